//! Lowering expressions to the arena: the forms of the language and what each gives.

use super::state::{Checker, Scope, Val, err};
use crate::ir::expr::{CellRef, Handle, UnOp};
use crate::lang::ast::{self, Expr, ExprKind, Ident, Span};

impl Checker<'_> {
    pub(super) fn scalar(&mut self, e: &Expr, scope: Scope) -> Handle {
        let v = self.lower(e, scope);
        match v {
            Val::F(h) => h,
            Val::B(h) => self.arena.unary(UnOp::BoolToF64, h),
            Val::Err => self.arena.constant(0.0),
            v => {
                let hint = match v {
                    Val::V(..) => "take a component (`.x`, `.y`), `norm(v)` or `dot(u, v)`",
                    _ => "compare cell types with `==`, e.g. `cell.type == founder`",
                };
                self.report(
                    err(
                        "pm::type-mismatch",
                        format!("expected a number, but this is {}", v.kind()),
                    )
                    .at(e.span, v.kind())
                    .help(hint),
                );
                self.arena.constant(0.0)
            }
        }
    }

    pub(super) fn condition(&mut self, e: &Expr, scope: Scope) -> Handle {
        let example = match scope {
            Scope::Global => "write a comparison, e.g. `cell_count > 50` or `t > 2`",
            _ => "write a comparison, e.g. `c1 < 0.01`",
        };
        match self.lower(e, scope) {
            Val::B(h) => h,
            Val::Err => self.arena.boolean(false),
            v => {
                self.report(
                    err(
                        "pm::type-mismatch",
                        format!("expected a condition, but this is {}", v.kind()),
                    )
                    .at(e.span, v.kind())
                    .help(example),
                );
                self.arena.boolean(false)
            }
        }
    }

    pub(super) fn to_f64(&mut self, v: Val, _span: Span) -> Handle {
        match v {
            Val::F(h) => h,
            Val::B(h) => self.arena.unary(UnOp::BoolToF64, h),
            _ => self.arena.constant(0.0),
        }
    }

    /// Lowers an expression, and reports a constant that folding made infinite or NaN from
    /// finite values, at the innermost operation the model wrote that did it (`log(0)`), once.
    pub(super) fn lower(&mut self, e: &Expr, scope: Scope) -> Val {
        let seen = self.nonfinite;
        let v = self.lower_node(e, scope);
        self.nonfinite_folded(e, scope, seen, v)
    }

    /// Lowers `e`; when `dead`, as a part that a constant condition leaves unused, where a
    /// non-finite constant or a division by zero is no mistake (`if P > 0 { 1 / P } else { 0 }`).
    pub(super) fn lower_maybe_dead(&mut self, e: &Expr, scope: Scope, dead: bool) -> Val {
        if !dead {
            return self.lower(e, scope);
        }
        let seen = self.nonfinite;
        self.dead += 1;
        let v = self.lower(e, scope);
        self.dead -= 1;
        self.nonfinite = seen;
        v
    }

    fn lower_node(&mut self, e: &Expr, scope: Scope) -> Val {
        match &e.kind {
            ExprKind::Number(v) => {
                if !v.is_finite() {
                    self.report(
                        err("pm::not-finite", "this number is too large")
                            .at(e.span, "overflows")
                            .help("the largest number is about 1.8e308"),
                    );
                    return Val::Err;
                }
                Val::F(self.arena.constant(*v))
            }
            ExprKind::Name(id) => self.name(id, scope),
            ExprKind::Member(base, field) => self.member(base, field, scope),
            ExprKind::Unary(op, a) => self.unary(op, a, scope),
            ExprKind::Binary(op, a, b) => {
                let va = self.lower(a, scope);
                // `false && b`, `true || b`: the constant decides, and `b` does not matter.
                let decided = match (op, va) {
                    (ast::BinOp::And, Val::B(h)) => self.arena.as_bool(h) == Some(false),
                    (ast::BinOp::Or, Val::B(h)) => self.arena.as_bool(h) == Some(true),
                    _ => false,
                };
                let vb = self.lower_maybe_dead(b, scope, decided);
                self.binary(*op, va, vb, a, b)
            }
            ExprKind::If(c, a, b) => self.if_else(c, a, b, scope),
            ExprKind::Call(call) => self.call(call, scope),
        }
    }

    /// `base.field`: a cell's attribute (`cell.area`, `a.type`) or a vector's component.
    fn member(&mut self, base: &Expr, field: &Ident, scope: Scope) -> Val {
        if let ExprKind::Name(id) = &base.kind {
            let who = match id.name.as_str() {
                "cell" => Some(CellRef::This),
                "a" if scope == Scope::Pair || !self.names.contains_key("a") => Some(CellRef::A),
                "b" if scope == Scope::Pair || !self.names.contains_key("b") => Some(CellRef::B),
                _ => None,
            };
            if let Some(who) = who {
                let ok = match who {
                    CellRef::This => matches!(
                        scope,
                        Scope::Node | Scope::Initial | Scope::CellAttrs | Scope::Cell
                    ),
                    _ => scope == Scope::Pair,
                };
                if !ok {
                    let hint = match (who, scope) {
                        (CellRef::This, Scope::Pair) => {
                            "contact rules see the two cells as `a` and `b`"
                        }
                        (_, Scope::Cell) => "cell rules see their cell as `cell`",
                        _ => {
                            "cell attributes are read in reactions, cell coefficients, rules and contact rules"
                        }
                    };
                    return self.scope_error(base.span, &format!("`{}`", id.name), scope, hint);
                }
                return self.cell_attr(who, field, scope);
            }
        }
        match (self.lower(base, scope), field.name.as_str()) {
            (Val::Err, _) => Val::Err,
            (Val::V(x, _), "x") => Val::F(x),
            (Val::V(_, y), "y") => Val::F(y),
            (Val::V(..), f) => {
                self.report(
                    err(
                        "pm::unknown-name",
                        format!("vectors have no component `{f}`"),
                    )
                    .at(field.span, "unknown component")
                    .help("the components are `.x` and `.y`"),
                );
                Val::Err
            }
            (v, f) => {
                self.report(
                    err(
                        "pm::type-mismatch",
                        format!("`.{f}` needs a vector or a cell, but this is {}", v.kind()),
                    )
                    .at(base.span, v.kind()),
                );
                Val::Err
            }
        }
    }

    /// `-a` and `!a`.
    fn unary(&mut self, op: &ast::UnOp, a: &Expr, scope: Scope) -> Val {
        let v = self.lower(a, scope);
        match (op, v) {
            (_, Val::Err) => Val::Err,
            (ast::UnOp::Neg, Val::F(h)) => Val::F(self.arena.unary(UnOp::Neg, h)),
            (ast::UnOp::Neg, Val::B(h)) => {
                let f = self.arena.unary(UnOp::BoolToF64, h);
                Val::F(self.arena.unary(UnOp::Neg, f))
            }
            (ast::UnOp::Neg, Val::V(x, y)) => Val::V(
                self.arena.unary(UnOp::Neg, x),
                self.arena.unary(UnOp::Neg, y),
            ),
            (ast::UnOp::Not, Val::B(h)) => Val::B(self.arena.unary(UnOp::Not, h)),
            (ast::UnOp::Not, v) => {
                self.report(
                    err(
                        "pm::type-mismatch",
                        format!("`!` needs a condition, but this is {}", v.kind()),
                    )
                    .at(a.span, v.kind())
                    .help(format!(
                        "for a number, compare it: `{} == 0`",
                        self.text(a.span)
                    )),
                );
                Val::Err
            }
            (ast::UnOp::Neg, v) => {
                self.report(
                    err("pm::type-mismatch", format!("cannot negate {}", v.kind()))
                        .at(a.span, v.kind()),
                );
                Val::Err
            }
        }
    }

    /// `if c { a } else { b }`: both branches of one kind; a constant condition leaves one
    /// unused.
    fn if_else(&mut self, c: &Expr, a: &Expr, b: &Expr, scope: Scope) -> Val {
        let vc = self.lower(c, scope);
        // A constant condition leaves one branch unused.
        let chosen = match vc {
            Val::B(h) => self.arena.as_bool(h),
            _ => None,
        };
        let va = self.lower_maybe_dead(a, scope, chosen == Some(false));
        let vb = self.lower_maybe_dead(b, scope, chosen == Some(true));
        let cond = match vc {
            Val::B(h) => h,
            Val::Err => return Val::Err,
            v => {
                self.report(
                    err(
                        "pm::type-mismatch",
                        format!(
                            "the condition of `if` must be true or false, but this is {}",
                            v.kind()
                        ),
                    )
                    .at(c.span, v.kind())
                    .help("write a comparison, e.g. `if c1 > 0.5 { ... }`"),
                );
                return Val::Err;
            }
        };
        match (va, vb) {
            (Val::Err, _) | (_, Val::Err) => Val::Err,
            (Val::F(x), Val::F(y)) => Val::F(self.arena.select(cond, x, y)),
            (Val::B(x), Val::B(y)) => Val::B(self.arena.select(cond, x, y)),
            (Val::F(_) | Val::B(_), Val::F(_) | Val::B(_)) => {
                let x = self.to_f64(va, a.span);
                let y = self.to_f64(vb, b.span);
                Val::F(self.arena.select(cond, x, y))
            }
            (Val::T(x), Val::T(y)) => Val::T(self.arena.select(cond, x, y)),
            (Val::V(x1, y1), Val::V(x2, y2)) => Val::V(
                self.arena.select(cond, x1, x2),
                self.arena.select(cond, y1, y2),
            ),
            (va, vb) => {
                self.report(
                    err(
                        "pm::type-mismatch",
                        format!(
                            "the branches of `if` differ: {} and {}",
                            va.kind(),
                            vb.kind()
                        ),
                    )
                    .at(b.span, vb.kind())
                    .also(a.span, va.kind())
                    .help("both branches must give the same kind of value"),
                );
                Val::Err
            }
        }
    }
}
