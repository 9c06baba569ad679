// The seed program's default scene (PolyMorph, Mueller & Vetter 2025): one cell grows into a
// tissue (32 cells at t = 10 with the default seed, 32 to 39 over seeds 1 to 6: docs/models.md)
// while two morphogens diffuse, decay, and steer it.
model morphogen_growth

param T = 10                          // end time; polymorph run ... --set T=20

time   { dt = 1e-4; end = T; frames = 100 }
domain { x = -15 .. 15; y = -15 .. 15; dx = 0.3 }
tissue { load "single_cell.off" }     // a unit circle of 40 vertices

cell types { founder, growing, differentiated }

cells {
  growth_rate ~ lognormal(mean: 1, cv: 0.3)
  max_area    ~ lognormal(mean: pi, cv: 0.1)
}

kinetic k1 { inside ~ lognormal(mean: 1, cv: 0.3); outside = 1 }   // decay of c1
kinetic k2 = 0.1                                                    // decay of c2
kinetic k3 = 1                                                      // production of c1

species c1 {
  diffusivity { inside ~ lognormal(mean: 32, cv: 0.3, max: 64); outside = 32 }
  // produced by the founder cell, decays everywhere
  reaction = -k1 * c1 + (cell.type == founder) * k3
}

species c2 {
  diffusivity { inside ~ lognormal(mean: 32, cv: 0.3, max: 64); outside = 32 }
  boundary west = dirichlet(1)
  reaction = -k2 * c2
}

rules {
  // chemotaxis up the gradient of c2
  acceleration = 500 * grad(c2)
  type = if cell.index == 0 { founder }
         else if cell.type == differentiated || (c1 < 0.01 && t > T / 2) { differentiated }
         else { growing }
  growth_rate = if cell.type == differentiated { 0 } else { cell.growth_rate }
}

output { cells = [area, type, c1, c2]; grid = [c1, c2] }   // 100 frames: every 1000 steps
