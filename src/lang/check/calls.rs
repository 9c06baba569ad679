//! Calls of the built-in functions: their arities, argument kinds and scopes.

use super::names::FUNCTIONS;
use super::state::{Checker, Scope, Val, err, suggest};
use crate::ir::expr::{Arena, BinOp, CellAttr, CellRef, Handle, Input, UnOp};
use crate::lang::ast::{self, ExprKind};

impl Checker<'_> {
    pub(super) fn call(&mut self, call: &ast::Call, scope: Scope) -> Val {
        let f = call.name.name.as_str();
        if let Some(a) = call.args.iter().find(|a| a.name.is_some())
            && FUNCTIONS.contains(&f)
        {
            self.report(
                err(
                    "pm::unknown-argument",
                    format!("`{f}` takes its arguments by position"),
                )
                .at(a.span, "named argument")
                .help(format!("write `{f}(...)` without names")),
            );
            return Val::Err;
        }
        let Some((lo, hi)) = self.arity(call) else {
            return Val::Err;
        };
        let n = call.args.len();
        if n < lo || n > hi {
            let want = if lo == hi {
                format!("{lo}")
            } else {
                format!("at least {lo}")
            };
            self.report(
                err(
                    "pm::wrong-arity",
                    format!(
                        "`{f}` takes {want} argument{}, but {n} {} given",
                        if lo == 1 && hi == 1 { "" } else { "s" },
                        if n == 1 { "is" } else { "are" }
                    ),
                )
                .at(call.span, "here")
                .help(signature(f)),
            );
            return Val::Err;
        }
        if f == "grad" {
            return self.grad(call, scope);
        }
        let Some((vals, hs)) = self.call_operands(call, scope) else {
            return Val::Err;
        };
        self.apply(f, &vals, &hs)
    }

    /// The least and most arguments of a function; `None` (reported) for a name that is not
    /// one, or that is a distribution or a boundary condition, out of place.
    fn arity(&mut self, call: &ast::Call) -> Option<(usize, usize)> {
        let f = call.name.name.as_str();
        let arity = |n: usize| -> (usize, usize) { (n, n) };
        let (lo, hi) = match f {
            "exp" | "log" | "sqrt" | "sin" | "cos" | "tanh" | "abs" | "floor" | "norm" | "grad" => {
                arity(1)
            }
            "pow" | "dot" | "vec" => arity(2),
            "min" | "max" => (2, usize::MAX),
            "hill" => arity(3),
            "lognormal" | "normal" | "uniform" | "constant" => {
                self.report(
                    err("pm::misplaced", format!("`{f}(...)` is a distribution, drawn once per cell"))
                        .at(call.span, "not an expression")
                        .help(format!("sample it with `~`, e.g. `growth_rate ~ {f}(...)` in `cells` or `inside ~ {f}(...)` in a coefficient")),
                );
                return None;
            }
            "dirichlet" | "neumann" | "zero_flux" => {
                self.report(
                    err(
                        "pm::misplaced",
                        format!("`{f}(...)` is a boundary condition"),
                    )
                    .at(call.span, "not an expression")
                    .help(format!(
                        "write it as `boundary west = {f}(...)` in a species"
                    )),
                );
                return None;
            }
            _ => {
                let d = err("pm::unknown-function", format!("unknown function `{f}`"))
                    .at(call.name.span, "not a function")
                    .help_opt(suggest(f, FUNCTIONS, "the functions are"));
                self.report(d);
                return None;
            }
        };
        Some((lo, hi))
    }

    /// `grad(species)`: the cell-averaged gradient, in a cell rule.
    fn grad(&mut self, call: &ast::Call, scope: Scope) -> Val {
        let arg = &call.args[0].value;
        let ExprKind::Name(id) = &arg.kind else {
            self.report(
                err("pm::type-mismatch", "`grad` takes the name of a species")
                    .at(arg.span, "not a species name")
                    .help("e.g. `grad(c1)`"),
            );
            return Val::Err;
        };
        let Some(i) = self.species_names.iter().position(|s| *s == id.name) else {
            if self.shadowed.contains(&id.name) {
                return Val::Err;
            }
            let refs: Vec<&str> = self.species_names.iter().map(String::as_str).collect();
            let d = err(
                "pm::unknown-name",
                format!("`grad` needs a species, and `{}` is not one", id.name),
            )
            .at(id.span, "not a species")
            .help_opt(suggest(&id.name, &refs, "the species are"));
            self.report(d);
            return Val::Err;
        };
        if scope != Scope::Cell {
            let hint = if scope == Scope::Node {
                "reactions see the concentration at each grid node; gradients are cell averages, read in `rules`"
            } else {
                "gradients are cell averages, read in `rules`"
            };
            return self.scope_error(
                call.span,
                &format!("the cell-averaged gradient `grad({})`", id.name),
                scope,
                hint,
            );
        }
        let x = self
            .arena
            .input(Input::Cell(CellRef::This, CellAttr::GradX(i as u32)));
        let y = self
            .arena
            .input(Input::Cell(CellRef::This, CellAttr::GradY(i as u32)));
        Val::V(x, y)
    }

    /// The lowered arguments, and those that are numbers as handles: numbers for most
    /// functions, vectors for `norm` and `dot`.
    fn call_operands(&mut self, call: &ast::Call, scope: Scope) -> Option<(Vec<Val>, Vec<Handle>)> {
        let f = call.name.name.as_str();
        let vals: Vec<Val> = call
            .args
            .iter()
            .map(|a| self.lower(&a.value, scope))
            .collect();
        if vals.iter().any(|v| matches!(v, Val::Err)) {
            return None;
        }
        let vectors = matches!(f, "norm" | "dot");
        let mut hs = Vec::new();
        for (v, arg) in vals.iter().zip(&call.args) {
            match (vectors, v) {
                (true, Val::V(..)) => {}
                (false, Val::F(h)) => hs.push(*h),
                (false, Val::B(h)) => hs.push(self.arena.unary(UnOp::BoolToF64, *h)),
                (want_vec, v) => {
                    self.report(
                        err(
                            "pm::type-mismatch",
                            format!(
                                "`{f}` expects {}, but this is {}",
                                if want_vec { "a vector" } else { "a number" },
                                v.kind()
                            ),
                        )
                        .at(arg.value.span, v.kind())
                        .help(signature(f)),
                    );
                    return None;
                }
            }
        }
        Some((vals, hs))
    }

    /// Applies the function `f` to its checked arguments.
    fn apply(&mut self, f: &str, vals: &[Val], hs: &[Handle]) -> Val {
        let a = &mut self.arena;
        let un = |a: &mut Arena, op| Val::F(a.unary(op, hs[0]));
        match f {
            "exp" => un(a, UnOp::Exp),
            "log" => un(a, UnOp::Log),
            "sqrt" => un(a, UnOp::Sqrt),
            "sin" => un(a, UnOp::Sin),
            "cos" => un(a, UnOp::Cos),
            "tanh" => un(a, UnOp::Tanh),
            "abs" => un(a, UnOp::Abs),
            "floor" => un(a, UnOp::Floor),
            "pow" => Val::F(self.power(hs[0], hs[1])),
            "min" | "max" => {
                let op = if f == "min" { BinOp::Min } else { BinOp::Max };
                let mut acc = hs[0];
                for &h in &hs[1..] {
                    acc = a.binary(op, acc, h);
                }
                Val::F(acc)
            }
            "hill" => Val::F(self.hill(hs[0], hs[1], hs[2])),
            "vec" => Val::V(hs[0], hs[1]),
            "norm" => {
                let Val::V(x, y) = vals[0] else {
                    unreachable!()
                };
                let xx = a.binary(BinOp::Mul, x, x);
                let yy = a.binary(BinOp::Mul, y, y);
                let s = a.binary(BinOp::Add, xx, yy);
                Val::F(a.unary(UnOp::Sqrt, s))
            }
            "dot" => {
                let (Val::V(x1, y1), Val::V(x2, y2)) = (vals[0], vals[1]) else {
                    unreachable!()
                };
                let xx = a.binary(BinOp::Mul, x1, x2);
                let yy = a.binary(BinOp::Mul, y1, y2);
                Val::F(a.binary(BinOp::Add, xx, yy))
            }
            _ => Val::Err,
        }
    }
}

fn signature(f: &str) -> String {
    match f {
        "pow" => "`pow(base, exponent)` takes two numbers".into(),
        "min" | "max" => format!("`{f}(a, b, ...)` takes two or more numbers"),
        "hill" => "`hill(x, K, n)` = x^n / (K^n + x^n) takes three numbers".into(),
        "norm" => "`norm(v)` takes one vector".into(),
        "dot" => "`dot(u, v)` takes two vectors".into(),
        "vec" => "`vec(x, y)` takes two numbers".into(),
        "grad" => "`grad(species)` takes a species name, in a cell rule".into(),
        _ => format!("`{f}(x)` takes one number"),
    }
}
