//! Distributions a per-cell value is drawn from (`lognormal`, `normal`, `uniform`,
//! `constant`), with the bounds that keep drawing from them possible.

use super::state::{Checker, err, suggest};
use crate::ir::model::*;
use crate::lang::ast::{self, Span};
use crate::text::short;

impl Checker<'_> {
    /// A sampled attribute's distribution (or an assigned constant).
    pub(super) fn attr_value(&mut self, def: &ast::AttrDef, diffusivity: bool) -> Distribution {
        match &def.value {
            ast::AttrValue::Assigned(e) => {
                Distribution::Constant(self.const_expr(e, "a cell attribute").unwrap_or(0.0))
            }
            ast::AttrValue::Sampled(call) => self
                .distribution(call, diffusivity)
                .unwrap_or(Distribution::Constant(0.0)),
        }
    }

    pub(super) fn distribution(
        &mut self,
        call: &ast::Call,
        diffusivity: bool,
    ) -> Option<Distribution> {
        let dists = ["lognormal", "normal", "uniform", "constant"];
        match call.name.name.as_str() {
            "lognormal" => self.lognormal(call, diffusivity),
            "normal" => self.normal(call, diffusivity),
            "uniform" => self.uniform(call, diffusivity),
            "constant" => self.constant(call, diffusivity),
            other => {
                let d = err(
                    "pm::unknown-name",
                    format!("unknown distribution `{other}`"),
                )
                .at(call.name.span, "not a distribution")
                .help_opt(suggest(other, &dists, "the distributions are"));
                self.report(d);
                None
            }
        }
    }

    /// Reports a parameter of a distribution that is out of range.
    fn bad_value(&mut self, span: Span, msg: String, help: &str) {
        self.report(
            err("pm::out-of-range", msg)
                .at(span, "here")
                .help(help.to_string()),
        );
    }

    /// `lognormal(mean, cv, max)`: positive values, capped at `max` (for a diffusivity, at twice
    /// the mean unless given).
    fn lognormal(&mut self, call: &ast::Call, diffusivity: bool) -> Option<Distribution> {
        let a = self.const_args(call, &["mean", "cv", "max"], 2)?;
        let (mean, cv) = (a[0].0, a[1].0);
        if mean <= 0.0 {
            self.bad_value(
                a[0].1,
                format!("a lognormal's mean must be positive, but it is {mean}"),
                "lognormal values are positive; use `normal` for signed values",
            );
            return None;
        }
        if cv < 0.0 {
            self.bad_value(
                a[1].1,
                format!("the coefficient of variation must not be negative, but it is {cv}"),
                "cv = standard deviation / mean, e.g. `cv: 0.3`",
            );
            return None;
        }
        // sigma^2 = ln(1 + cv^2) must be a number to draw from.
        if !(1.0 + cv * cv).ln().is_finite() {
            self.bad_value(
                a[1].1,
                format!(
                    "the coefficient of variation {} is too large to draw from: \
                     sigma^2 = ln(1 + cv^2) overflows",
                    short(cv)
                ),
                "cv = standard deviation / mean; values above 10 already put almost \
                 every draw near zero",
            );
            return None;
        }
        let max = if a[2].0.is_nan() {
            diffusivity.then_some(2.0 * mean)
        } else {
            Some(a[2].0)
        };
        if let Some(m) = max
            && m < mean
        {
            self.bad_value(
                a[2].1,
                format!("the cap max = {m} is below the mean {mean}: most draws would be rejected"),
                "use a cap above the mean, e.g. twice the mean",
            );
            return None;
        }
        Some(Distribution::LogNormal { mean, cv, max })
    }

    /// `normal(mean, sd, min, max)`: draws outside the bounds are redrawn.
    fn normal(&mut self, call: &ast::Call, diffusivity: bool) -> Option<Distribution> {
        let a = self.const_args(call, &["mean", "sd", "min", "max"], 2)?;
        let (mean, sd) = (a[0].0, a[1].0);
        if sd < 0.0 {
            self.bad_value(
                a[1].1,
                format!("the standard deviation must not be negative, but it is {sd}"),
                "e.g. `sd: 0.1`",
            );
            return None;
        }
        let min = (!a[2].0.is_nan()).then_some(a[2].0);
        let max = (!a[3].0.is_nan()).then_some(a[3].0);
        match (min, max) {
            (Some(lo), Some(hi)) if lo >= hi || mean < lo || mean > hi => {
                self.bad_value(
                    call.span,
                    format!(
                        "the bounds {} .. {} must be increasing and contain the mean {}",
                        short(lo),
                        short(hi),
                        short(mean)
                    ),
                    "widen the bounds",
                );
                return None;
            }
            // One bound: draws beyond it are redrawn, so the mean must be on the kept
            // side (or most draws, possibly all, would be rejected).
            (Some(lo), None) if mean < lo => {
                self.bad_value(
                    a[2].1,
                    format!(
                        "the lower bound min = {} is above the mean {}: most draws would be rejected",
                        short(lo),
                        short(mean)
                    ),
                    "use a lower bound at or below the mean",
                );
                return None;
            }
            (None, Some(hi)) if mean > hi => {
                self.bad_value(
                    a[3].1,
                    format!(
                        "the upper bound max = {} is below the mean {}: most draws would be rejected",
                        short(hi),
                        short(mean)
                    ),
                    "use an upper bound at or above the mean",
                );
                return None;
            }
            // Two bounds around the mean: draws outside are redrawn, so a window
            // much narrower than sd would take ever more draws (and with a window
            // of 1e-300 sd, forever). Half-widths of at least sd / 1000 keep at
            // least about 1 draw in 2,500.
            (Some(lo), Some(hi)) if (mean - lo).max(hi - mean) < 1e-3 * sd => {
                self.bad_value(
                    call.span,
                    format!(
                        "the bounds {} .. {} are too narrow for sd = {}: almost every \
                         draw would be rejected",
                        short(lo),
                        short(hi),
                        short(sd)
                    ),
                    "use a smaller sd, or bounds at least sd / 1000 from the mean",
                );
                return None;
            }
            _ => {}
        }
        if diffusivity && min.is_none_or(|m| m < 0.0) {
            self.bad_value(
                call.span,
                "a normal diffusivity can be drawn negative".into(),
                "add a lower bound `min: 0`, or use `lognormal`",
            );
            return None;
        }
        Some(Distribution::Normal { mean, sd, min, max })
    }

    /// `uniform(min, max)`.
    fn uniform(&mut self, call: &ast::Call, diffusivity: bool) -> Option<Distribution> {
        let a = self.const_args(call, &["min", "max"], 2)?;
        if a[0].0 > a[1].0 {
            self.bad_value(
                call.span,
                format!(
                    "uniform(min: {}, max: {}) has min above max",
                    a[0].0, a[1].0
                ),
                "swap the bounds",
            );
            return None;
        }
        if diffusivity && a[0].0 < 0.0 {
            self.bad_value(
                a[0].1,
                "a diffusivity cannot be negative".into(),
                "use `min: 0` or above",
            );
            return None;
        }
        Some(Distribution::Uniform {
            min: a[0].0,
            max: a[1].0,
        })
    }

    /// `constant(value)`: the same value in every cell.
    fn constant(&mut self, call: &ast::Call, diffusivity: bool) -> Option<Distribution> {
        let a = self.const_args(call, &["value"], 1)?;
        if diffusivity && a[0].0 < 0.0 {
            self.bad_value(
                a[0].1,
                format!(
                    "a diffusivity cannot be negative, but this is {}",
                    short(a[0].0)
                ),
                "a diffusivity is zero or positive",
            );
            return None;
        }
        Some(Distribution::Constant(a[0].0))
    }
}
