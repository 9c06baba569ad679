// Wound healing: a disc of cells is removed from a growing sheet at t = 0.5; the cells around
// the wound grow and divide into the gap, pulled by a morphogen released by the wound edge.
model wound_healing
param T = 5
param radius = 1.6             // of the wound
time   { dt = 1e-4; end = T; frames = 50 }
domain { x = -7 .. 7; y = -7 .. 7; dx = 0.2 }
tissue { hexagonal(rows: 8, cols: 8, size: 0.6) }
cells {
  growth_rate ~ lognormal(mean: 0.4, cv: 0.3)
  max_area    ~ lognormal(mean: 1.2, cv: 0.1)
}
kinetic release { inside = 0; outside = 1 }   // the signal is made where there are no cells
species s {
  diffusivity = 1
  reaction = release * (norm(vec(x, y)) < 2 * radius) - 2 * s
}
rules {
  acceleration = 200 * grad(s)
  growth_rate = cell.growth_rate * (1 + 4 * s)
}
event wound at 0.5 { remove cells where norm(cell.centroid) < radius }
output { cells = [area, s]; grid = [s] }
