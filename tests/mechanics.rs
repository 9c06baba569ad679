//! The mechanics engine through its Rust API: relaxation, contact, momentum, division,
//! growth from one cell, and bitwise determinism across thread counts.

mod common;

use common::tissue::first_overlap;
use common::{fresh_dir, root, with_threads};
use polymorph::io::off;
use polymorph::mechanics::contact;
use polymorph::mechanics::forces::Walls;
use polymorph::mechanics::random::{Purpose, Streams, lognormal};
use polymorph::mechanics::topology::{divide, division_axis};
use polymorph::mechanics::{CellInputs, Field, MechParams, Mechanics, PairField, Tissue};

const DT: f64 = 1e-4;

fn run(m: &mut Mechanics, t: &mut Tissue, inputs: &CellInputs, steps: usize) {
    let s = Streams::new(1);
    for k in 0..steps {
        m.step(t, inputs, DT, k as f64 * DT, &s);
    }
}

fn no_growth() -> CellInputs<'static> {
    CellInputs::defaults(0.0, 1e9)
}

#[test]
fn area_elasticity_relaxes_to_the_target_area() {
    let mut t = Tissue::circle(1.0, 40, 0.0, 0.0);
    let a = t.area(0);
    t.target_area[0] = 1.15 * a;
    let inputs = CellInputs {
        contractility: Field::Uniform(0.0),
        line_tension: Field::Uniform(0.0),
        ..no_growth()
    };
    let mut m = Mechanics::new(MechParams::default(), None);
    run(&mut m, &mut t, &inputs, 20_000);
    let rel = (t.area(0) - t.target_area[0]).abs() / t.target_area[0];
    assert!(
        rel < 1e-3,
        "area {} vs target {}: {rel}",
        t.area(0),
        t.target_area[0]
    );
}

#[test]
fn with_tension_and_contractility_the_cell_reaches_a_steady_shape() {
    let mut t = Tissue::circle(1.0, 40, 0.0, 0.0);
    t.target_area[0] *= 1.1;
    let mut m = Mechanics::new(MechParams::default(), None);
    run(&mut m, &mut t, &no_growth(), 30_000);
    let a1 = t.area(0);
    run(&mut m, &mut t, &no_growth(), 1_000);
    assert!(t.max_speed() < 1e-6, "max speed {}", t.max_speed());
    assert!((t.area(0) - a1).abs() < 1e-9 * a1, "steady area");
    // Line tension and contractility hold the area below the target.
    assert!(t.area(0) < t.target_area[0]);
}

/// The smallest distance from a vertex of one cell to an edge of the other.
fn gap(t: &Tissue, a: usize, b: usize) -> f64 {
    let mut best = f64::MAX;
    for (p, q) in [(a, b), (b, a)] {
        let rq = t.range(q);
        let n = rq.len();
        for v in t.range(p) {
            for i in 0..n {
                let (i0, i1) = (rq.start + i, rq.start + (i + 1) % n);
                let (ex, ey) = (t.x[i1] - t.x[i0], t.y[i1] - t.y[i0]);
                let (wx, wy) = (t.x[v] - t.x[i0], t.y[v] - t.y[i0]);
                let s = ((wx * ex + wy * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
                best = best.min((wx - s * ex).hypot(wy - s * ey));
            }
        }
    }
    best
}

fn pair(distance: f64) -> Tissue {
    let mut t = Tissue::new();
    for cx in [-0.5 * distance, 0.5 * distance] {
        let c = Tissue::circle(0.5, 24, cx, 0.0);
        t.push_cell(&c.x, &c.y, 0, 0.0);
    }
    t
}

/// Distance from vertex `v` to the nearest edge of cell `q`.
fn vertex_gap(t: &Tissue, v: usize, q: usize) -> f64 {
    let rq = t.range(q);
    let n = rq.len();
    (0..n)
        .map(|i| {
            let (i0, i1) = (rq.start + i, rq.start + (i + 1) % n);
            let (ex, ey) = (t.x[i1] - t.x[i0], t.y[i1] - t.y[i0]);
            let (wx, wy) = (t.x[v] - t.x[i0], t.y[v] - t.y[i0]);
            let s = ((wx * ex + wy * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
            (wx - s * ex).hypot(wy - s * ey)
        })
        .fold(f64::MAX, f64::min)
}

/// Presses the pair together, releases it, and returns the sorted vertex gaps of the contact.
fn settle_pair(params: &MechParams, line_tension: f64) -> Vec<f64> {
    let mut t = pair(1.02);
    let mut m = Mechanics::new(params.clone(), None);
    let (ax, ay) = (vec![100.0, -100.0], vec![0.0, 0.0]);
    let free = || CellInputs {
        line_tension: Field::Uniform(line_tension),
        ..no_growth()
    };
    let pressed = CellInputs {
        acceleration: Some((&ax, &ay)),
        ..free()
    };
    run(&mut m, &mut t, &pressed, 5_000);
    run(&mut m, &mut t, &free(), 20_000);
    assert!(t.max_speed() < 1e-3, "at rest");
    let mut d: Vec<f64> = t
        .range(0)
        .map(|v| vertex_gap(&t, v, 1))
        .chain(t.range(1).map(|v| vertex_gap(&t, v, 0)))
        .filter(|&d| d < params.drmax())
        .collect();
    d.sort_by(f64::total_cmp);
    assert!(d.len() >= 4, "a contact of several vertices: {d:?}");
    d
}

#[test]
fn adhering_cells_settle_between_h_and_h_plus_sh() {
    // At rest the rim of the contact (in the adhesion zone) pulls and its centre (just inside
    // h) pushes back, so the gap of the contact is its mean vertex gap, which settles in the
    // hardening zone [h, h + sh]; no vertex is pressed more than 1 % into the repulsion zone.
    // Once with the defaults, once for cells that carry no inner pressure at rest (no line
    // tension; the contractility's shape factor set to the polygon's isoperimetric ratio).
    let c = Tissue::circle(0.5, 24, 0.0, 0.0);
    let ratio = 4.0 * std::f64::consts::PI * c.area(0) / c.perimeter(0).powi(2);
    for (p, line_tension) in [
        (MechParams::default(), 1e4),
        (
            MechParams {
                shape_factor: ratio,
                ..MechParams::default()
            },
            0.0,
        ),
    ] {
        let d = settle_pair(&p, line_tension);
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        assert!(
            mean >= p.h && mean <= p.h + p.sh,
            "contact gap {mean}: {d:?}"
        );
        assert!(
            d[0] > 0.99 * p.h && d[d.len() - 1] <= p.h + p.sh,
            "vertex gaps {d:?}"
        );
    }
}

#[test]
fn without_adhesion_cells_pressed_together_stay_apart() {
    let mut t = pair(1.02);
    let p = MechParams::default();
    let mut m = Mechanics::new(p.clone(), None);
    // Push the two cells into each other for the whole run.
    let (ax, ay) = (vec![200.0, -200.0], vec![0.0, 0.0]);
    let inputs = CellInputs {
        acceleration: Some((&ax, &ay)),
        adhesion: PairField::Uniform(0.0),
        ..no_growth()
    };
    let s = Streams::new(1);
    let mut closest = f64::MAX;
    for k in 0..10_000 {
        m.step(&mut t, &inputs, DT, k as f64 * DT, &s);
        closest = closest.min(gap(&t, 0, 1));
    }
    assert!(closest >= p.h / 2.0, "closest approach {closest}");
}

#[test]
fn a_colliding_pair_conserves_momentum() {
    let mut t = Tissue::new();
    // Cells of radius about 1, as in the default scene (much smaller ones are collapsed by the
    // default line tension when undamped), with edges that stay inside the remeshing bounds.
    let a = Tissue::circle(1.0, 48, -1.1, 0.0);
    let b = Tissue::circle(0.9, 44, 0.95, 0.2);
    t.push_cell(&a.x, &a.y, 0, 0.0);
    t.push_cell(&b.x, &b.y, 0, 0.0);
    for v in t.range(0) {
        t.vx[v] = 1.0;
        t.vy[v] = 0.3;
    }
    for v in t.range(1) {
        t.vx[v] = -0.5;
    }
    let params = MechParams {
        cv: 0.0,
        ..MechParams::default()
    };
    let mut m = Mechanics::new(params, None);
    let momentum = |t: &Tissue| (t.vx.iter().sum::<f64>(), t.vy.iter().sum::<f64>());
    let p0 = momentum(&t);
    let s = Streams::new(1);
    let mut touched = false;
    for k in 0..10_000 {
        let e = m.step(&mut t, &no_growth(), DT, k as f64 * DT, &s);
        touched |= e.contacts > 0;
        assert_eq!(
            t.vertex_count(),
            92,
            "no remeshing, which would change the vertex masses"
        );
    }
    assert!(touched, "the cells collided");
    let p1 = momentum(&t);
    let rel = (p1.0 - p0.0).hypot(p1.1 - p0.1) / p0.0.hypot(p0.1);
    assert!(rel < 1e-12, "momentum drift {rel}");
}

fn ellipse(a: f64, b: f64, n: usize) -> Tissue {
    let mut t = Tissue::new();
    let (xs, ys): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|i| {
            let th = std::f64::consts::TAU * (i as f64 + 0.37) / n as f64;
            (a * th.cos(), b * th.sin())
        })
        .unzip();
    t.push_cell(&xs, &ys, 0, 0.0);
    t
}

#[test]
fn division_cuts_across_the_long_axis_and_keeps_area() {
    for angle in [0.0f64, 0.3, 1.2] {
        let mut t = ellipse(2.0, 1.0, 120);
        // Rotate the ellipse, so that the test does not favour the coordinate axes.
        let (c, s) = (angle.cos(), angle.sin());
        for v in 0..t.vertex_count() {
            let (x, y) = (t.x[v], t.y[v]);
            t.x[v] = c * x - s * y;
            t.y[v] = s * x + c * y;
        }
        let mother = t.area(0);
        let (ux, uy) = division_axis(&t.x, &t.y).unwrap();
        // The short axis is (-sin, cos).
        let dev = (ux * -s + uy * c).abs().min(1.0).acos().to_degrees();
        assert!(dev < 1.0, "cut {dev} degrees off the short axis");
        let before = t.clone();
        let q = divide(&mut t, 0, 0.0, &MechParams::default(), &Streams::new(1)).expect("divides");
        assert_eq!(t.cell_count(), 2);
        assert!(t.range(0).len() >= 3 && t.range(q).len() >= 3);
        assert_eq!(
            t.range(0).len() + t.range(q).len(),
            120,
            "every vertex goes to a daughter"
        );
        // The daughters are separated by the strip between the two cut edges (physics.md: their
        // end vertices at least h apart): the quadrilateral from the last vertex of daughter 2
        // to the first of daughter 1, and from the last of daughter 1 to the first of daughter 2.
        let corner = |p: usize, last: bool| {
            let r = t.range(p);
            let v = if last { r.end - 1 } else { r.start };
            (t.x[v], t.y[v])
        };
        let quad = [
            corner(q, true),
            corner(0, false),
            corner(0, true),
            corner(q, false),
        ];
        let strip =
            polymorph::mechanics::tissue::polygon_area(&quad.map(|c| c.0), &quad.map(|c| c.1));
        assert!(strip > 0.0, "the strip is a proper quadrilateral");
        let sum = t.area(0) + t.area(q) + strip;
        assert!((sum - mother).abs() < 1e-12 * mother, "{sum} vs {mother}");
        let gap = (quad[0].0 - quad[1].0)
            .hypot(quad[0].1 - quad[1].1)
            .min((quad[2].0 - quad[3].0).hypot(quad[2].1 - quad[3].1));
        assert!(gap >= MechParams::default().h, "cut edge ends {gap} apart");
        let _ = before;
        // The cut is through the centroid: the halves are equal.
        assert!((t.area(0) - t.area(q)).abs() < 0.02 * mother);
        assert!((t.target_area[0] + t.target_area[q] - mother).abs() < 1e-12 * mother);
    }
}

#[test]
fn an_isotropic_cell_divides_along_a_random_but_reproducible_axis() {
    let mut a = Tissue::circle(1.0, 64, 0.0, 0.0);
    let mut b = a.clone();
    assert!(division_axis(&a.x, &a.y).is_none());
    divide(&mut a, 0, 0.0, &MechParams::default(), &Streams::new(5)).unwrap();
    divide(&mut b, 0, 0.0, &MechParams::default(), &Streams::new(5)).unwrap();
    assert_eq!(a, b);
}

/// Growth with the default per-cell draws: growth rate ~ lognormal(1, 0.3), division area
/// ~ lognormal(pi, 0.1), drawn per cell from its own stream.
struct Grower {
    streams: Streams,
}

impl Grower {
    fn draw(&self, t: &mut Tissue, p: usize) {
        let mut rng = self.streams.rng(t.birth_id[p], Purpose::Attributes);
        t.columns[0][p] = lognormal(&mut rng, 1.0, 0.3, None);
        t.columns[1][p] = lognormal(&mut rng, std::f64::consts::PI, 0.1, None);
    }
}

fn grow(t: &mut Tissue, steps: usize, frame: usize, walls: Option<Walls>) -> Vec<usize> {
    let g = Grower {
        streams: Streams::new(42),
    };
    t.add_column(0.0);
    t.add_column(0.0);
    for p in 0..t.cell_count() {
        g.draw(t, p);
    }
    let mut m = Mechanics::new(MechParams::default(), walls);
    let mut counts = vec![t.cell_count()];
    for k in 0..steps {
        let (alpha, amax) = (t.columns[0].clone(), t.columns[1].clone());
        let inputs = CellInputs {
            growth_rate: Field::PerCell(&alpha),
            max_area: Field::PerCell(&amax),
            ..CellInputs::defaults(0.0, 0.0)
        };
        let e = m.step(t, &inputs, DT, k as f64 * DT, &g.streams);
        // Daughter 1 keeps the mother's draws; daughter 2 draws its own.
        for &(_, q) in &e.divisions {
            g.draw(t, q);
        }
        if (k + 1) % frame == 0 {
            counts.push(t.cell_count());
        }
    }
    counts
}

#[test]
fn growth_from_one_cell_to_t_10() {
    let path = root().join("models/single_cell.off");
    let (off, _) = off::read_off(&path).unwrap();
    let mut t = Tissue::from_off(&off);
    let walls = Walls {
        x0: -15.0,
        x1: 15.0,
        y0: -15.0,
        y1: 15.0,
    };
    let counts = grow(&mut t, 100_000, 1000, Some(walls));
    let text: String = counts
        .iter()
        .enumerate()
        .map(|(f, c)| format!("t={:.1} cells={c}\n", f as f64 * 0.1))
        .collect();
    insta::assert_snapshot!("growth_cell_count", text);
    // Without chemistry no cell differentiates, so all keep growing (the default scene stops
    // at about 60 because cells far from the founder stop growing after t = 5).
    let area: f64 = (0..t.cell_count()).map(|p| t.area(p)).sum();
    let target: f64 = t.target_area.iter().sum();
    eprintln!("cells {} area {area} target {target}", t.cell_count());
    assert!(
        area > 0.8 * target && area <= target,
        "total area {area} vs target {target}"
    );
    assert!(counts.windows(2).all(|w| w[1] >= w[0]), "no cell is lost");
    assert_eq!(first_overlap(&t), None);
    for p in 0..t.cell_count() {
        assert!(t.area(p) > 0.0, "every cell stays counter-clockwise");
    }
}

#[test]
fn bitwise_identical_at_one_and_two_threads() {
    let sheet = || {
        let mut t = Tissue::hexagonal(20, 25, 0.6, 0.0, 0.0, 0.01, 0.2);
        // Unequal targets so that cells push and slide.
        for p in 0..t.cell_count() {
            t.target_area[p] *= 1.0 + 0.2 * ((p * 7919) % 13) as f64 / 13.0;
        }
        t
    };
    let run_with = |threads: usize| {
        with_threads(threads, || {
            let mut t = sheet();
            assert_eq!(t.cell_count(), 500);
            let mut m = Mechanics::new(MechParams::default(), None);
            let inputs = CellInputs::defaults(0.5, 1e9);
            let s = Streams::new(3);
            for k in 0..2000 {
                m.step(&mut t, &inputs, DT, k as f64 * DT, &s);
            }
            t
        })
    };
    let one = run_with(1);
    let two = run_with(2);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(one.offsets, two.offsets);
    assert_eq!(bits(&one.x), bits(&two.x));
    assert_eq!(bits(&one.y), bits(&two.y));
    assert_eq!(bits(&one.vx), bits(&two.vx));
    assert!(one.max_speed() > 0.0, "the sheet moved");
}

#[test]
fn the_final_state_round_trips_through_off() {
    let mut t = Tissue::hexagonal(3, 3, 1.0, 0.0, 0.0, 0.01, 0.2);
    t.phase[4] = 1;
    let mut m = Mechanics::new(MechParams::default(), None);
    run(&mut m, &mut t, &CellInputs::defaults(0.5, 1e9), 200);
    let dir = fresh_dir("off");
    let path = dir.join("final.off");
    off::write_off_file(&t.to_off(), &path).unwrap();
    let (back, warnings) = off::read_off(&path).unwrap();
    assert!(warnings.is_empty());
    let u = Tissue::from_off(&back);
    assert_eq!(u.offsets, t.offsets);
    assert_eq!(u.x, t.x);
    assert_eq!(u.y, t.y);
    assert_eq!(u.phase, t.phase);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A touching sheet with every vertex moved by up to `amp` in x and y and given a velocity of
/// up to 1 per component (a splitmix64 stream, so the sheet is the same on every run).
fn jittered_sheet(rows: usize, cols: usize, amp: f64) -> Tissue {
    let mut t = Tissue::hexagonal(rows, cols, 0.6, 0.0, 0.0, 0.01, 0.1);
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut uniform = || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for v in 0..t.vertex_count() {
        t.x[v] += amp * uniform();
        t.y[v] += amp * uniform();
        t.vx[v] = uniform();
        t.vy[v] = uniform();
    }
    t
}

/// The contact accelerations and interaction count of `t` along `path`.
fn contact_along(
    t: &Tissue,
    params: &MechParams,
    inputs: &CellInputs,
    path: contact::Path,
) -> (Vec<u64>, Vec<u64>, usize) {
    let mut topo = contact::Topology::default();
    topo.build(t);
    let mut list = contact::CellList::default();
    let reach = polymorph::mechanics::step::max_edge(t) + params.drmax();
    list.build(t, &topo, reach);
    let n = t.vertex_count();
    // Non-zero starting accelerations, as the forces stage leaves them.
    let mut ax: Vec<f64> = (0..n).map(|v| (v % 7) as f64 * 0.25).collect();
    let mut ay: Vec<f64> = (0..n).map(|v| (v % 5) as f64 * -0.5).collect();
    let mut scratch = contact::ContactScratch::default();
    let count = contact::contact_forces_with(
        t,
        &topo,
        &list,
        inputs,
        params,
        &mut scratch,
        &mut ax,
        &mut ay,
        Some(path),
    );
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect();
    (bits(&ax), bits(&ay), count)
}

#[test]
fn every_contact_path_gives_the_same_bits() {
    use contact::Path;
    let paths = [Path::Scalar, Path::Avx2, Path::Avx512];
    let available: Vec<Path> = paths.into_iter().filter(|p| p.available()).collect();
    // Plain contact; then with friction, self-contact checks (lmin < h) and a rigid cell.
    let mut self_params = MechParams::default();
    self_params.lmin = 0.005;
    let mut t2 = jittered_sheet(9, 11, 0.006);
    t2.rigid[40] = true;
    let mut with_friction = no_growth();
    with_friction.friction = PairField::Uniform(0.3);
    let cases = [
        (
            jittered_sheet(12, 15, 0.006),
            MechParams::default(),
            no_growth(),
        ),
        (t2, self_params, with_friction),
    ];
    for (t, params, inputs) in &cases {
        let reference = contact_along(t, params, inputs, Path::Scalar);
        // Each vertex touches about two edges: the sheet is in contact everywhere.
        assert!(
            reference.2 > t.vertex_count(),
            "{} contacts for {} vertices",
            reference.2,
            t.vertex_count()
        );
        for &path in &available {
            let got = contact_along(t, params, inputs, path);
            assert_eq!(got.2, reference.2, "{path:?}: interaction count");
            assert!(got.0 == reference.0, "{path:?}: x accelerations differ");
            assert!(got.1 == reference.1, "{path:?}: y accelerations differ");
        }
    }
    eprintln!("paths compared: {available:?}");
}

/// Whether r0 (vertex `v0`) is more than `h` away along its polygon from the edge (v1, v2),
/// both ways round (physics.md section 3, self-contact), walked vertex by vertex.
fn far_along_polygon(t: &Tissue, v0: usize, v1: usize, v2: usize, h: f64) -> bool {
    let r = t.range(t.offsets.partition_point(|&o| o <= v0) - 1);
    let len = r.len();
    let at = |k: usize| r.start + k % len;
    let step = |a: usize, b: usize| (t.x[a] - t.x[b]).hypot(t.y[a] - t.y[b]);
    let k0 = v0 - r.start;
    [1, len - 1].iter().all(|&dir| {
        let (mut l, mut k) = (0.0, k0);
        while l <= h && at(k) != v1 && at(k) != v2 {
            l += step(at(k), at(k + dir));
            k += dir;
        }
        l > h
    })
}

/// The contact accelerations of physics.md section 3 from every pair of a vertex r0 and a
/// vertex r1 of the tissue (no cell list), with the sum of the magnitudes of the terms each
/// vertex receives (the scale of the rounding error of any summation order).
fn contact_by_all_pairs(
    t: &Tissue,
    params: &MechParams,
    inputs: &CellInputs,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, usize) {
    let n = t.vertex_count();
    let (mut ax, mut ay, mut scale) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut owner = vec![0; n];
    let (mut prev, mut next) = (vec![0; n], vec![0; n]);
    for p in 0..t.cell_count() {
        let r = t.range(p);
        for v in r.clone() {
            owner[v] = p;
            prev[v] = if v == r.start { r.end - 1 } else { v - 1 };
            next[v] = if v + 1 == r.end { r.start } else { v + 1 };
        }
    }
    let (h, sh, ss, drmax) = (params.h, params.sh, params.ss, params.drmax());
    let mut count = 0;
    for v0 in 0..n {
        let p0 = owner[v0];
        for v1 in 0..n {
            if v1 == v0 || v1 == prev[v0] || v1 == next[v0] {
                continue;
            }
            let p1 = owner[v1];
            let (wx, wy) = (t.x[v0] - t.x[v1], t.y[v0] - t.y[v1]);
            let closest = |v2: usize| {
                let (ex, ey) = (t.x[v2] - t.x[v1], t.y[v2] - t.y[v1]);
                let xi = (wx * ex + wy * ey) / (ex * ex + ey * ey);
                let xt = xi.clamp(0.0, 1.0);
                let (dx, dy) = (wx - xt * ex, wy - xt * ey);
                (v2, xi, xt, dx, dy, dx * dx + dy * dy)
            };
            let (a, b) = (closest(prev[v1]), closest(next[v1]));
            let (v2, xi, xt, drx, dry, d2) = if b.5 < a.5 { b } else { a };
            let d = d2.sqrt();
            if xi > 1.0 || d >= drmax || (t.rigid[p0] && t.rigid[p1]) {
                continue;
            }
            if p0 == p1 && params.lmin < h && !far_along_polygon(t, v0, v1, v2, h) {
                continue;
            }
            let dvx = t.vx[v0] - t.vx[v1] - xt * (t.vx[v2] - t.vx[v1]);
            let dvy = t.vy[v0] - t.vy[v1] - xt * (t.vy[v2] - t.vy[v1]);
            let q = (drx * dvx + dry * dvy) / d2;
            let mut f = -params.cc * q;
            if d < h {
                f += params.kr * (h / d - 1.0);
            } else if p0 != p1 {
                let kh = inputs.adhesion.get(p0, p1, &t.cell_type);
                f += if d < h + sh {
                    kh * (h / d - 1.0)
                } else {
                    kh * sh / ss * (1.0 - drmax / d)
                };
            }
            let (mut fx, mut fy) = (f * drx, f * dry);
            let (tx, ty) = (dvx - q * drx, dvy - q * dry);
            let tv = tx.hypot(ty);
            if p0 != p1 && tv > 0.0 {
                let mu = inputs.friction.get(p0, p1, &t.cell_type);
                fx -= mu * f.abs() * d * tx / tv;
                fy -= mu * f.abs() * d * ty / tv;
            }
            for (v, w) in [(v0, 1.0), (v1, xt - 1.0), (v2, -xt)] {
                ax[v] += w * fx;
                ay[v] += w * fy;
                scale[v] += (w * fx).abs() + (w * fy).abs();
            }
            count += 1;
        }
    }
    (ax, ay, scale, count)
}

#[test]
fn contact_matches_the_sum_over_all_pairs() {
    // As in `every_contact_path_gives_the_same_bits`: plain; friction, self-contact and a
    // rigid cell; and adhesion by cell type.
    let mut self_params = MechParams::default();
    self_params.lmin = 0.005;
    let mut t2 = jittered_sheet(9, 11, 0.006);
    t2.rigid[40] = true;
    t2.rigid[41] = true;
    let mut with_friction = no_growth();
    with_friction.friction = PairField::Uniform(0.3);
    let mut t3 = jittered_sheet(10, 8, 0.008);
    for p in 0..t3.cell_count() {
        t3.cell_type[p] = (p % 3) as u32;
    }
    let table = [1e6, 2e5, 0.0, 2e5, 5e6, 1e5, 0.0, 1e5, 3e6];
    let mut by_type = no_growth();
    by_type.adhesion = PairField::ByType {
        table: &table,
        types: 3,
    };
    let cases = [
        (
            jittered_sheet(12, 15, 0.006),
            MechParams::default(),
            no_growth(),
        ),
        (t2, self_params, with_friction),
        (t3, MechParams::default(), by_type),
    ];
    for (case, (t, params, inputs)) in cases.iter().enumerate() {
        let (ax, ay, scale, count) = contact_by_all_pairs(t, params, inputs);
        let got = contact_along(t, params, inputs, contact::Path::best());
        let n = t.vertex_count();
        assert!(
            count > n,
            "case {case}: only {count} contacts for {n} vertices"
        );
        assert_eq!(got.2, count, "case {case}: interaction count");
        for v in 0..n {
            // `contact_along` starts from these accelerations.
            let (x0, y0) = ((v % 7) as f64 * 0.25, (v % 5) as f64 * -0.5);
            let (gx, gy) = (f64::from_bits(got.0[v]) - x0, f64::from_bits(got.1[v]) - y0);
            let tol = 1e-12 * (scale[v] + x0.abs() + y0.abs()) + 1e-300;
            assert!(
                (gx - ax[v]).abs() <= tol && (gy - ay[v]).abs() <= tol,
                "case {case}, vertex {v}: ({gx}, {gy}) by the cell list, ({}, {}) by all pairs \
                 (scale {})",
                ax[v],
                ay[v],
                scale[v]
            );
        }
    }
}

/// The bounding box [x0, x1, y0, y1] of a tissue's vertices.
fn bbox(t: &Tissue) -> [f64; 4] {
    let lo = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    [lo(&t.x), hi(&t.x), lo(&t.y), hi(&t.y)]
}

/// The checker refuses a sheet outside the domain by the same span: a domain that is the
/// extent (gap 0) holds the sheet, one a millionth narrower on any side does not, and the
/// refusal reports that span.
#[test]
fn the_checker_holds_the_generated_span_against_the_domain() {
    use polymorph::lang::check::{Options, check_source};
    let (cx, cy, size) = (0.7, -1.3, 0.9);
    let file = std::path::Path::new("inline.pm");
    for rows in 1..=4 {
        for cols in 1..=4 {
            let t = Tissue::hexagonal(rows, cols, size, cx, cy, 0.0, 0.2);
            let e = bbox(&t);
            let (w, h) = (e[1] - e[0], e[3] - e[2]);
            let model = |[x0, x1, y0, y1]: [f64; 4]| {
                format!(
                    "model hex\ntime {{ dt = 0.1; steps = 1 }}\n\
                     domain {{ x = {x0:?} .. {x1:?}; y = {y0:?} .. {y1:?}; dx = {:?}; dy = {:?} }}\n\
                     tissue {{ hexagonal(rows: {rows}, cols: {cols}, size: {size}, x: {cx}, y: {cy}) }}\n",
                    x1 - x0,
                    y1 - y0
                )
            };
            let checked = check_source(&model(e), file, &Options::default());
            assert!(
                checked.ir.is_some(),
                "{rows} x {cols} in its own extent {e:?}: {:?}",
                checked.diagnostics
            );
            for side in 0..4 {
                let mut d = e;
                let by = 1e-6 * if side < 2 { w } else { h };
                d[side] += if side % 2 == 0 { by } else { -by };
                let checked = check_source(&model(d), file, &Options::default());
                let refusal = checked
                    .diagnostics
                    .iter()
                    .find(|d| d.code == "pm::tissue-outside")
                    .unwrap_or_else(|| {
                        panic!(
                            "{rows} x {cols}, side {side} moved in: {:?}",
                            checked.diagnostics
                        )
                    });
                // Four significant digits, as the message rounds them.
                let r4 = |v: f64| format!("{}", format!("{v:.3e}").parse::<f64>().unwrap());
                let spans = format!(
                    "it spans {} .. {} x {} .. {}",
                    r4(e[0]),
                    r4(e[1]),
                    r4(e[2]),
                    r4(e[3])
                );
                assert!(
                    refusal.message.contains(&spans),
                    "{}: {spans}",
                    refusal.message
                );
            }
        }
    }
}
