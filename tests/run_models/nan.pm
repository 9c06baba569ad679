// A rule that turns into NaN at t > 0.0025: the run must stop with exit 3 (tests/run.rs).
model nan
time { dt = 1e-4; end = 0.01; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { circle(radius: 1, vertices: 40) }
rules { acceleration = vec(if t > 0.0025 { log(cell.age - 1) } else { 0 }, 0) }
