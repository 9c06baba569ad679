//! Error measures, fitted orders and exact solutions for the solver tests.

use polymorph::chemistry::{
    Chemistry, Grid, Schemes, SpeciesInputs, StabilityError, StepInputs, Velocity,
};
use polymorph::ir::model::AdvectionScheme;

/// Least-squares slope of log(err) against log(h): the order of convergence.
pub fn order(h: &[f64], err: &[f64]) -> f64 {
    let n = h.len() as f64;
    let (x, y): (Vec<f64>, Vec<f64>) = h.iter().zip(err).map(|(a, b)| (a.ln(), b.ln())).unzip();
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    eprintln!("measured order {:.3} from errors {err:?}", sxy / sxx);
    sxy / sxx
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The smallest and the largest value.
pub fn range(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}

/// 1 on [1, 3], 0 elsewhere.
pub fn step_profile(x: f64) -> f64 {
    if (1.0..=3.0).contains(&x) { 1.0 } else { 0.0 }
}

const CELLS: usize = 200;
const SPEED: f64 = 1.0;
const T_END: f64 = 4.0;

/// A profile f(x) carried by v = (1, 0) to t = 4 on [0, 10] with diffusivity `d`: a 1D
/// problem on 200 cells and 3 rows.
pub struct Advection {
    pub grid: Grid,
    chem: Chemistry,
    d: f64,
    vx: Vec<f64>,
    vy: Vec<f64>,
    steps: usize,
    exact: Vec<f64>,
}

/// An advection problem at t = 4.
pub struct Advected {
    pub grid: Grid,
    /// The concentration on every node.
    pub c: Vec<f64>,
    /// The concentration along the middle row.
    pub row: Vec<f64>,
    /// f(x - v t) along the middle row.
    pub exact: Vec<f64>,
}

fn inputs<'a>(d: f64, vx: &'a [f64], vy: &'a [f64]) -> StepInputs<'a> {
    let mut sp = SpeciesInputs::uniform(d);
    sp.advected = true;
    StepInputs {
        species: vec![sp],
        velocity: Some(Velocity { vx, vy }),
    }
}

impl Advection {
    /// The problem with its time step at Courant number `courant`.
    pub fn new(scheme: AdvectionScheme, d: f64, f: impl Fn(f64) -> f64, courant: f64) -> Self {
        let dx = 10.0 / CELLS as f64;
        let grid = Grid::new(CELLS + 1, 3, 0.0, 0.0, dx, 1.0).unwrap();
        let mut chem = Chemistry::new(
            grid,
            Schemes {
                advection: scheme,
                ..Schemes::default()
            },
            1,
        );
        chem.fill(0, |x, _| f(x));
        let steps = (T_END * SPEED / (courant * dx)).round() as usize;
        let exact = (0..=CELLS).map(|i| f(grid.x(i) - SPEED * T_END)).collect();
        Advection {
            grid,
            chem,
            d,
            vx: vec![SPEED; grid.nodes()],
            vy: vec![0.0; grid.nodes()],
            steps,
            exact,
        }
    }

    /// The stability guard's answer for the time step: 1 where it is stable as it is.
    pub fn substeps(&self) -> Result<usize, StabilityError> {
        let inputs = inputs(self.d, &self.vx, &self.vy);
        self.chem
            .substeps(T_END / self.steps as f64, &["c"], &inputs, false)
    }

    /// Advances to t = 4.
    pub fn run(mut self) -> Advected {
        let inputs = inputs(self.d, &self.vx, &self.vy);
        self.chem.advance(T_END, self.steps, &inputs, None).unwrap();
        let g = self.grid;
        let c = self.chem.concentration(0);
        Advected {
            grid: g,
            row: (0..=CELLS).map(|i| c[g.index(i, 1)]).collect(),
            c: c.to_vec(),
            exact: self.exact,
        }
    }
}
