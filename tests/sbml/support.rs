//! Test-only machinery for the SBML suite: the case files, a reference evaluator of the
//! flattened system, and an adaptive Dormand-Prince 5(4) integrator with tight tolerances, so
//! that the flattening's meaning is checked independently of the engine.

use polymorph::sbml::{BinOp, Expr, OdeSystem, Source, UnOp, Var};
use std::path::Path;

/// A case's `NNNNN-settings.txt`.
#[derive(Debug, Clone, Default)]
pub struct Settings {
    pub start: f64,
    pub duration: f64,
    pub steps: usize,
    pub variables: Vec<String>,
    pub absolute: f64,
    pub relative: f64,
    pub amount: Vec<String>,
    pub concentration: Vec<String>,
}

fn list(v: &str) -> Vec<String> {
    v.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .collect()
}

pub fn read_settings(path: &Path) -> Result<Settings, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut s = Settings::default();
    let num = |v: &str| v.trim().parse::<f64>().map_err(|e| format!("{v}: {e}"));
    for line in text.lines() {
        let Some((key, value)) = line.split_once(':') else {
            continue;
        };
        match key.trim() {
            "start" => s.start = num(value)?,
            "duration" => s.duration = num(value)?,
            "steps" => s.steps = num(value)? as usize,
            "variables" => s.variables = list(value),
            "absolute" => s.absolute = num(value)?,
            "relative" => s.relative = num(value)?,
            "amount" => s.amount = list(value),
            "concentration" => s.concentration = list(value),
            _ => {}
        }
    }
    Ok(s)
}

/// A case's `NNNNN-results.csv`: the column names and the rows.
pub fn read_results(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = list(lines.next().ok_or("empty results")?);
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| match v.trim() {
                    "INF" | "inf" => Ok(f64::INFINITY),
                    "-INF" | "-inf" => Ok(f64::NEG_INFINITY),
                    "NaN" | "nan" => Ok(f64::NAN),
                    v => v.parse::<f64>().map_err(|e| format!("{v}: {e}")),
                })
                .collect::<Result<Vec<f64>, String>>()
        })
        .collect::<Result<_, _>>()?;
    Ok((header, rows))
}

/// The values an expression reads.
pub struct Env<'a> {
    pub t: f64,
    pub params: &'a [f64],
    pub states: &'a [f64],
    pub assigned: &'a [f64],
}

pub fn eval(e: &Expr, env: &Env) -> f64 {
    match e {
        Expr::Num(v) => *v,
        Expr::Time => env.t,
        Expr::Var(Var::Param(i)) => env.params[*i as usize],
        Expr::Var(Var::State(i)) => env.states[*i as usize],
        Expr::Var(Var::Assigned(i)) => env.assigned[*i as usize],
        Expr::Unary(UnOp::BoolToF64, a) => {
            if eval_bool(a, env) {
                1.0
            } else {
                0.0
            }
        }
        Expr::Unary(op, a) => op.eval(eval(a, env)),
        Expr::Binary(op, a, b) => op.eval_f64(eval(a, env), eval(b, env)),
        Expr::Select(c, a, b) => {
            if eval_bool(c, env) {
                eval(a, env)
            } else {
                eval(b, env)
            }
        }
        Expr::Bool(_) => panic!("a bool where a number is expected: {e:?}"),
    }
}

pub fn eval_bool(e: &Expr, env: &Env) -> bool {
    match e {
        Expr::Bool(b) => *b,
        Expr::Unary(UnOp::Not, a) => !eval_bool(a, env),
        Expr::Binary(BinOp::And, a, b) => eval_bool(a, env) && eval_bool(b, env),
        Expr::Binary(BinOp::Or, a, b) => eval_bool(a, env) || eval_bool(b, env),
        Expr::Binary(op, a, b) => op.eval_cmp(eval(a, env), eval(b, env)),
        Expr::Select(c, a, b) => {
            if eval_bool(c, env) {
                eval_bool(a, env)
            } else {
                eval_bool(b, env)
            }
        }
        _ => panic!("a number where a bool is expected: {e:?}"),
    }
}

/// The flattened system, ready to evaluate: assignments that are constant for the run are
/// evaluated once.
pub struct Model<'a> {
    pub system: &'a OdeSystem,
    pub params: Vec<f64>,
    constant: Vec<bool>,
    assigned: Vec<f64>,
}

impl<'a> Model<'a> {
    pub fn new(system: &'a OdeSystem) -> Self {
        let params: Vec<f64> = system.params.iter().map(|p| p.value).collect();
        let constant: Vec<bool> = system
            .assignments
            .iter()
            .map(|a| a.source == Source::InitialValue)
            .collect();
        let mut m = Model {
            system,
            params,
            constant,
            assigned: vec![0.0; system.assignments.len()],
        };
        let states: Vec<f64> = vec![f64::NAN; system.states.len()];
        for (i, a) in system.assignments.iter().enumerate() {
            if m.constant[i] {
                let env = Env {
                    t: 0.0,
                    params: &m.params,
                    states: &states,
                    assigned: &m.assigned,
                };
                m.assigned[i] = eval(&a.expr, &env);
            }
        }
        m
    }

    pub fn initial(&self) -> Vec<f64> {
        let env = Env {
            t: 0.0,
            params: &self.params,
            states: &[],
            assigned: &self.assigned,
        };
        self.system
            .states
            .iter()
            .map(|s| eval(&s.initial, &env))
            .collect()
    }

    /// Evaluates the assignments at `(t, y)`.
    pub fn assign(&mut self, t: f64, y: &[f64]) {
        for (i, a) in self.system.assignments.iter().enumerate() {
            if !self.constant[i] {
                let env = Env {
                    t,
                    params: &self.params,
                    states: y,
                    assigned: &self.assigned,
                };
                self.assigned[i] = eval(&a.expr, &env);
            }
        }
    }

    pub fn rates(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.assign(t, y);
        let env = Env {
            t,
            params: &self.params,
            states: y,
            assigned: &self.assigned,
        };
        for (d, s) in dy.iter_mut().zip(&self.system.states) {
            *d = eval(&s.rate, &env);
        }
    }

    /// The value of `e` at `(t, y)` (after [`Model::assign`]).
    pub fn value(&self, e: &Expr, t: f64, y: &[f64]) -> f64 {
        let env = Env {
            t,
            params: &self.params,
            states: y,
            assigned: &self.assigned,
        };
        eval(e, &env)
    }
}

/// Dormand-Prince 5(4) coefficients.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order weights (the last row of A) minus the fourth-order ones: the error estimate.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

pub struct Tolerance {
    pub relative: f64,
    pub absolute: f64,
    pub max_steps: usize,
}

/// Integrates from `t0` to each time of `outputs` (ascending, >= t0) and calls `record` there.
pub fn integrate(
    model: &mut Model,
    t0: f64,
    y0: Vec<f64>,
    outputs: &[f64],
    tol: &Tolerance,
    mut record: impl FnMut(&mut Model, f64, &[f64]),
) -> Result<(), String> {
    let n = y0.len();
    let mut y = y0;
    let mut t = t0;
    let mut k: Vec<Vec<f64>> = vec![vec![0.0; n]; 7];
    let mut stage = vec![0.0; n];
    let mut y_new = vec![0.0; n];
    let span = outputs.last().map_or(0.0, |&end| end - t0);
    let mut h = if span > 0.0 { span * 1e-4 } else { 1e-3 };
    let mut steps = 0usize;
    let mut fresh = true;
    for &t_out in outputs {
        while t < t_out {
            if steps > tol.max_steps {
                return Err(format!(
                    "more than {} steps before t = {t_out}",
                    tol.max_steps
                ));
            }
            let last = t + h >= t_out;
            let step = if last { t_out - t } else { h };
            if fresh {
                model.rates(t, &y, &mut k[0]);
                fresh = false;
            }
            for s in 1..7 {
                for i in 0..n {
                    stage[i] = y[i] + step * (0..s).map(|j| A[s][j] * k[j][i]).sum::<f64>();
                }
                let (done, rest) = k.split_at_mut(s);
                let _ = done;
                model.rates(t + C[s] * step, &stage, &mut rest[0]);
            }
            // Stage 7 is evaluated at y_new (first same as last).
            y_new.copy_from_slice(&stage);
            let mut err = 0.0f64;
            for i in 0..n {
                let e = step * (0..7).map(|j| E[j] * k[j][i]).sum::<f64>();
                let scale = tol.absolute + tol.relative * y[i].abs().max(y_new[i].abs());
                err = err.max((e / scale).abs());
            }
            steps += 1;
            if err <= 1.0 || !err.is_finite() && step < 1e-14 * t_out.abs().max(1.0) {
                t = if last { t_out } else { t + step };
                std::mem::swap(&mut y, &mut y_new);
                let (first, rest) = k.split_at_mut(1);
                first[0].copy_from_slice(&rest[5]);
                let grow = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                if !last || grow < 1.0 {
                    h = step * grow;
                }
            } else {
                let shrink = if err.is_finite() {
                    (0.9 * err.powf(-0.2)).clamp(0.1, 0.9)
                } else {
                    0.1
                };
                h = step * shrink;
            }
        }
        record(model, t_out, &y);
    }
    Ok(())
}
