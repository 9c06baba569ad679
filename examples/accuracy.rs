//! What accuracy costs in time: the grid solver's schemes against exact solutions, and the
//! mechanics' time step (docs/accuracy.md).
//!
//! ```text
//! cargo run --release --example accuracy -- -o docs/accuracy               # quick: minutes
//! cargo run --release --example accuracy -- -o docs/accuracy --default-scene [--end 10]
//! ```
//!
//! Writes `results.csv` (one row per run: problem, scheme, sweep, reference, grid, dt, relative
//! L2 and max errors, wall time), `orders.csv` (fitted orders against theory), PNG plots
//! (`cost_*.png`: error against wall time, one curve per scheme along its cheapest runs;
//! `orders_*.png`: error against dx and against dt with the fitted orders) and `tables.md`.
//! `--default-scene` adds the default scene (models/morphogen_growth.pm) at three time steps
//! over five seeds (`default_scene.csv`, `default_scene.md`); it takes a long time.

use plotters::prelude::*;
use polymorph::chemistry::{
    BoundaryCondition, Chemistry, Grid, NodeValues, Reactions, Schemes, SpeciesInputs, StepInputs,
    Velocity,
};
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

fn gradient_1d(rows: &mut Vec<Row>) {
    let (d, k, len) = (32.0f64, 1.0f64, 15.0f64);
    let lambda = (d / k).sqrt();
    let j = d / lambda; // c(0) ~ 1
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
            let dt = match schemes.diffusion {
                DiffusionScheme::Explicit => 0.9 * 0.5 / (d * (1.0 / (dx * dx) + 1.0)),
                _ => 0.5 / k,
            };
            assert_eq!(chem.substeps(dt, &["c"], &inputs, false), Ok(1));
            let clock = Instant::now();
            let mut prev = chem.concentration(0).to_vec();
            let mut steps = 0;
            loop {
                chem.step(dt, &inputs, Some(&Decay(k))).unwrap();
                steps += 1;
                let c = chem.concentration(0);
                let change = c
                    .iter()
                    .zip(&prev)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                prev.copy_from_slice(c);
                // Implicit steps stall at round-off a little above this: a step cap ends them.
                let cap = if schemes.diffusion == DiffusionScheme::Explicit {
                    1_000_000
                } else {
                    4_000
                };
                if change < 1e-10 * dt || steps >= cap {
                    break;
                }
            }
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
// 3. Advection of a bump (with a little diffusion, so that the exact solution is a
//    spreading Gaussian and the central scheme is stable)

const ADV_D: f64 = 0.02;

fn bump(t: f64, x: f64) -> f64 {
    let s0 = 0.4 * 0.4;
    let s = s0 + 2.0 * ADV_D * t;
    (s0 / s).sqrt() * (-(x - 2.5 - t) * (x - 2.5 - t) / (2.0 * s)).exp()
}

fn advect_run(scheme: AdvectionScheme, cells: usize, steps: usize) -> (Grid, Vec<f64>, f64) {
    let t_end = 4.0;
    let dx = 10.0 / cells as f64;
    let g = Grid::new(cells + 1, 3, 0.0, 0.0, dx, 1.0).unwrap();
    let mut chem = Chemistry::new(
        g,
        Schemes {
            advection: scheme,
            ..Schemes::default()
        },
        1,
    );
    chem.fill(0, |x, _| bump(0.0, x));
    let vx = vec![1.0; g.nodes()];
    let vy = vec![0.0; g.nodes()];
    let mut sp = SpeciesInputs::uniform(ADV_D);
    sp.advected = true;
    let inputs = StepInputs {
        species: vec![sp],
        velocity: Some(Velocity { vx: &vx, vy: &vy }),
    };
    assert_eq!(
        chem.substeps(t_end / steps as f64, &["c"], &inputs, false),
        Ok(1)
    );
    let clock = Instant::now();
    chem.advance(t_end, steps, &inputs, None).unwrap();
    (
        g,
        chem.concentration(0).to_vec(),
        clock.elapsed().as_secs_f64(),
    )
}

fn advection(rows: &mut Vec<Row>) {
    let t_end = 4.0;
    for (name, scheme) in [
        ("upwind", AdvectionScheme::Upwind),
        ("van_leer", AdvectionScheme::VanLeer),
        ("minmod", AdvectionScheme::Minmod),
        ("central", AdvectionScheme::Central),
    ] {
        // Space: dt ~ dx^2 (Courant 0.1 at dx = 0.1), so the forward-Euler error is small.
        for cells in [100usize, 200, 400, 800] {
            let r = cells / 100;
            let steps = 400 * r * r * r;
            let (g, c, wall) = advect_run(scheme, cells, steps);
            let exact: Vec<f64> = (0..g.nodes()).map(|p| bump(t_end, g.x(p % g.nx))).collect();
            let (l2, max) = errors(&g, &c, &exact, Some(1));
            rows.push(Row {
                problem: "advection",
                scheme: name.into(),
                sweep: "space",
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
        // Time: dx = 0.025, Courant 0.4 down to 0.025, against Courant 0.003125.
        let cells = 400;
        let (g, reference, _) = advect_run(scheme, cells, 51_200);
        let exact: Vec<f64> = (0..g.nodes()).map(|p| bump(t_end, g.x(p % g.nx))).collect();
        for k in 0..5 {
            let steps = 400usize << k;
            let (_, c, wall) = advect_run(scheme, cells, steps);
            for (sweep, reference, e) in
                [("time", "fine-dt", &reference), ("cost", "exact", &exact)]
            {
                let (l2, max) = errors(&g, &c, e, Some(1));
                rows.push(Row {
                    problem: "advection",
                    scheme: name.into(),
                    sweep,
                    reference,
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
    theory: f64,
    l2: f64,
    max: f64,
}

fn theory(problem: &str, scheme: &str, sweep: &str) -> f64 {
    match (problem, sweep) {
        (_, "space") if scheme == "upwind" => 1.0,
        (_, "space") => 2.0,
        ("gaussian_2d", "time") if scheme == "adi" => 2.0,
        // A uniform decay rate commutes with diffusion: the exact exponential update adds no
        // splitting error, so ADI keeps its second order.
        ("decay_mode", "time") if scheme == "adi+exp" => 2.0,
        _ => 1.0,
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

fn tables(rows: &[Row], orders: &[Order]) -> String {
    let mut md = String::new();
    writeln!(
        md,
        "### Fitted orders (least-squares slope of log error against log dx or log dt)\n"
    )
    .unwrap();
    writeln!(
        md,
        "| problem | scheme | in | reference | theory | L2 order | max order | within 0.2 |\n| --- | --- | --- | --- | --- | --- | --- | --- |"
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
            o.theory,
            o.l2,
            o.max,
            if (o.l2 - o.theory).abs() <= 0.2 {
                "yes"
            } else {
                "**no**"
            }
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
            other => {
                return Err(format!(
                    "unknown argument `{other}`; usage: accuracy [-o DIR] [--default-scene [--end T]]"
                )
                .into());
            }
        }
        k += 1;
    }
    std::fs::create_dir_all(&out)?;
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| "the bundled font does not load")?;
    // One thread: wall times comparable between schemes and machines of any core count.
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()?;

    let mut rows = Vec::new();
    let clock = Instant::now();
    for (name, f) in [
        ("gradient_1d", gradient_1d as fn(&mut Vec<Row>)),
        ("gaussian_2d", gaussian_2d),
        ("advection", advection),
        ("decay_mode", decay_mode),
        ("cell_relaxation", relaxation),
    ] {
        let t = Instant::now();
        f(&mut rows);
        eprintln!("{name}: {:.1} s", t.elapsed().as_secs_f64());
    }
    let orders = fit_orders(&rows);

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
    let mut ocsv = String::from("problem,scheme,sweep,theory,order_l2,order_max\n");
    for o in &orders {
        writeln!(
            ocsv,
            "{},{},{},{},{:.4},{:.4}",
            o.problem, o.scheme, o.sweep, o.theory, o.l2, o.max
        )?;
    }
    std::fs::write(out.join("orders.csv"), ocsv)?;
    std::fs::write(out.join("tables.md"), tables(&rows, &orders))?;

    for (problem, title) in [
        ("gradient_1d", "1D steady gradient (D = 32, k = 1)"),
        ("gaussian_2d", "2D anisotropic Gaussian"),
        ("advection", "Advection of a bump"),
        ("decay_mode", "Decaying mode (D = 32, k = 1)"),
    ] {
        cost_plot(&out, problem, title, &rows)?;
        order_plot(&out, problem, title, &rows, &orders)?;
    }
    order_plot(&out, "cell_relaxation", "Cell relaxation", &rows, &orders)?;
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
