// A four-cell colony that grows and divides while it makes and loses a morphogen: the sweep
// tests' model (tests/sweep.rs, .ci/slurm_test.sh). Two params to vary, random growth rates so
// that replicates differ, and short enough that a dozen runs take a few seconds.
model colony

param k = 1          // decay rate of m
param g = 2          // mean growth rate

time   { dt = 1e-4; end = 0.05; frames = 5 }
domain { x = -4 .. 4; y = -4 .. 4; dx = 0.25 }
tissue { hexagonal(rows: 2, cols: 2, size: 0.8) }

cells {
  growth_rate ~ lognormal(mean: g, cv: 0.3)
  max_area    ~ lognormal(mean: 1.8, cv: 0.1)
}

species m {
  diffusivity = 1
  reaction = -k * m + (cell.index == 0) * 5
}

rules { acceleration = 100 * grad(m) }

output { cells = [area, m]; grid = [m] }
