// A bistable toggle switch (two genes that repress each other; Gardner, Cantor & Collins
// 2000) in every cell of a sheet, tipped by a morphogen made at the west edge. The morphogen
// is switched off at t = 5 and fades, but the cells keep the fate it set: the border between
// the two fates stays where the gradient put it. Rules that read the morphogen alone would
// lose it (hysteresis needs a state).
model toggle_switch

param T = 12
param source = 1        // the morphogen at the west edge, until `fade`
param a = 3             // the genes' maximal production
param n = 2.5           // cooperativity of the repression
param push = 4          // how strongly the morphogen drives u (it flips cells where m > 0.15)

time   { dt = 1e-4; end = T; frames = 60 }
domain { x = -6 .. 6; y = -3 .. 3; dx = 0.1 }
tissue { hexagonal(rows: 6, cols: 12, size: 0.5) }   // the French flag's sheet

cell types { anterior, posterior }

cells {
  growth_rate ~ constant(0)
  max_area    ~ constant(100)
}

species m {
  diffusivity = 2
  boundary west = dirichlet(source)
  reaction = -0.5 * m
}

state u { initial = 0; rate = a / (1 + v^n) - u + push * m }
state v { initial = 2; rate = a / (1 + u^n) - v }

rules { type = if cell.u > cell.v { anterior } else { posterior } }

event fade at 5 { set source = 0 }

numerics { cell_method = rk4; cell_dt = 0.01 }
output { cells = [area, type, u, v, m]; grid = [m] }
