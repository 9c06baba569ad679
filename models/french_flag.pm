// Wolpert's French flag: a morphogen made at the west edge diffuses and decays into a sheet of
// cells, which read its local level with two thresholds and take one of three fates.
model french_flag
param T = 3
param k = 0.5                  // decay rate: decay length sqrt(D / k) = 2
param high = 0.14              // blue above this level ...
param low = 0.02               // ... white above this, red below
time   { dt = 1e-4; end = T; frames = 30 }
domain { x = -6 .. 6; y = -3 .. 3; dx = 0.1 }
tissue { hexagonal(rows: 6, cols: 12, size: 0.5) }
cell types { blue: "#0055a4", white: "#ffffff", red: "#ef4135" }   // the flag's own colours
cells {
  growth_rate ~ constant(0)    // a fixed sheet: no growth, no division
  max_area    ~ constant(100)
}
species m {
  diffusivity = 2
  boundary west = dirichlet(1)
  reaction = -k * m
}
rules { type = if m > high { blue } else if m > low { white } else { red } }
output { cells = [area, type, m]; grid = [m] }
