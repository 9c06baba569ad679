// Cell sorting by differential adhesion (Steinberg): two cell types, mixed at random in a sheet,
// adhere more strongly to their own kind and pay a higher line tension at the mixed interfaces,
// so like cells gather into patches as the sheet grows.
model cell_sorting
param T = 4
time   { dt = 1e-4; end = T; frames = 40 }
domain { x = -8 .. 8; y = -8 .. 8; dx = 0.25 }
tissue { hexagonal(rows: 6, cols: 6, size: 0.6) }
cell types { dark, light }
cells {
  coin ~ uniform(min: 0, max: 1)               // drawn once per cell: its type
}
rules {
  type = if cell.coin < 0.5 { dark } else { light }
  line_tension = if cell.type == dark { 2e4 } else { 1e4 }
}
contact {
  adhesion = if a.type == b.type { 2e6 } else { 2e5 }
}
output { cells = [area, type, neighbours] }
