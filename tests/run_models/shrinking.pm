// A cell that shrinks below min_area over many steps: the mechanics removes it, and the run
// says so (tests/run.rs).
model shrinking
time { dt = 1e-4; end = 0.05; frames = 5 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { circle(radius: 0.3, vertices: 20) }
cells { growth_rate = -10 }
mechanics { min_area = 0.1 }
