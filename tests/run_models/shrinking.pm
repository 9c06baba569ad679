// Cells that shrink to nothing: a negative growth rate takes the target area below zero and
// the mechanics removes the cells (area below min_area); the run says so (tests/run.rs).
model shrinking
time { dt = 1e-4; end = 0.4; frames = 4 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { circle(radius: 1, vertices: 40) }
rules { growth_rate = -10 }
