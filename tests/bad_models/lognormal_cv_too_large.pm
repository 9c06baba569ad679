// Wrong on purpose: a lognormal whose coefficient of variation overflows sigma^2.
model lognormal_cv_too_large

time   { dt = 1e-3; end = 1; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { circle(radius: 1, vertices: 20) }

cells {
  growth_rate ~ lognormal(mean: 1, cv: 1e200)
}
