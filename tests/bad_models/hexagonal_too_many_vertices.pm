// Wrong on purpose: a sheet of a million by a million cells, far more vertices than a run
// can hold.
model hexagonal_too_many_vertices

time   { dt = 1e-4; end = 0.01; frames = 10 }
domain { x = -1e7 .. 1e7; y = -1e7 .. 1e7; dx = 1e5 }
tissue { hexagonal(rows: 1000000, cols: 1000000, size: 1) }
