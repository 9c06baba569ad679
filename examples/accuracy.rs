//! What accuracy costs in time: the grid solver's schemes against exact solutions, the
//! default scene's morphogen on its own (frozen) tissue, and the mechanics' time step
//! (docs/accuracy.md).
//!
//! ```text
//! cargo run --release --example accuracy -- -o docs/accuracy               # about 3 minutes
//! cargo run --release --example accuracy -- -o docs/accuracy --only advection_front
//! cargo run --release --example accuracy -- -o docs/accuracy --default-scene [--end 10]
//! ```
//!
//! Writes `results.csv` (one row per run: problem, scheme, sweep, reference, grid, dt, relative
//! L2 and max errors, wall time), `orders.csv` (fitted orders against theory), PNG plots
//! (`cost_*.png`: error against wall time, one curve per scheme along its cheapest runs;
//! `orders_*.png`: error against dx and against dt with the fitted orders), `tables.md` and
//! `default_profile.md` (the default scene's 1 % dx and dt and their cost). `--only` runs a
//! subset of the problems. `--default-scene` adds the whole default scene
//! (models/morphogen_growth.pm) at three time steps over five seeds (`default_scene.csv`,
//! `default_scene.md`); it takes a long time.

use plotters::prelude::*;
use polymorph::chemistry::{
    BoundaryCondition, Chemistry, Grid, NodeValues, Reactions, Schemes, SpeciesInputs, StepInputs,
    Velocity,
};
use polymorph::coupling::{Coupling, GridGeometry};
use polymorph::ir::model::{AdvectionScheme, DiffusionScheme, ReactionScheme, Side};
use polymorph::lang::check::{Options, check_source};
use polymorph::mechanics::random::Streams;
use polymorph::mechanics::{CellInputs, Field, MechParams, Mechanics, Tissue};
use polymorph::sim::engine::Engine;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

type Res<T> = Result<T, Box<dyn std::error::Error>>;

#[derive(Clone, Debug)]
struct Row {
    problem: &'static str,
    scheme: String,
    /// `space` (dx varies), `time` (dt varies on one grid) or `cost` (any).
    sweep: &'static str,
    /// `exact`, `semi-discrete` (the exact solution of the space-discrete equations) or
    /// `fine-dt` (the same grid and scheme at a much smaller dt).
    reference: &'static str,
    nx: usize,
    ny: usize,
    dx: f64,
    dt: f64,
    steps: usize,
    l2: f64,
    max: f64,
    wall: f64,
}

/// Relative errors: node-area weighted L2 norm and max norm, each over the reference's norm.
fn errors(g: &Grid, c: &[f64], exact: &[f64], rows: Option<usize>) -> (f64, f64) {
    let (mut num, mut den, mut emax, mut vmax) = (0.0, 0.0, 0.0f64, 0.0f64);
    for j in 0..g.ny {
        if rows.is_some_and(|r| r != j) {
            continue;
        }
        for i in 0..g.nx {
            let p = g.index(i, j);
            let w = g.node_area(i, j);
            let e = c[p] - exact[p];
            num += w * e * e;
            den += w * exact[p] * exact[p];
            emax = emax.max(e.abs());
            vmax = vmax.max(exact[p].abs());
        }
    }
    ((num / den).sqrt(), emax / vmax)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Least-squares slope of log(err) against log(h).
fn slope(h: &[f64], err: &[f64]) -> f64 {
    let n = h.len() as f64;
    let (x, y): (Vec<f64>, Vec<f64>) = h.iter().zip(err).map(|(a, b)| (a.ln(), b.ln())).unzip();
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

struct Decay(f64);

impl Reactions for Decay {
    fn rates(&self, _t: f64, _first: usize, c: &[&[f64]], out: &mut [&mut [f64]]) {
        for (o, v) in out[0].iter_mut().zip(c[0]) {
            *o = -self.0 * v;
        }
    }
}

fn diffusion_schemes() -> Vec<(String, Schemes)> {
    [
        ("explicit", DiffusionScheme::Explicit),
        ("lod", DiffusionScheme::Lod),
        ("adi", DiffusionScheme::Adi),
    ]
    .into_iter()
    .map(|(n, d)| {
        (
            n.to_string(),
            Schemes {
                diffusion: d,
                ..Schemes::default()
            },
        )
    })
    .collect()
}

// ---------------------------------------------------------------------------------------
// 1. The 1D steady gradient with the default scene's c1 constants (D = 32, k = 1)

/// Peaceman-Rachford's classic cycle of step sizes for reaching a steady state: half steps
/// dt/2 spaced geometrically from 1/mu_max (the stiffest mode, mu_max = 4 D / dx^2) to
/// 1/(2 k) (the smoothest, damped by the decay). Each mode mu is damped by
/// |1 - mu dt/2| / (1 + mu dt/2) <= 1/3 at the cycle's step nearest to 2/mu and never
/// amplified at the others; one fixed large dt instead damps the stiff modes by a factor
/// close to -1 per step (r = D dt / dx^2 in the thousands), which is what left ADI
/// unconverged within 4000 steps before.
fn adi_cycle(d: f64, k: f64, dx: f64) -> Vec<f64> {
    let (h_min, h_max) = (dx * dx / (4.0 * d), 0.5 / k);
    let m = ((h_max / h_min).ln() / 4f64.ln()).ceil().max(1.0) as usize + 1;
    (0..m)
        .map(|i| 2.0 * h_min * (h_max / h_min).powf(i as f64 / (m - 1) as f64))
        .collect()
}

fn gradient_1d(rows: &mut Vec<Row>) {
    let (d, k, len) = (32.0f64, 1.0f64, 15.0f64);
    let lambda = (d / k).sqrt();
    let j = d / lambda; // c(0) ~ 1
    // The distance to the discrete steady state, far below the smallest discretisation error
    // (about 1e-5 at dx = 1/16).
    let tolerance = 1e-10;
    for (name, schemes) in diffusion_schemes() {
        for cells in [15usize, 30, 60, 120, 240] {
            let dx = len / cells as f64;
            let g = Grid::new(cells + 1, 3, 0.0, 0.0, dx, 1.0).unwrap();
            let mut chem = Chemistry::new(g, schemes, 1);
            let inflow = vec![j / d; 3];
            let mut sp = SpeciesInputs::uniform(d);
            sp.boundaries[Side::West as usize] = BoundaryCondition::Neumann(&inflow);
            let inputs = StepInputs {
                species: vec![sp],
                velocity: None,
            };
            // The fixed point of every scheme here is the discrete steady state at any dt
            // (explicit: c + dt (L c + R); LOD: y-uniform, no splitting error; ADI: the
            // sources in both half steps), so the step sizes only decide how fast it comes.
            let dts = match schemes.diffusion {
                DiffusionScheme::Explicit => {
                    vec![0.9 * 0.5 / (d * (1.0 / (dx * dx) + 1.0))]
                }
                DiffusionScheme::Lod => vec![0.5 / k],
                DiffusionScheme::Adi => adi_cycle(d, k, dx),
            };
            for &dt in &dts {
                assert_eq!(chem.substeps(dt, &["c"], &inputs, false), Ok(1));
            }
            // The slowest mode's contraction per cycle (one step, or ADI's whole cycle): the
            // distance to the fixed point is at most change / (1 - rho) once the change over
            // a cycle is measured. Explicit and LOD: the smoothest mode, 1 - k dt; ADI: every
            // mode by 1/3 or more (1/2 taken).
            let rho = match schemes.diffusion {
                DiffusionScheme::Adi => 0.5,
                _ => 1.0 - k * dts[0],
            };
            let clock = Instant::now();
            let mut steps = 0;
            let mut start = chem.concentration(0).to_vec();
            loop {
                for &dt in &dts {
                    chem.step(dt, &inputs, Some(&Decay(k))).unwrap();
                }
                steps += dts.len();
                let c = chem.concentration(0);
                let change = max_abs_diff(c, &start);
                start.copy_from_slice(c);
                if change < tolerance * (1.0 - rho) {
                    break;
                }
                assert!(steps < 2_000_000, "{name} at dx = {dx}: change {change:e}");
            }
            let dt = dts.iter().copied().fold(0.0, f64::max);
            let wall = clock.elapsed().as_secs_f64();
            let exact: Vec<f64> = (0..g.nodes())
                .map(|p| {
                    let x = g.x(p % g.nx);
                    j * lambda / d * ((len - x) / lambda).cosh() / (len / lambda).sinh()
                })
                .collect();
            let (l2, max) = errors(&g, chem.concentration(0), &exact, Some(1));
            rows.push(Row {
                problem: "gradient_1d",
                scheme: name.clone(),
                sweep: "space",
                reference: "exact",
                nx: g.nx,
                ny: g.ny,
                dx,
                dt,
                steps,
                l2,
                max,
                wall,
            });
        }
    }
}

// ---------------------------------------------------------------------------------------
// 2. The 2D anisotropic Gaussian

const ALPHA: f64 = 0.25;

fn gaussian(t: f64, x: f64, y: f64) -> f64 {
    let s0 = 0.25;
    let sx = s0 + 2.0 * t;
    let sy = s0 + 2.0 * ALPHA * t;
    s0 / (sx * sy).sqrt() * (-x * x / (2.0 * sx) - y * y / (2.0 * sy)).exp()
}

/// Runs the Gaussian to t = 0.25 with `steps` steps; None when the explicit step is unstable.
fn gaussian_run(schemes: Schemes, cells: usize, steps: usize) -> Option<(Grid, Vec<f64>, f64)> {
    let dx = 12.0 / cells as f64;
    let g = Grid::new(cells + 1, cells + 1, -6.0, -6.0, dx, dx).unwrap();
    let mut chem = Chemistry::new(g, schemes, 1);
    chem.fill(0, |x, y| gaussian(0.0, x, y));
    let mut sp = SpeciesInputs::uniform(1.0);
    sp.anisotropy = ALPHA;
    let inputs = StepInputs {
        species: vec![sp],
        velocity: None,
    };
    let t_end = 0.25;
    if chem.substeps(t_end / steps as f64, &["c"], &inputs, false) != Ok(1) {
        return None;
    }
    let clock = Instant::now();
    chem.advance(t_end, steps, &inputs, None).unwrap();
    Some((
        g,
        chem.concentration(0).to_vec(),
        clock.elapsed().as_secs_f64(),
    ))
}

fn gaussian_2d(rows: &mut Vec<Row>) {
    let t_end = 0.25;
    let cells = 48;
    let (g, reference, _) = gaussian_run(
        Schemes {
            diffusion: DiffusionScheme::Adi,
            ..Schemes::default()
        },
        cells,
        640 * 16,
    )
    .unwrap();
    for (name, schemes) in diffusion_schemes() {
        // Every (dx, dt) pair: the cost rows; dt ~ dx^2 among them is the space sweep.
        for cells in [24usize, 48, 96, 192] {
            for k in 0..9 {
                let steps = 5usize << k;
                let Some((g, c, wall)) = gaussian_run(schemes, cells, steps) else {
                    continue;
                };
                let exact: Vec<f64> = (0..g.nodes())
                    .map(|p| gaussian(t_end, g.x(p % g.nx), g.y(p / g.nx)))
                    .collect();
                let (l2, max) = errors(&g, &c, &exact, None);
                let space = steps == 5 * (cells / 24) * (cells / 24);
                rows.push(Row {
                    problem: "gaussian_2d",
                    scheme: name.clone(),
                    sweep: if space { "space" } else { "cost" },
                    reference: "exact",
                    nx: g.nx,
                    ny: g.ny,
                    dx: g.dx,
                    dt: t_end / steps as f64,
                    steps,
                    l2,
                    max,
                    wall,
                });
            }
        }
        // Time: one grid, against the same grid at 1/16 of the smallest dt (ADI).
        for k in 0..8 {
            let steps = 5usize << k;
            let Some((_, c, wall)) = gaussian_run(schemes, cells, steps) else {
                continue;
            };
            let (l2, max) = errors(&g, &c, &reference, None);
            rows.push(Row {
                problem: "gaussian_2d",
                scheme: name.clone(),
                sweep: "time",
                reference: "fine-dt",
                nx: g.nx,
                ny: g.ny,
                dx: g.dx,
                dt: t_end / steps as f64,
                steps,
                l2,
                max,
                wall,
            });
        }
    }
}

// ---------------------------------------------------------------------------------------
// 3. Advection with v = 1 on [0, 20] and a little diffusion D (so that the exact solutions
//    are known and the central scheme is stable), to t = 4, from width sigma_0 = 1 at x = 5:
//    - `advection`: a Gaussian bump (exact: a moving, spreading Gaussian). Its peak is a
//      smooth extremum, where the limiters clip the slope to zero.
//    - `advection_front`: a smooth monotone front, 0.5 erfc of a spreading width (the
//      initial front convolved with the heat kernel). No extremum: the limiters stay on their
//      smooth branch everywhere, the case the textbook orders (upwind 1, the others 2) are
//      stated for.
//    sigma_0 = 1 makes upwind's numerical spreading v dx t (1 - C) small against the
//    profile's sigma^2 (1.16 at t = 4) on the sweep's grids (its asymptotic regime); both
//    domain edges stay 5 widths from the profile (exact values 0 or 1 there to 1e-6).

const ADV_D: f64 = 0.02;
const ADV_T: f64 = 4.0;
const ADV_LEN: f64 = 20.0;
const ADV_X0: f64 = 5.0;
const ADV_W: f64 = 1.0;

/// sigma(t)^2 of both profiles.
fn adv_width2(t: f64) -> f64 {
    ADV_W * ADV_W + 2.0 * ADV_D * t
}

fn bump(t: f64, x: f64) -> f64 {
    let s = adv_width2(t);
    let u = x - ADV_X0 - t;
    (ADV_W * ADV_W / s).sqrt() * (-u * u / (2.0 * s)).exp()
}

fn front(t: f64, x: f64) -> f64 {
    let u = x - ADV_X0 - t;
    0.5 * libm::erfc(u / (2.0 * adv_width2(t)).sqrt())
}

/// Advects `profile` to t = 4 in `steps` steps on `cells` cells; None where the stability
/// guard refuses the step (no run is ever made above a limit).
fn advect_run(
    scheme: AdvectionScheme,
    profile: fn(f64, f64) -> f64,
    cells: usize,
    steps: usize,
) -> Option<(Grid, Vec<f64>, f64)> {
    let dx = ADV_LEN / cells as f64;
    let g = Grid::new(cells + 1, 3, 0.0, 0.0, dx, 1.0).unwrap();
    let mut chem = Chemistry::new(
        g,
        Schemes {
            advection: scheme,
            ..Schemes::default()
        },
        1,
    );
    chem.fill(0, |x, _| profile(0.0, x));
    let vx = vec![1.0; g.nodes()];
    let vy = vec![0.0; g.nodes()];
    let mut sp = SpeciesInputs::uniform(ADV_D);
    sp.advected = true;
    let inputs = StepInputs {
        species: vec![sp],
        velocity: Some(Velocity { vx: &vx, vy: &vy }),
    };
    if chem.substeps(ADV_T / steps as f64, &["c"], &inputs, false) != Ok(1) {
        return None;
    }
    let clock = Instant::now();
    chem.advance(ADV_T, steps, &inputs, None).unwrap();
    Some((
        g,
        chem.concentration(0).to_vec(),
        clock.elapsed().as_secs_f64(),
    ))
}

const ADVECTION_SCHEMES: [(&str, AdvectionScheme); 4] = [
    ("upwind", AdvectionScheme::Upwind),
    ("van_leer", AdvectionScheme::VanLeer),
    ("minmod", AdvectionScheme::Minmod),
    ("central", AdvectionScheme::Central),
];

/// One advection problem: the space sweep (dx = 0.1 to 0.0125), the time sweep (dx = 0.1).
fn advection_problem(rows: &mut Vec<Row>, problem: &'static str, profile: fn(f64, f64) -> f64) {
    let row = |scheme: &str, sweep, reference, g: &Grid, steps: usize, e: (f64, f64), wall| Row {
        problem,
        scheme: scheme.into(),
        sweep,
        reference,
        nx: g.nx,
        ny: g.ny,
        dx: g.dx,
        dt: ADV_T / steps as f64,
        steps,
        l2: e.0,
        max: e.1,
        wall,
    };
    for (name, scheme) in ADVECTION_SCHEMES {
        // Space: the space-discrete solution, without the forward-Euler error: two runs at
        // dt = 2 dx^2 and dt / 2 extrapolated to dt -> 0 (2 c(dt/2) - c(dt), Richardson; the
        // time error left is O(dt^2) = O(dx^4)). The run at dt / 2 is a cost row.
        for cells in [200usize, 400, 800, 1600] {
            let dx = ADV_LEN / cells as f64;
            let steps = (ADV_T / (2.0 * dx * dx)).round() as usize;
            let (g, coarse, _) = advect_run(scheme, profile, cells, steps).expect("stable");
            let (_, fine, wall) = advect_run(scheme, profile, cells, 2 * steps).expect("stable");
            let exact: Vec<f64> = (0..g.nodes())
                .map(|p| profile(ADV_T, g.x(p % g.nx)))
                .collect();
            let c: Vec<f64> = fine.iter().zip(&coarse).map(|(f, c)| 2.0 * f - c).collect();
            let e = errors(&g, &c, &exact, Some(1));
            rows.push(row(name, "space", "exact (dt -> 0)", &g, steps, e, wall));
            let e = errors(&g, &fine, &exact, Some(1));
            rows.push(row(name, "cost", "exact", &g, 2 * steps, e, wall));
        }
        // Time: dx = 0.1, Courant number 0.25 down to 1/64 (each within the guard's combined
        // limit), against the same grid at Courant number 1/1024: the space error cancels,
        // what is left is the forward-Euler error.
        let cells = 200;
        let (g, reference, _) = advect_run(scheme, profile, cells, 160 << 8).expect("stable");
        let exact: Vec<f64> = (0..g.nodes())
            .map(|p| profile(ADV_T, g.x(p % g.nx)))
            .collect();
        for k in 0..5 {
            let steps = 160usize << k;
            let (_, c, wall) = advect_run(scheme, profile, cells, steps).expect("stable");
            for (sweep, reference, e) in
                [("time", "fine-dt", &reference), ("cost", "exact", &exact)]
            {
                let e = errors(&g, &c, e, Some(1));
                rows.push(row(name, sweep, reference, &g, steps, e, wall));
            }
        }
    }
}

fn advection(rows: &mut Vec<Row>) {
    advection_problem(rows, "advection", bump);
}

fn advection_front(rows: &mut Vec<Row>) {
    advection_problem(rows, "advection_front", front);
}

// ---------------------------------------------------------------------------------------
// 4. Linear reaction-diffusion with a known decay rate: c = e^{-kt} + cos(pi x / L)
//    cos(pi y / L) e^{-rt}, r = k + 2 D (pi / L)^2, with the default scene's D = 32, k = 1,
//    L = 30, zero flux. The sampled cosine is an exact eigenvector of the discrete
//    zero-flux Laplacian, so the space-discrete solution is known exactly too.

fn decay_mode(rows: &mut Vec<Row>) {
    let (d, k, len, t_end) = (32.0f64, 1.0f64, 30.0f64, 1.0f64);
    let mut schemes = diffusion_schemes();
    for (name, diffusion) in [
        ("explicit+exp", DiffusionScheme::Explicit),
        ("adi+exp", DiffusionScheme::Adi),
    ] {
        schemes.push((
            name.to_string(),
            Schemes {
                diffusion,
                reaction: ReactionScheme::Exponential,
                ..Schemes::default()
            },
        ));
    }
    let pi = std::f64::consts::PI;
    for (name, schemes) in schemes {
        for cells in [25usize, 50, 100] {
            let dx = len / cells as f64;
            let g = Grid::new(cells + 1, cells + 1, 0.0, 0.0, dx, dx).unwrap();
            let mode = |x: f64, y: f64| (pi * x / len).cos() * (pi * y / len).cos();
            // Continuous and discrete decay rates of the mode.
            let r = k + 2.0 * d * (pi / len).powi(2);
            let rh = k + 2.0 * d * 2.0 * (1.0 - (pi / cells as f64).cos()) / (dx * dx);
            let exact = |rate: f64| -> Vec<f64> {
                (0..g.nodes())
                    .map(|p| {
                        let (x, y) = (g.x(p % g.nx), g.y(p / g.nx));
                        (-k * t_end).exp() + mode(x, y) * (-rate * t_end).exp()
                    })
                    .collect()
            };
            let (continuous, discrete) = (exact(r), exact(rh));
            let mut sp = SpeciesInputs::uniform(d);
            sp.decay = NodeValues::Uniform(k);
            let inputs = StepInputs {
                species: vec![sp],
                velocity: None,
            };
            for s in 0..9 {
                let steps = 10usize << s;
                let dt = t_end / steps as f64;
                let mut chem = Chemistry::new(g, schemes, 1);
                if chem.substeps(dt, &["c"], &inputs, false) != Ok(1) {
                    continue;
                }
                chem.fill(0, |x, y| 1.0 + mode(x, y));
                let clock = Instant::now();
                chem.advance(t_end, steps, &inputs, Some(&Decay(k)))
                    .unwrap();
                let wall = clock.elapsed().as_secs_f64();
                let c = chem.concentration(0);
                for (sweep, reference, e) in [
                    ("time", "semi-discrete", &discrete),
                    ("cost", "exact", &continuous),
                ] {
                    let (l2, max) = errors(&g, c, e, None);
                    rows.push(Row {
                        problem: "decay_mode",
                        scheme: name.clone(),
                        sweep,
                        reference,
                        nx: g.nx,
                        ny: g.ny,
                        dx,
                        dt,
                        steps,
                        l2,
                        max,
                        wall,
                    });
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// 6. The default scene's morphogen c1 on its own tissue, frozen at the end of a run
//
// The default scene (models/morphogen_growth.pm, seed 1) is run to t = 10; its tissue is then
// held fixed and c1's equation, D lap c - k1 c + (founder) k3 with the cells' own sampled D
// and k1, is solved on grids of 51 to 801 nodes a side over the same domain with the
// project's scatter (node -> parent cell) and solver. Space: the steady state on each grid
// against the 801 grid's. Time: the 101 grid (the scene's dx = 0.3) from c = 0 to t = 1 (one
// decay time, a profile still building up) against the same grid's dt -> 0 solution. A frozen
// tissue measures the grid's discretisation error only: not the mechanics, whose
// trajectories diverge between runs at different dt.

struct FrozenScene {
    tissue: Tissue,
    /// Per cell: c1's diffusivity, k1, and the production k3 (founder cells only).
    diffusivity: Vec<f64>,
    decay: Vec<f64>,
    production: Vec<f64>,
    d_outside: f64,
    k_outside: f64,
    x0: f64,
    y0: f64,
    len: f64,
    schemes: Schemes,
    /// The run: wall time, chemistry time, steps, grid nodes, species.
    run_wall: f64,
    run_chemistry: f64,
    run_steps: u64,
    run_nodes: usize,
    run_species: usize,
    founder_nodes_default_grid: usize,
}

fn frozen_default_scene() -> FrozenScene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/morphogen_growth.pm");
    let text = std::fs::read_to_string(&path).unwrap();
    // The equation solved below is this model's c1, and its domain is square.
    assert!(text.contains("reaction = -k1 * c1 + (cell.type == founder) * k3"));
    assert!(text.contains("domain { x = -15 .. 15; y = -15 .. 15; dx = 0.3 }"));
    let checked = check_source(&text, &path, &Options::default());
    let ir = checked.ir.expect("the default scene checks");
    let clock = Instant::now();
    let mut e = Engine::new(ir, 1, true).unwrap();
    while e.step < e.total_steps() {
        e.advance().unwrap();
    }
    let run_wall = clock.elapsed().as_secs_f64();
    let ir = &e.ir;
    let kinetic = |name: &str| ir.kinetics.iter().position(|k| k.name == name).unwrap();
    let (k1, k3) = (kinetic("k1"), kinetic("k3"));
    let c1 = ir.species.iter().position(|s| s.name == "c1").unwrap();
    let founder = ir.cell_types.iter().position(|t| t == "founder").unwrap() as u32;
    let t = &e.tissue;
    let n = t.cell_count();
    let column = |c: Option<usize>| t.columns[c.expect("a sampled column")].clone();
    let diffusivity = column(e.layout.diffusivity[c1]);
    let decay = column(e.layout.kinetic[k1]);
    let k3_value = match &ir.kinetics[k3].inside {
        polymorph::ir::model::CellValue::Sampled(polymorph::ir::model::Distribution::Constant(
            v,
        )) => *v,
        other => panic!("k3 is {other:?}"),
    };
    let production: Vec<f64> = (0..n)
        .map(|p| {
            if t.cell_type[p] == founder {
                k3_value
            } else {
                0.0
            }
        })
        .collect();
    assert_eq!(production.iter().filter(|&&v| v > 0.0).count(), 1);
    let g = e.grid.as_mut().expect("a grid");
    let founder_cell = production.iter().position(|&v| v > 0.0).unwrap();
    let founder_nodes_default_grid = g
        .coupling
        .as_mut()
        .and_then(|c| c.node_count(founder_cell))
        .unwrap_or(0);
    let d = &ir.domain;
    assert_eq!(d.x1 - d.x0, d.y1 - d.y0);
    eprintln!(
        "default scene to t = {}: {n} cells, {:.1} s",
        e.time, run_wall
    );
    FrozenScene {
        tissue: e.tissue.clone(),
        diffusivity,
        decay,
        production,
        d_outside: ir.species[c1].diffusivity.outside,
        k_outside: ir.kinetics[k1].outside,
        x0: d.x0,
        y0: d.y0,
        len: d.x1 - d.x0,
        schemes: Schemes::from_numerics(&ir.numerics),
        run_wall,
        run_chemistry: e.timers.chemistry.as_secs_f64(),
        run_steps: e.step,
        run_nodes: d.nodes(),
        run_species: ir.species.len(),
        founder_nodes_default_grid,
    }
}

/// Linear kinetics per node: R = -k c + s.
struct Linear<'a> {
    k: &'a [f64],
    s: &'a [f64],
}

impl Reactions for Linear<'_> {
    fn rates(&self, _t: f64, first: usize, c: &[&[f64]], out: &mut [&mut [f64]]) {
        let (k, s) = (&self.k[first..], &self.s[first..]);
        for (i, (o, v)) in out[0].iter_mut().zip(c[0]).enumerate() {
            *o = -k[i] * v + s[i];
        }
    }
}

/// The scene's c1 coefficients scattered onto an n x n grid over the domain.
struct ProfileGrid {
    grid: Grid,
    d: Vec<f64>,
    k: Vec<f64>,
    s: Vec<f64>,
}

impl ProfileGrid {
    fn new(scene: &FrozenScene, n: usize) -> ProfileGrid {
        let dx = scene.len / (n - 1) as f64;
        let grid = Grid::new(n, n, scene.x0, scene.y0, dx, dx).unwrap();
        let geom = GridGeometry::new(n, n, scene.x0, scene.y0, dx, dx).unwrap();
        let mut coupling = Coupling::new(geom).unwrap();
        coupling.scatter(&scene.tissue).unwrap();
        let field = |per_cell: &[f64], outside: f64| {
            let mut out = vec![0.0; n * n];
            coupling.fill(per_cell, outside, &mut out).unwrap();
            out
        };
        ProfileGrid {
            grid,
            d: field(&scene.diffusivity, scene.d_outside),
            k: field(&scene.decay, scene.k_outside),
            s: field(&scene.production, 0.0),
        }
    }

    fn inputs(&self) -> StepInputs<'_> {
        let mut sp = SpeciesInputs::uniform(0.0);
        sp.diffusivity = NodeValues::PerNode(&self.d);
        sp.decay = NodeValues::PerNode(&self.k);
        StepInputs {
            species: vec![sp],
            velocity: None,
        }
    }

    fn reactions(&self) -> Linear<'_> {
        Linear {
            k: &self.k,
            s: &self.s,
        }
    }

    /// The discrete steady state of the model's explicit scheme, reached with
    /// ADI's cycle of step sizes (ADI's fixed point is the same discrete steady state at any
    /// dt); returns it and the steps taken.
    fn steady(&self, form: polymorph::ir::model::DiffusionForm) -> (Vec<f64>, usize) {
        let schemes = Schemes {
            diffusion: DiffusionScheme::Adi,
            form,
            ..Schemes::default()
        };
        let mut chem = Chemistry::new(self.grid, schemes, 1);
        let inputs = self.inputs();
        let d_max = self.d.iter().copied().fold(0.0, f64::max);
        let k_max = self.k.iter().copied().fold(0.0, f64::max);
        let dts = adi_cycle(d_max, k_max, self.grid.dx);
        for &dt in &dts {
            assert_eq!(chem.substeps(dt, &["c1"], &inputs, false), Ok(1));
        }
        let reactions = self.reactions();
        let mut start = chem.concentration(0).to_vec();
        let mut steps = 0;
        loop {
            for &dt in &dts {
                chem.step(dt, &inputs, Some(&reactions)).unwrap();
            }
            steps += dts.len();
            let c = chem.concentration(0);
            let cmax = c.iter().copied().fold(0.0, f64::max);
            let change = max_abs_diff(c, &start);
            start.copy_from_slice(c);
            if change < 1e-10 * cmax {
                break;
            }
            assert!(steps < 100_000, "no steady state: change {change:e}");
        }
        (start, steps)
    }

    /// c1 at t = 1 from c = 0 with `steps` steps of the given schemes (None if unstable), and
    /// the wall time.
    fn transient(&self, schemes: Schemes, steps: usize) -> Option<(Vec<f64>, f64)> {
        let mut chem = Chemistry::new(self.grid, schemes, 1);
        let inputs = self.inputs();
        let dt = PROFILE_T / steps as f64;
        if chem.substeps(dt, &["c1"], &inputs, false) != Ok(1) {
            return None;
        }
        let reactions = self.reactions();
        let clock = Instant::now();
        chem.advance(PROFILE_T, steps, &inputs, Some(&reactions))
            .unwrap();
        Some((
            chem.concentration(0).to_vec(),
            clock.elapsed().as_secs_f64(),
        ))
    }
}

const PROFILE_T: f64 = 1.0;

/// The coarse grid's nodes taken from a finer grid whose spacing divides it.
fn inject(fine: &Grid, c: &[f64], coarse: &Grid) -> Vec<f64> {
    let r = ((coarse.dx / fine.dx).round()) as usize;
    assert_eq!((coarse.nx - 1) * r, fine.nx - 1);
    (0..coarse.nodes())
        .map(|p| c[fine.index((p % coarse.nx) * r, (p / coarse.nx) * r)])
        .collect()
}

/// Where log(err) against log(h) crosses `level`, between the measured points (None if
/// it does not within them).
fn crossing(h: &[f64], err: &[f64], level: f64) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = h.iter().copied().zip(err.iter().copied()).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts.windows(2).find_map(|w| {
        let ((h0, e0), (h1, e1)) = (w[0], w[1]);
        ((e0 - level) * (e1 - level) <= 0.0 && e0 != e1).then(|| {
            let f = (level.ln() - e0.ln()) / (e1.ln() - e0.ln());
            (h0.ln() + f * (h1.ln() - h0.ln())).exp()
        })
    })
}

/// ns per node and step of these schemes on this grid (c1 alone, one thread).
fn step_cost(pg: &ProfileGrid, schemes: Schemes, dt: f64) -> f64 {
    let mut chem = Chemistry::new(pg.grid, schemes, 1);
    let inputs = pg.inputs();
    let reactions = pg.reactions();
    let steps = (2e7 / pg.grid.nodes() as f64).ceil() as usize;
    let clock = Instant::now();
    for _ in 0..steps {
        chem.step(dt, &inputs, Some(&reactions)).unwrap();
    }
    clock.elapsed().as_secs_f64() * 1e9 / (steps * pg.grid.nodes()) as f64
}

fn default_profile(rows: &mut Vec<Row>) -> String {
    let scene = frozen_default_scene();
    let form = scene.schemes.form;
    let mut md = String::new();
    let cells = scene.tissue.cell_count();
    writeln!(
        md,
        "The default scene (seed 1) run to t = 10 at its own dx = 0.3 and dt = 1e-4: {cells} \
         cells; wall time {:.1} s, of which chemistry {:.1} s ({} steps, {} nodes, {} species: \
         {:.1} ns per node-step and species, JIT reactions, one thread). The founder cell \
         covers {} nodes of that grid.\n",
        scene.run_wall,
        scene.run_chemistry,
        scene.run_steps,
        scene.run_nodes,
        scene.run_species,
        scene.run_chemistry * 1e9
            / (scene.run_steps as f64 * scene.run_nodes as f64 * scene.run_species as f64),
        scene.founder_nodes_default_grid,
    )
    .unwrap();

    // Space: steady states against the 801 grid's.
    let fine = ProfileGrid::new(&scene, 801);
    let (reference, ref_steps) = fine.steady(form);
    eprintln!("default_profile: 801 x 801 steady state in {ref_steps} ADI steps");
    let mut space = Vec::new();
    for n in [51usize, 101, 201, 401] {
        let pg = ProfileGrid::new(&scene, n);
        let clock = Instant::now();
        let (c, steps) = pg.steady(form);
        let wall = clock.elapsed().as_secs_f64();
        if n == 101 {
            // ADI's fixed point is the model's explicit scheme's steady state: explicit
            // steps from it change nothing beyond round-off.
            let mut chem = Chemistry::new(pg.grid, scene.schemes, 1);
            chem.concentration_mut(0).copy_from_slice(&c);
            let inputs = pg.inputs();
            let dt = 1e-4;
            assert_eq!(chem.substeps(dt, &["c1"], &inputs, false), Ok(1));
            for _ in 0..100 {
                chem.step(dt, &inputs, Some(&pg.reactions())).unwrap();
            }
            let drift = max_abs_diff(chem.concentration(0), &c);
            let cmax = c.iter().copied().fold(0.0, f64::max);
            assert!(
                drift < 1e-9 * cmax,
                "explicit drift {drift:e} from ADI's steady state"
            );
        }
        let e = errors(
            &pg.grid,
            &c,
            &inject(&fine.grid, &reference, &pg.grid),
            None,
        );
        // The founder's source as the grid sees it: its nodes times dx^2.
        let source_area = pg.s.iter().filter(|&&v| v > 0.0).count() as f64 * pg.grid.dx.powi(2);
        space.push((pg.grid.dx, e, source_area));
        rows.push(Row {
            problem: "default_profile",
            scheme: "steady state".into(),
            sweep: "space",
            reference: "801 nodes",
            nx: n,
            ny: n,
            dx: pg.grid.dx,
            dt: 0.0,
            steps,
            l2: e.0,
            max: e.1,
            wall,
        });
    }
    let founder_area = {
        let p = scene.production.iter().position(|&v| v > 0.0).unwrap();
        scene.tissue.area(p)
    };
    let fine_source = fine.s.iter().filter(|&&v| v > 0.0).count() as f64 * fine.grid.dx.powi(2);
    let h: Vec<f64> = space.iter().map(|s| s.0).collect();
    let l2: Vec<f64> = space.iter().map(|s| s.1.0).collect();
    let max: Vec<f64> = space.iter().map(|s| s.1.1).collect();
    let dx_l2 = crossing(&h, &l2, 0.01);
    let dx_max = crossing(&h, &max, 0.01);

    // Time: the scene's grid, t = 0 .. 1, against the dt -> 0 solution (explicit at its
    // smallest dt, Richardson-extrapolated: 2 c(dt/2) - c(dt)).
    let pg = ProfileGrid::new(&scene, 101);
    let mut explicit_limit = 0.0;
    {
        let chem = Chemistry::new(pg.grid, scene.schemes, 1);
        if let Err(e) = chem.substeps(1.0, &["c1"], &pg.inputs(), false) {
            explicit_limit = e.max_dt;
        }
    }
    assert!(explicit_limit > 0.0);
    let first = (PROFILE_T / (0.9 * explicit_limit)).ceil() as usize;
    let explicit_steps: Vec<usize> = (0..5).map(|k| first << k).collect();
    let smallest = *explicit_steps.last().unwrap();
    let (c1, _) = pg.transient(scene.schemes, smallest).unwrap();
    let (c2, _) = pg.transient(scene.schemes, 2 * smallest).unwrap();
    let reference: Vec<f64> = c2.iter().zip(&c1).map(|(b, a)| 2.0 * b - a).collect();
    let mut time_rows: Vec<(String, f64, (f64, f64), f64)> = Vec::new();
    let with = |diffusion, reaction| Schemes {
        diffusion,
        reaction,
        ..scene.schemes
    };
    // Down to dt = 4e-4: LOD and ADI with the exponential update need small steps here (the
    // founder's source is a spike on a few nodes, see docs/accuracy.md).
    let implicit_steps: Vec<usize> = (0..10).map(|k| 5usize << k).collect();
    for (name, schemes, steps) in [
        ("explicit", scene.schemes, &explicit_steps),
        (
            "lod",
            with(DiffusionScheme::Lod, ReactionScheme::Explicit),
            &implicit_steps,
        ),
        (
            "adi",
            with(DiffusionScheme::Adi, ReactionScheme::Explicit),
            &implicit_steps,
        ),
        (
            "adi+exp",
            with(DiffusionScheme::Adi, ReactionScheme::Exponential),
            &implicit_steps,
        ),
    ] {
        for &n in steps {
            let Some((c, wall)) = pg.transient(schemes, n) else {
                continue;
            };
            let e = errors(&pg.grid, &c, &reference, None);
            let dt = PROFILE_T / n as f64;
            time_rows.push((name.to_string(), dt, e, wall));
            rows.push(Row {
                problem: "default_profile",
                scheme: name.into(),
                sweep: "time",
                reference: "dt -> 0",
                nx: pg.grid.nx,
                ny: pg.grid.ny,
                dx: pg.grid.dx,
                dt,
                steps: n,
                l2: e.0,
                max: e.1,
                wall,
            });
        }
    }

    writeln!(
        md,
        "| nodes a side | dx | relative L2 error | relative max error | founder's nodes x dx^2 \
         over its area |\n| --- | --- | --- | --- | --- |"
    )
    .unwrap();
    for (dx, e, source) in &space {
        writeln!(
            md,
            "| {} | {:.4} | {:.2e} | {:.2e} | {:.4} |",
            (scene.len / dx).round() as usize + 1,
            dx,
            e.0,
            e.1,
            source / founder_area
        )
        .unwrap();
    }
    writeln!(
        md,
        "| 801 (reference) | {:.4} | | | {:.4} |",
        fine.grid.dx,
        fine_source / founder_area
    )
    .unwrap();
    // How well a grid of spacing dx samples the founder's area, over 64 placements of the
    // grid (shifts by fractions of dx): the source's error that one placement happens to have.
    let founder_cell = {
        let p = scene.production.iter().position(|&v| v > 0.0).unwrap();
        let r = scene.tissue.range(p);
        let mut t = Tissue::new();
        t.push_cell(&scene.tissue.x[r.clone()], &scene.tissue.y[r], 0, 0.0);
        t
    };
    writeln!(
        md,
        "\n| dx | founder's nodes x dx^2 over its area, RMS deviation from 1 over 64 grid \
         placements | largest |\n| --- | --- | --- |"
    )
    .unwrap();
    for n in [51usize, 101, 151, 201, 301, 401] {
        let dx = scene.len / (n - 1) as f64;
        let mut devs = Vec::new();
        for a in 0..8 {
            for b in 0..8 {
                let (ox, oy) = ((a as f64 + 0.5) / 8.0 * dx, (b as f64 + 0.5) / 8.0 * dx);
                let geom = GridGeometry::new(n, n, scene.x0 + ox, scene.y0 + oy, dx, dx).unwrap();
                let mut coupling = Coupling::new(geom).unwrap();
                coupling.scatter(&founder_cell).unwrap();
                let nodes = coupling.node_count(0).unwrap();
                devs.push(nodes as f64 * dx * dx / founder_area - 1.0);
            }
        }
        let rms = (devs.iter().map(|d| d * d).sum::<f64>() / devs.len() as f64).sqrt();
        let worst = devs.iter().map(|d| d.abs()).fold(0.0, f64::max);
        writeln!(md, "| {dx:.3} | {rms:.4} | {worst:.4} |").unwrap();
    }
    let show = |v: Option<f64>| v.map_or("beyond the sweep".to_string(), |x| format!("{x:.2}"));
    writeln!(
        md,
        "\nSteady c1 against the 801-node grid's (dx = {:.4}). A 1 % error is reached at dx = {} \
         (L2) and dx = {} (max), by log-log interpolation between the grids.\n",
        fine.grid.dx,
        show(dx_l2),
        show(dx_max)
    )
    .unwrap();
    writeln!(
        md,
        "| scheme | dt | relative L2 error | relative max error |\n| --- | --- | --- | --- |"
    )
    .unwrap();
    for (name, dt, e, _) in &time_rows {
        writeln!(md, "| {name} | {dt:.3e} | {:.2e} | {:.2e} |", e.0, e.1).unwrap();
    }
    writeln!(
        md,
        "\nc1 at t = 1 from c = 0 on the 101-node grid (dx = 0.3) against its dt -> 0 \
         solution. The explicit scheme's stability limit on this tissue is dt = {:.3e}.\n",
        explicit_limit
    )
    .unwrap();
    let mut adi_dt = None;
    for name in ["explicit", "lod", "adi", "adi+exp"] {
        let sel: Vec<&(String, f64, (f64, f64), f64)> =
            time_rows.iter().filter(|r| r.0 == name).collect();
        let h: Vec<f64> = sel.iter().map(|r| r.1).collect();
        let l2: Vec<f64> = sel.iter().map(|r| r.2.0).collect();
        let max: Vec<f64> = sel.iter().map(|r| r.2.1).collect();
        let hmax = h.iter().copied().fold(0.0, f64::max);
        let at = |v: Option<f64>, errs: &[f64]| match v {
            Some(x) => format!("{x:.3}"),
            None if errs.iter().all(|&e| e < 0.01) => {
                format!("above {hmax:.3e} (every stable dt is within 1 %)")
            }
            None => "below the sweep".into(),
        };
        writeln!(
            md,
            "- {name}: 1 % at dt = {} (L2), {} (max)",
            at(crossing(&h, &l2, 0.01), &l2),
            at(crossing(&h, &max, 0.01), &max)
        )
        .unwrap();
        if name == "adi" {
            adi_dt = crossing(&h, &l2, 0.01);
        }
    }
    // Cost: the explicit step (the scene's scheme) and an ADI step per node, and what the
    // scene's run (its steps, both species) would spend in chemistry on each grid; the
    // explicit scheme sub-steps where its limit falls below the scene's dt.
    let scene_dt = 10.0 / scene.run_steps as f64;
    let adi_dt = adi_dt.expect("ADI reaches 1 % within its sweep");
    let engine_ns = scene.run_chemistry * 1e9
        / (scene.run_steps as f64 * scene.run_nodes as f64 * scene.run_species as f64);
    writeln!(
        md,
        "\n| nodes a side | dx | explicit limit dt | sub-steps per dt = {scene_dt:e} | explicit ns \
         per node-step | the scene's chemistry, explicit [s] | the same at the engine's ns [s] \
         | ADI ns per node-step | the scene's chemistry, ADI at dt = {adi_dt:.3} [s] |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    .unwrap();
    let mut engine_scale = 1.0;
    for n in [101usize, 201, 401] {
        let pg = ProfileGrid::new(&scene, n);
        let chem = Chemistry::new(pg.grid, scene.schemes, 1);
        let limit = match chem.substeps(1.0, &["c1"], &pg.inputs(), false) {
            Err(e) => e.max_dt,
            Ok(_) => f64::INFINITY,
        };
        let sub = (scene_dt / limit).ceil().max(1.0);
        let ns = step_cost(&pg, scene.schemes, scene_dt / sub);
        if n == 101 {
            // The engine adds the JIT kernels and the guard to the same step on this grid.
            engine_scale = engine_ns / ns;
        }
        let adi = Schemes {
            diffusion: DiffusionScheme::Adi,
            ..scene.schemes
        };
        let ns_adi = step_cost(&pg, adi, adi_dt);
        let per_step = 1e-9 * (n * n) as f64 * scene.run_species as f64;
        let seconds = ns * per_step * scene.run_steps as f64 * sub;
        let seconds_adi = ns_adi * per_step * (10.0 / adi_dt).ceil();
        writeln!(
            md,
            "| {n} | {:.3} | {limit:.2e} | {sub} | {ns:.1} | {seconds:.0} | {:.0} | {ns_adi:.0} \
             | {seconds_adi:.1} |",
            pg.grid.dx,
            seconds * engine_scale
        )
        .unwrap();
    }
    writeln!(
        md,
        "\nns per node-step: c1 alone, its kinetics as Rust, one thread. The scene's chemistry: \
         that times nodes x {} species x {} steps x sub-steps (explicit), scaled by the \
         engine's measured {engine_ns:.1} ns over this kernel's on the 101 grid (JIT kinetics, \
         guard, boundaries); ADI at the dt that keeps c1's time error at 1 % on the 101 grid, \
         10 / dt steps. Scatter and gather, once per chemistry step, are not counted.",
        scene.run_species, scene.run_steps
    )
    .unwrap();
    md
}

// ---------------------------------------------------------------------------------------
// 5. Mechanics: a single cell relaxing to a larger target area, error against dt

fn relaxation(rows: &mut Vec<Row>) {
    let t_end = 0.2;
    let run = |dt: f64| -> (Tissue, f64) {
        let mut t = Tissue::circle(1.0, 40, 0.0, 0.0);
        t.target_area[0] = 1.15 * t.area(0);
        let inputs = CellInputs {
            contractility: Field::Uniform(0.0),
            line_tension: Field::Uniform(0.0),
            ..CellInputs::defaults(0.0, 1e9)
        };
        let mut m = Mechanics::new(MechParams::default(), None);
        let s = Streams::new(1);
        let steps = (t_end / dt).round() as usize;
        let clock = Instant::now();
        for k in 0..steps {
            m.step(&mut t, &inputs, dt, k as f64 * dt, &s);
        }
        (t, clock.elapsed().as_secs_f64())
    };
    let (reference, _) = run(1.5625e-6);
    let r0 = Tissue::circle(1.0, 40, 0.0, 0.0);
    for dt in [2e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5] {
        let (t, wall) = run(dt);
        assert_eq!(t.vertex_count(), reference.vertex_count());
        // Vertex displacement error relative to the reference's displacement.
        let (mut num, mut den, mut emax, mut dmax) = (0.0, 0.0, 0.0f64, 0.0f64);
        for v in 0..t.vertex_count() {
            let e = (t.x[v] - reference.x[v]).hypot(t.y[v] - reference.y[v]);
            let u = (reference.x[v] - r0.x[v]).hypot(reference.y[v] - r0.y[v]);
            num += e * e;
            den += u * u;
            emax = emax.max(e);
            dmax = dmax.max(u);
        }
        rows.push(Row {
            problem: "cell_relaxation",
            scheme: "semi-implicit euler".into(),
            sweep: "time",
            reference: "fine-dt",
            nx: 0,
            ny: 0,
            dx: 0.0,
            dt,
            steps: (t_end / dt).round() as usize,
            l2: (num / den).sqrt(),
            max: emax / dmax,
            wall,
        });
    }
}

// ---------------------------------------------------------------------------------------
// Orders

struct Order {
    problem: &'static str,
    scheme: String,
    sweep: &'static str,
    /// The theory's order in the L2 and in the max norm, where one applies.
    theory: (Option<f64>, Option<f64>),
    l2: f64,
    max: f64,
}

impl Order {
    /// "yes" if each norm with a theory is within 0.2 of it, "–" where none applies.
    fn verdict(&self) -> &'static str {
        let checks = [(self.theory.0, self.l2), (self.theory.1, self.max)];
        if checks.iter().all(|c| c.0.is_none()) {
            "–"
        } else if checks
            .iter()
            .all(|&(t, m)| t.is_none_or(|t| (m - t).abs() <= 0.2))
        {
            "yes"
        } else {
            "**no**"
        }
    }
}

fn theory(problem: &str, scheme: &str, sweep: &str) -> (Option<f64>, Option<f64>) {
    let both = |p: f64| (Some(p), Some(p));
    match (problem, sweep) {
        // Piecewise-constant coefficients on a staircase of nodes (cell outlines cut the grid
        // anywhere): no single order applies; measured, not tested.
        ("default_profile", "space") => (None, None),
        // The implicit schemes at dt up to 0.2: the founder's source is a spike on a few nodes
        // whose stiff modes their splitting errors act on; not in the asymptotic range.
        ("default_profile", "time") if scheme != "explicit" => (None, None),
        (_, "space") if scheme == "upwind" => both(1.0),
        // At the bump's peak (a smooth extremum) the limiters clip the slope to zero: the L2
        // norm keeps order 2, the max norm has no sharp theory value there.
        ("advection", "space") if scheme == "van_leer" || scheme == "minmod" => (Some(2.0), None),
        (_, "space") => both(2.0),
        ("gaussian_2d", "time") if scheme == "adi" => both(2.0),
        // A uniform decay rate commutes with diffusion: the exact exponential update adds no
        // splitting error, so ADI keeps its second order.
        ("decay_mode", "time") if scheme == "adi+exp" => both(2.0),
        _ => both(1.0),
    }
}

fn fit_orders(rows: &[Row]) -> Vec<Order> {
    let mut keys: Vec<(&'static str, String, &'static str)> = Vec::new();
    for r in rows {
        if r.sweep != "cost"
            && !keys
                .iter()
                .any(|k| k.0 == r.problem && k.1 == r.scheme && k.2 == r.sweep)
        {
            keys.push((r.problem, r.scheme.clone(), r.sweep));
        }
    }
    keys.into_iter()
        .filter_map(|(problem, scheme, sweep)| {
            let sel: Vec<&Row> = rows
                .iter()
                .filter(|r| r.problem == problem && r.scheme == scheme && r.sweep == sweep)
                .filter(|r| problem != "decay_mode" || r.nx == 51)
                .collect();
            if sel.len() < 3 {
                return None;
            }
            let h: Vec<f64> = sel
                .iter()
                .map(|r| if sweep == "space" { r.dx } else { r.dt })
                .collect();
            let l2: Vec<f64> = sel.iter().map(|r| r.l2).collect();
            let max: Vec<f64> = sel.iter().map(|r| r.max).collect();
            Some(Order {
                theory: theory(problem, &scheme, sweep),
                problem,
                scheme,
                sweep,
                l2: slope(&h, &l2),
                max: slope(&h, &max),
            })
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// Plots

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

type Series = (String, Vec<(f64, f64)>);

fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
    let (lo, hi) = (
        10f64.powf(lo.log10().floor()),
        10f64.powf(hi.log10().ceil()),
    );
    lo..hi.max(lo * 10.0)
}

fn sci(v: &f64) -> String {
    let e = v.log10().round() as i32;
    if (v / 10f64.powi(e) - 1.0).abs() < 1e-6 {
        format!("1e{e}")
    } else {
        String::new()
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
) -> Res<()>
where
    DB::ErrorType: 'static,
{
    let xr = log_range(series.iter().flat_map(|s| s.1.iter().map(|p| p.0)));
    let yr = log_range(series.iter().flat_map(|s| s.1.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(xr.log_scale(), yr.log_scale())?;
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .label_style(("sans-serif", 17))
        .axis_desc_style(("sans-serif", 19))
        .x_label_formatter(&sci)
        .y_label_formatter(&sci)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for (k, (name, pts)) in series.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 17))
        .position(SeriesLabelPosition::LowerRight)
        .draw()?;
    Ok(())
}

/// Error against wall time along each scheme's cheapest runs (the lower envelope).
fn cost_plot(out: &Path, problem: &str, title: &str, rows: &[Row]) -> Res<()> {
    let mut schemes: Vec<String> = Vec::new();
    for r in rows.iter().filter(|r| r.problem == problem) {
        if !schemes.contains(&r.scheme) {
            schemes.push(r.scheme.clone());
        }
    }
    let series: Vec<Series> = schemes
        .iter()
        .map(|s| {
            let mut pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.problem == problem && &r.scheme == s && r.reference == "exact")
                .map(|r| (r.wall.max(1e-6), r.l2))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            // Keep a run only if it is more accurate than every cheaper one.
            let mut front: Vec<(f64, f64)> = Vec::new();
            for p in pts {
                if front.last().is_none_or(|l| p.1 < l.1) {
                    front.push(p);
                }
            }
            (s.clone(), front)
        })
        .collect();
    let path = out.join(format!("cost_{problem}.png"));
    let (w, h) = (900, 650);
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        draw_panel(&root, title, "wall time [s]", "relative L2 error", &series)?;
        root.present()?;
    }
    polymorph::io::render::write_png(&path, &rgb, w, h)?;
    Ok(())
}

/// Error against dx (space sweep) and against dt (time sweep), with the fitted orders.
fn order_plot(out: &Path, problem: &str, title: &str, rows: &[Row], orders: &[Order]) -> Res<()> {
    let path = out.join(format!("orders_{problem}.png"));
    let (w, h) = (1500, 620);
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let sweeps: Vec<&str> = ["space", "time"]
            .into_iter()
            .filter(|s| rows.iter().any(|r| r.problem == problem && r.sweep == *s))
            .collect();
        let panels = root.split_evenly((1, sweeps.len()));
        for (panel, sweep) in panels.iter().zip(sweeps) {
            let series: Vec<Series> = orders
                .iter()
                .filter(|o| o.problem == problem && o.sweep == sweep)
                .map(|o| {
                    let pts = rows
                        .iter()
                        .filter(|r| {
                            r.problem == problem && r.scheme == o.scheme && r.sweep == sweep
                        })
                        .filter(|r| problem != "decay_mode" || r.nx == 51)
                        .map(|r| (if sweep == "space" { r.dx } else { r.dt }, r.l2))
                        .collect();
                    (format!("{}: order {:.2}", o.scheme, o.l2), pts)
                })
                .collect();
            let reference = rows
                .iter()
                .find(|r| r.problem == problem && r.sweep == sweep)
                .map_or("", |r| r.reference);
            let (x, what) = if sweep == "space" {
                ("dx", "against dx")
            } else {
                ("dt", "against dt")
            };
            draw_panel(
                panel,
                &format!("{title}: {what}"),
                x,
                &format!("relative L2 error ({reference})"),
                &series,
            )?;
        }
        root.present()?;
    }
    polymorph::io::render::write_png(&path, &rgb, w, h)?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// The default scene at three time steps

struct SceneRun {
    dt: f64,
    seed: u64,
    cells: usize,
    mean_area: f64,
    wall: f64,
}

fn default_scene(end: f64) -> Vec<SceneRun> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/morphogen_growth.pm");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("dt = 1e-4") && text.contains("param T = 10"));
    let mut out = Vec::new();
    for dt in ["2e-4", "1e-4", "5e-5"] {
        for seed in 1..=5u64 {
            let source = text
                .replace("dt = 1e-4", &format!("dt = {dt}"))
                .replace("param T = 10", &format!("param T = {end}"));
            let checked = check_source(&source, &path, &Options::default());
            let ir = checked.ir.expect("the default scene checks");
            let clock = Instant::now();
            let mut e = Engine::new(ir, seed, true).unwrap();
            while e.step < e.total_steps() {
                e.advance().unwrap();
            }
            let wall = clock.elapsed().as_secs_f64();
            let n = e.tissue.cell_count();
            let mean_area = (0..n).map(|p| e.tissue.area(p)).sum::<f64>() / n as f64;
            eprintln!(
                "default scene dt {dt} seed {seed}: {n} cells, mean area {mean_area:.4}, {wall:.1} s"
            );
            out.push(SceneRun {
                dt: dt.parse().unwrap(),
                seed,
                cells: n,
                mean_area,
                wall,
            });
        }
    }
    out
}

fn scene_tables(runs: &[SceneRun], end: f64) -> (String, String) {
    let mut csv = String::from("dt,seed,cells,mean_area,wall_s\n");
    for r in runs {
        writeln!(
            csv,
            "{},{},{},{},{:.3}",
            r.dt, r.seed, r.cells, r.mean_area, r.wall
        )
        .unwrap();
    }
    let mut md = format!(
        "| dt | cells at t = {end} (5 seeds) | mean | mean cell area | run time per run [s] |\n| --- | --- | --- | --- | --- |\n"
    );
    let mut dts: Vec<f64> = runs.iter().map(|r| r.dt).collect();
    dts.dedup();
    for dt in dts {
        let sel: Vec<&SceneRun> = runs.iter().filter(|r| r.dt == dt).collect();
        let n = sel.len() as f64;
        let counts: Vec<String> = sel.iter().map(|r| r.cells.to_string()).collect();
        let mean_cells = sel.iter().map(|r| r.cells as f64).sum::<f64>() / n;
        let mean_area = sel.iter().map(|r| r.mean_area).sum::<f64>() / n;
        let sd_area = (sel
            .iter()
            .map(|r| (r.mean_area - mean_area).powi(2))
            .sum::<f64>()
            / (n - 1.0).max(1.0))
        .sqrt();
        let wall = sel.iter().map(|r| r.wall).sum::<f64>() / n;
        writeln!(
            md,
            "| {dt:e} | {} | {mean_cells:.1} | {mean_area:.4} ± {sd_area:.4} | {wall:.1} |",
            counts.join(", ")
        )
        .unwrap();
    }
    (csv, md)
}

// ---------------------------------------------------------------------------------------

fn theory_text(t: (Option<f64>, Option<f64>)) -> String {
    let v = |x: Option<f64>| x.map_or("–".to_string(), |p| p.to_string());
    if t.0 == t.1 {
        v(t.0)
    } else {
        format!("{}, {}", v(t.0), v(t.1))
    }
}

fn tables(rows: &[Row], orders: &[Order]) -> String {
    let mut md = String::new();
    writeln!(
        md,
        "### Fitted orders (least-squares slope of log error against log dx or log dt)\n"
    )
    .unwrap();
    writeln!(
        md,
        "| problem | scheme | in | reference | theory L2, max | L2 order | max order | within 0.2 |\n| --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    .unwrap();
    for o in orders {
        let reference = rows
            .iter()
            .find(|r| r.problem == o.problem && r.sweep == o.sweep)
            .map_or("", |r| r.reference);
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.2} | {:.2} | {} |",
            o.problem,
            o.scheme,
            if o.sweep == "space" { "dx" } else { "dt" },
            reference,
            theory_text(o.theory),
            o.l2,
            o.max,
            o.verdict()
        )
        .unwrap();
    }
    let mut problems: Vec<&str> = Vec::new();
    for r in rows {
        if !problems.contains(&r.problem) {
            problems.push(r.problem);
        }
    }
    for p in problems {
        writeln!(
            md,
            "\n### {p}\n\n| scheme | sweep | reference | nx x ny | dx | dt | steps | L2 error | max error | wall [s] |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        )
        .unwrap();
        for r in rows.iter().filter(|r| r.problem == p) {
            writeln!(
                md,
                "| {} | {} | {} | {} x {} | {:.4} | {:.3e} | {} | {:.3e} | {:.3e} | {:.4} |",
                r.scheme,
                r.sweep,
                r.reference,
                r.nx,
                r.ny,
                r.dx,
                r.dt,
                r.steps,
                r.l2,
                r.max,
                r.wall
            )
            .unwrap();
        }
    }
    md
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut out = PathBuf::from("docs/accuracy");
    let mut scene = false;
    let mut end = 10.0;
    let mut only: Option<Vec<String>> = None;
    let mut k = 0;
    while k < args.len() {
        match args[k].as_str() {
            "-o" | "--out" => {
                k += 1;
                out = PathBuf::from(&args[k]);
            }
            "--default-scene" => scene = true,
            "--end" => {
                k += 1;
                end = args[k].parse()?;
            }
            // A subset of the problems (comma-separated), for working on one of them.
            "--only" => {
                k += 1;
                only = Some(args[k].split(',').map(String::from).collect());
            }
            other => {
                return Err(format!(
                    "unknown argument `{other}`; usage: accuracy [-o DIR] [--only P1,P2] [--default-scene [--end T]]"
                )
                .into());
            }
        }
        k += 1;
    }
    std::fs::create_dir_all(&out)?;
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| "the bundled font does not load")?;
    // One thread: wall times comparable between schemes and machines of any core count. The
    // study runs on the pool's thread itself: called from outside, every parallel loop would
    // hand its work to the worker and wait, and on short runs that hand-off was most of the
    // time measured (the explicit scheme's 101-node runs 3 to 6 times slower).
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(|| study(&out, scene, end, only.as_deref()).map_err(|e| e.to_string()))?;
    Ok(())
}

/// Every problem, its tables and plots into `out`; with `scene`, the whole-scene runs too.
fn study(out: &Path, scene: bool, end: f64, only: Option<&[String]>) -> Res<()> {
    let out = out.to_path_buf();
    let mut rows = Vec::new();
    let clock = Instant::now();
    for (name, f) in [
        ("gradient_1d", gradient_1d as fn(&mut Vec<Row>)),
        ("gaussian_2d", gaussian_2d),
        ("advection", advection),
        ("advection_front", advection_front),
        ("decay_mode", decay_mode),
        ("cell_relaxation", relaxation),
    ] {
        if only.as_ref().is_some_and(|o| !o.iter().any(|p| p == name)) {
            continue;
        }
        let t = Instant::now();
        f(&mut rows);
        eprintln!("{name}: {:.1} s", t.elapsed().as_secs_f64());
    }
    let selected = |name: &str| only.as_ref().is_none_or(|o| o.iter().any(|p| p == name));
    if selected("default_profile") {
        let t = Instant::now();
        let md = default_profile(&mut rows);
        std::fs::write(out.join("default_profile.md"), md)?;
        eprintln!("default_profile: {:.1} s", t.elapsed().as_secs_f64());
    }
    let orders = fit_orders(&rows);
    for o in &orders {
        eprintln!(
            "{} {} {}: theory {}, L2 {:.3}, max {:.3}: {}",
            o.problem,
            o.scheme,
            o.sweep,
            theory_text(o.theory),
            o.l2,
            o.max,
            o.verdict()
        );
    }

    let mut csv =
        String::from("problem,scheme,sweep,reference,nx,ny,dx,dt,steps,err_l2,err_max,wall_s\n");
    for r in &rows {
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{:e},{:e},{:e}",
            r.problem,
            r.scheme,
            r.sweep,
            r.reference,
            r.nx,
            r.ny,
            r.dx,
            r.dt,
            r.steps,
            r.l2,
            r.max,
            r.wall
        )?;
    }
    std::fs::write(out.join("results.csv"), csv)?;
    let mut ocsv = String::from("problem,scheme,sweep,theory_l2,theory_max,order_l2,order_max\n");
    let num = |x: Option<f64>| x.map_or(String::new(), |p| p.to_string());
    for o in &orders {
        writeln!(
            ocsv,
            "{},{},{},{},{},{:.4},{:.4}",
            o.problem,
            o.scheme,
            o.sweep,
            num(o.theory.0),
            num(o.theory.1),
            o.l2,
            o.max
        )?;
    }
    std::fs::write(out.join("orders.csv"), ocsv)?;
    std::fs::write(out.join("tables.md"), tables(&rows, &orders))?;

    for (problem, title) in [
        ("gradient_1d", "1D steady gradient (D = 32, k = 1)"),
        ("gaussian_2d", "2D anisotropic Gaussian"),
        ("advection", "Advection of a bump"),
        ("advection_front", "Advection of a smooth front"),
        ("decay_mode", "Decaying mode (D = 32, k = 1)"),
    ] {
        if !rows.iter().any(|r| r.problem == problem) {
            continue;
        }
        cost_plot(&out, problem, title, &rows)?;
        order_plot(&out, problem, title, &rows, &orders)?;
    }
    for (problem, title) in [
        ("cell_relaxation", "Cell relaxation"),
        ("default_profile", "Default scene's c1, frozen tissue"),
    ] {
        if rows.iter().any(|r| r.problem == problem) {
            order_plot(&out, problem, title, &rows, &orders)?;
        }
    }
    eprintln!(
        "quick study: {:.1} s; wrote {}",
        clock.elapsed().as_secs_f64(),
        out.display()
    );

    if scene {
        let runs = default_scene(end);
        let (csv, md) = scene_tables(&runs, end);
        std::fs::write(out.join("default_scene.csv"), csv)?;
        std::fs::write(out.join("default_scene.md"), md)?;
    }
    Ok(())
}
