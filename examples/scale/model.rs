//! The scale scenes: a sheet of hexagonal cells with the default scene's chemistry, rules and
//! numerics, on a grid of spacing `DX` just larger than the sheet.

/// Circumradius of the cells: 8 vertices per side at the default longest edge (0.2), 48 per
/// cell, as the seed's 100,000-cell figure (about 4.5 million vertices) assumes.
pub const SIZE: f64 = 1.5;

/// Grid spacing (close to the default scene's 0.3, in proportion to the larger cells).
pub const DX: f64 = 0.41;

/// Half the width of the sheet's bounding square.
fn half_extent(rows: usize, cols: usize) -> f64 {
    let x = (cols as f64 + 0.5) * 3f64.sqrt() / 2.0 * SIZE;
    let y = (3.0 * rows as f64 + 1.0) * SIZE / 4.0;
    x.max(y)
}

/// The fewest grid nodes per side that hold the sheet with a margin of two cells.
#[allow(dead_code)]
pub fn nodes_for(rows: usize, cols: usize) -> usize {
    let half = half_extent(rows, cols) + 2.0 * SIZE;
    (2.0 * half / DX).ceil() as usize + 1
}

/// The model text of a rows x cols sheet on a nodes x nodes grid.
pub fn model(rows: usize, cols: usize, nodes: usize) -> String {
    let half = DX * (nodes - 1) as f64 / 2.0;
    assert!(
        half >= half_extent(rows, cols),
        "a {nodes}-node grid is too small for {rows} x {cols} cells"
    );
    format!(
        "model hex_{rows}x{cols}
param T = 10
time   {{ dt = 1e-4; end = T; frames = 1 }}
domain {{ x = -{half} .. {half}; y = -{half} .. {half}; dx = {DX} }}
tissue {{ hexagonal(rows: {rows}, cols: {cols}, size: {SIZE}) }}
cell types {{ founder, growing, differentiated }}
cells {{
  growth_rate ~ lognormal(mean: 1, cv: 0.3)
  max_area    ~ lognormal(mean: 12, cv: 0.1)
}}
kinetic k1 {{ inside ~ lognormal(mean: 1, cv: 0.3); outside = 1 }}
kinetic k2 = 0.1
kinetic k3 = 1
species c1 {{
  diffusivity {{ inside ~ lognormal(mean: 32, cv: 0.3, max: 64); outside = 32 }}
  reaction = -k1 * c1 + (cell.type == founder) * k3
}}
species c2 {{
  diffusivity {{ inside ~ lognormal(mean: 32, cv: 0.3, max: 64); outside = 32 }}
  boundary west = dirichlet(1)
  reaction = -k2 * c2
}}
rules {{
  acceleration = 500 * grad(c2)
  type = if cell.index == 0 {{ founder }}
         else if cell.type == differentiated || (c1 < 0.01 && t > T / 2) {{ differentiated }}
         else {{ growing }}
  growth_rate = if cell.type == differentiated {{ 0 }} else {{ cell.growth_rate }}
}}
output {{ cells = [area, type, c1, c2]; grid = [c1, c2] }}
"
    )
}
