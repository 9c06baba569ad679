//! Constant folding: which expressions are constants, their values, and the constants that
//! folding makes infinite or NaN.

use super::state::{Checker, NameKind, Scope, Val, err};
use crate::ir::expr::{Handle, UnOp};
use crate::lang::ast::{self, Expr, ExprKind};
use crate::lang::diagnostics::Diagnostic;

impl Checker<'_> {
    /// Whether an expression uses only numbers, constant params and `pi`.
    pub(super) fn is_constant(&self, e: &Expr) -> bool {
        match &e.kind {
            ExprKind::Number(_) => true,
            ExprKind::Name(id) => {
                id.name == "pi"
                    || matches!(self.names.get(&id.name), Some((NameKind::Param(i), _)) if !self.params[*i].mutable)
            }
            ExprKind::Member(..) => false,
            ExprKind::Call(c) => {
                c.name.name != "grad" && c.args.iter().all(|a| self.is_constant(&a.value))
            }
            ExprKind::Unary(_, a) => self.is_constant(a),
            ExprKind::Binary(_, a, b) => self.is_constant(a) && self.is_constant(b),
            ExprKind::If(c, a, b) => {
                self.is_constant(c) && self.is_constant(a) && self.is_constant(b)
            }
        }
    }

    /// Evaluates a constant expression (folded through the arena).
    pub(super) fn const_expr(&mut self, e: &Expr, what: &str) -> Option<f64> {
        let before = self.diags.len();
        let h = match self.lower(e, Scope::Const) {
            Val::F(h) => h,
            Val::B(h) => self.arena.unary(UnOp::BoolToF64, h),
            Val::Err => return None,
            v => {
                self.report(
                    err(
                        "pm::type-mismatch",
                        format!("{what} must be a number, but this is {}", v.kind()),
                    )
                    .at(e.span, v.kind()),
                );
                return None;
            }
        };
        if self.diags.len() > before {
            return None;
        }
        match self.arena.as_const(h) {
            Some(v) if v.is_finite() => Some(v),
            // Reported where it arose, or made of a param whose definition failed.
            Some(_) if self.diags.iter().any(Diagnostic::is_error) => None,
            Some(v) => {
                self.report(
                    err("pm::not-finite", format!("{what} evaluates to {v}"))
                        .at(e.span, "not a finite number")
                        .help("check for overflow, log of zero, or 0/0"),
                );
                None
            }
            None => {
                self.report(
                    err("pm::not-constant", format!("{what} must be a constant"))
                        .at(e.span, "not known before the run")
                        .help("use numbers, params and `pi` only"),
                );
                None
            }
        }
    }

    /// Reports `v` when it is a constant that folding made infinite or NaN from finite values,
    /// at the innermost operation the model wrote that did it (`log(0)`), once: `seen` is the
    /// count of such constants before `e` was lowered.
    pub(super) fn nonfinite_folded(&mut self, e: &Expr, scope: Scope, seen: usize, v: Val) -> Val {
        let value = |cx: &Self, h: Handle| cx.arena.as_const(h).filter(|x| !x.is_finite());
        let bad = match v {
            Val::F(h) => value(self, h),
            Val::V(x, y) => value(self, x).or_else(|| value(self, y)),
            _ => None,
        };
        let Some(x) = bad else {
            return v;
        };
        self.nonfinite += 1;
        let operation = matches!(
            e.kind,
            ExprKind::Unary(..) | ExprKind::Binary(..) | ExprKind::Call(_)
        );
        if !operation || seen != self.nonfinite - 1 || self.dead > 0 {
            // A name whose value failed (already reported), a value made of one that is
            // reported inside, or a branch that a constant condition leaves unused.
            return v;
        }
        let text = self.text(e.span);
        let shown = if text.len() <= 40 && !text.contains('\n') {
            format!("`{text}`")
        } else {
            "this expression".to_string()
        };
        let what = if x.is_nan() {
            "NaN (not a number)".to_string()
        } else {
            format!("{x}")
        };
        let mut help = nonfinite_help(e, x);
        if scope != Scope::Const {
            help.push_str(" (this part is computed before the run, from numbers and params)");
        }
        self.report(
            err("pm::not-finite", format!("{shown} is {what}"))
                .at(e.span, "not a finite number")
                .help(help),
        );
        Val::Err
    }
}

/// Why an operation gives the non-finite `x`, and what to check.
fn nonfinite_help(e: &Expr, x: f64) -> String {
    match &e.kind {
        ExprKind::Call(c) if c.name.name == "log" => {
            "`log` of 0 is -inf and of a negative number NaN: check its argument".into()
        }
        ExprKind::Call(c) if c.name.name == "sqrt" => {
            "`sqrt` of a negative number is NaN: check its argument".into()
        }
        ExprKind::Call(c) if c.name.name == "pow" && x.is_nan() => {
            "a negative number to a fractional power is NaN".into()
        }
        ExprKind::Binary(ast::BinOp::Pow, ..) if x.is_nan() => {
            "a negative number to a fractional power is NaN".into()
        }
        _ if x.is_infinite() => {
            "the result is beyond the largest number (about 1.8e308), or a power of 0 with a negative exponent".into()
        }
        _ => "it has no value (as 0/0, inf - inf or 0 * inf): check the values it uses".into(),
    }
}
