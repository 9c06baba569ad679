// Cells that remember: each integrates the signal it sees over time (a state with the signal
// as its rate) and differentiates for good once the integral passes a threshold. A source at
// the domain's centre makes the signal; cells near it differentiate first, and the front of
// differentiation moves out as the integrals of farther cells catch up, while the cells grow
// and divide (daughters inherit their mother's memory).
model signal_memory

param T = 6
param threshold = 1.5

time   { dt = 1e-4; end = T; frames = 60 }
domain { x = -12 .. 12; y = -12 .. 12; dx = 0.3 }
tissue { hexagonal(rows: 4, cols: 4, size: 1) }

cell types { naive, differentiated }

cells {
  growth_rate ~ lognormal(mean: 0.4, cv: 0.3)
  max_area    ~ lognormal(mean: 4, cv: 0.1)
}

species signal {
  diffusivity = 8
  reaction = 4 * exp(-(x^2 + y^2) / 2) - 0.2 * signal
}

state memory { initial = 0; rate = signal }    // copied to both daughters at division

rules {
  type = if cell.type == differentiated || cell.memory > threshold { differentiated } else { naive }
  growth_rate = if cell.type == differentiated { 0 } else { cell.growth_rate }
}

output { cells = [area, type, memory, signal]; grid = [signal] }
