// Wrong on purpose: a normal drawn within bounds far narrower than its sd (nearly every draw
// would be redrawn).
model normal_window_too_narrow

time   { dt = 1e-3; end = 1; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { circle(radius: 1, vertices: 20) }

cells {
  growth_rate ~ normal(mean: 0, sd: 1e300, min: -1, max: 1)
}
