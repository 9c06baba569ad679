// A clock in every cell: a Goodwin oscillator (a gene's mRNA makes a protein, which makes a
// repressor of the gene; Goodwin 1965; period about 8 here). The cells secrete a signal s with
// the repressor, and s feeds every cell's gene, which pulls the clocks together. The clock
// gates division: a cell grows only while its repressor is near its peak, so cells divide at
// one phase of their clock.
model clock_division

param T = 24
param n = 20            // the repression's Hill exponent (the loop oscillates above 8 with equal decays)
param b = 0.5           // decay of the three
param coupling = 0.2    // how strongly the signal feeds the gene (it pulls the clocks together)
param gate = 1.3        // cells grow while their repressor is above this: near the clock's peak

time   { dt = 1e-4; end = T; frames = 80 }
domain { x = -12 .. 12; y = -12 .. 12; dx = 0.4 }
tissue { hexagonal(rows: 3, cols: 3, size: 1) }

cells {
  growth_rate ~ lognormal(mean: 0.3, cv: 0.2)
  max_area    ~ lognormal(mean: 4, cv: 0.1)
}

species s {
  diffusivity = 2
  reaction = -0.5 * s
}

state mrna {
  initial ~ uniform(min: 0, max: 2)   // each cell starts at its own phase
  rate = 1 / (1 + repressor^n) + coupling * s - b * mrna
}
state protein { initial = 0.5; rate = mrna - b * protein }
state repressor {
  initial = 0.5
  rate = protein - b * repressor
  exchange s = 0.2 * repressor * cell.area    // secreted in proportion to the repressor
}

rules {
  growth_rate = if repressor > gate { cell.growth_rate } else { 0 }
}

numerics { cell_method = rk4; cell_dt = 0.01 }
output { cells = [area, mrna, protein, repressor, s]; grid = [s] }
