// A growth rate that flings the vertices apart within two steps: the run must stop with exit 3
// (tests/run.rs), not lose the cell or remesh its edges without end.
model runaway_growth
time { dt = 1e-4; end = 0.01; frames = 100 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { circle(radius: 1, vertices: 40) }
cells { growth_rate = 1e300 }
