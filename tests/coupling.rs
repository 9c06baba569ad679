//! The tissue-grid coupling (physics.md section 6): scatter against a brute-force even-odd
//! search, fill, the velocity field's three exterior rules, gather against exact fields and
//! a node-by-node reference, and bitwise determinism across thread counts.

mod common;

use common::with_threads;
use polymorph::coupling::{
    Coupling, CouplingError, Exterior, GridGeometry, NO_PARENT, fill, interpolate,
};
use polymorph::mechanics::Tissue;
use polymorph::mechanics::tissue::point_in_polygon;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every node's parent by the definition: the lowest-index cell whose even-odd test contains
/// the node's position.
fn brute_force_parent(g: &GridGeometry, t: &Tissue) -> Vec<u32> {
    let mut out = vec![NO_PARENT; g.len()];
    for j in 0..g.ny {
        for i in 0..g.nx {
            let (px, py) = (g.node_x(i), g.node_y(j));
            for p in 0..t.cell_count() {
                let r = t.range(p);
                if point_in_polygon(&t.x[r.clone()], &t.y[r], px, py) {
                    out[g.index(i, j)] = p as u32;
                    break;
                }
            }
        }
    }
    out
}

fn assert_parents(g: &GridGeometry, t: &Tissue, c: &Coupling, what: &str) {
    let expect = brute_force_parent(g, t);
    for (k, (&a, &b)) in c.parent().iter().zip(&expect).enumerate() {
        assert_eq!(
            a,
            b,
            "{what}: node ({}, {}) at ({}, {})",
            k % g.nx,
            k / g.nx,
            g.node_x(k % g.nx),
            g.node_y(k / g.nx)
        );
    }
}

#[test]
fn first_node_at_or_after_agrees_with_comparing_every_node() {
    let g = GridGeometry::new(7, 5, -0.3, 0.1, 0.1, 0.7).unwrap();
    let on_node = g.node_x(3);
    for v in [
        -1.0,
        -0.3,
        -0.2,
        0.0,
        on_node,
        on_node + 1e-17,
        0.3,
        0.31,
        5.0,
    ] {
        let expect = (0..g.nx).find(|&i| g.node_x(i) >= v).unwrap_or(g.nx);
        assert_eq!(g.first_col_at_or_after(v), expect, "x = {v}");
        let expect = (0..g.ny).find(|&j| g.node_y(j) >= v).unwrap_or(g.ny);
        assert_eq!(g.first_row_at_or_after(v), expect, "y = {v}");
    }
    assert_eq!(g.first_col_at_or_after(f64::NEG_INFINITY), 0);
    assert_eq!(g.first_col_at_or_after(f64::INFINITY), g.nx);
    // Spacing below the origin's rounding step: nodes coincide in groups, and the guess from
    // the scaled offset is several nodes off (the binary-search path).
    let g = GridGeometry::new(64, 64, 1e6, -1e6, 3e-11, 7e-11).unwrap();
    for k in 0..200 {
        let v = 1e6 + (k as f64 - 50.0) * 1.3e-11;
        let expect = (0..g.nx).find(|&i| g.node_x(i) >= v).unwrap_or(g.nx);
        assert_eq!(g.first_col_at_or_after(v), expect, "x = {v}");
        let v = -1e6 + (k as f64 - 50.0) * 2.9e-11;
        let expect = (0..g.ny).find(|&j| g.node_y(j) >= v).unwrap_or(g.ny);
        assert_eq!(g.first_row_at_or_after(v), expect, "y = {v}");
    }
}

/// A star-shaped polygon: increasing angles, radii in [0.4 r, r].
fn star(rng: &mut ChaCha8Rng, cx: f64, cy: f64, r: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut angles: Vec<f64> = (0..n)
        .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
        .collect();
    angles.sort_by(f64::total_cmp);
    angles
        .iter()
        .map(|a| {
            let rr = r * rng.random_range(0.4..1.0);
            (cx + rr * a.cos(), cy + rr * a.sin())
        })
        .unzip()
}

/// Moves every vertex onto the nearest grid node: vertices on nodes, horizontal edges along
/// rows and vertical edges through nodes (the ties of the even-odd rule).
fn snap(g: &GridGeometry, t: &mut Tissue) {
    for k in 0..t.vertex_count() {
        let i = ((t.x[k] - g.x0) / g.dx).round();
        let j = ((t.y[k] - g.y0) / g.dy).round();
        t.x[k] = g.x0 + i * g.dx;
        t.y[k] = g.y0 + j * g.dy;
    }
}

fn random_tissue(g: &GridGeometry, kind: u8, snapped: bool, seed: u64) -> Tissue {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (w, h) = ((g.nx - 1) as f64 * g.dx, (g.ny - 1) as f64 * g.dy);
    let mut t = Tissue::new();
    match kind {
        // Random star polygons, overlapping each other and the grid's edges.
        0 => {
            let cells = rng.random_range(1..10);
            for _ in 0..cells {
                let cx = g.x0 + rng.random_range(-0.2..1.2) * w;
                let cy = g.y0 + rng.random_range(-0.2..1.2) * h;
                let r = rng.random_range(0.3..4.0) * g.dx.max(g.dy);
                let n = rng.random_range(3..24);
                let (xs, ys) = star(&mut rng, cx, cy, r, n);
                t.push_cell(&xs, &ys, 0, 0.0);
            }
        }
        // A jittered hexagonal sheet, possibly sticking out of the grid.
        _ => {
            let size = rng.random_range(1.0..4.0) * g.dx.max(g.dy);
            let rows = rng.random_range(1..6);
            let cols = rng.random_range(1..6);
            let cx = g.x0 + rng.random_range(0.0..1.0) * w;
            let cy = g.y0 + rng.random_range(0.0..1.0) * h;
            t = Tissue::hexagonal(rows, cols, size, cx, cy, 0.05 * size, 0.4 * size);
            let jit = 0.05 * size;
            for k in 0..t.vertex_count() {
                t.x[k] += rng.random_range(-jit..jit);
                t.y[k] += rng.random_range(-jit..jit);
            }
        }
    }
    if snapped {
        snap(g, &mut t);
    }
    t
}

fn grid_strategy() -> impl Strategy<Value = GridGeometry> {
    (
        2usize..40,
        2usize..40,
        -5.0f64..5.0,
        -5.0f64..5.0,
        0.05f64..0.6,
        0.05f64..0.6,
    )
        .prop_map(|(nx, ny, x0, y0, dx, dy)| GridGeometry::new(nx, ny, x0, y0, dx, dy).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]

    /// The rasteriser gives every node the brute-force parent: on the first scatter, after the
    /// tissue moved a little (previous parents in place), after a cell was removed (indices
    /// compacted) and after a cell was appended (as a division appends daughter 2).
    #[test]
    fn scatter_matches_brute_force(
        g in grid_strategy(),
        kind in 0u8..2,
        snapped in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let mut t = random_tissue(&g, kind, snapped, seed);
        let mut c = Coupling::new(g).unwrap();
        c.scatter(&t).unwrap();
        assert_parents(&g, &t, &c, "first scatter");

        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9);
        let (sx, sy) = (rng.random_range(-0.5..0.5) * g.dx, rng.random_range(-0.5..0.5) * g.dy);
        for k in 0..t.vertex_count() {
            t.x[k] += sx + rng.random_range(-0.05..0.05) * g.dx;
            t.y[k] += sy + rng.random_range(-0.05..0.05) * g.dy;
        }
        if snapped {
            snap(&g, &mut t);
        }
        c.scatter(&t).unwrap();
        assert_parents(&g, &t, &c, "after moving");

        let mut keep = vec![true; t.cell_count()];
        keep[rng.random_range(0..t.cell_count())] = false;
        t.retain_cells(&keep);
        c.scatter(&t).unwrap();
        assert_parents(&g, &t, &c, "after removing a cell");

        let (cx, cy) = (g.node_x(g.nx / 2) + 0.3 * g.dx, g.node_y(g.ny / 2) + 0.3 * g.dy);
        let (xs, ys) = star(&mut rng, cx, cy, 2.0 * g.dx.max(g.dy), 9);
        t.push_cell(&xs, &ys, 0, 0.0);
        c.scatter(&t).unwrap();
        assert_parents(&g, &t, &c, "after appending a cell");
    }
}

/// A 40 x 40 grid with dx = dy = 0.25 from the origin, and a jittered 4 x 5 hexagonal sheet
/// whose left column sticks out of the grid.
fn sheet_scene() -> (GridGeometry, Tissue) {
    let g = GridGeometry::new(40, 40, 0.0, 0.0, 0.25, 0.25).unwrap();
    let mut t = Tissue::hexagonal(4, 5, 1.0, 4.0, 5.0, 0.05, 0.3);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for k in 0..t.vertex_count() {
        t.x[k] += rng.random_range(-0.03..0.03);
        t.y[k] += rng.random_range(-0.03..0.03);
    }
    (g, t)
}

fn node_field(g: &GridGeometry, f: impl Fn(f64, f64) -> f64) -> Vec<f64> {
    let mut v = vec![0.0; g.len()];
    for j in 0..g.ny {
        for i in 0..g.nx {
            v[g.index(i, j)] = f(g.node_x(i), g.node_y(j));
        }
    }
    v
}

#[test]
fn the_sheet_scene_covers_the_cases() {
    let (g, t) = sheet_scene();
    let mut c = Coupling::new(g).unwrap();
    c.scatter(&t).unwrap();
    // Some cell reaches the grid's left edge (the one-sided gradient), every cell has nodes.
    assert!((0..g.ny).any(|j| c.parent()[g.index(0, j)] != NO_PARENT));
    for p in 0..t.cell_count() {
        assert!(c.node_count(p).unwrap() > 0, "cell {p}");
    }
}

#[test]
fn fill_writes_cell_values_and_background_and_forgets_cells_that_left() {
    let (g, mut t) = sheet_scene();
    let mut c = Coupling::new(g).unwrap();
    c.scatter(&t).unwrap();
    let per_cell: Vec<f64> = (0..t.cell_count()).map(|p| 10.0 + p as f64).collect();
    let mut out = vec![f64::NAN; g.len()];
    let mut inside = vec![f64::NAN; g.len()];
    c.fill(&per_cell, -1.0, &mut out).unwrap();
    c.fill_inside(&mut inside).unwrap();
    for k in 0..g.len() {
        let p = c.parent()[k];
        let (v, ins) = if p == NO_PARENT {
            (-1.0, 0.0)
        } else {
            (per_cell[p as usize], 1.0)
        };
        assert_eq!(out[k], v);
        assert_eq!(inside[k], ins);
    }
    // The tissue moves far away: every node it covered gets the background, not a stale
    // cell value (the seed's program only updates the tissue's bounding box).
    for x in &mut t.x {
        *x += 100.0;
    }
    c.scatter(&t).unwrap();
    c.fill(&per_cell, -1.0, &mut out).unwrap();
    assert!(out.iter().all(|&v| v == -1.0));
    assert!(c.parent().iter().all(|&p| p == NO_PARENT));
}

#[test]
fn gather_of_a_constant_field_is_that_constant_with_zero_gradient() {
    let (g, t) = sheet_scene();
    let mut c = Coupling::new(g).unwrap();
    c.scatter(&t).unwrap();
    let field = vec![3.7; g.len()];
    let n = t.cell_count();
    let (mut m, mut gx, mut gy) = (vec![0.0; n], vec![1.0; n], vec![1.0; n]);
    c.gather(&t, &field, &mut m, Some((&mut gx, &mut gy)))
        .unwrap();
    for p in 0..n {
        assert!(
            (m[p] - 3.7).abs() <= 4.0 * f64::EPSILON * 3.7,
            "cell {p}: {}",
            m[p]
        );
        assert_eq!((gx[p], gy[p]), (0.0, 0.0));
    }
}

#[test]
fn gather_of_a_linear_field_gives_its_gradient_and_its_value_at_the_mean_node() {
    let (g, t) = sheet_scene();
    let mut c = Coupling::new(g).unwrap();
    c.scatter(&t).unwrap();
    let (a, b, c0) = (0.7, -1.3, 2.0);
    let field = node_field(&g, |x, y| a * x + b * y + c0);
    let n = t.cell_count();
    let (mut m, mut gx, mut gy) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    c.gather(&t, &field, &mut m, Some((&mut gx, &mut gy)))
        .unwrap();
    let (mut sx, mut sy, mut cnt) = (vec![0.0; n], vec![0.0; n], vec![0usize; n]);
    for (k, &p) in c.parent().iter().enumerate() {
        if p != NO_PARENT {
            sx[p as usize] += g.node_x(k % g.nx);
            sy[p as usize] += g.node_y(k / g.nx);
            cnt[p as usize] += 1;
        }
    }
    for p in 0..n {
        assert!(
            (gx[p] - a).abs() < 1e-12 && (gy[p] - b).abs() < 1e-12,
            "cell {p}"
        );
        let (mx, my) = (sx[p] / cnt[p] as f64, sy[p] / cnt[p] as f64);
        assert!((m[p] - (a * mx + b * my + c0)).abs() < 1e-12, "cell {p}");
    }
    // The mean without gradients is the same number.
    let mut m2 = vec![0.0; n];
    c.gather(&t, &field, &mut m2, None).unwrap();
    assert_eq!(m, m2);
}

/// The reference gradient, node by node: central inside, one-sided on the edge.
fn reference_gradient(g: &GridGeometry, f: &[f64], i: usize, j: usize) -> (f64, f64) {
    let at = |i: usize, j: usize| f[j * g.nx + i];
    let gx = match i {
        0 => (at(1, j) - at(0, j)) / g.dx,
        _ if i == g.nx - 1 => (at(i, j) - at(i - 1, j)) / g.dx,
        _ => (at(i + 1, j) - at(i - 1, j)) / (2.0 * g.dx),
    };
    let gy = match j {
        0 => (at(i, 1) - at(i, 0)) / g.dy,
        _ if j == g.ny - 1 => (at(i, j) - at(i, j - 1)) / g.dy,
        _ => (at(i, j + 1) - at(i, j - 1)) / (2.0 * g.dy),
    };
    (gx, gy)
}

#[test]
fn gather_equals_node_order_sums_bitwise() {
    let (g, t) = sheet_scene();
    let mut c = Coupling::new(g).unwrap();
    c.scatter(&t).unwrap();
    let field = node_field(&g, |x, y| (1.3 * x).sin() * (0.7 * y).cos() + 0.1 * x * y);
    let n = t.cell_count();
    let (mut m, mut gx, mut gy) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    c.gather(&t, &field, &mut m, Some((&mut gx, &mut gy)))
        .unwrap();
    let mut sums = vec![(0.0, 0.0, 0.0, 0usize); n];
    for j in 0..g.ny {
        for i in 0..g.nx {
            let p = c.parent()[g.index(i, j)];
            if p != NO_PARENT {
                let (a, b) = reference_gradient(&g, &field, i, j);
                let s = &mut sums[p as usize];
                s.0 += field[g.index(i, j)];
                s.1 += a;
                s.2 += b;
                s.3 += 1;
            }
        }
    }
    for p in 0..n {
        let (s, sx, sy, k) = sums[p];
        let k = k as f64;
        assert_eq!((m[p], gx[p], gy[p]), (s / k, sx / k, sy / k), "cell {p}");
    }
}

#[test]
fn a_cell_without_nodes_gets_the_bilinear_value_at_its_centroid() {
    let g = GridGeometry::new(20, 20, 0.0, 0.0, 0.5, 0.5).unwrap();
    // A tiny cell between nodes (4, 6), (5, 6), (4, 7), (5, 7), and one large cell.
    let mut t = Tissue::circle(0.1, 12, 2.3, 3.15);
    let big = Tissue::circle(2.0, 40, 7.0, 7.0);
    t.push_cell(&big.x, &big.y, 0, 0.0);
    let mut c = Coupling::new(g).unwrap();
    c.scatter(&t).unwrap();
    assert_eq!(c.node_count(0), Some(0));
    assert!(c.node_count(1).unwrap() > 0);
    let (cx, cy) = t.centroid(0);

    let f = |x: f64, y: f64| x * x + (2.0 * y).sin();
    let field = node_field(&g, f);
    let (mut m, mut gx, mut gy) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
    c.gather(&t, &field, &mut m, Some((&mut gx, &mut gy)))
        .unwrap();
    // The reference: weights from the centroid's place in its grid square.
    let (tx, ty) = ((cx - 2.0) / 0.5, (cy - 3.0) / 0.5);
    let w = [
        (4, 6, (1.0 - tx) * (1.0 - ty)),
        (5, 6, tx * (1.0 - ty)),
        (4, 7, (1.0 - tx) * ty),
        (5, 7, tx * ty),
    ];
    let (mut v, mut ex, mut ey) = (0.0, 0.0, 0.0);
    for (i, j, w) in w {
        let (a, b) = reference_gradient(&g, &field, i, j);
        v += w * field[g.index(i, j)];
        ex += w * a;
        ey += w * b;
    }
    assert!((m[0] - v).abs() < 1e-12, "{} vs {v}", m[0]);
    assert!((gx[0] - ex).abs() < 1e-12 && (gy[0] - ey).abs() < 1e-12);
    assert_eq!(
        interpolate(&g, &field, cx, cy).unwrap(),
        (m[0], gx[0], gy[0])
    );

    // A linear field is reproduced exactly at the centroid.
    let lin = node_field(&g, |x, y| 2.0 * x - 0.5 * y + 1.0);
    c.gather(&t, &lin, &mut m, Some((&mut gx, &mut gy)))
        .unwrap();
    assert!((m[0] - (2.0 * cx - 0.5 * cy + 1.0)).abs() < 1e-12);
    assert!((gx[0] - 2.0).abs() < 1e-12 && (gy[0] + 0.5).abs() < 1e-12);
}

#[test]
fn a_uniform_vertex_velocity_is_the_velocity_of_every_inside_node() {
    let (g, mut t) = sheet_scene();
    t.vx.fill(0.8);
    t.vy.fill(-1.7);
    let mut c = Coupling::new(g).unwrap();
    c.scatter(&t).unwrap();
    let (mut vx, mut vy) = (vec![f64::NAN; g.len()], vec![f64::NAN; g.len()]);
    c.velocity(&t, Exterior::Zero, &mut vx, &mut vy).unwrap();
    for k in 0..g.len() {
        if c.parent()[k] == NO_PARENT {
            assert_eq!((vx[k], vy[k]), (0.0, 0.0));
        } else {
            assert!(
                (vx[k] - 0.8).abs() < 1e-14 && (vy[k] + 1.7).abs() < 1e-14,
                "node {k}"
            );
        }
    }
}

#[test]
fn a_rigidly_rotating_cell_turns_the_right_way_and_rests_at_its_centre() {
    let g = GridGeometry::new(41, 41, -5.0, -5.0, 0.25, 0.25).unwrap();
    let mut t = Tissue::circle(2.0, 48, 0.0, 0.0);
    let omega = 3.0;
    for k in 0..t.vertex_count() {
        t.vx[k] = -omega * t.y[k];
        t.vy[k] = omega * t.x[k];
    }
    let mut c = Coupling::new(g).unwrap();
    c.scatter(&t).unwrap();
    let (mut vx, mut vy) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    c.velocity(&t, Exterior::Zero, &mut vx, &mut vy).unwrap();
    let centre = g.index(20, 20);
    assert!(vx[centre].abs() < 1e-12 && vy[centre].abs() < 1e-12);
    // Counter-clockwise: up on the right, down on the left, left at the top; the weighted
    // mean of rim speeds never exceeds the rim speed.
    let rim = omega * 2.0;
    for (i, j) in [(24, 20), (27, 20)] {
        let k = g.index(i, j);
        assert!(
            vy[k] > 0.0 && vy[k] <= rim && vx[k].abs() < 1e-12,
            "({i}, {j})"
        );
        let k = g.index(40 - i, j);
        assert!(vy[k] < 0.0 && vy[k] >= -rim, "({}, {j})", 40 - i);
    }
    let k = g.index(20, 26);
    assert!(vx[k] < 0.0 && vx[k] >= -rim && vy[k].abs() < 1e-12);
    // Farther from the centre, faster.
    assert!(vy[g.index(27, 20)] > vy[g.index(24, 20)]);
}

/// The exterior sources: nodes inside cells and boundary nodes.
fn is_source(g: &GridGeometry, parent: &[u32], i: usize, j: usize) -> bool {
    parent[g.index(i, j)] != NO_PARENT || i == 0 || j == 0 || i == g.nx - 1 || j == g.ny - 1
}

/// A cell moving right in the middle of a grid, and its velocities with the inside rule.
fn moving_cell_scene() -> (GridGeometry, Tissue, Coupling, Vec<f64>, Vec<f64>) {
    two_cell_scene(10.5)
}

/// [`moving_cell_scene`] with the second cell centred at x = `second_x` (14.6 puts it across
/// the east wall).
fn two_cell_scene(second_x: f64) -> (GridGeometry, Tissue, Coupling, Vec<f64>, Vec<f64>) {
    let g = GridGeometry::new(61, 41, 0.0, 0.0, 0.25, 0.25).unwrap();
    let mut t = Tissue::circle(1.0, 30, 6.0, 5.0);
    let c2 = Tissue::circle(0.8, 24, second_x, 4.6);
    t.push_cell(&c2.x, &c2.y, 0, 0.0);
    for k in 0..t.vertex_count() {
        t.vx[k] = if k < 30 { 1.0 } else { -0.5 };
        t.vy[k] = if k < 30 { 0.5 } else { 2.0 };
    }
    let mut c = Coupling::new(g).unwrap();
    c.scatter(&t).unwrap();
    let (mut vx, mut vy) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    c.velocity(&t, Exterior::Zero, &mut vx, &mut vy).unwrap();
    (g, t, c, vx, vy)
}

#[test]
fn exterior_idw_agrees_with_all_pairs_and_is_zero_beyond_the_cutoff() {
    let (near, far) = exterior_idw_against_all_pairs(1.6, 10.5);
    // Both cases happen in this scene.
    assert!(near > 50 && far > 50, "near {near}, far {far}");
    // A cell across the east wall: wall nodes inside it carry its velocity.
    let (near, far) = exterior_idw_against_all_pairs(1.6, 14.6);
    assert!(near > 50 && far > 50, "near {near}, far {far}");
    // A cutoff beyond the grid's diagonal: every source counts everywhere, and the padding
    // must keep the convolution from wrapping round.
    let (near, far) = exterior_idw_against_all_pairs(20.0, 10.5);
    assert!(near > 1000 && far == 0, "near {near}, far {far}");
}

/// Checks every exterior node against the direct sum; the numbers of nodes with a nonzero
/// velocity and with no source within the cutoff.
fn exterior_idw_against_all_pairs(cutoff: f64, second_x: f64) -> (usize, usize) {
    let (g, t, mut c, inner_x, inner_y) = two_cell_scene(second_x);
    let wall_in_cell = (0..g.ny).any(|j| c.parent()[g.index(g.nx - 1, j)] != NO_PARENT);
    assert_eq!(wall_in_cell, second_x > 14.0);
    let (mut vx, mut vy) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    c.velocity(&t, Exterior::Idw { cutoff }, &mut vx, &mut vy)
        .unwrap();
    let eps = 1e-3 * 0.25;
    let parent = c.parent().to_vec();
    // The sums are convolutions done by FFT, whose round-off is relative to the largest sum:
    // at most ~ eps_mach log2(N) x sum(kernel) x max|v| in sum(w v), hence the bound on v =
    // sum(w v) / sum(w) below. Any wrong weight costs far more (one source at the cutoff is
    // 1/(cutoff^2 + eps^2) = 0.39 of sum(w)).
    let reach = (cutoff / g.dx).ceil() as i64;
    let mut kernel_sum = 0.0;
    for dj in -reach..=reach {
        for di in -reach..=reach {
            let d2 = ((di * di + dj * dj) as f64) * g.dx * g.dx;
            if (di, dj) != (0, 0) && d2 <= cutoff * cutoff {
                kernel_sum += 1.0 / (d2 + eps * eps);
            }
        }
    }
    let v_max = inner_x
        .iter()
        .chain(&inner_y)
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let log_n = ((4 * g.nx * g.ny) as f64).log2();
    let (mut near, mut far) = (0, 0);
    for j in 0..g.ny {
        for i in 0..g.nx {
            let k = g.index(i, j);
            if parent[k] != NO_PARENT {
                assert_eq!((vx[k], vy[k]), (inner_x[k], inner_y[k]));
                continue;
            }
            if is_source(&g, &parent, i, j) {
                assert_eq!((vx[k], vy[k]), (0.0, 0.0));
                continue;
            }
            // All pairs: every source within the cutoff.
            let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
            for jj in 0..g.ny {
                for ii in 0..g.nx {
                    if !is_source(&g, &parent, ii, jj) {
                        continue;
                    }
                    let (ddx, ddy) = (g.node_x(ii) - g.node_x(i), g.node_y(jj) - g.node_y(j));
                    let d2 = ddx * ddx + ddy * ddy;
                    if d2 <= cutoff * cutoff {
                        let w = 1.0 / (d2 + eps * eps);
                        sw += w;
                        sx += w * inner_x[g.index(ii, jj)];
                        sy += w * inner_y[g.index(ii, jj)];
                    }
                }
            }
            if sw == 0.0 {
                far += 1;
                assert_eq!((vx[k], vy[k]), (0.0, 0.0), "node ({i}, {j})");
            } else {
                let (ex, ey) = (sx / sw, sy / sw);
                let bound = 4.0 * f64::EPSILON * log_n * kernel_sum * v_max / sw;
                let err = (vx[k] - ex).abs().max((vy[k] - ey).abs());
                assert!(
                    err <= bound,
                    "node ({i}, {j}): off by {err:e}, bound {bound:e}"
                );
                if ex != 0.0 {
                    near += 1;
                }
            }
        }
    }
    (near, far)
}

#[test]
fn exterior_bilinear_is_linear_between_the_nearest_sources() {
    let (g, t, mut c, inner_x, inner_y) = moving_cell_scene();
    let (mut vx, mut vy) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    c.velocity(&t, Exterior::Bilinear, &mut vx, &mut vy)
        .unwrap();
    let parent = c.parent().to_vec();
    let mut between_cells = 0;
    for j in 0..g.ny {
        for i in 0..g.nx {
            let k = g.index(i, j);
            if is_source(&g, &parent, i, j) {
                assert_eq!((vx[k], vy[k]), (inner_x[k], inner_y[k]));
                continue;
            }
            let l = (0..i)
                .rev()
                .find(|&l| is_source(&g, &parent, l, j))
                .unwrap();
            let r = (i + 1..g.nx)
                .find(|&r| is_source(&g, &parent, r, j))
                .unwrap();
            let b = (0..j)
                .rev()
                .find(|&b| is_source(&g, &parent, i, b))
                .unwrap();
            let a = (j + 1..g.ny)
                .find(|&a| is_source(&g, &parent, i, a))
                .unwrap();
            let s = (i - l) as f64 / (r - l) as f64;
            let ex = inner_x[g.index(l, j)] * (1.0 - s) + inner_x[g.index(r, j)] * s;
            let s = (j - b) as f64 / (a - b) as f64;
            let ey = inner_y[g.index(i, b)] * (1.0 - s) + inner_y[g.index(i, a)] * s;
            assert!((vx[k] - ex).abs() < 1e-14, "vx at ({i}, {j})");
            assert!((vy[k] - ey).abs() < 1e-14, "vy at ({i}, {j})");
            if parent[g.index(l, j)] == 0 && parent[g.index(r, j)] == 1 {
                between_cells += 1;
            }
        }
    }
    assert!(between_cells > 10);
}

/// Everything the coupling computes for one scene, as bits.
fn run_all(g: &GridGeometry, t: &Tissue) -> Vec<u64> {
    let mut c = Coupling::new(*g).unwrap();
    let mut bits: Vec<u64> = Vec::new();
    c.scatter(t).unwrap();
    bits.extend(c.parent().iter().map(|&p| p as u64));
    let n = t.cell_count();
    let per_cell: Vec<f64> = (0..n).map(|p| (p as f64).sqrt()).collect();
    let mut out = vec![0.0; g.len()];
    c.fill(&per_cell, 0.25, &mut out).unwrap();
    bits.extend(out.iter().map(|v| v.to_bits()));
    for ext in [
        Exterior::Zero,
        Exterior::Bilinear,
        // The default cutoff: ~110 nodes here, a window of ~500 x 500 nodes, whose FFTs run
        // in parallel.
        Exterior::idw_default(t).unwrap(),
    ] {
        let (mut vx, mut vy) = (vec![0.0; g.len()], vec![0.0; g.len()]);
        c.velocity(t, ext, &mut vx, &mut vy).unwrap();
        bits.extend(vx.iter().chain(&vy).map(|v| v.to_bits()));
    }
    let field = node_field(g, |x, y| (0.3 * x).sin() + (0.2 * y).cos() * x);
    let (mut m, mut gx, mut gy) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    c.gather(t, &field, &mut m, Some((&mut gx, &mut gy)))
        .unwrap();
    bits.extend(m.iter().chain(&gx).chain(&gy).map(|v| v.to_bits()));
    bits
}

#[test]
fn results_are_bitwise_identical_at_one_and_two_threads() {
    // 520 x 520 nodes: several bands of rows in the scatter and several run-building tasks.
    let g = GridGeometry::new(520, 520, -1.0, -1.0, 0.1, 0.1).unwrap();
    let mut t = Tissue::hexagonal(12, 12, 1.8, 25.0, 25.0, 0.05, 0.3);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for k in 0..t.vertex_count() {
        t.x[k] += rng.random_range(-0.05..0.05);
        t.y[k] += rng.random_range(-0.05..0.05);
        t.vx[k] = rng.random_range(-1.0..1.0);
        t.vy[k] = rng.random_range(-1.0..1.0);
    }
    let runs: Vec<Vec<u64>> = [1, 2]
        .iter()
        .map(|&n| with_threads(n, || run_all(&g, &t)))
        .collect();
    assert_eq!(runs[0].len(), runs[1].len());
    assert!(runs[0] == runs[1]);
}

#[test]
fn bad_input_is_refused_with_an_error() {
    assert_eq!(
        GridGeometry::new(1, 5, 0.0, 0.0, 0.1, 0.1),
        Err(CouplingError::GridTooSmall { nx: 1, ny: 5 })
    );
    assert!(matches!(
        GridGeometry::new(5, 5, 0.0, 0.0, 0.0, 0.1),
        Err(CouplingError::BadSpacing { .. })
    ));
    assert!(matches!(
        GridGeometry::new(5, 5, f64::NAN, 0.0, 0.1, 0.1),
        Err(CouplingError::BadOrigin { .. })
    ));
    assert!(matches!(
        GridGeometry::new(1 << 20, 1 << 20, 0.0, 0.0, 0.1, 0.1),
        Err(CouplingError::GridTooLarge { .. })
    ));
    let bad_grid = GridGeometry {
        nx: 4,
        ny: 4,
        x0: 0.0,
        y0: 0.0,
        dx: -1.0,
        dy: 1.0,
    };
    assert!(Coupling::new(bad_grid).is_err());

    let g = GridGeometry::new(10, 10, 0.0, 0.0, 0.5, 0.5).unwrap();
    let mut c = Coupling::new(g).unwrap();
    let mut t = Tissue::circle(1.0, 10, 2.0, 2.0);
    let mut out = vec![0.0; g.len()];
    assert_eq!(
        c.fill(&[1.0], 0.0, &mut out),
        Err(CouplingError::NotScattered)
    );

    t.x[3] = f64::NAN;
    assert!(matches!(
        c.scatter(&t),
        Err(CouplingError::NonFiniteVertex {
            vertex: 3,
            cell: 0,
            ..
        })
    ));
    t.x[3] = 2.0;
    c.scatter(&t).unwrap();
    assert!(matches!(
        c.fill(&[], 0.0, &mut out),
        Err(CouplingError::Length { .. })
    ));
    assert!(matches!(
        c.fill(&[1.0], 0.0, &mut out[1..]),
        Err(CouplingError::Length { .. })
    ));
    // The free fill names the node whose parent has no value.
    let k = c.parent().iter().position(|&p| p == 0).unwrap();
    assert_eq!(
        fill(c.parent(), &[], 0.0, &mut out),
        Err(CouplingError::BadParent {
            node: k,
            parent: 0,
            cells: 0
        })
    );
    // Cells added since the last scatter.
    let t2 = {
        let mut t2 = t.clone();
        t2.push_cell(&[5.0, 6.0, 5.0], &[5.0, 5.0, 6.0], 0, 0.0);
        t2
    };
    let (mut vx, mut vy) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    assert_eq!(
        c.velocity(&t2, Exterior::Zero, &mut vx, &mut vy),
        Err(CouplingError::StaleScatter {
            scattered: 1,
            cells: 2
        })
    );
    assert_eq!(
        c.velocity(&t, Exterior::Idw { cutoff: -1.0 }, &mut vx, &mut vy),
        Err(CouplingError::BadCutoff(-1.0))
    );
    let mut m = vec![0.0; 1];
    assert!(matches!(
        c.gather(&t, &out[1..], &mut m, None),
        Err(CouplingError::Length { .. })
    ));
    // Degenerate polygons.
    let mut t3 = Tissue::new();
    t3.push_cell(&[1.0, 2.0], &[1.0, 1.0], 0, 0.0);
    assert_eq!(
        c.scatter(&t3),
        Err(CouplingError::TooFewVertices {
            cell: 0,
            vertices: 2
        })
    );
    let mut t4 = t.clone();
    t4.offsets.push(5);
    assert!(matches!(
        c.scatter(&t4),
        Err(CouplingError::BadTissue { .. })
    ));
    // A failed scatter leaves nothing that looks valid.
    assert_eq!(
        c.fill(&[1.0], 0.0, &mut out),
        Err(CouplingError::NotScattered)
    );
}
