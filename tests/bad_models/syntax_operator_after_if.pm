// Wrong on purpose: an operator after an `if` expression that is not in parentheses.
model syntax_operator_after_if

param T = 1
param K = 0.5

time   { dt = 1e-3; end = T; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { circle(radius: 1, vertices: 20) }

cell types { founder, growing }

cells {
  growth_rate ~ lognormal(mean: 1, cv: 0.3)
}

kinetic k1 = 0.1

species c1 {
  diffusivity = 1
  boundary west = dirichlet(1)
  reaction = -k1 * c1 + (cell.type == founder) * K
}

rules {
  acceleration = 10 * grad(c1)
  type = if cell.index == 0 { founder } else { growing }
  growth_rate = if c1 > 0.5 { cell.growth_rate } else { 0 } * 2
}

output { cells = [area, type, c1]; grid = [c1] }
