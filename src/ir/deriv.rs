//! Symbolic differentiation of IR expressions: the Jacobian of a cell system for its stiff
//! integrator and for `check`'s stiffness estimate. Derivatives are built in the same arena,
//! so they are hash-consed, folded and compiled like any other expression.
//!
//! The rules are the calculus ones; where a function has no derivative at a point (`abs` at
//! 0, `floor`, `min` and `max` at a tie, the arms of an `if`) the derivative of the branch
//! taken is used, which is what an integrator needs.

use super::expr::{Arena, BinOp, Handle, Input, Node, Ty, UnOp};
use std::collections::HashMap;

/// d `root` / d `var`, or `None` where it is zero whatever the inputs (the expression does not
/// read `var`). `root` must be a number, not a condition.
pub fn derivative(arena: &mut Arena, root: Handle, var: Input) -> Option<Handle> {
    debug_assert_eq!(arena.ty(root), Ty::F64);
    let mut d = Differentiator {
        var,
        memo: HashMap::new(),
    };
    d.of(arena, root)
}

/// d `root` / d `var`, as an expression (the constant 0 where it is zero).
pub fn derivative_or_zero(arena: &mut Arena, root: Handle, var: Input) -> Handle {
    derivative(arena, root, var).unwrap_or_else(|| arena.constant(0.0))
}

struct Differentiator {
    var: Input,
    memo: HashMap<Handle, Option<Handle>>,
}

/// `a + b` where either may be structurally zero.
fn add(arena: &mut Arena, a: Option<Handle>, b: Option<Handle>) -> Option<Handle> {
    match (a, b) {
        (Some(a), Some(b)) => Some(arena.binary(BinOp::Add, a, b)),
        (a, None) => a,
        (None, b) => b,
    }
}

fn mul(arena: &mut Arena, a: Handle, b: Option<Handle>) -> Option<Handle> {
    b.map(|b| arena.binary(BinOp::Mul, a, b))
}

fn neg(arena: &mut Arena, a: Option<Handle>) -> Option<Handle> {
    a.map(|a| arena.unary(UnOp::Neg, a))
}

impl Differentiator {
    fn of(&mut self, arena: &mut Arena, h: Handle) -> Option<Handle> {
        if let Some(&d) = self.memo.get(&h) {
            return d;
        }
        // Operands first, without recursion: an expression may be thousands of nodes deep.
        let mut stack = vec![h];
        while let Some(&top) = stack.last() {
            let pending: Vec<Handle> = arena
                .operands(top)
                .into_iter()
                .filter(|o| arena.ty(*o) == Ty::F64 && !self.memo.contains_key(o))
                .collect();
            if pending.is_empty() {
                stack.pop();
                if !self.memo.contains_key(&top) {
                    let d = self.node(arena, top);
                    self.memo.insert(top, d);
                }
            } else {
                stack.extend(pending);
            }
        }
        self.memo[&h]
    }

    /// The derivative of one node whose operands' derivatives are known.
    fn node(&mut self, arena: &mut Arena, h: Handle) -> Option<Handle> {
        let d = |s: &Self, x: Handle| s.memo[&x];
        match arena.node(h) {
            Node::Const(_) | Node::Bool(_) => None,
            Node::Input(i) => (i == self.var).then(|| arena.constant(1.0)),
            Node::Unary(op, a) => {
                if arena.ty(a) != Ty::F64 {
                    return None;
                }
                let da = d(self, a)?;
                let factor = match op {
                    UnOp::Neg => return Some(arena.unary(UnOp::Neg, da)),
                    UnOp::Abs => {
                        let zero = arena.constant(0.0);
                        let negative = arena.binary(BinOp::Lt, a, zero);
                        let minus = arena.unary(UnOp::Neg, da);
                        return Some(arena.select(negative, minus, da));
                    }
                    UnOp::Floor | UnOp::Not | UnOp::BoolToF64 => return None,
                    UnOp::Sqrt => {
                        // 1 / (2 sqrt(a))
                        let two = arena.constant(2.0);
                        let twice = arena.binary(BinOp::Mul, two, h);
                        let one = arena.constant(1.0);
                        arena.binary(BinOp::Div, one, twice)
                    }
                    UnOp::Exp => h,
                    UnOp::Log => {
                        let one = arena.constant(1.0);
                        arena.binary(BinOp::Div, one, a)
                    }
                    UnOp::Sin => arena.unary(UnOp::Cos, a),
                    UnOp::Cos => {
                        let s = arena.unary(UnOp::Sin, a);
                        arena.unary(UnOp::Neg, s)
                    }
                    UnOp::Tanh => {
                        let one = arena.constant(1.0);
                        let sq = arena.binary(BinOp::Mul, h, h);
                        arena.binary(BinOp::Sub, one, sq)
                    }
                };
                Some(arena.binary(BinOp::Mul, factor, da))
            }
            Node::Binary(op, a, b) => {
                if op.result() != Ty::F64 {
                    return None;
                }
                let (da, db) = (d(self, a), d(self, b));
                match op {
                    BinOp::Add => add(arena, da, db),
                    BinOp::Sub => {
                        let nb = neg(arena, db);
                        add(arena, da, nb)
                    }
                    BinOp::Mul => {
                        let left = mul(arena, b, da);
                        let right = mul(arena, a, db);
                        add(arena, left, right)
                    }
                    BinOp::Div => {
                        // a'/b - (a/b) b'/b
                        let left = da.map(|da| arena.binary(BinOp::Div, da, b));
                        let right = db.map(|db| {
                            let q = arena.binary(BinOp::Div, db, b);
                            let r = arena.binary(BinOp::Mul, h, q);
                            arena.unary(UnOp::Neg, r)
                        });
                        add(arena, left, right)
                    }
                    BinOp::Pow => power(arena, h, a, b, da, db),
                    BinOp::Min | BinOp::Max => {
                        if da.is_none() && db.is_none() {
                            return None;
                        }
                        let cmp = if op == BinOp::Min {
                            BinOp::Lt
                        } else {
                            BinOp::Gt
                        };
                        let first = arena.binary(cmp, a, b);
                        let zero = arena.constant(0.0);
                        let (da, db) = (da.unwrap_or(zero), db.unwrap_or(zero));
                        Some(arena.select(first, da, db))
                    }
                    _ => unreachable!("comparisons are conditions"),
                }
            }
            Node::Select(c, a, b) => {
                let (da, db) = (d(self, a), d(self, b));
                if da.is_none() && db.is_none() {
                    return None;
                }
                let zero = arena.constant(0.0);
                let (da, db) = (da.unwrap_or(zero), db.unwrap_or(zero));
                Some(arena.select(c, da, db))
            }
            Node::Hill(x, k, n) => {
                // x^n / (k^n + x^n), differentiated as written.
                let u = arena.binary(BinOp::Pow, x, n);
                let w = arena.binary(BinOp::Pow, k, n);
                let (dx, dk, dn) = (d(self, x), d(self, k), d(self, n));
                let du = power(arena, u, x, n, dx, dn);
                let dw = power(arena, w, k, n, dk, dn);
                // (u' w - u w') / (w + u)^2
                let left = mul(arena, w, du);
                let right = mul(arena, u, dw);
                let right = neg(arena, right);
                let top = add(arena, left, right)?;
                let sum = arena.binary(BinOp::Add, w, u);
                let sq = arena.binary(BinOp::Mul, sum, sum);
                Some(arena.binary(BinOp::Div, top, sq))
            }
        }
    }
}

/// d (a^b) where `h` is the node a^b: b a^(b-1) a' + a^b ln(a) b'.
fn power(
    arena: &mut Arena,
    h: Handle,
    a: Handle,
    b: Handle,
    da: Option<Handle>,
    db: Option<Handle>,
) -> Option<Handle> {
    let base = da.map(|da| {
        let one = arena.constant(1.0);
        let b1 = arena.binary(BinOp::Sub, b, one);
        let p = arena.binary(BinOp::Pow, a, b1);
        let f = arena.binary(BinOp::Mul, b, p);
        arena.binary(BinOp::Mul, f, da)
    });
    let exponent = db.map(|db| {
        let ln = arena.unary(UnOp::Log, a);
        let f = arena.binary(BinOp::Mul, h, ln);
        arena.binary(BinOp::Mul, f, db)
    });
    add(arena, base, exponent)
}
