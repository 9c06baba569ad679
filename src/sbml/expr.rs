//! The expression type of the flat ODE description: a tree of `f64` and `bool` nodes whose
//! operators map one to one onto the IR's ([`crate::ir::expr`]) or onto the elementary functions
//! the IR lacks today (the `UnOp`s marked below), so that lowering is a table.
//!
//! One tree type serves both stages: [`Expr<Name>`] is MathML as read (identifiers not yet
//! resolved, each with its place in the file), [`Expr<Var>`] is the flattened system, whose
//! leaves are states, params and earlier assignments. Typing follows the IR: every node is an
//! `f64` or a `bool`; the MathML reader inserts [`UnOp::BoolToF64`] and `x != 0` where SBML mixes
//! them, so a well-formed tree never needs an implicit conversion.

use super::error::Location;

/// An SBML identifier in MathML as written, with where it stands.
#[derive(Debug, Clone, PartialEq)]
pub struct Name {
    pub id: String,
    pub at: Location,
}

/// What a leaf of the flattened system reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Var {
    /// `OdeSystem::states[i]`, the current value of a state variable.
    State(u32),
    /// `OdeSystem::params[i]`, a value fixed for the run (settable before it).
    Param(u32),
    /// `OdeSystem::assignments[i]`, defined before every use (an assignment only reads lower
    /// indices).
    Assigned(u32),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Ty {
    F64,
    Bool,
}

/// Unary operators. The IR has `Neg, Not, Abs, Sqrt, Floor, Exp, Log (= Ln), Sin, Cos, Tanh,
/// BoolToF64`; the others are the elementary functions SBML adds (each `f64 -> f64`, evaluated
/// by [`UnOp::eval`], which the JIT can call).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UnOp {
    Neg,
    Not,
    Abs,
    Sqrt,
    Floor,
    Ceil,
    /// Rounds toward zero (MathML `quotient` is `trunc(a / b)`).
    Trunc,
    Exp,
    /// Natural logarithm (the IR's `Log`).
    Ln,
    Log10,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Asinh,
    Acosh,
    Atanh,
    /// `x!` for whole `x >= 0`, `Γ(x + 1)` otherwise.
    Factorial,
    /// `true` to 1, `false` to 0.
    BoolToF64,
}

/// Binary operators: the IR's set plus `Rem` (MathML `rem`: `a - b * trunc(a / b)`, C's
/// `fmod`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Min,
    Max,
    Rem,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

/// An expression over leaves `V`.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr<V = Var> {
    Num(f64),
    Bool(bool),
    Var(V),
    Time,
    Unary(UnOp, Box<Expr<V>>),
    Binary(BinOp, Box<Expr<V>>, Box<Expr<V>>),
    /// `if c { a } else { b }` (`c` is a `bool`, `a` and `b` of one type).
    Select(Box<Expr<V>>, Box<Expr<V>>, Box<Expr<V>>),
}

impl UnOp {
    pub fn operand(self) -> Ty {
        match self {
            UnOp::Not | UnOp::BoolToF64 => Ty::Bool,
            _ => Ty::F64,
        }
    }
    pub fn result(self) -> Ty {
        if self == UnOp::Not { Ty::Bool } else { Ty::F64 }
    }
    /// The value of an `f64 -> f64` operator.
    pub fn eval(self, a: f64) -> f64 {
        match self {
            UnOp::Neg => -a,
            UnOp::Abs => a.abs(),
            UnOp::Sqrt => a.sqrt(),
            UnOp::Floor => a.floor(),
            UnOp::Ceil => a.ceil(),
            UnOp::Trunc => a.trunc(),
            UnOp::Exp => a.exp(),
            UnOp::Ln => a.ln(),
            UnOp::Log10 => a.log10(),
            UnOp::Sin => a.sin(),
            UnOp::Cos => a.cos(),
            UnOp::Tan => a.tan(),
            UnOp::Asin => a.asin(),
            UnOp::Acos => a.acos(),
            UnOp::Atan => a.atan(),
            UnOp::Sinh => a.sinh(),
            UnOp::Cosh => a.cosh(),
            UnOp::Tanh => a.tanh(),
            UnOp::Asinh => a.asinh(),
            UnOp::Acosh => a.acosh(),
            UnOp::Atanh => a.atanh(),
            UnOp::Factorial => factorial(a),
            UnOp::Not | UnOp::BoolToF64 => unreachable!("bool operand"),
        }
    }
}

impl BinOp {
    pub fn operand(self) -> Ty {
        match self {
            BinOp::And | BinOp::Or => Ty::Bool,
            _ => Ty::F64,
        }
    }
    pub fn result(self) -> Ty {
        match self {
            BinOp::Add
            | BinOp::Sub
            | BinOp::Mul
            | BinOp::Div
            | BinOp::Pow
            | BinOp::Min
            | BinOp::Max
            | BinOp::Rem => Ty::F64,
            _ => Ty::Bool,
        }
    }
    /// The value of an arithmetic operator (min and max as the IR's, NaN-propagating).
    pub fn eval_f64(self, a: f64, b: f64) -> f64 {
        use crate::ir::ops;
        match self {
            BinOp::Add => a + b,
            BinOp::Sub => a - b,
            BinOp::Mul => a * b,
            BinOp::Div => a / b,
            BinOp::Pow => a.powf(b),
            BinOp::Min => ops::min(a, b),
            BinOp::Max => ops::max(a, b),
            BinOp::Rem => a % b,
            _ => unreachable!("not arithmetic"),
        }
    }
    /// The value of a comparison.
    pub fn eval_cmp(self, a: f64, b: f64) -> bool {
        match self {
            BinOp::Lt => a < b,
            BinOp::Le => a <= b,
            BinOp::Gt => a > b,
            BinOp::Ge => a >= b,
            BinOp::Eq => a == b,
            BinOp::Ne => a != b,
            _ => unreachable!("not a comparison"),
        }
    }
}

/// `n!` by the product for whole `0 <= n <= 170` (exact as far as `f64` goes), `Γ(x + 1)` by
/// Lanczos' approximation (g = 7, 9 terms, about 15 digits) otherwise; NaN below the poles.
pub fn factorial(x: f64) -> f64 {
    if x.fract() == 0.0 && (0.0..=170.0).contains(&x) {
        return (1..=x as u32).fold(1.0, |p, k| p * k as f64);
    }
    gamma(x + 1.0)
}

fn gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x.is_nan() || (x <= 0.0 && x.fract() == 0.0) {
        return f64::NAN;
    }
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 - x) = π / sin(πx).
        return std::f64::consts::PI / ((std::f64::consts::PI * x).sin() * gamma(1.0 - x));
    }
    let x = x - 1.0;
    let t = x + G + 0.5;
    let series = C[1..]
        .iter()
        .enumerate()
        .fold(C[0], |s, (i, c)| s + c / (x + i as f64 + 1.0));
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * series
}

impl<V> Expr<V> {
    pub fn unary(op: UnOp, a: Expr<V>) -> Self {
        Expr::Unary(op, Box::new(a))
    }
    pub fn binary(op: BinOp, a: Expr<V>, b: Expr<V>) -> Self {
        Expr::Binary(op, Box::new(a), Box::new(b))
    }
    pub fn select(c: Expr<V>, a: Expr<V>, b: Expr<V>) -> Self {
        Expr::Select(Box::new(c), Box::new(a), Box::new(b))
    }

    /// The type of the node (a tree built by the reader is well typed).
    pub fn ty(&self) -> Ty {
        match self {
            Expr::Num(_) | Expr::Var(_) | Expr::Time => Ty::F64,
            Expr::Bool(_) => Ty::Bool,
            Expr::Unary(op, _) => op.result(),
            Expr::Binary(op, _, _) => op.result(),
            Expr::Select(_, a, _) => a.ty(),
        }
    }

    /// The value as an `f64`: a `bool` becomes 1 or 0.
    pub fn into_f64(self) -> Self {
        match self.ty() {
            Ty::F64 => self,
            Ty::Bool => match self {
                Expr::Bool(b) => Expr::Num(if b { 1.0 } else { 0.0 }),
                e => Expr::unary(UnOp::BoolToF64, e),
            },
        }
    }

    /// The value as a `bool`: a number is true when non-zero.
    pub fn into_bool(self) -> Self {
        match self.ty() {
            Ty::Bool => self,
            Ty::F64 => Expr::binary(BinOp::Ne, self, Expr::Num(0.0)),
        }
    }

    /// The same tree with every leaf replaced by `f(leaf)`, which may fail.
    pub fn try_map<W, E>(
        &self,
        f: &mut impl FnMut(&V) -> Result<Expr<W>, E>,
    ) -> Result<Expr<W>, E> {
        Ok(match self {
            Expr::Num(v) => Expr::Num(*v),
            Expr::Bool(b) => Expr::Bool(*b),
            Expr::Time => Expr::Time,
            Expr::Var(v) => f(v)?,
            Expr::Unary(op, a) => Expr::unary(*op, a.try_map(f)?),
            Expr::Binary(op, a, b) => Expr::binary(*op, a.try_map(f)?, b.try_map(f)?),
            Expr::Select(c, a, b) => Expr::select(c.try_map(f)?, a.try_map(f)?, b.try_map(f)?),
        })
    }

    /// The same tree with `time` replaced by `t`.
    pub fn at_time(&self, t: f64) -> Self
    where
        V: Clone,
    {
        match self {
            Expr::Time => Expr::Num(t),
            Expr::Num(_) | Expr::Bool(_) | Expr::Var(_) => self.clone(),
            Expr::Unary(op, a) => Expr::unary(*op, a.at_time(t)),
            Expr::Binary(op, a, b) => Expr::binary(*op, a.at_time(t), b.at_time(t)),
            Expr::Select(c, a, b) => Expr::select(c.at_time(t), a.at_time(t), b.at_time(t)),
        }
    }

    /// Calls `f` on every leaf, left to right.
    pub fn for_each_var(&self, f: &mut impl FnMut(&V)) {
        match self {
            Expr::Var(v) => f(v),
            Expr::Num(_) | Expr::Bool(_) | Expr::Time => {}
            Expr::Unary(_, a) => a.for_each_var(f),
            Expr::Binary(_, a, b) => {
                a.for_each_var(f);
                b.for_each_var(f);
            }
            Expr::Select(c, a, b) => {
                c.for_each_var(f);
                a.for_each_var(f);
                b.for_each_var(f);
            }
        }
    }

    /// Whether the tree reads `time`.
    pub fn reads_time(&self) -> bool {
        match self {
            Expr::Time => true,
            Expr::Num(_) | Expr::Bool(_) | Expr::Var(_) => false,
            Expr::Unary(_, a) => a.reads_time(),
            Expr::Binary(_, a, b) => a.reads_time() || b.reads_time(),
            Expr::Select(c, a, b) => c.reads_time() || a.reads_time() || b.reads_time(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factorial_whole_and_fractional() {
        assert_eq!(factorial(0.0), 1.0);
        assert_eq!(factorial(5.0), 120.0);
        assert!((factorial(0.5) - std::f64::consts::PI.sqrt() / 2.0).abs() < 1e-14);
        assert!((factorial(-0.5) - std::f64::consts::PI.sqrt()).abs() < 1e-13);
        assert!(factorial(-1.0).is_nan());
    }

    #[test]
    fn conversions_keep_types() {
        let b: Expr<Var> = Expr::binary(BinOp::Lt, Expr::Time, Expr::Num(1.0));
        assert_eq!(b.clone().into_f64().ty(), Ty::F64);
        assert_eq!(Expr::<Var>::Num(2.0).into_bool().ty(), Ty::Bool);
        assert_eq!(Expr::<Var>::Bool(true).into_f64(), Expr::Num(1.0));
    }
}
