// A small growing sheet with two types, type-dependent adhesion and a removal event: the
// engine's test scene without species (tests/run.rs).
model sheet
param T = 0.2
param DT = 1e-4
time { dt = DT; end = T; frames = 40 }
domain { x = -10 .. 10; y = -10 .. 10; dx = 0.5 }
tissue { hexagonal(rows: 4, cols: 5, size: 1) }
cell types { a, b }
rules { type = if cell.index < 10 { a } else { b } }
contact { adhesion = if a.type == b.type { 1e6 } else { 2e5 } }
event cut at 0.1 { remove cells where cell.centroid.x > 2 }
output { cells = [area, type, age, growth_rate] }
