// c' = r c^2 from c = 1 blows up at t = 1 / r: with r = 1 the run ends at t = 0.05, with
// r = 100 it overflows soon after t = 0.01 and stops with exit 3. A sweep with a failing run
// (tests/sweep.rs).
model explode
param r = 1
time   { dt = 1e-3; end = 0.05; frames = 5 }
domain { x = 0 .. 1; y = 0 .. 1; dx = 0.1 }
species c {
  diffusivity = 0.01
  initial = 1
  reaction = r * c^2
}
