// An exploding reaction: c' = c^2 from c = 1 has the solution 1 / (1 - t), which blows up at
// t = 1. The run must stop with exit 3 at the first non-finite value, keeping the frames
// before it, instead of writing fields full of infinity and NaN.
model explode
time   { dt = 1e-3; end = 2; frames = 20 }
domain { x = 0 .. 1; y = 0 .. 1; dx = 0.1 }
species c {
  diffusivity = 0.01
  initial = 1
  reaction = c^2
}
