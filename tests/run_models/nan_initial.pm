// An initial value that is not a number where x <= 0: the run must stop at t = 0 with exit 3,
// before any frame (tests/run.rs).
model nan_initial
time { dt = 1e-4; end = 0.01; frames = 1 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { none }
species c1 { diffusivity = 1; initial = log(x) }
