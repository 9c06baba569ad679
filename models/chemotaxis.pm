// Chemotaxis: a cluster of seven cells migrates up a gradient of an attractant supplied at
// the east wall. The cells take the attractant up, so the cluster sharpens the gradient it
// follows; cells at the front (highest concentration) become leaders and adhere less to the rest.
model chemotaxis

param strength = 300       // chemotactic acceleration per unit gradient
param T = 5

time   { dt = 1e-4; end = T; frames = 50 }
domain { x = -12 .. 12; y = -6 .. 6; dx = 0.2 }
tissue { load "cluster7.off" }

cell types { follower, leader }

cells {
  growth_rate ~ constant(0)
  max_area    ~ constant(10)
  motility    ~ lognormal(mean: 1, cv: 0.2, max: 2)    // cell-to-cell variability
}

kinetic uptake { inside ~ lognormal(mean: 2, cv: 0.3); outside = 0 }

species attractant {
  diffusivity { inside = 5; outside = 10 }
  boundary east = dirichlet(1)
  initial = (x + 12) / 24                                 // a linear ramp to start
  reaction = -uptake * attractant
}

rules {
  acceleration = strength * cell.motility * grad(attractant)
  type = if attractant > 0.6 { leader } else { follower }
}

contact {
  adhesion = if a.type == b.type { 1e6 } else { 5e5 }
}

// Switch the guidance off near the end to watch the cluster relax.
event stop when t > 0.8 * T { set strength = 0 }

output { every = 1000; cells = [area, type, motility, attractant]; grid = [attractant, uptake] }
