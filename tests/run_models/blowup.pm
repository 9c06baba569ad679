// Autocatalysis without a limit: u grows without bound and overflows to infinity in a few
// hundred steps; the run must stop with exit 3 naming the species and the node.
model blowup
time   { dt = 1e-3; end = 1; frames = 10 }
domain { x = -1 .. 1; y = -1 .. 1; dx = 0.1 }
species u {
  diffusivity = 0.01
  initial = 1 + 0.5 * exp(-(x * x + y * y) / 0.1)
  reaction = 100 * u * u
}
