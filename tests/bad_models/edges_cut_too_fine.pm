// Wrong on purpose: edges at most 1e-9 long would cut one unit circle into 6e9 vertices.
model edges_cut_too_fine

time   { dt = 1e-4; end = 0.01; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { circle(radius: 1, vertices: 40) }
mechanics { max_edge_length = 1e-9; min_edge_length = 1e-10 }
