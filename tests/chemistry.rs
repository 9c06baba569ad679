//! The grid solver against exact solutions, conservation, stability limits and determinism.

mod common;

use common::models::{engine, file_ir};
use common::numerics::{Advected, Advection, max_abs_diff, order, range, step_profile};
use common::{root, with_threads};
use polymorph::chemistry::stability::{self, Limit, SpeciesBounds};
use polymorph::chemistry::{
    BoundaryCondition, Chemistry, ChemistryError, Grid, NodeValues, Reactions, Schemes,
    SpeciesInputs, StepInputs, Velocity,
};
use polymorph::ir::model::{AdvectionScheme, DiffusionForm, DiffusionScheme, ReactionScheme, Side};

fn schemes(diffusion: DiffusionScheme) -> Schemes {
    Schemes {
        diffusion,
        ..Schemes::default()
    }
}

/// Linear decay R = -k c as a Reactions implementation.
struct Decay(Vec<f64>);

impl Reactions for Decay {
    fn rates(&self, _t: f64, _first: usize, c: &[&[f64]], out: &mut [&mut [f64]]) {
        for s in 0..c.len() {
            for (o, v) in out[s].iter_mut().zip(c[s]) {
                *o = -self.0[s] * v;
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// 1D steady morphogen gradient

/// Steady state of D c'' = k c on [0, L], inflow j at x = 0, zero flux at x = L:
/// c = (j lambda / D) cosh((L - x)/lambda) / sinh(L/lambda); lambda = sqrt(D/k).
/// For L >> lambda this is the textbook (j lambda / D) exp(-x/lambda).
fn gradient_error(cells: usize) -> f64 {
    let (d, k, j, len): (f64, f64, f64, f64) = (2.0, 0.5, 1.5, 12.0);
    let lambda = (d / k).sqrt();
    let dx = len / cells as f64;
    let g = Grid::new(cells + 1, 3, 0.0, 0.0, dx, 1.0).unwrap();
    let mut chem = Chemistry::new(g, schemes(DiffusionScheme::Lod), 1);
    // Outward derivative at the west side: -dc/dx = j / D (inflow j).
    let inflow = vec![j / d; 3];
    let mut sp = SpeciesInputs::uniform(d);
    sp.boundaries[Side::West as usize] = BoundaryCondition::Neumann(&inflow);
    let inputs = StepInputs {
        species: vec![sp],
        velocity: None,
    };
    let decay = Decay(vec![k]);
    // LOD with explicit reactions: in 1D its fixed point is the discrete steady state.
    let dt = 0.5 / k;
    let mut prev = chem.concentration(0).to_vec();
    for step in 0.. {
        chem.step(dt, &inputs, Some(&decay)).unwrap();
        let change = max_abs_diff(&prev, chem.concentration(0));
        prev.copy_from_slice(chem.concentration(0));
        if change < 1e-15 {
            break;
        }
        assert!(step < 10_000, "no steady state");
    }
    let exact = |x: f64| j * lambda / d * ((len - x) / lambda).cosh() / (len / lambda).sinh();
    let c = chem.concentration(0);
    (0..=cells)
        .map(|i| (c[g.index(i, 1)] - exact(g.x(i))).abs())
        .fold(0.0, f64::max)
}

#[test]
fn steady_morphogen_gradient_is_second_order() {
    let cells = [30, 60, 120, 240];
    let err: Vec<f64> = cells.iter().map(|&n| gradient_error(n)).collect();
    let h: Vec<f64> = cells.iter().map(|&n| 12.0 / n as f64).collect();
    let p = order(&h, &err);
    assert!((1.8..=2.2).contains(&p), "order {p}, errors {err:?}");
    // c(0) = j lambda / D coth(L / lambda) ~ j lambda / D.
    assert!(err[3] < 1e-3, "errors {err:?}");
}

// ---------------------------------------------------------------------------------------
// 2D anisotropic Gaussian

const ALPHA: f64 = 0.25;
const SIGMA0: f64 = 0.5;

/// c_t = D (c_xx + alpha c_yy) from a Gaussian of variance sigma0^2.
fn gaussian(d: f64, t: f64, x: f64, y: f64) -> f64 {
    let sx = SIGMA0 * SIGMA0 + 2.0 * d * t;
    let sy = SIGMA0 * SIGMA0 + 2.0 * ALPHA * d * t;
    SIGMA0 * SIGMA0 / (sx * sy).sqrt() * (-x * x / (2.0 * sx) - y * y / (2.0 * sy)).exp()
}

/// Runs the Gaussian to t_end on [-6, 6]^2 (dy = aspect dx) and returns the max error
/// against the exact solution and the solution.
fn gaussian_run(
    scheme: DiffusionScheme,
    cells: usize,
    aspect: usize,
    steps: usize,
    t_end: f64,
) -> (f64, Vec<f64>) {
    let d = 1.0;
    let dx = 12.0 / cells as f64;
    let g = Grid::new(
        cells + 1,
        cells / aspect + 1,
        -6.0,
        -6.0,
        dx,
        dx * aspect as f64,
    )
    .unwrap();
    let mut chem = Chemistry::new(g, schemes(scheme), 1);
    chem.fill(0, |x, y| gaussian(d, 0.0, x, y));
    let mut sp = SpeciesInputs::uniform(d);
    sp.anisotropy = ALPHA;
    let inputs = StepInputs {
        species: vec![sp],
        velocity: None,
    };
    let dt = t_end / steps as f64;
    assert_eq!(
        chem.substeps(dt, &["c"], &inputs, false),
        Ok(1),
        "dt {dt} unstable"
    );
    chem.advance(t_end, steps, &inputs, None).unwrap();
    let c = chem.concentration(0);
    let mut err: f64 = 0.0;
    for j in 0..g.ny {
        for i in 0..g.nx {
            err = err.max((c[g.index(i, j)] - gaussian(d, t_end, g.x(i), g.y(j))).abs());
        }
    }
    (err, c.to_vec())
}

fn space_order(scheme: DiffusionScheme, aspect: usize) -> (f64, Vec<f64>) {
    // dt proportional to dx^2 so that the time error shrinks with the space error.
    let cells = [48, 96, 192];
    let t_end = 0.25;
    let err: Vec<f64> = cells
        .iter()
        .map(|&n| {
            let steps = 10 * (n / 48) * (n / 48) * aspect;
            gaussian_run(scheme, n, aspect, steps, t_end).0
        })
        .collect();
    let h: Vec<f64> = cells.iter().map(|&n| 12.0 / n as f64).collect();
    (order(&h, &err), err)
}

#[test]
fn gaussian_explicit_second_order_in_space() {
    let (p, err) = space_order(DiffusionScheme::Explicit, 1);
    assert!((1.8..=2.2).contains(&p), "order {p}, errors {err:?}");
}

#[test]
fn gaussian_adi_second_order_in_space() {
    let (p, err) = space_order(DiffusionScheme::Adi, 1);
    assert!((1.8..=2.2).contains(&p), "order {p}, errors {err:?}");
}

#[test]
fn gaussian_lod_second_order_in_space() {
    let (p, err) = space_order(DiffusionScheme::Lod, 1);
    assert!((1.8..=2.2).contains(&p), "order {p}, errors {err:?}");
}

#[test]
fn gaussian_with_dy_twice_dx() {
    for scheme in [DiffusionScheme::Explicit, DiffusionScheme::Adi] {
        let (p, err) = space_order(scheme, 2);
        assert!(
            (1.8..=2.2).contains(&p),
            "{scheme:?}: order {p}, errors {err:?}"
        );
    }
}

/// Order in time on a fixed grid from successive halvings of dt (the space error cancels).
fn time_order(scheme: DiffusionScheme, steps0: usize) -> (f64, Vec<f64>) {
    let runs: Vec<Vec<f64>> = (0..4)
        .map(|k| gaussian_run(scheme, 48, 1, steps0 << k, 0.5).1)
        .collect();
    let diffs: Vec<f64> = runs
        .windows(2)
        .map(|w| max_abs_diff(&w[0], &w[1]))
        .collect();
    let h: Vec<f64> = (0..3).map(|k| 1.0 / (steps0 << k) as f64).collect();
    (order(&h, &diffs), diffs)
}

#[test]
fn explicit_euler_is_first_order_in_time() {
    let (p, d) = time_order(DiffusionScheme::Explicit, 25);
    assert!((0.9..=1.1).contains(&p), "order {p}, differences {d:?}");
}

#[test]
fn lod_is_first_order_in_time() {
    let (p, d) = time_order(DiffusionScheme::Lod, 10);
    assert!((0.9..=1.1).contains(&p), "order {p}, differences {d:?}");
}

#[test]
fn adi_is_second_order_in_time() {
    let (p, d) = time_order(DiffusionScheme::Adi, 10);
    assert!((1.8..=2.2).contains(&p), "order {p}, differences {d:?}");
}

// ---------------------------------------------------------------------------------------
// Advection

/// Advects the profile f(x) with v = (1, 0) to t = 4 on [0, 10] (a 1D problem on 3 rows).
fn advect(scheme: AdvectionScheme, d: f64, f: impl Fn(f64) -> f64, courant: f64) -> Advected {
    Advection::new(scheme, d, f, courant).run()
}

fn bump(x: f64) -> f64 {
    (-(x - 2.5) * (x - 2.5) / (2.0 * 0.4 * 0.4)).exp()
}

fn l1(a: &Advected) -> f64 {
    a.row
        .iter()
        .zip(&a.exact)
        .map(|(x, y)| (x - y).abs())
        .sum::<f64>()
        * a.grid.dx
}

#[test]
fn upwind_and_limited_advection_create_no_new_extrema() {
    for profile in [bump as fn(f64) -> f64, step_profile] {
        let upwind = advect(AdvectionScheme::Upwind, 0.0, profile, 0.25);
        for scheme in [AdvectionScheme::VanLeer, AdvectionScheme::Minmod] {
            let limited = advect(scheme, 0.0, profile, 0.25);
            for a in [&upwind, &limited] {
                let (lo, hi) = range(&a.row);
                assert!(
                    lo >= -1e-14 && hi <= 1.0 + 1e-14,
                    "{scheme:?}: range {lo} .. {hi}"
                );
            }
            let (eu, el) = (l1(&upwind), l1(&limited));
            assert!(
                el < 0.6 * eu,
                "{scheme:?}: limited L1 error {el} vs upwind {eu}"
            );
        }
    }
}

#[test]
fn central_advection_overshoots_at_cell_peclet_10() {
    // Cell Peclet number v dx / D = 10.
    let d = 1.0 * 0.05 / 10.0;
    let central = advect(AdvectionScheme::Central, d, step_profile, 0.1);
    let (lo, hi) = range(&central.row);
    assert!(hi > 1.01 && lo < -0.01, "central range {lo} .. {hi}");
    let upwind = advect(AdvectionScheme::Upwind, d, step_profile, 0.1);
    let (lo, hi) = range(&upwind.row);
    assert!(
        hi <= 1.0 + 1e-14 && lo >= -1e-14,
        "upwind range {lo} .. {hi}"
    );
}

// ---------------------------------------------------------------------------------------
// Mass conservation where D jumps

fn mass_drift(form: DiffusionForm, steps: usize) -> f64 {
    let (nx, ny) = (40, 30);
    let g = Grid::new(nx, ny, 0.0, 0.0, 0.1, 0.13).unwrap();
    let mut chem = Chemistry::new(
        g,
        Schemes {
            form,
            ..Schemes::default()
        },
        1,
    );
    chem.fill(0, |x, y| 1.0 + (3.0 * x).sin() * (2.0 * y).cos() + x * y);
    // A disk of D = 1000 in a background of D = 1.
    let mut d = vec![1.0; g.nodes()];
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) = (g.x(i) - 2.0, g.y(j) - 2.0);
            if x * x + y * y < 1.0 {
                d[g.index(i, j)] = 1000.0;
            }
        }
    }
    let mut sp = SpeciesInputs::uniform(0.0);
    sp.diffusivity = NodeValues::PerNode(&d);
    let inputs = StepInputs {
        species: vec![sp],
        velocity: None,
    };
    let dt = 0.9 * 0.5 / (1000.0 * (1.0 / (g.dx * g.dx) + 1.0 / (g.dy * g.dy)));
    assert_eq!(chem.substeps(dt, &["c"], &inputs, false), Ok(1));
    let m0 = chem.mass(0);
    for _ in 0..steps {
        chem.step(dt, &inputs, None).unwrap();
    }
    (chem.mass(0) - m0).abs() / m0
}

#[test]
fn conservative_form_conserves_mass_where_d_jumps() {
    let drift = mass_drift(DiffusionForm::Conservative, 10_000);
    assert!(drift < 1e-12, "relative mass drift {drift}");
}

#[test]
fn pointwise_form_does_not_conserve_mass_where_d_jumps() {
    let drift = mass_drift(DiffusionForm::Pointwise, 10_000);
    assert!(drift > 1e-4, "relative mass drift {drift}");
}

#[test]
fn implicit_schemes_conserve_mass_where_d_jumps() {
    let g = Grid::new(30, 20, 0.0, 0.0, 0.1, 0.15).unwrap();
    let d: Vec<f64> = (0..g.nodes())
        .map(|p| if p % 7 < 3 { 1000.0 } else { 1.0 })
        .collect();
    for scheme in [DiffusionScheme::Lod, DiffusionScheme::Adi] {
        let mut chem = Chemistry::new(g, schemes(scheme), 1);
        chem.fill(0, |x, y| 1.0 + x * x + (y * 5.0).sin());
        let mut sp = SpeciesInputs::uniform(0.0);
        sp.diffusivity = NodeValues::PerNode(&d);
        let inputs = StepInputs {
            species: vec![sp],
            velocity: None,
        };
        let m0 = chem.mass(0);
        for _ in 0..200 {
            chem.step(1e-3, &inputs, None).unwrap();
        }
        let drift = (chem.mass(0) - m0).abs() / m0;
        assert!(drift < 1e-12, "{scheme:?}: relative mass drift {drift}");
    }
}

// ---------------------------------------------------------------------------------------
// Stability

#[test]
fn explicit_run_above_the_diffusion_limit_is_refused() {
    let g = Grid::new(101, 101, -15.0, -15.0, 0.3, 0.3).unwrap();
    let chem = Chemistry::new(g, Schemes::default(), 1);
    let inputs = StepInputs {
        species: vec![SpeciesInputs::uniform(32.0)],
        velocity: None,
    };
    // Limit: dt (D/dx^2 + D/dy^2) = 1/2.
    let limit = 0.5 / (32.0 * 2.0 / 0.09);
    let err = chem
        .substeps(1.1 * limit, &["c1"], &inputs, false)
        .unwrap_err();
    assert_eq!(err.limit, Limit::Diffusion);
    let msg = err.to_string();
    for part in [
        "species `c1`",
        "diffusion number",
        "is 0.55",
        "the limit 0.5",
        &format!("dt <= {}", polymorph::text::sig3(limit)),
        "`numerics { diffusion = lod }`",
        "`numerics { diffusion = adi }`",
    ] {
        assert!(msg.contains(part), "`{part}` missing from: {msg}");
    }
    // With automatic sub-stepping: two sub-steps of 0.55 dt each.
    assert_eq!(chem.substeps(1.1 * limit, &["c1"], &inputs, true), Ok(2));
    assert_eq!(chem.substeps(0.99 * limit, &["c1"], &inputs, false), Ok(1));
    // The implicit schemes have no diffusion limit.
    let lod = Chemistry::new(g, schemes(DiffusionScheme::Lod), 1);
    assert_eq!(lod.substeps(100.0 * limit, &["c1"], &inputs, false), Ok(1));
    // Sub-stepping stops at MAX_SUBSTEPS (a coefficient near overflow would otherwise take
    // forever), with the count it would need in the message.
    let max = polymorph::chemistry::stability::MAX_SUBSTEPS;
    assert_eq!(
        chem.substeps(max as f64 * limit, &["c1"], &inputs, true),
        Ok(max)
    );
    let err = chem
        .substeps(2.0 * max as f64 * limit, &["c1"], &inputs, true)
        .unwrap_err();
    assert_eq!(err.substeps_needed, 2.0 * max as f64);
    assert!(
        err.to_string()
            .contains("`substep = on` would take 20000 sub-steps per step, more than the 10000"),
        "{err}"
    );
}

#[test]
fn stability_guard_names_decay_and_advection_limits() {
    let g = Grid::new(11, 11, 0.0, 0.0, 0.1, 0.2).unwrap();
    let bounds = [SpeciesBounds {
        species: "m".into(),
        d_max: 0.0,
        anisotropy: 1.0,
        speed_max: 0.0,
        decay_max: 10.0,
    }];
    let run = |reaction, dt| {
        stability::check(
            &g,
            DiffusionScheme::Explicit,
            AdvectionScheme::Upwind,
            reaction,
            false,
            dt,
            &bounds,
        )
    };
    let err = run(ReactionScheme::Explicit, 0.25).unwrap_err();
    assert_eq!(err.limit, Limit::Decay);
    let msg = err.to_string();
    assert!(
        msg.contains("species `m`") && msg.contains("is 2.5"),
        "{msg}"
    );
    assert!(
        msg.contains("dt <= 0.2") && msg.contains("reaction = exponential"),
        "{msg}"
    );
    assert_eq!(run(ReactionScheme::Exponential, 0.25), Ok(1));
    // Advection: |v| dt (1/dx + 1/dy) = 2 * 0.1 * 15 = 3 > 1 for upwind.
    let moving = [SpeciesBounds {
        speed_max: 2.0,
        decay_max: 0.0,
        ..bounds[0].clone()
    }];
    let err = stability::check(
        &g,
        DiffusionScheme::Adi,
        AdvectionScheme::Upwind,
        ReactionScheme::Explicit,
        false,
        0.1,
        &moving,
    )
    .unwrap_err();
    assert_eq!(err.limit, Limit::Advection);
    assert!(err.to_string().contains("is 3 at dt = 0.1"), "{err}");
}

/// Advects a step with explicit diffusion at Courant number 0.4 and r = D dt / dx^2 = 0.32:
/// each number alone is within its limit, together they are not (C + 2 r = 1.04 for upwind,
/// 2 C + 2 r = 1.44 for the limited schemes). Returns the guard's answer and the range of
/// c after `steps` unguarded steps.
fn advection_with_diffusion(
    scheme: AdvectionScheme,
    steps: usize,
) -> (
    Result<usize, stability::StabilityError>,
    Result<usize, stability::StabilityError>,
    (f64, f64),
) {
    let (dx, d, v, dt) = (0.025, 0.02, 1.0, 0.01);
    let g = Grid::new(401, 3, 0.0, 0.0, dx, 1.0).unwrap();
    let mut chem = Chemistry::new(
        g,
        Schemes {
            advection: scheme,
            ..Schemes::default()
        },
        1,
    );
    chem.fill(0, |x, _| if (2.0..=4.0).contains(&x) { 1.0 } else { 0.0 });
    let vx = vec![v; g.nodes()];
    let vy = vec![0.0; g.nodes()];
    let mut sp = SpeciesInputs::uniform(d);
    sp.advected = true;
    let inputs = StepInputs {
        species: vec![sp],
        velocity: Some(Velocity { vx: &vx, vy: &vy }),
    };
    let refused = chem.substeps(dt, &["c"], &inputs, false);
    let substeps = chem.substeps(dt, &["c"], &inputs, true);
    for _ in 0..steps {
        chem.step(dt, &inputs, None).unwrap();
    }
    let c = chem.concentration(0);
    let range = c
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    (refused, substeps, range)
}

#[test]
fn explicit_advection_and_diffusion_are_limited_together() {
    for scheme in [
        AdvectionScheme::Upwind,
        AdvectionScheme::VanLeer,
        AdvectionScheme::Minmod,
    ] {
        let (refused, substeps, (lo, hi)) = advection_with_diffusion(scheme, 400);
        // The step the guard used to pass blows up: the bound is real.
        assert!(
            hi > 10.0 || lo < -10.0,
            "{scheme:?}: range {lo} .. {hi} after 400 unguarded steps"
        );
        let err = refused.unwrap_err();
        assert_eq!(err.limit, Limit::Combined, "{scheme:?}");
        let msg = err.to_string();
        assert!(
            msg.contains("combined forward-Euler number") && msg.contains("above the limit 1"),
            "{msg}"
        );
        // |v| dt (1/dx + 1/dy) = 0.41 over its limit plus 2 D dt (1/dx^2 + 1/dy^2) = 0.64.
        let limit = stability::advection_limit(scheme);
        let expected = 0.41 / limit + 2.0 * 0.02 * 0.01 * (1600.0 + 1.0);
        assert!(
            (err.value - expected).abs() < 1e-12,
            "{} vs {expected}",
            err.value
        );
        assert_eq!(substeps, Ok(2), "{scheme:?}");
        // Sub-stepped as the guard asks, the run keeps the maximum principle.
        let g = Grid::new(401, 3, 0.0, 0.0, 0.025, 1.0).unwrap();
        let mut chem = Chemistry::new(
            g,
            Schemes {
                advection: scheme,
                ..Schemes::default()
            },
            1,
        );
        chem.fill(0, |x, _| if (2.0..=4.0).contains(&x) { 1.0 } else { 0.0 });
        let vx = vec![1.0; g.nodes()];
        let vy = vec![0.0; g.nodes()];
        let mut sp = SpeciesInputs::uniform(0.02);
        sp.advected = true;
        let inputs = StepInputs {
            species: vec![sp],
            velocity: Some(Velocity { vx: &vx, vy: &vy }),
        };
        chem.advance(4.0, 800, &inputs, None).unwrap();
        let (lo, hi) = chem
            .concentration(0)
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
        assert!(
            lo >= -1e-12 && hi <= 1.0 + 1e-12,
            "{scheme:?}: range {lo} .. {hi} with the guard's sub-steps"
        );
    }
    // Diffusion and decay share the update too: 2 D dt (1/dx^2 + 1/dy^2) + k dt <= 2.
    let g = Grid::new(11, 11, 0.0, 0.0, 0.1, 0.1).unwrap();
    let bounds = [SpeciesBounds {
        species: "m".into(),
        d_max: 1.0,
        anisotropy: 1.0,
        speed_max: 0.0,
        decay_max: 100.0,
    }];
    let run = |dt| {
        stability::check(
            &g,
            DiffusionScheme::Explicit,
            AdvectionScheme::Upwind,
            ReactionScheme::Explicit,
            false,
            dt,
            &bounds,
        )
    };
    // dt = 4e-3: diffusion number 0.8 (alone too large); dt = 2e-3: 0.4 and k dt = 0.2, each
    // within its limit, but 0.8 + 0.1 = 0.9 <= 1; dt = 2.4e-3: 0.96 + 0.12 > 1.
    assert_eq!(run(4e-3).unwrap_err().limit, Limit::Diffusion);
    assert_eq!(run(2e-3), Ok(1));
    assert_eq!(run(2.4e-3).unwrap_err().limit, Limit::Combined);
}

/// Steady state of D lap c = k c with c = 1 + y on the west side, zero flux elsewhere.
/// Returns the final field, the largest |c| seen, and at every step the distance (in the
/// node-area weighted 2-norm) to `reference`.
fn steady_problem(
    scheme: DiffusionScheme,
    dt: f64,
    steps: usize,
    reference: Option<&[f64]>,
) -> (Vec<f64>, f64, Vec<f64>) {
    let g = Grid::new(41, 41, 0.0, 0.0, 0.025, 0.025).unwrap();
    let mut chem = Chemistry::new(g, schemes(scheme), 1);
    let west: Vec<f64> = (0..g.ny).map(|j| 1.0 + g.y(j)).collect();
    let mut sp = SpeciesInputs::uniform(1.0);
    sp.boundaries[Side::West as usize] = BoundaryCondition::Dirichlet(&west);
    sp.decay = NodeValues::Uniform(2.0);
    let inputs = StepInputs {
        species: vec![sp],
        velocity: None,
    };
    let decay = Decay(vec![2.0]);
    let mut peak: f64 = 0.0;
    let mut distances = Vec::new();
    for _ in 0..steps {
        chem.step(dt, &inputs, Some(&decay)).unwrap();
        let c = chem.concentration(0);
        peak = peak.max(c.iter().fold(0.0, |m, v| m.max(v.abs())));
        if let Some(r) = reference {
            let mut sum = 0.0;
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let p = g.index(i, j);
                    sum += g.node_area(i, j) * (c[p] - r[p]) * (c[p] - r[p]);
                }
            }
            distances.push(sum.sqrt());
        }
    }
    (chem.concentration(0).to_vec(), peak, distances)
}

#[test]
fn stable_schemes_far_above_the_limit_stay_bounded_and_reach_the_steady_state() {
    let limit = 0.5 / (2.0 / (0.025 * 0.025));
    let (fine, _, _) = steady_problem(DiffusionScheme::Explicit, 0.9 * limit, 40_000, None);
    for factor in [10.0, 100.0] {
        let dt = factor * limit;
        let steps = (8.0 / dt) as usize;
        // ADI is not monotone (it may overshoot in the transient) but the weighted 2-norm of
        // its distance to the steady state never grows, and its fixed point is exact.
        let (c, _, dist) = steady_problem(DiffusionScheme::Adi, dt, steps, Some(&fine));
        for (n, w) in dist.windows(2).enumerate() {
            assert!(
                w[1] <= w[0] + 1e-12,
                "ADI x{factor}: distance grew at step {n}: {w:?}"
            );
        }
        let err = max_abs_diff(&c, &fine);
        assert!(err < 1e-3, "ADI x{factor}: steady states differ by {err}");
        // LOD (backward Euler per direction) keeps the maximum principle: c <= max boundary.
        let (c, peak, _) = steady_problem(DiffusionScheme::Lod, dt, steps, None);
        assert!(peak <= 2.0 + 1e-12, "LOD x{factor}: peak {peak}");
        assert!(
            c.iter().all(|v| *v >= 0.0),
            "LOD x{factor}: negative values"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Determinism, reactions, input errors

/// A scene that uses every path: per-node D and decay, reactions, advection, Dirichlet and
/// Neumann sides.
fn busy_run(diffusion: DiffusionScheme, reaction: ReactionScheme) -> Vec<Vec<f64>> {
    let g = Grid::new(150, 90, 0.0, 0.0, 0.02, 0.03).unwrap();
    let mut chem = Chemistry::new(
        g,
        Schemes {
            diffusion,
            form: DiffusionForm::Conservative,
            advection: AdvectionScheme::VanLeer,
            reaction,
        },
        2,
    );
    chem.fill(0, |x, y| (5.0 * x).sin().abs() + y);
    chem.fill(1, |x, y| 1.0 / (1.0 + x + y));
    let d: Vec<f64> = (0..g.nodes())
        .map(|p| 0.01 + 0.05 * ((p * 7919) % 13) as f64 / 13.0)
        .collect();
    let k: Vec<f64> = (0..g.nodes())
        .map(|p| 1.0 + ((p * 31) % 5) as f64)
        .collect();
    let vx: Vec<f64> = (0..g.nodes())
        .map(|p| ((p % 150) as f64 * 0.1).sin())
        .collect();
    let vy: Vec<f64> = (0..g.nodes())
        .map(|p| ((p / 150) as f64 * 0.07).cos())
        .collect();
    let west = vec![1.0; g.ny];
    let north: Vec<f64> = (0..g.nx).map(|i| 0.1 * i as f64 / g.nx as f64).collect();
    let mut a = SpeciesInputs::uniform(0.0);
    a.diffusivity = NodeValues::PerNode(&d);
    a.decay = NodeValues::PerNode(&k);
    a.advected = true;
    a.boundaries[Side::West as usize] = BoundaryCondition::Dirichlet(&west);
    a.boundaries[Side::North as usize] = BoundaryCondition::Neumann(&north);
    let mut b = SpeciesInputs::uniform(0.02);
    b.anisotropy = 0.3;
    b.decay = NodeValues::Uniform(0.5);
    let inputs = StepInputs {
        species: vec![a, b],
        velocity: Some(Velocity { vx: &vx, vy: &vy }),
    };
    let nx = g.nx;
    let reactions = move |_t: f64, first: usize, c: &[&[f64]], out: &mut [&mut [f64]]| {
        let (r0, r1) = out.split_at_mut(1);
        for (n, (o0, o1)) in r0[0].iter_mut().zip(r1[0].iter_mut()).enumerate() {
            let (a, b) = (c[0][n], c[1][n]);
            let kk = 1.0 + (((first + n) * 31) % 5) as f64;
            *o0 = -kk * a + a * a / (1.0 + b) + if (first + n) % nx < 3 { 1.0 } else { 0.0 };
            *o1 = a * a - 0.5 * b;
        }
    };
    // Within the guard's combined limit (diffusion, advection and decay numbers summed: 0.97).
    let dt = 1.5e-3;
    assert_eq!(chem.substeps(dt, &["a", "b"], &inputs, false), Ok(1));
    for _ in 0..20 {
        chem.step(dt, &inputs, Some(&reactions)).unwrap();
    }
    chem.check_finite().unwrap();
    (0..2).map(|s| chem.concentration(s).to_vec()).collect()
}

#[test]
fn results_are_bitwise_identical_with_one_and_two_threads() {
    for (diffusion, reaction) in [
        (DiffusionScheme::Explicit, ReactionScheme::Explicit),
        (DiffusionScheme::Explicit, ReactionScheme::Exponential),
        (DiffusionScheme::Lod, ReactionScheme::Exponential),
        (DiffusionScheme::Adi, ReactionScheme::Explicit),
        (DiffusionScheme::Adi, ReactionScheme::Exponential),
    ] {
        let runs: Vec<Vec<Vec<f64>>> = [1, 2]
            .iter()
            .map(|&n| with_threads(n, || busy_run(diffusion, reaction)))
            .collect();
        for s in 0..2 {
            let same = runs[0][s]
                .iter()
                .zip(&runs[1][s])
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{diffusion:?} {reaction:?}: species {s} differs");
        }
    }
}

#[test]
fn exponential_update_matches_exact_decay_every_step() {
    let g = Grid::new(8, 6, 0.0, 0.0, 0.1, 0.1).unwrap();
    let kn: Vec<f64> = (0..g.nodes()).map(|p| 0.5 + p as f64 * 0.25).collect();
    for scheme in [
        DiffusionScheme::Explicit,
        DiffusionScheme::Lod,
        DiffusionScheme::Adi,
    ] {
        let mut chem = Chemistry::new(
            g,
            Schemes {
                diffusion: scheme,
                reaction: ReactionScheme::Exponential,
                ..Schemes::default()
            },
            2,
        );
        chem.fill(0, |_, _| 1.0);
        chem.fill(1, |_, _| 3.0);
        // Uniform fields: diffusion leaves them alone, the decay alone acts.
        let mut a = SpeciesInputs::uniform(0.0);
        a.decay = NodeValues::Uniform(4.0);
        let mut b = SpeciesInputs::uniform(0.0);
        b.decay = NodeValues::PerNode(&kn);
        let inputs = StepInputs {
            species: vec![a, b],
            velocity: None,
        };
        let nx = g.nx;
        let reactions = |_t: f64, first: usize, c: &[&[f64]], out: &mut [&mut [f64]]| {
            for n in 0..c[0].len() {
                out[0][n] = -4.0 * c[0][n];
                out[1][n] = -(0.5 + (first + n) as f64 * 0.25) * c[1][n];
            }
            let _ = nx;
        };
        // k dt = 2 and more: far above the explicit decay limit.
        let dt = 0.5;
        for step in 1..=10 {
            chem.step(dt, &inputs, Some(&reactions)).unwrap();
            let t = step as f64 * dt;
            let e0 = (-4.0 * t).exp();
            for (p, v) in chem.concentration(0).iter().enumerate() {
                assert!(
                    (v - e0).abs() <= 1e-14 * e0,
                    "{scheme:?} step {step} node {p}: {v} vs {e0}"
                );
            }
            for (p, v) in chem.concentration(1).iter().enumerate() {
                let e1 = 3.0 * (-kn[p] * t).exp();
                assert!(
                    (v - e1).abs() <= 1e-14 * e1 + 1e-300,
                    "{scheme:?} step {step} node {p}: {v} vs {e1}"
                );
            }
        }
    }
}

#[test]
fn bad_inputs_are_errors_that_say_what_and_where() {
    let g = Grid::new(10, 5, 0.0, 0.0, 0.1, 0.1).unwrap();
    let mut chem = Chemistry::new(g, Schemes::default(), 1);
    let short = vec![1.0; 7];
    let mut sp = SpeciesInputs::uniform(1.0);
    sp.boundaries[Side::South as usize] = BoundaryCondition::Dirichlet(&short);
    let inputs = StepInputs {
        species: vec![sp],
        velocity: None,
    };
    let err = chem.step(1e-4, &inputs, None).unwrap_err();
    assert_eq!(
        err.to_string(),
        "chemistry: species 0: south boundary has 7 values, the side has 10 nodes"
    );
    let d = vec![1.0; 49];
    let mut sp = SpeciesInputs::uniform(1.0);
    sp.diffusivity = NodeValues::PerNode(&d);
    let err = chem
        .step(
            1e-4,
            &StepInputs {
                species: vec![sp],
                velocity: None,
            },
            None,
        )
        .unwrap_err();
    assert!(matches!(err, ChemistryError::Input(_)));
    assert_eq!(
        err.to_string(),
        "chemistry: species 0: diffusivity has 49 values, the grid has 50 nodes (10 x 5)"
    );
    assert_eq!(
        Grid::new(2, 5, 0.0, 0.0, 0.1, 0.1).unwrap_err().to_string(),
        "chemistry: grid of 2 x 5 nodes: the solver needs at least 3 nodes in each direction"
    );
    let err = chem
        .step(
            0.0,
            &StepInputs {
                species: vec![SpeciesInputs::uniform(1.0)],
                velocity: None,
            },
            None,
        )
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "chemistry: time step dt = 0 must be positive and finite"
    );
}

#[test]
fn the_default_scene_bounds_from_check_drive_the_guard() {
    let ir = file_ir(&root().join("models/morphogen_growth.pm"));
    let g = Grid::from_domain(&ir.domain).unwrap();
    let bounds = polymorph::report::species_bounds(&ir);
    let run = |dt| {
        stability::check(
            &g,
            ir.numerics.diffusion,
            ir.numerics.advection,
            ir.numerics.reaction,
            false,
            dt,
            &bounds,
        )
    };
    // D at its cap of 64: 64 * 1e-4 * 2 / 0.09 = 0.142 at the model's dt.
    assert_eq!(run(ir.numerics.chemistry_dt), Ok(1));
    let err = run(4.0 * ir.numerics.chemistry_dt).unwrap_err();
    assert_eq!(err.limit, Limit::Diffusion);
    assert!(
        err.to_string()
            .starts_with("species `c1` would be unstable"),
        "{err}"
    );
    assert!(err.to_string().contains("is 0.569"), "{err}");
}

// ---------------------------------------------------------------------------------------
// Time-dependent boundary values through the engine

fn chem(e: &polymorph::sim::engine::Engine) -> &Chemistry {
    &e.grid.as_ref().expect("a grid").chem
}

/// The west nodes hold the boundary value at the field's time: at t = 0 (before any step)
/// and after every step, not the value of the step's start.
#[test]
fn dirichlet_sides_hold_the_value_at_the_fields_time() {
    for numerics in [
        "",
        "numerics { chemistry_dt = 0.125 }",
        "numerics { diffusion = adi }",
    ] {
        let mut e = engine(
            &format!(
                "model lag
time {{ dt = 0.5; steps = 4; frames = 4 }}
domain {{ x = 0 .. 1; y = 0 .. 1; dx = 1 }}
species b {{ boundary west = dirichlet(10 + t) }}
species c {{ initial = 3; boundary east = dirichlet(1) }}
output {{ grid = [b, c] }}
{numerics}"
            ),
            1,
        );
        for step in 0..=4 {
            let g = *chem(&e).grid();
            let t = e.time;
            for j in 0..g.ny {
                let b = chem(&e).concentration(0)[g.index(0, j)];
                assert_eq!(b, 10.0 + t, "`{numerics}`: west node {j} at t = {t}");
                let c = chem(&e).concentration(1)[g.index(g.nx - 1, j)];
                assert_eq!(c, 1.0, "`{numerics}`: constant east node {j} at t = {t}");
            }
            if step < 4 {
                e.advance().unwrap();
            }
        }
    }
}

/// c = 1 + 2 t + (x^2 + y^2) / 2 solves dc/dt = D lap c with D = 1, and the explicit scheme
/// reproduces it to round-off (the 5-point Laplacian is exact for quadratics and forward
/// Euler for a solution linear in t) if, and only if, every step sees the Dirichlet values
/// at its own start time. Time-dependent values on all four sides, with one chemistry step
/// per mechanics step, four per step, one per two steps, and automatic sub-steps.
#[test]
fn time_dependent_dirichlet_is_exact_for_the_explicit_scheme() {
    let exact = |t: f64, x: f64, y: f64| 1.0 + 2.0 * t + 0.5 * (x * x + y * y);
    for (dt, steps, numerics) in [
        (0.01, 40, ""),
        (0.04, 10, "numerics { chemistry_dt = 0.01 }"),
        (0.005, 80, "numerics { chemistry_dt = 0.01 }"),
        (0.04, 10, "numerics { substep = on }"),
    ] {
        let mut e = engine(
            &format!(
                "model exact
time {{ dt = {dt}; steps = {steps}; frames = 1 }}
domain {{ x = 0 .. 1; y = 0 .. 1; dx = 0.25 }}
species c {{
  diffusivity = 1
  initial = 1 + 0.5 * (x * x + y * y)
  boundary all = dirichlet(1 + 2 * t + 0.5 * (x * x + y * y))
}}
output {{ grid = [c] }}
{numerics}"
            ),
            1,
        );
        let mut worst: f64 = 0.0;
        for _ in 0..=steps {
            let ch = chem(&e);
            let g = *ch.grid();
            // The field's time: the engine's, or the last chemistry step's when the
            // chemistry steps every other mechanics step.
            let t = ch.time();
            assert!(
                e.time - t < dt * 1.5,
                "`{numerics}`: chemistry at {t}, engine at {}",
                e.time
            );
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let err = (ch.concentration(0)[g.index(i, j)] - exact(t, g.x(i), g.y(j))).abs();
                    assert!(
                        err < 1e-12,
                        "`{numerics}`: node ({i}, {j}) at t = {t} is off by {err}"
                    );
                    worst = worst.max(err);
                }
            }
            if e.step < steps {
                e.advance().unwrap();
            }
        }
        assert!((chem(&e).time() - e.time).abs() < 1e-12);
        eprintln!("`{numerics}`: worst error {worst:e}");
    }
}

/// The time and field after `steps` steps to `t_end` of dc/dt = lap c on the unit square
/// from `initial`, with the values `boundary` (an expression of x, y, t) on every side,
/// with `scheme` (and `numerics`, more settings).
fn dirichlet_run(
    scheme: &str,
    numerics: &str,
    [initial, boundary]: [&str; 2],
    t_end: f64,
    steps: usize,
) -> (f64, Vec<f64>) {
    let dt = t_end / steps as f64;
    let mut e = engine(
        &format!(
            "model moving
time {{ dt = {dt}; steps = {steps}; frames = 1 }}
domain {{ x = 0 .. 1; y = 0 .. 1; dx = 0.125 }}
species c {{
  diffusivity = 1
  initial = {initial}
  boundary all = dirichlet({boundary})
}}
output {{ grid = [c] }}
numerics {{ diffusion = {scheme}; {numerics} }}"
        ),
        1,
    );
    for _ in 0..steps {
        e.advance().unwrap();
    }
    (e.time, chem(&e).concentration(0).to_vec())
}

/// c = 1 + 2 t + (x^2 + y^2) / 2 solves dc/dt = lap c, and every scheme's discrete solution
/// is exact for it (the Laplacian of the quadratic is exact, and each stage of every scheme
/// is exact for a solution linear in t) if, and only if, each sweep holds the right boundary
/// values: the step's end values for the implicit sweeps, Peaceman-Rachford's intermediate
/// values for ADI's first sweep. With the start values (the old treatment) ADI was off by
/// about (dg/dt) dt. LOD, which holds the end values in both sweeps, is first order there
/// (its intermediate is not a state: see the next test).
const QUADRATIC: [&str; 2] = [
    "1 + 0.5 * (x * x + y * y)",
    "1 + 2 * t + 0.5 * (x * x + y * y)",
];

#[test]
fn time_dependent_dirichlet_is_exact_for_adi() {
    let exact = |t: f64, x: f64, y: f64| 1.0 + 2.0 * t + 0.5 * (x * x + y * y);
    let g = Grid::new(9, 9, 0.0, 0.0, 0.125, 0.125).unwrap();
    for numerics in [
        "",
        "chemistry_dt = 0.01",
        "reaction = exponential",
        "substep = on",
    ] {
        for steps in [5, 20] {
            let (t, c) = dirichlet_run("adi", numerics, QUADRATIC, 0.8, steps);
            let mut worst: f64 = 0.0;
            for j in 0..g.ny {
                for i in 0..g.nx {
                    worst = worst.max((c[g.index(i, j)] - exact(t, g.x(i), g.y(j))).abs());
                }
            }
            assert!(
                worst < 1e-12,
                "`{numerics}`, {steps} steps: off by {worst:e} at t = {t}"
            );
        }
    }
}

/// A solution that is no polynomial: c = 1 + e^{-2 k^2 t} cos(k x) cos(k y) (k = pi/2) with
/// its time-dependent values on every side. On a fixed grid the differences between runs
/// of dt, dt/2, dt/4, ... shrink as dt^p (the space error cancels): ADI keeps its second
/// order, LOD its first, with boundary values that change in time (the old treatment made
/// both first order).
#[test]
fn time_dependent_dirichlet_keeps_the_order_of_the_implicit_schemes() {
    let solution = [
        "1 + cos(pi / 2 * x) * cos(pi / 2 * y)",
        "1 + exp(-0.5 * pi * pi * t) * cos(pi / 2 * x) * cos(pi / 2 * y)",
    ];
    let steps = [32usize, 64, 128, 256, 512];
    let h: Vec<f64> = steps[..4].iter().map(|&n| 0.5 / n as f64).collect();
    for (scheme, want) in [("adi", 1.8..=2.2), ("lod", 0.9..=1.1)] {
        let runs: Vec<Vec<f64>> = steps
            .iter()
            .map(|&n| dirichlet_run(scheme, "", solution, 0.5, n).1)
            .collect();
        let diffs: Vec<f64> = runs
            .windows(2)
            .map(|w| max_abs_diff(&w[0], &w[1]))
            .collect();
        let p = order(&h, &diffs);
        assert!(want.contains(&p), "{scheme}: order {p} from {diffs:?}");
    }
}
