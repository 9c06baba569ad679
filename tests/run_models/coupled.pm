// Every coupling at once on a small grid: per-cell diffusivity and kinetics (scatter), a
// species carried by the moving cells (velocity field, advection), a reaction that reads the
// cell type, rules that read concentrations and gradients (gather), growth and division.
model coupled
param T = 0.2
time   { dt = 1e-4; end = T; frames = 40 }
domain { x = -4 .. 4; y = -4 .. 4; dx = 0.2 }
tissue { hexagonal(rows: 2, cols: 2, size: 0.8) }
cell types { source, other }
cells {
  growth_rate ~ lognormal(mean: 2, cv: 0.3)
  max_area    ~ lognormal(mean: 1.8, cv: 0.1)
}
kinetic k { inside ~ lognormal(mean: 1, cv: 0.3); outside = 0.5 }
species a {
  diffusivity { inside ~ lognormal(mean: 1, cv: 0.3, max: 2); outside = 1 }
  reaction = -k * a + (cell.type == source) * 5
}
species b {
  diffusivity = 0.5
  advection = on
  boundary west = dirichlet(1 + 0.1 * y)
  reaction = -0.2 * b
}
rules {
  type = if cell.index == 0 { source } else { other }
  acceleration = 300 * grad(b)
  growth_rate = cell.growth_rate * (1 + a)
}
output { cells = [area, type, a, b, k]; grid = [a, b, k, parent, inside, velocity, diffusivity_a, grad_b] }
