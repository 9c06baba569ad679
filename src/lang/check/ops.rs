//! Operators: which kinds of values each combines, and the products that small whole powers
//! become.

use super::state::{Checker, Val, err};
use crate::ir::expr::{BinOp, Handle, UnOp};
use crate::lang::ast::{self, Expr, ExprKind};

impl Checker<'_> {
    pub(super) fn binary(&mut self, op: ast::BinOp, va: Val, vb: Val, a: &Expr, b: &Expr) -> Val {
        use ast::BinOp as A;
        if matches!(va, Val::Err) || matches!(vb, Val::Err) {
            return Val::Err;
        }
        let sym = op.symbol();
        // Points at the operand that does not fit (`left` or the right one), names the kind
        // of both, and says what would.
        let mismatch = |cx: &mut Self, left: bool, help: &str| {
            let (bad, bad_v, other, other_v) = if left {
                (a.span, va, b.span, vb)
            } else {
                (b.span, vb, a.span, va)
            };
            cx.report(
                err(
                    "pm::type-mismatch",
                    format!("`{sym}` cannot combine {} and {}", va.kind(), vb.kind()),
                )
                .at(bad, bad_v.kind())
                .also(other, other_v.kind())
                .help(help.to_string()),
            );
            Val::Err
        };
        let is_b = |v: Val| matches!(v, Val::B(_));
        let is_t = |v: Val| matches!(v, Val::T(_));
        let is_v = |v: Val| matches!(v, Val::V(..));
        let is_f = |v: Val| matches!(v, Val::F(_));
        // Booleans count as 0 and 1 in arithmetic, so `(cell.type == founder) * k` works.
        let num = |cx: &mut Self, v: Val| -> Option<Handle> {
            match v {
                Val::F(h) => Some(h),
                Val::B(h) => Some(cx.arena.unary(UnOp::BoolToF64, h)),
                _ => None,
            }
        };
        match op {
            A::Or | A::And => match (va, vb) {
                (Val::B(x), Val::B(y)) => {
                    let o = if op == A::Or { BinOp::Or } else { BinOp::And };
                    Val::B(self.arena.binary(o, x, y))
                }
                _ => mismatch(
                    self,
                    !is_b(va),
                    &format!(
                        "`{sym}` joins conditions; for a number, compare it, e.g. `c1 > 0.5 {sym} ...`"
                    ),
                ),
            },
            A::Eq | A::Ne => {
                let o = if op == A::Eq { BinOp::Eq } else { BinOp::Ne };
                match (va, vb) {
                    (Val::T(x), Val::T(y)) => Val::B(self.arena.binary(o, x, y)),
                    (Val::T(_), _) | (_, Val::T(_)) => mismatch(
                        self,
                        !is_t(va),
                        "a cell type compares only with another cell type, e.g. `cell.type == founder`",
                    ),
                    (Val::V(..), _) | (_, Val::V(..)) => mismatch(
                        self,
                        is_v(va),
                        "compare vector components or norms, e.g. `norm(v) == 0`",
                    ),
                    _ => {
                        let (x, y) = (num(self, va).unwrap(), num(self, vb).unwrap());
                        Val::B(self.arena.binary(o, x, y))
                    }
                }
            }
            A::Lt | A::Le | A::Gt | A::Ge => match (va, vb) {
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
                    mismatch(self, !is_f(va), &help)
                }
            },
            A::Add | A::Sub => {
                let o = if op == A::Add { BinOp::Add } else { BinOp::Sub };
                match (va, vb) {
                    (Val::V(x1, y1), Val::V(x2, y2)) => {
                        Val::V(self.arena.binary(o, x1, x2), self.arena.binary(o, y1, y2))
                    }
                    (Val::T(_), _) | (_, Val::T(_)) => mismatch(
                        self,
                        is_t(va),
                        "a cell type is a label, not a number; compare it, e.g. `(cell.type == founder) * k`",
                    ),
                    (Val::V(..), _) | (_, Val::V(..)) => mismatch(
                        self,
                        is_v(va),
                        "a vector adds only to a vector: take a component (`.x`, `.y`) or the length `norm(...)` of the vector",
                    ),
                    _ => {
                        let (x, y) = (num(self, va).unwrap(), num(self, vb).unwrap());
                        Val::F(self.arena.binary(o, x, y))
                    }
                }
            }
            A::Mul => match (va, vb) {
                (Val::T(_), _) | (_, Val::T(_)) => mismatch(
                    self,
                    is_t(va),
                    "a cell type is a label, not a number; compare it, e.g. `(cell.type == founder) * k`",
                ),
                (Val::V(..), Val::V(..)) => {
                    mismatch(self, false, "for the scalar product write `dot(u, v)`")
                }
                (Val::V(x, y), s) | (s, Val::V(x, y)) => {
                    let s = num(self, s).unwrap();
                    Val::V(
                        self.arena.binary(BinOp::Mul, s, x),
                        self.arena.binary(BinOp::Mul, s, y),
                    )
                }
                _ => {
                    let (x, y) = (num(self, va).unwrap(), num(self, vb).unwrap());
                    Val::F(self.arena.binary(BinOp::Mul, x, y))
                }
            },
            A::Div => {
                if is_t(va) {
                    return mismatch(
                        self,
                        true,
                        "a cell type is a label, not a number; compare it, e.g. `(cell.type == founder) * k`",
                    );
                }
                let d = match vb {
                    Val::F(_) | Val::B(_) => num(self, vb).unwrap(),
                    _ => {
                        return mismatch(
                            self,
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
                        let x = num(self, va).unwrap();
                        Val::F(self.arena.binary(BinOp::Div, x, d))
                    }
                }
            }
            A::Pow => {
                let (Some(x), Some(y)) = (num(self, va), num(self, vb)) else {
                    let left = num(self, va).is_none();
                    return mismatch(
                        self,
                        left,
                        "`^` raises a number to a number; for a vector's length write `norm(v)`",
                    );
                };
                Val::F(self.power(x, y))
            }
        }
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
