//! Integration over an interval with the step chosen by the Rosenbrock method's embedded error
//! estimate (the standalone `polymorph sbml` and any system given tolerances). One step size
//! serves the whole batch, set by its worst component, so the result is the same at any thread
//! count.

use super::method::Method;
use super::step::{StepError, Stepper, System};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    pub absolute: f64,
    pub relative: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AdaptiveError {
    #[error(transparent)]
    Step(#[from] StepError),
    #[error("the step fell below {h:e} at t = {t} (the system is too stiff or not finite there)")]
    StepTooSmall { t: f64, h: f64 },
    #[error("a state is not finite at t = {t}")]
    NonFinite { t: f64 },
}

/// Counts of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    pub accepted: u64,
    pub rejected: u64,
}

/// An integration that remembers its step size from one interval to the next.
#[derive(Debug)]
pub struct Adaptive {
    pub tolerances: Tolerances,
    stepper: Stepper,
    /// The step to try next (0: choose one).
    h: f64,
    trial: Vec<f64>,
    pub stats: Stats,
}

impl Adaptive {
    pub fn new(tolerances: Tolerances) -> Adaptive {
        Adaptive {
            tolerances,
            stepper: Stepper::new(),
            h: 0.0,
            trial: Vec::new(),
            stats: Stats::default(),
        }
    }

    /// Advances `y` from `t0` to exactly `t1`.
    pub fn integrate(
        &mut self,
        sys: &mut dyn System,
        t0: f64,
        t1: f64,
        y: &mut [f64],
    ) -> Result<(), AdaptiveError> {
        let span = t1 - t0;
        if span <= 0.0 {
            return Ok(());
        }
        if self.h <= 0.0 {
            self.h = span.min(1e-3 * span.max(1e-6)).max(1e-12 * span);
        }
        let min_h = 1e-14 * t1.abs().max(span);
        let mut t = t0;
        while t < t1 {
            let last = self.h >= t1 - t;
            let h = if last { t1 - t } else { self.h };
            self.trial.clear();
            self.trial.extend_from_slice(y);
            self.stepper
                .step(Method::Rosenbrock, sys, t, h, &mut self.trial)?;
            let err = self.error_norm(y);
            if err <= 1.0 {
                y.copy_from_slice(&self.trial);
                if y.iter().any(|v| !v.is_finite()) {
                    return Err(AdaptiveError::NonFinite { t: t + h });
                }
                t = if last { t1 } else { t + h };
                self.stats.accepted += 1;
                // Order 3 estimate: the step grows by err^(-1/4), within [0.2, 6].
                let grow = if err == 0.0 {
                    6.0
                } else {
                    (0.9 * err.powf(-0.25)).clamp(0.2, 6.0)
                };
                // A shortened last step says nothing about the step to come.
                if !last || h >= self.h {
                    self.h = h * grow;
                }
            } else {
                self.stats.rejected += 1;
                let shrink = if err.is_finite() {
                    (0.9 * err.powf(-0.25)).clamp(0.1, 0.9)
                } else {
                    0.1
                };
                self.h = h * shrink;
                if self.h < min_h {
                    return Err(AdaptiveError::StepTooSmall { t, h: self.h });
                }
            }
        }
        Ok(())
    }

    /// The root-mean-square of the error estimate relative to the tolerances.
    fn error_norm(&self, y: &[f64]) -> f64 {
        let tol = self.tolerances;
        let e = &self.stepper.error;
        let mut sum = 0.0;
        for i in 0..y.len() {
            let scale = tol.absolute + tol.relative * y[i].abs().max(self.trial[i].abs());
            let r = e[i] / scale;
            sum += r * r;
        }
        let norm = (sum / y.len().max(1) as f64).sqrt();
        if norm.is_nan() { f64::INFINITY } else { norm }
    }
}
