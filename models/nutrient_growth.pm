// Nutrient-limited growth: a nutrient enters from every edge of the domain and is consumed by
// the cells; each cell grows at a Monod rate of its local nutrient level, so the colony's
// core starves and growth continues at the rim.
model nutrient_growth
param T = 8
param uptake = 4               // consumption rate inside cells
param half = 0.3               // nutrient level of half-maximal growth
time   { dt = 1e-4; end = T; frames = 80 }
domain { x = -10 .. 10; y = -10 .. 10; dx = 0.25 }
tissue { circle(radius: 1, vertices: 40) }
species n {
  diffusivity = 2
  boundary all = dirichlet(1)
  initial = 1
  reaction = -uptake * inside * n
}
rules { growth_rate = cell.growth_rate * n / (n + half) }
output { cells = [area, n, growth_rate]; grid = [n] }
