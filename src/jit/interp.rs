//! The reference interpreter of the IR. It evaluates nodes in arena order with the arithmetic
//! of [`crate::ir::ops`], so its results are the definition that compiled kernels must match
//! bit for bit.

use crate::ir::expr::{Arena, Handle, Input, Node, Ty, UnOp};

/// A value of the IR: a number or a condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    F64(f64),
    Bool(bool),
}

impl Value {
    pub fn f64(self) -> f64 {
        match self {
            Value::F64(v) => v,
            Value::Bool(b) => f64::from(u8::from(b)),
        }
    }
    pub fn bool(self) -> bool {
        match self {
            Value::Bool(b) => b,
            Value::F64(v) => v != 0.0,
        }
    }
    /// Bitwise equality (NaN equals NaN, -0 differs from +0).
    pub fn same_bits(self, other: Value) -> bool {
        match (self, other) {
            (Value::F64(a), Value::F64(b)) => {
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
            }
            (Value::Bool(a), Value::Bool(b)) => a == b,
            _ => false,
        }
    }
}

/// Where a kernel's inputs come from. Booleans (`inside`) are read as 0 or 1.
pub trait Env {
    fn input(&self, input: Input) -> f64;
}

impl<F: Fn(Input) -> f64> Env for F {
    fn input(&self, input: Input) -> f64 {
        self(input)
    }
}

/// A set of roots prepared for repeated evaluation: only their live nodes, in order.
#[derive(Debug, Clone)]
pub struct Program {
    live: Vec<Handle>,
    roots: Vec<Handle>,
    /// Position of each arena node in `live` (usize::MAX if dead).
    slot: Vec<usize>,
}

impl Program {
    pub fn new(arena: &Arena, roots: &[Handle]) -> Self {
        let live = arena.live(roots);
        let mut slot = vec![usize::MAX; arena.len()];
        for (i, h) in live.iter().enumerate() {
            slot[h.index()] = i;
        }
        Program {
            live,
            roots: roots.to_vec(),
            slot,
        }
    }

    /// Evaluates every root; `scratch` is reused between calls.
    pub fn eval(&self, arena: &Arena, env: &dyn Env, scratch: &mut Vec<f64>, out: &mut Vec<Value>) {
        scratch.clear();
        scratch.resize(self.live.len(), 0.0);
        for (i, &h) in self.live.iter().enumerate() {
            let get = |x: Handle| scratch[self.slot[x.index()]];
            let truth = |x: Handle| scratch[self.slot[x.index()]] != 0.0;
            let v = match arena.node(h) {
                Node::Const(bits) => f64::from_bits(bits),
                Node::Bool(b) => f64::from(u8::from(b)),
                Node::Input(input) => {
                    let v = env.input(input);
                    if input == Input::Inside {
                        f64::from(u8::from(v != 0.0))
                    } else {
                        v
                    }
                }
                Node::Unary(UnOp::Not, a) => f64::from(u8::from(!truth(a))),
                Node::Unary(UnOp::BoolToF64, a) => f64::from(u8::from(truth(a))),
                Node::Unary(op, a) => op.eval(get(a)),
                Node::Binary(op, a, b) => match op {
                    crate::ir::expr::BinOp::And => f64::from(u8::from(truth(a) && truth(b))),
                    crate::ir::expr::BinOp::Or => f64::from(u8::from(truth(a) || truth(b))),
                    _ if op.result() == Ty::Bool => {
                        f64::from(u8::from(op.eval_cmp(get(a), get(b))))
                    }
                    _ => op.eval_f64(get(a), get(b)),
                },
                Node::Select(c, a, b) => {
                    if truth(c) {
                        get(a)
                    } else {
                        get(b)
                    }
                }
                Node::Hill(x, k, n) => crate::ir::ops::hill(get(x), get(k), get(n)),
            };
            scratch[i] = v;
        }
        out.clear();
        for &r in &self.roots {
            let v = scratch[self.slot[r.index()]];
            out.push(match arena.ty(r) {
                Ty::F64 => Value::F64(v),
                Ty::Bool => Value::Bool(v != 0.0),
            });
        }
    }
}

/// Evaluates one expression.
pub fn eval(arena: &Arena, root: Handle, env: &dyn Env) -> Value {
    let p = Program::new(arena, &[root]);
    let mut scratch = Vec::new();
    let mut out = Vec::new();
    p.eval(arena, env, &mut scratch, &mut out);
    out[0]
}

/// Forward-mode derivative of `root` with respect to one input, at the point `env`
/// (used for the decay rate in the stability numbers). Returns (value, derivative).
pub fn derivative(arena: &Arena, root: Handle, wrt: Input, env: &dyn Env) -> (f64, f64) {
    use crate::ir::expr::BinOp as B;
    let live = arena.live(&[root]);
    let mut val = vec![0.0; arena.len()];
    let mut der = vec![0.0; arena.len()];
    for &h in &live {
        let i = h.index();
        let (v, d) = match arena.node(h) {
            Node::Const(bits) => (f64::from_bits(bits), 0.0),
            Node::Bool(b) => (f64::from(u8::from(b)), 0.0),
            Node::Input(input) => (env.input(input), if input == wrt { 1.0 } else { 0.0 }),
            Node::Unary(op, a) => {
                let (x, dx) = (val[a.index()], der[a.index()]);
                match op {
                    UnOp::Not => (f64::from(u8::from(x == 0.0)), 0.0),
                    UnOp::BoolToF64 => (f64::from(u8::from(x != 0.0)), 0.0),
                    UnOp::Neg => (-x, -dx),
                    UnOp::Abs => (x.abs(), if x < 0.0 { -dx } else { dx }),
                    UnOp::Sqrt => (x.sqrt(), 0.5 * dx / x.sqrt()),
                    UnOp::Floor => (x.floor(), 0.0),
                    UnOp::Exp => (x.exp(), x.exp() * dx),
                    UnOp::Log => (x.ln(), dx / x),
                    UnOp::Sin => (x.sin(), x.cos() * dx),
                    UnOp::Cos => (x.cos(), -x.sin() * dx),
                    UnOp::Tanh => (x.tanh(), (1.0 - x.tanh().powi(2)) * dx),
                }
            }
            Node::Binary(op, a, b) => {
                let (x, dx, y, dy) = (
                    val[a.index()],
                    der[a.index()],
                    val[b.index()],
                    der[b.index()],
                );
                match op {
                    B::Add => (x + y, dx + dy),
                    B::Sub => (x - y, dx - dy),
                    B::Mul => (x * y, dx * y + x * dy),
                    B::Div => (x / y, (dx * y - x * dy) / (y * y)),
                    B::Pow => {
                        let p = x.powf(y);
                        let dlog = if dy == 0.0 { 0.0 } else { p * x.ln() * dy };
                        let dbase = if dx == 0.0 {
                            0.0
                        } else {
                            y * x.powf(y - 1.0) * dx
                        };
                        (p, dbase + dlog)
                    }
                    B::Min => {
                        if x <= y {
                            (x, dx)
                        } else {
                            (y, dy)
                        }
                    }
                    B::Max => {
                        if x >= y {
                            (x, dx)
                        } else {
                            (y, dy)
                        }
                    }
                    B::And => (f64::from(u8::from(x != 0.0 && y != 0.0)), 0.0),
                    B::Or => (f64::from(u8::from(x != 0.0 || y != 0.0)), 0.0),
                    _ => (f64::from(u8::from(op.eval_cmp(x, y))), 0.0),
                }
            }
            Node::Select(c, a, b) => {
                if val[c.index()] != 0.0 {
                    (val[a.index()], der[a.index()])
                } else {
                    (val[b.index()], der[b.index()])
                }
            }
            Node::Hill(xh, kh, nh) => {
                let (x, dx, k, n) = (
                    val[xh.index()],
                    der[xh.index()],
                    val[kh.index()],
                    val[nh.index()],
                );
                let v = crate::ir::ops::hill(x, k, n);
                // d/dx x^n/(K^n+x^n) = n K^n x^(n-1) / (K^n+x^n)^2
                let kn = k.powf(n);
                let s = kn + x.powf(n);
                (v, n * kn * x.powf(n - 1.0) / (s * s) * dx)
            }
        };
        val[i] = v;
        der[i] = d;
    }
    (val[root.index()], der[root.index()])
}
