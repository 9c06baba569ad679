//! Every conservative force term against its energy (physics.md sections 2 and 3). The
//! energies are written here from physics.md's definitions, independently of `src/`; the
//! force the engine computes on random polygons is compared with a central finite difference
//! of the energy along random directions of the whole configuration. A central difference
//! has an error that shrinks as h^2 when the force is the energy's gradient, and stays put
//! when it is not, so the test fits the order over a run of steps h instead of trusting one
//! tolerance. All quantities are per unit vertex mass (forces are accelerations).

use polymorph::mechanics::contact::{self, CellList, ContactScratch, Topology};
use polymorph::mechanics::forces::{self, Terms};
use polymorph::mechanics::{CellInputs, Field, MechParams, PairField, Tissue};
use std::f64::consts::PI;

/// splitmix64: the test's own reproducible random numbers.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A random star-shaped counter-clockwise polygon of `n` vertices around (cx, cy).
fn random_polygon(rng: &mut Rng, n: usize, cx: f64, cy: f64, radius: f64) -> (Vec<f64>, Vec<f64>) {
    (0..n)
        .map(|k| {
            let a = 2.0 * PI * (k as f64 + rng.range(-0.3, 0.3)) / n as f64;
            let r = radius * rng.range(0.75, 1.25);
            (cx + r * a.cos(), cy + r * a.sin())
        })
        .unzip()
}

/// A tissue of `cells` random polygons side by side, with random rest lengths and target
/// areas, phase alternating 0, 1.
fn random_tissue(rng: &mut Rng, cells: usize) -> Tissue {
    let mut t = Tissue::new();
    for c in 0..cells {
        let n = 7 + (rng.next() % 9) as usize;
        let cy = rng.range(-1.0, 1.0);
        let (x, y) = random_polygon(rng, n, 3.0 * c as f64, cy, 1.0);
        let p = t.push_cell(&x, &y, (c % 2) as u8, 0.0);
        for v in t.range(p) {
            t.rest[v] *= rng.range(0.7, 1.3);
        }
        t.target_area[p] *= rng.range(0.8, 1.25);
    }
    t
}

// ---- the energies, from physics.md's definitions ----

fn cell_xy(t: &Tissue, p: usize) -> (&[f64], &[f64]) {
    let r = t.range(p);
    (&t.x[r.clone()], &t.y[r])
}

/// Vertex i's edge to the next vertex, cyclically.
fn edge(x: &[f64], y: &[f64], i: usize) -> (f64, f64) {
    let j = (i + 1) % x.len();
    (x[j] - x[i], y[j] - y[i])
}

/// A = 1/2 sum r_i x r_{i+1}.
fn area(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len();
    0.5 * (0..n)
        .map(|i| x[i] * y[(i + 1) % n] - x[(i + 1) % n] * y[i])
        .sum::<f64>()
}

/// The first moment int y dA = 1/6 sum (y_i + y_{i+1}) (r_i x r_{i+1}).
fn moment_y(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len();
    (0..n)
        .map(|i| {
            let j = (i + 1) % n;
            (y[i] + y[j]) * (x[i] * y[j] - x[j] * y[i])
        })
        .sum::<f64>()
        / 6.0
}

/// Area elasticity: E = ka/2 (A - A0)^2, whose gradient is -(ka/2)(A - A0) n (n = -2 grad A).
fn area_energy(t: &Tissue, ka: f64) -> f64 {
    (0..t.cell_count())
        .map(|p| {
            let (x, y) = cell_xy(t, p);
            0.5 * ka * (area(x, y) - t.target_area[p]).powi(2)
        })
        .sum()
}

/// Line tension: E = gamma L.
fn line_tension_energy(t: &Tissue, gamma: f64) -> f64 {
    (0..t.cell_count())
        .map(|p| {
            let (x, y) = cell_xy(t, p);
            gamma
                * (0..x.len())
                    .map(|i| edge(x, y, i))
                    .map(|(ex, ey)| ex.hypot(ey))
                    .sum::<f64>()
        })
        .sum()
}

/// Edge contractility: each edge a spring of stiffness kl s / l0 and rest length l0 / s,
/// E = sum_i kl s / (2 l0_i) (l_i - l0_i / s)^2 with s = L0 / sqrt(4 pi A0 / C) (a constant
/// of the positions).
fn contractility_energy(t: &Tissue, kl: f64, shape_factor: f64) -> f64 {
    (0..t.cell_count())
        .map(|p| {
            let (x, y) = cell_xy(t, p);
            let rest = &t.rest[t.range(p)];
            let l0: f64 = rest.iter().sum();
            let s = l0 / (4.0 * PI * t.target_area[p] / shape_factor).sqrt();
            (0..x.len())
                .map(|i| {
                    let (ex, ey) = edge(x, y, i);
                    kl * s / (2.0 * rest[i]) * (ex.hypot(ey) - rest[i] / s).powi(2)
                })
                .sum::<f64>()
        })
        .sum()
}

/// Bending: (kb/2) int kappa^2 ds with the discrete curvature kappa_i = 2 tan(theta_i/2) /
/// ((l_{i-1} + l_i)/2) at vertex i (theta_i the turning angle, tan(theta_i/2) = a_i of
/// physics.md), over the vertex's length (l_{i-1} + l_i)/2: E = 4 kb sum_i a_i^2 / (l_{i-1} +
/// l_i), the energy whose gradient physics.md's 8 kb a_m / ((l_m + l_{m+1}) b_m) prefactors
/// come from.
fn bending_energy(t: &Tissue, kb: f64) -> f64 {
    (0..t.cell_count())
        .map(|p| {
            let (x, y) = cell_xy(t, p);
            let n = x.len();
            (0..n)
                .map(|i| {
                    let (ax, ay) = edge(x, y, (i + n - 1) % n);
                    let (bx, by) = edge(x, y, i);
                    let (la, lb) = (ax.hypot(ay), bx.hypot(by));
                    let tan_half = (ax * by - ay * bx) / (la * lb + ax * bx + ay * by);
                    4.0 * kb * tan_half * tan_half / (la + lb)
                })
                .sum::<f64>()
        })
        .sum()
}

/// Edge gravity: E = gl sum_i y_i.
fn gravity_energy(t: &Tissue, gl: f64) -> f64 {
    gl * t.y.iter().sum::<f64>()
}

/// Hydrostatic pressure: E = rho g (2 phase - 1) int y dA, the potential energy of a cell of
/// density contrast +-rho in a field g (phase 1 sinks, phase 0 floats).
fn hydrostatic_energy(t: &Tissue, rho: f64, g: f64) -> f64 {
    (0..t.cell_count())
        .map(|p| {
            let (x, y) = cell_xy(t, p);
            rho * g * (2.0 * f64::from(t.phase[p]) - 1.0) * moment_y(x, y)
        })
        .sum()
}

/// The closest point of segment (r1, r2) to r0: (xi, xt, d).
fn closest(r0: (f64, f64), r1: (f64, f64), r2: (f64, f64)) -> (f64, f64, f64) {
    let (ex, ey) = (r2.0 - r1.0, r2.1 - r1.1);
    let (wx, wy) = (r0.0 - r1.0, r0.1 - r1.1);
    let xi = (wx * ex + wy * ey) / (ex * ex + ey * ey);
    let xt = xi.clamp(0.0, 1.0);
    (xi, xt, (wx - xt * ex).hypot(wy - xt * ey))
}

/// The contact potential U(d) whose -U'(d)/d is physics.md's scalar law f (without the
/// collision damping): repulsion kr/2 (h - d)^2 below h; between different cells, adhesion
/// kh/2 (d - h)^2 - kh sh (sh + ss)/2 up to h + sh and softening -kh (sh/ss)(drmax - d)^2/2
/// up to drmax (continuous, zero at drmax).
fn contact_potential(d: f64, same_cell: bool, p: &MechParams, kh: f64) -> f64 {
    let drmax = p.h + p.sh + p.ss;
    if d < p.h {
        0.5 * p.kr * (p.h - d).powi(2)
    } else if same_cell {
        0.0
    } else if d < p.h + p.sh {
        0.5 * kh * (d - p.h).powi(2) - 0.5 * kh * p.sh * (p.sh + p.ss)
    } else {
        -0.5 * kh * p.sh / p.ss * (drmax - d).powi(2)
    }
}

/// A pair where physics.md section 3 says vertex `v0` interacts with the edge (`v1`, `v2`)
/// of the closer of vertex v1's two edges: its closest point's xt, dr = r0 - closest point,
/// its distance d, and whether both are of one cell.
struct Pair {
    v0: usize,
    v1: usize,
    v2: usize,
    xt: f64,
    dr: (f64, f64),
    d: f64,
    same: bool,
}

/// Each pair (vertex r0, vertex r1 of any cell but r0 and its two neighbours) that
/// interacts. `margin` gets the smallest distance, over the pairs in or near range, to a
/// place where the law or the choice of edge switches (the energy is smooth only between
/// them).
fn contact_pairs(t: &Tissue, p: &MechParams, margin: &mut f64) -> Vec<Pair> {
    let drmax = p.h + p.sh + p.ss;
    let mut pairs = Vec::new();
    let cell_of = |v: usize| {
        (0..t.cell_count())
            .find(|&c| t.range(c).contains(&v))
            .unwrap()
    };
    let ring = |v: usize, step: isize| {
        let r = t.range(cell_of(v));
        let n = r.len() as isize;
        r.start + ((v - r.start) as isize + step).rem_euclid(n) as usize
    };
    let at = |v: usize| (t.x[v], t.y[v]);
    for v0 in 0..t.vertex_count() {
        for v1 in 0..t.vertex_count() {
            let same = cell_of(v0) == cell_of(v1);
            if v1 == v0 || (same && (v1 == ring(v0, 1) || v1 == ring(v0, -1))) {
                continue;
            }
            let a = closest(at(v0), at(v1), at(ring(v1, 1)));
            let b = closest(at(v0), at(v1), at(ring(v1, -1)));
            let ((xi, xt, d), v2) = if a.2 <= b.2 {
                (a, ring(v1, 1))
            } else {
                (b, ring(v1, -1))
            };
            if d > drmax + 0.01 {
                continue;
            }
            let mut m = [d - p.h, d - p.h - p.sh, d - drmax, xi - 1.0].map(f64::abs);
            if xt > 0.0 {
                m[3] = m[3].min(xi.abs());
            }
            if a.1 > 0.0 || b.1 > 0.0 {
                m[0] = m[0].min((a.2 - b.2).abs());
            }
            *margin = m.into_iter().fold(*margin, f64::min);
            if xi <= 1.0 && d < drmax {
                let dr = (
                    t.x[v0] - t.x[v1] - xt * (t.x[v2] - t.x[v1]),
                    t.y[v0] - t.y[v1] - xt * (t.y[v2] - t.y[v1]),
                );
                pairs.push(Pair {
                    v0,
                    v1,
                    v2,
                    xt,
                    dr,
                    d,
                    same,
                });
            }
        }
    }
    pairs
}

fn contact_energy(t: &Tissue, p: &MechParams, kh: f64) -> f64 {
    let mut margin = f64::INFINITY;
    contact_pairs(t, p, &mut margin)
        .into_iter()
        .map(|q| contact_potential(q.d, q.same, p, kh))
        .sum()
}

// ---- the engine's forces ----

/// Every cell's own forces (physics.md section 2), as the forces stage computes them.
fn internal_forces(t: &Tissue, inputs: &CellInputs, params: &MechParams) -> (Vec<f64>, Vec<f64>) {
    let n = t.vertex_count();
    let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
    let terms = Terms::new(inputs, params);
    for p in 0..t.cell_count() {
        let r = t.range(p);
        let a = t.area(p);
        forces::cell_forces(
            t,
            p,
            a,
            inputs,
            params,
            terms,
            None,
            &mut ax[r.clone()],
            &mut ay[r],
        );
    }
    (ax, ay)
}

/// The contact accelerations (physics.md section 3), as the contact stage computes them.
fn contact_accelerations(
    t: &Tissue,
    inputs: &CellInputs,
    params: &MechParams,
) -> (Vec<f64>, Vec<f64>) {
    let mut topo = Topology::default();
    topo.build(t);
    let mut list = CellList::default();
    let longest = t.longest_edge().map_or(0.0, |(l2, _, _)| l2.sqrt());
    list.build(t, &topo, longest + params.drmax());
    let n = t.vertex_count();
    let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
    let mut scratch = ContactScratch::default();
    contact::contact_forces(
        t,
        &topo,
        &list,
        inputs,
        params,
        &mut scratch,
        &mut ax,
        &mut ay,
    );
    (ax, ay)
}

/// Inputs with every stiffness zero: a test turns on the one it checks.
fn nothing() -> CellInputs<'static> {
    CellInputs {
        area_stiffness: Field::Uniform(0.0),
        contractility: Field::Uniform(0.0),
        line_tension: Field::Uniform(0.0),
        bending_stiffness: Field::Uniform(0.0),
        adhesion: PairField::Uniform(0.0),
        ..CellInputs::defaults(0.0, 1e9)
    }
}

// ---- the comparison ----

/// The directional derivatives dE/ds along `dirs` (unit vectors over all coordinates, x then
/// y) by central differences of step `h`.
fn central_differences(
    t: &Tissue,
    energy: &dyn Fn(&Tissue) -> f64,
    dirs: &[Vec<f64>],
    h: f64,
) -> Vec<f64> {
    let n = t.vertex_count();
    dirs.iter()
        .map(|u| {
            let moved = |s: f64| {
                let mut m = t.clone();
                for v in 0..n {
                    m.x[v] += s * u[v];
                    m.y[v] += s * u[n + v];
                }
                energy(&m)
            };
            (moved(h) - moved(-h)) / (2.0 * h)
        })
        .collect()
}

/// For the steps h0, h0/2, ... (`halvings` + 1 of them), the error of the central differences against -F . u,
/// relative to |F| (RMS over the directions), and the order fitted to them by least squares
/// in log-log.
struct Comparison {
    errors: Vec<(f64, f64)>,
    order: f64,
}

fn compare(
    t: &Tissue,
    force: (Vec<f64>, Vec<f64>),
    energy: &dyn Fn(&Tissue) -> f64,
    (h0, halvings): (f64, u32),
    rng: &mut Rng,
) -> Comparison {
    let n = t.vertex_count();
    let f: Vec<f64> = force.0.iter().chain(&force.1).copied().collect();
    let norm = f.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(
        norm > 0.0 && norm.is_finite(),
        "a force to compare: |F| = {norm}"
    );
    let dirs: Vec<Vec<f64>> = (0..8)
        .map(|_| {
            let u: Vec<f64> = (0..2 * n).map(|_| rng.range(-1.0, 1.0)).collect();
            let l = u.iter().map(|v| v * v).sum::<f64>().sqrt();
            u.into_iter().map(|v| v / l).collect()
        })
        .collect();
    let exact: Vec<f64> = dirs
        .iter()
        .map(|u| -u.iter().zip(&f).map(|(a, b)| a * b).sum::<f64>())
        .collect();
    let errors: Vec<(f64, f64)> = (0..=halvings)
        .map(|k| {
            let h = h0 / f64::from(1 << k);
            let fd = central_differences(t, energy, &dirs, h);
            let sq: f64 = fd.iter().zip(&exact).map(|(a, b)| (a - b).powi(2)).sum();
            (h, (sq / dirs.len() as f64).sqrt() / norm)
        })
        .collect();
    let pts: Vec<(f64, f64)> = errors.iter().map(|&(h, e)| (h.ln(), e.ln())).collect();
    let m = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / m, sy / m);
    let (num, den) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    Comparison {
        errors,
        order: num / den,
    }
}

/// The force is the energy's gradient: the fitted order is 2 (within 0.2) and the finest
/// step's relative error is small.
fn assert_gradient(name: &str, c: &Comparison) {
    let table: Vec<String> = c
        .errors
        .iter()
        .map(|(h, e)| format!("h = {h:.3e}: {e:.3e}"))
        .collect();
    eprintln!("{name}: fitted order {:.3}; {}", c.order, table.join(", "));
    assert!(
        (c.order - 2.0).abs() <= 0.2,
        "{name}: the force is not the gradient of its energy: fitted order {:.3} (want 2), \
         errors {table:?}",
        c.order
    );
    let finest = c.errors.last().unwrap().1;
    assert!(finest < 1e-5, "{name}: finest relative error {finest:e}");
}

#[test]
fn area_elasticity_is_the_gradient_of_its_energy() {
    let mut rng = Rng(1);
    let t = random_tissue(&mut rng, 3);
    let inputs = CellInputs {
        area_stiffness: Field::Uniform(1e5),
        ..nothing()
    };
    let p = MechParams::default();
    let c = compare(
        &t,
        internal_forces(&t, &inputs, &p),
        &|t| area_energy(t, 1e5),
        (0.02, 6),
        &mut rng,
    );
    assert_gradient("area elasticity", &c);
}

#[test]
fn line_tension_is_the_gradient_of_its_energy() {
    let mut rng = Rng(2);
    let t = random_tissue(&mut rng, 3);
    let inputs = CellInputs {
        line_tension: Field::Uniform(1e4),
        ..nothing()
    };
    let p = MechParams::default();
    let c = compare(
        &t,
        internal_forces(&t, &inputs, &p),
        &|t| line_tension_energy(t, 1e4),
        (0.02, 6),
        &mut rng,
    );
    assert_gradient("line tension", &c);
}

#[test]
fn contractility_is_the_gradient_of_its_energy() {
    let mut rng = Rng(3);
    let t = random_tissue(&mut rng, 3);
    let inputs = CellInputs {
        contractility: Field::Uniform(1e4),
        ..nothing()
    };
    for shape_factor in [1.0, 0.8] {
        let p = MechParams {
            shape_factor,
            ..MechParams::default()
        };
        let energy = |t: &Tissue| contractility_energy(t, 1e4, shape_factor);
        let c = compare(
            &t,
            internal_forces(&t, &inputs, &p),
            &energy,
            (0.02, 6),
            &mut rng,
        );
        assert_gradient(&format!("contractility (C = {shape_factor})"), &c);
    }
}

/// Fails today: the engine's bending force (physics.md section 2's formula) differs from
/// -grad E by a relative 8.9% at every step h (fitted order 0). The formula is the gradient
/// of E with the lengths held fixed (l_m l_{m+1} in b_m and l_m + l_{m+1}): it drops those
/// terms of da_m/dr. Reported to the lead; the physics is not changed here (the default
/// scene has kb = 0, but bending models would change).
#[test]
#[ignore = "the bending force is not the gradient of E = 4 kb sum a_i^2 / (l_{i-1} + l_i): reported, see the doc comment"]
fn bending_is_the_gradient_of_its_energy() {
    let mut rng = Rng(4);
    let t = random_tissue(&mut rng, 3);
    let inputs = CellInputs {
        bending_stiffness: Field::Uniform(10.0),
        ..nothing()
    };
    let p = MechParams::default();
    let c = compare(
        &t,
        internal_forces(&t, &inputs, &p),
        &|t| bending_energy(t, 10.0),
        (0.02, 6),
        &mut rng,
    );
    assert_gradient("bending", &c);
}

#[test]
fn hydrostatic_pressure_is_the_gradient_of_its_energy() {
    let mut rng = Rng(5);
    let t = random_tissue(&mut rng, 4);
    let p = MechParams {
        rho: 1.3,
        g: 9.81,
        ..MechParams::default()
    };
    let c = compare(
        &t,
        internal_forces(&t, &nothing(), &p),
        &|t| hydrostatic_energy(t, 1.3, 9.81),
        (0.02, 6),
        &mut rng,
    );
    assert_gradient("hydrostatic pressure", &c);
}

/// Gravity's energy is linear in the positions: a central difference of it is exact, so there
/// is no order to fit; the force must equal the difference to rounding at every step.
#[test]
fn edge_gravity_is_the_gradient_of_its_energy() {
    let mut rng = Rng(6);
    let t = random_tissue(&mut rng, 3);
    let p = MechParams {
        gl: 9.81,
        ..MechParams::default()
    };
    let c = compare(
        &t,
        internal_forces(&t, &nothing(), &p),
        &|t| gravity_energy(t, 9.81),
        (0.02, 6),
        &mut rng,
    );
    for (h, e) in &c.errors {
        assert!(*e < 1e-9, "edge gravity: relative error {e:e} at h = {h:e}");
    }
}

/// All of a cell's own terms at once (gravity included), on more cells: the sum is the
/// gradient of the summed energy.
#[test]
fn all_cell_terms_together_are_the_gradient_of_their_energy() {
    let mut rng = Rng(7);
    let t = random_tissue(&mut rng, 5);
    let inputs = CellInputs {
        area_stiffness: Field::Uniform(2e3),
        contractility: Field::Uniform(3e2),
        line_tension: Field::Uniform(4e2),
        bending_stiffness: Field::Uniform(0.0),
        ..nothing()
    };
    let p = MechParams {
        gl: 300.0,
        rho: 2.0,
        g: 100.0,
        shape_factor: 0.9,
        ..MechParams::default()
    };
    let energy = |t: &Tissue| {
        area_energy(t, 2e3)
            + contractility_energy(t, 3e2, 0.9)
            + line_tension_energy(t, 4e2)
            + gravity_energy(t, 300.0)
            + hydrostatic_energy(t, 2.0, 100.0)
    };
    let c = compare(
        &t,
        internal_forces(&t, &inputs, &p),
        &energy,
        (0.02, 6),
        &mut rng,
    );
    assert_gradient("all cell terms", &c);
}

/// Two random cells whose facing sides are zig-zags a few edge thicknesses apart, so that
/// pairs fall in the repulsion, adhesion and softening zones, with every pair at least
/// `margin` from a switch of the law or of the closest edge.
fn touching_pair(rng: &mut Rng, p: &MechParams, margin: f64) -> Tissue {
    let k = 12;
    for _ in 0..10_000 {
        let mut t = Tissue::new();
        // Lower cell: its top side runs from right to left at y = -offset.
        let (mut x, mut y) = (vec![0.0, 1.2], vec![-1.0, -1.0]);
        for j in (0..k).rev() {
            x.push(0.1 * (j as f64 + 0.5) + rng.range(-0.02, 0.02));
            y.push(-rng.range(0.0005, 0.015));
        }
        t.push_cell(&x, &y, 0, 0.0);
        // Upper cell: its bottom side runs from left to right at y = +offset.
        let (mut x, mut y) = (vec![], vec![]);
        for j in 0..=k {
            x.push(0.1 * j as f64 + rng.range(-0.02, 0.02));
            y.push(rng.range(0.0005, 0.015));
        }
        x.extend([1.2, 0.0]);
        y.extend([1.0, 1.0]);
        t.push_cell(&x, &y, 0, 0.0);
        let mut m = f64::INFINITY;
        let pairs = contact_pairs(&t, p, &mut m);
        let zone = |lo: f64, hi: f64| pairs.iter().any(|q| !q.same && q.d >= lo && q.d < hi);
        let drmax = p.h + p.sh + p.ss;
        if m > margin && zone(0.0, p.h) && zone(p.h, p.h + p.sh) && zone(p.h + p.sh, drmax) {
            return t;
        }
    }
    panic!("no configuration with every pair {margin} from a switch");
}

/// The contact springs are stiff (kr = 1e7) and the configuration is smooth only within
/// 1e-4 of each pair's place: steps from 4e-5 down to 2.5e-6, where the truncation error
/// (about 1e-10 of |F|) is still well above the energy's rounding (eps |E| / h ~ 1e-11).
const CONTACT_STEPS: (f64, u32) = (4e-5, 4);

#[test]
fn contact_repulsion_and_adhesion_are_the_gradient_of_their_energy() {
    let mut rng = Rng(8);
    let p = MechParams::default();
    for kh in [1e6, 3e5] {
        let t = touching_pair(&mut rng, &p, 1e-4);
        let inputs = CellInputs {
            adhesion: PairField::Uniform(kh),
            ..nothing()
        };
        let mut margin = f64::INFINITY;
        let pairs = contact_pairs(&t, &p, &mut margin);
        eprintln!("{} pairs in contact", pairs.len());
        let energy = |t: &Tissue| contact_energy(t, &p, kh);
        let c = compare(
            &t,
            contact_accelerations(&t, &inputs, &p),
            &energy,
            CONTACT_STEPS,
            &mut rng,
        );
        assert_gradient(&format!("contact (kh = {kh:e})"), &c);
    }
}

// ---- the dissipative terms, against closed forms ----

/// physics.md section 3's scalar law f without the collision damping: -U'(d)/d of
/// `contact_potential`.
fn contact_law(d: f64, same_cell: bool, p: &MechParams, kh: f64) -> f64 {
    let drmax = p.h + p.sh + p.ss;
    if d < p.h {
        p.kr * (p.h / d - 1.0)
    } else if same_cell {
        0.0
    } else if d < p.h + p.sh {
        kh * (p.h / d - 1.0)
    } else {
        kh * p.sh / p.ss * (1.0 - drmax / d)
    }
}

/// Dynamic Coulomb friction a = -mu |f| d dvt/|dvt| acts along dvt, the tangential part of
/// the pair's relative velocity dv (dvt . dv = |dvt|^2), so its power, summed over the
/// vertices it is applied to (+a, (xt - 1) a, -xt a), is a . dv = -mu |f| d |dvt| per pair.
/// The engine's friction (its accelerations with mu less those without) must dissipate at
/// that rate, on two cells sliding past each other with random vertex velocities.
#[test]
fn contact_friction_dissipates_at_the_rate_of_its_law() {
    let mut rng = Rng(9);
    let p = MechParams::default();
    let (kh, mu) = (1e6, 0.3);
    let mut t = touching_pair(&mut rng, &p, 1e-4);
    // The upper cell slides to the right over the lower one, each vertex with some jitter.
    let upper = t.range(1);
    for v in 0..t.vertex_count() {
        let slide = if upper.contains(&v) { 1.0 } else { 0.0 };
        t.vx[v] = slide + rng.range(-0.2, 0.2);
        t.vy[v] = rng.range(-0.2, 0.2);
    }
    let with = |mu: f64| {
        let inputs = CellInputs {
            adhesion: PairField::Uniform(kh),
            friction: PairField::Uniform(mu),
            ..nothing()
        };
        contact_accelerations(&t, &inputs, &p)
    };
    let ((ax1, ay1), (ax0, ay0)) = (with(mu), with(0.0));
    let engine: f64 = (0..t.vertex_count())
        .map(|v| (ax1[v] - ax0[v]) * t.vx[v] + (ay1[v] - ay0[v]) * t.vy[v])
        .sum();
    let mut margin = f64::INFINITY;
    let pairs = contact_pairs(&t, &p, &mut margin);
    let law: f64 = pairs
        .iter()
        .filter(|q| !q.same)
        .map(|q| {
            let rel = |w: &[f64]| w[q.v0] - w[q.v1] - q.xt * (w[q.v2] - w[q.v1]);
            let dv = (rel(&t.vx), rel(&t.vy));
            let rate = (q.dr.0 * dv.0 + q.dr.1 * dv.1) / (q.d * q.d);
            let f = contact_law(q.d, false, &p, kh) - p.cc * rate;
            let dvt = (dv.0 - rate * q.dr.0, dv.1 - rate * q.dr.1);
            -mu * f.abs() * q.d * dvt.0.hypot(dvt.1)
        })
        .sum();
    eprintln!("friction power: engine {engine:e}, law {law:e}");
    assert!(law < 0.0, "friction must dissipate: {law:e}");
    assert!(
        (engine - law).abs() <= 1e-9 * law.abs(),
        "friction power {engine:e}, its law gives {law:e}"
    );
}

/// One cell falling under edge gravity gl against linear damping cv and quadratic drag
/// -(rho cd / 4) |v . n_i| v at each vertex. Every vertex has unit mass, so the cell's mass
/// is m = N; moving at (0, -V), vertex i's drag is (rho cd / 4) V^2 |n_i,y| with n_i,y =
/// x_{i+1} - x_{i-1}, so the cell's drag is c V^2 with c = (rho cd / 4) S, S = sum_i
/// |x_{i+1} - x_{i-1}|. The internal forces sum to zero, so the terminal velocity solves
/// cv m V + c V^2 = m gl: V = sqrt(m gl / c) without damping.
#[test]
fn a_falling_cell_reaches_the_terminal_velocity_of_its_drag() {
    use polymorph::mechanics::Mechanics;
    use polymorph::mechanics::random::Streams;
    for cv in [0.0, 5.0] {
        let (rho, cd, gl) = (1.0, 200.0, 10.0);
        let params = MechParams {
            cv,
            rho,
            cd,
            gl,
            ..MechParams::default()
        };
        let mut t = Tissue::circle(1.0, 40, 0.0, 0.0);
        let mut m = Mechanics::new(params, None);
        let inputs = CellInputs::defaults(0.0, 1e9);
        let (dt, streams) = (1e-4, Streams::new(1));
        // The velocity relaxes on V / gl = 0.1: 20 of those.
        for k in 0..20_000 {
            m.step(&mut t, &inputs, dt, k as f64 * dt, &streams);
        }
        let n = t.vertex_count();
        let s: f64 = (0..n)
            .map(|i| (t.x[(i + 1) % n] - t.x[(i + n - 1) % n]).abs())
            .sum();
        let (mass, c) = (n as f64, rho * cd / 4.0 * s);
        let want = if cv == 0.0 {
            (mass * gl / c).sqrt()
        } else {
            let b = cv * mass;
            (-b + (b * b + 4.0 * c * mass * gl).sqrt()) / (2.0 * c)
        };
        let vy = t.vy.iter().sum::<f64>() / n as f64;
        let vx = t.vx.iter().sum::<f64>() / n as f64;
        eprintln!("cv = {cv}: fall speed {}, terminal velocity {want}", -vy);
        assert!(
            (-vy - want).abs() < 1e-6 * want && vx.abs() < 1e-9,
            "cv = {cv}: the cell falls at ({vx:e}, {vy}), its terminal velocity is {want}"
        );
    }
}
