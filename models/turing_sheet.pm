// A Turing pattern in a growing tissue: Schnakenberg kinetics run inside the cells of a
// hexagonal sheet whose cells slowly grow (without dividing), so the pattern is laid down on
// an expanding domain. The activator u diffuses slowly, the
// substrate v fast; the uniform state u = a + b, v = b / (a + b)^2 is unstable to spots.
model turing_sheet

param a = 0.1
param b = 0.9
param gamma = 1          // reaction speed
param T = 20

time   { dt = 1e-4; end = T; frames = 100 }
domain { x = -8 .. 8; y = -8 .. 8; dx = 0.2 }
tissue { load "hex_sheet.off" }      // 6 x 6 hexagonal cells

cells {
  growth_rate ~ constant(0.05)        // slow growth: the target area rises by 1 over T ...
  max_area    ~ constant(100)         // ... and no division
}

species u {
  diffusivity { inside = 0.05; outside = 0.05 }
  initial = a + b + 0.01 * sin(3.1 * x) * cos(2.3 * y)
  reaction = inside * gamma * (a - u + u^2 * v)
}

species v {
  diffusivity = 2
  initial = b / (a + b)^2
  reaction = inside * gamma * (b - u^2 * v)
}

numerics { chemistry_dt = 1e-3 }      // the chemistry steps once per 10 mechanics steps

output { every = 2000; cells = [area, u, v]; grid = [u, v] }
