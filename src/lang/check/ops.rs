//! Operators: which kinds of values each combines, and the products that small whole powers
//! become.

use super::state::{Checker, Val, err};
use crate::ir::expr::{BinOp, Handle, UnOp};
// `A::Add` is the operator as written, `BinOp::Add` the arena's.
use crate::lang::ast::{self, BinOp as A, Expr, ExprKind};

/// A binary operator and its two operands, lowered, with the expressions they came from.
#[derive(Clone, Copy)]
struct Operands<'e> {
    op: ast::BinOp,
    va: Val,
    vb: Val,
    a: &'e Expr,
    b: &'e Expr,
}

fn is_b(v: Val) -> bool {
    matches!(v, Val::B(_))
}

fn is_t(v: Val) -> bool {
    matches!(v, Val::T(_))
}

fn is_v(v: Val) -> bool {
    matches!(v, Val::V(..))
}

fn is_f(v: Val) -> bool {
    matches!(v, Val::F(_))
}

impl Checker<'_> {
    pub(super) fn binary(&mut self, op: ast::BinOp, va: Val, vb: Val, a: &Expr, b: &Expr) -> Val {
        if matches!(va, Val::Err) || matches!(vb, Val::Err) {
            return Val::Err;
        }
        let operands = Operands { op, va, vb, a, b };
        match op {
            A::Or | A::And => self.logic(operands),
            A::Eq | A::Ne => self.equality(operands),
            A::Lt | A::Le | A::Gt | A::Ge => self.ordering(operands),
            A::Add | A::Sub => self.sum(operands),
            A::Mul => self.product(operands),
            A::Div => self.quotient(operands),
            A::Pow => self.raise(operands),
        }
    }

    /// Points at the operand that does not fit (`left` or the right one), names the kind of
    /// both, and says what would.
    fn mismatch(&mut self, operands: Operands, left: bool, help: &str) -> Val {
        let Operands { op, va, vb, a, b } = operands;
        let sym = op.symbol();
        let (bad, bad_v, other, other_v) = if left {
            (a.span, va, b.span, vb)
        } else {
            (b.span, vb, a.span, va)
        };
        self.report(
            err(
                "pm::type-mismatch",
                format!("`{sym}` cannot combine {} and {}", va.kind(), vb.kind()),
            )
            .at(bad, bad_v.kind())
            .also(other, other_v.kind())
            .help(help.to_string()),
        );
        Val::Err
    }

    /// A number or a condition as a number: booleans count as 0 and 1 in arithmetic, so
    /// `(cell.type == founder) * k` works.
    fn num(&mut self, v: Val) -> Option<Handle> {
        match v {
            Val::F(h) => Some(h),
            Val::B(h) => Some(self.arena.unary(UnOp::BoolToF64, h)),
            _ => None,
        }
    }

    /// `||` and `&&` join conditions.
    fn logic(&mut self, operands: Operands) -> Val {
        let Operands { op, va, vb, .. } = operands;
        let sym = op.symbol();
        match (va, vb) {
            (Val::B(x), Val::B(y)) => {
                let o = if op == A::Or { BinOp::Or } else { BinOp::And };
                Val::B(self.arena.binary(o, x, y))
            }
            _ => self.mismatch(
                operands,
                !is_b(va),
                &format!(
                    "`{sym}` joins conditions; for a number, compare it, e.g. `c1 > 0.5 {sym} ...`"
                ),
            ),
        }
    }

    /// `==` and `!=`: two cell types, or two numbers (a condition counts as 0 or 1).
    fn equality(&mut self, operands: Operands) -> Val {
        let Operands { op, va, vb, .. } = operands;
        let o = if op == A::Eq { BinOp::Eq } else { BinOp::Ne };
        match (va, vb) {
            (Val::T(x), Val::T(y)) => Val::B(self.arena.binary(o, x, y)),
            (Val::T(_), _) | (_, Val::T(_)) => self.mismatch(
                operands,
                !is_t(va),
                "a cell type compares only with another cell type, e.g. `cell.type == founder`",
            ),
            (Val::V(..), _) | (_, Val::V(..)) => self.mismatch(
                operands,
                is_v(va),
                "compare vector components or norms, e.g. `norm(v) == 0`",
            ),
            _ => {
                let (x, y) = (self.num(va).unwrap(), self.num(vb).unwrap());
                Val::B(self.arena.binary(o, x, y))
            }
        }
    }

    /// `<`, `<=`, `>`, `>=` order two numbers.
    fn ordering(&mut self, operands: Operands) -> Val {
        let Operands { op, va, vb, .. } = operands;
        let sym = op.symbol();
        match (va, vb) {
            (Val::F(x), Val::F(y)) => {
                let o = match op {
                    A::Lt => BinOp::Lt,
                    A::Le => BinOp::Le,
                    A::Gt => BinOp::Gt,
                    _ => BinOp::Ge,
                };
                Val::B(self.arena.binary(o, x, y))
            }
            _ => {
                let help = if is_v(va) || is_v(vb) {
                    "ordering comparisons need two numbers: compare a component or the length, e.g. `norm(v) < 1`".to_string()
                } else if is_t(va) || is_t(vb) {
                    "cell types have no order: compare them with `==` or `!=`".to_string()
                } else {
                    format!(
                        "`{sym}` orders two numbers, and true and false have no order (a condition counts as 1 or 0 only in arithmetic, `==` and `!=`): compare the numbers themselves, or join conditions with `&&` or `||`"
                    )
                };
                self.mismatch(operands, !is_f(va), &help)
            }
        }
    }

    /// `+` and `-`: two vectors, or two numbers.
    fn sum(&mut self, operands: Operands) -> Val {
        let Operands { op, va, vb, .. } = operands;
        let o = if op == A::Add { BinOp::Add } else { BinOp::Sub };
        match (va, vb) {
            (Val::V(x1, y1), Val::V(x2, y2)) => {
                Val::V(self.arena.binary(o, x1, x2), self.arena.binary(o, y1, y2))
            }
            (Val::T(_), _) | (_, Val::T(_)) => self.mismatch(
                operands,
                is_t(va),
                "a cell type is a label, not a number; compare it, e.g. `(cell.type == founder) * k`",
            ),
            (Val::V(..), _) | (_, Val::V(..)) => self.mismatch(
                operands,
                is_v(va),
                "a vector adds only to a vector: take a component (`.x`, `.y`) or the length `norm(...)` of the vector",
            ),
            _ => {
                let (x, y) = (self.num(va).unwrap(), self.num(vb).unwrap());
                Val::F(self.arena.binary(o, x, y))
            }
        }
    }

    /// `*`: two numbers, or a vector scaled by a number.
    fn product(&mut self, operands: Operands) -> Val {
        let Operands { va, vb, .. } = operands;
        match (va, vb) {
            (Val::T(_), _) | (_, Val::T(_)) => self.mismatch(
                operands,
                is_t(va),
                "a cell type is a label, not a number; compare it, e.g. `(cell.type == founder) * k`",
            ),
            (Val::V(..), Val::V(..)) => {
                self.mismatch(operands, false, "for the scalar product write `dot(u, v)`")
            }
            (Val::V(x, y), s) | (s, Val::V(x, y)) => {
                let s = self.num(s).unwrap();
                Val::V(
                    self.arena.binary(BinOp::Mul, s, x),
                    self.arena.binary(BinOp::Mul, s, y),
                )
            }
            _ => {
                let (x, y) = (self.num(va).unwrap(), self.num(vb).unwrap());
                Val::F(self.arena.binary(BinOp::Mul, x, y))
            }
        }
    }

    /// `/`: by a number, never by a constant zero.
    fn quotient(&mut self, operands: Operands) -> Val {
        let Operands { va, vb, b, .. } = operands;
        if is_t(va) {
            return self.mismatch(
                operands,
                true,
                "a cell type is a label, not a number; compare it, e.g. `(cell.type == founder) * k`",
            );
        }
        let d = match vb {
            Val::F(_) | Val::B(_) => self.num(vb).unwrap(),
            _ => {
                return self.mismatch(
                    operands,
                    false,
                    "divide by a number; for a vector take a component or `norm(...)`",
                );
            }
        };
        if self.arena.as_const(d) == Some(0.0) && self.dead == 0 {
            let help = if matches!(b.kind, ExprKind::Number(_)) {
                "divide by a number other than 0, or remove the division".to_string()
            } else if let ExprKind::Name(id) = &b.kind {
                format!(
                    "the param `{}` is 0: divide by a param that is not",
                    id.name
                )
            } else {
                let text = self.text(b.span);
                format!("`{text}` is 0 with the values of the params it uses; check them")
            };
            self.report(
                err("pm::division-by-zero", "division by zero")
                    .at(b.span, "this is zero")
                    .help(help),
            );
            return Val::Err;
        }
        match va {
            Val::V(x, y) => Val::V(
                self.arena.binary(BinOp::Div, x, d),
                self.arena.binary(BinOp::Div, y, d),
            ),
            _ => {
                let x = self.num(va).unwrap();
                Val::F(self.arena.binary(BinOp::Div, x, d))
            }
        }
    }

    /// `^`: a number to a number.
    fn raise(&mut self, operands: Operands) -> Val {
        let Operands { va, vb, .. } = operands;
        let (Some(x), Some(y)) = (self.num(va), self.num(vb)) else {
            let left = self.num(va).is_none();
            return self.mismatch(
                operands,
                left,
                "`^` raises a number to a number; for a vector's length write `norm(v)`",
            );
        };
        Val::F(self.power(x, y))
    }

    /// `hill(x, K, n)` = x^n / (K^n + x^n); with a small whole constant n the powers are
    /// products, as for `^`.
    pub(super) fn hill(&mut self, x: Handle, k: Handle, n: Handle) -> Handle {
        match self.arena.as_const(n) {
            Some(v) if v.fract() == 0.0 && v.abs() <= 4.0 => {
                let xn = self.power(x, n);
                let kn = self.power(k, n);
                let den = self.arena.binary(BinOp::Add, kn, xn);
                self.arena.binary(BinOp::Div, xn, den)
            }
            _ => self.arena.hill(x, k, n),
        }
    }

    /// `x ^ n`: small whole exponents become products (exact, and as cheap as it gets).
    pub(super) fn power(&mut self, x: Handle, y: Handle) -> Handle {
        let a = &mut self.arena;
        match a.as_const(y) {
            Some(n) if n.fract() == 0.0 && n.abs() <= 4.0 => {
                let k = n.abs() as u32;
                let p = match k {
                    0 => return a.constant(1.0),
                    1 => x,
                    2 => a.binary(BinOp::Mul, x, x),
                    3 => {
                        let sq = a.binary(BinOp::Mul, x, x);
                        a.binary(BinOp::Mul, sq, x)
                    }
                    _ => {
                        let sq = a.binary(BinOp::Mul, x, x);
                        a.binary(BinOp::Mul, sq, sq)
                    }
                };
                if n < 0.0 {
                    let one = a.constant(1.0);
                    a.binary(BinOp::Div, one, p)
                } else {
                    p
                }
            }
            _ => a.binary(BinOp::Pow, x, y),
        }
    }
}
