// Bending too stiff for dt: the cell turns inside out in one step, and the run stops with
// exit 3 naming the stiffness (tests/run.rs).
model stiff_bending
time { dt = 1e-4; end = 0.005; frames = 5 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { circle(radius: 1, vertices: 40) }
mechanics { bending_stiffness = 1000 }
