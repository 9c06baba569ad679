// A wide domain for docs/models.md's pictures (20 x 4): a French flag along a channel. A
// morphogen made at the west end diffuses and decays along a fixed strip of cells, which
// read it with two thresholds. Not a bundled model: docs/models/pictures.sh runs it.
model wide_channel
param T = 5
param k = 0.2                  // decay rate: decay length sqrt(D / k) = 4.5
param high = 0.23              // blue above this (the west third) ...
param low = 0.05               // ... white above this, red below
time   { dt = 1e-4; end = T; frames = 20 }
domain { x = -10 .. 10; y = -2 .. 2; dx = 0.1 }
tissue { hexagonal(rows: 3, cols: 20, size: 0.5) }
cell types { blue: "#0055a4", white: "#ffffff", red: "#ef4135" }
cells {
  growth_rate ~ constant(0)
  max_area    ~ constant(100)
}
species m {
  diffusivity = 4
  boundary west = dirichlet(1)
  reaction = -k * m
}
rules { type = if m > high { blue } else if m > low { white } else { red } }
output { cells = [area, type, m]; grid = [m] }
