//! Why a value is not a number: the model's expression re-evaluated with the reference
//! interpreter, node by node, at the place where it first gave that value, to name the first
//! operation whose result is not finite from finite operands, with the values it was given.
//! The run only calls this after a failure.

use crate::ir::expr::{Arena, BinOp, Handle, Input, Node, UnOp};
use crate::ir::model::ModelIr;
use crate::jit::interp::Program;
use crate::lang::ast::Span;
use std::collections::HashMap;
use std::fmt;

/// The operation that first gave a value that is not finite.
#[derive(Debug, Clone, PartialEq)]
pub struct Cause {
    /// The operation, written as in a model (`1 / (u - u)`).
    pub expression: String,
    /// The operation with its operands' values (`1 / 0`).
    pub with_values: String,
    pub value: f64,
    /// Whether it overflowed (an infinity from finite operands by +, -, *, exp, a power or a
    /// division by a non-zero number): values that grew too large, which a blow-up of the
    /// step does too; else the operation has no value there (a division by zero, the log or
    /// square root of a negative number), whatever the step.
    pub overflow: bool,
    /// Where the whole expression (the reaction, the rule) is written in the model.
    pub span: Option<Span>,
}

impl fmt::Display for Cause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "`{}` is {} there ({})",
            self.expression,
            super::numbers::readable(self.value),
            self.with_values
        )
    }
}

/// The first node of `root` (in evaluation order) that is not finite, with its inputs read
/// from `env`; `None` if every node is finite.
pub fn cause(
    ir: &ModelIr,
    root: Handle,
    env: &dyn Fn(Input) -> f64,
    span: Option<Span>,
) -> Option<Cause> {
    let arena = &ir.arena;
    let live = arena.live(&[root]);
    let program = Program::new(arena, &live);
    let (mut scratch, mut out) = (Vec::new(), Vec::new());
    program.eval(arena, &env, &mut scratch, &mut out);
    let value: HashMap<Handle, f64> = live.iter().zip(&out).map(|(h, v)| (*h, v.f64())).collect();
    let (&h, v) = live.iter().zip(&out).find(|(_, v)| !v.f64().is_finite())?;
    let shown = |x: Handle| super::numbers::readable(value[&x]);
    let with_values = match arena.node(h) {
        Node::Unary(op, a) => format!("{}({})", unary_name(op), shown(a)),
        Node::Binary(op, a, b) => format!("{} {} {}", shown(a), binary_symbol(op), shown(b)),
        Node::Hill(x, k, n) => format!("hill({}, {}, {})", shown(x), shown(k), shown(n)),
        Node::Input(i) => format!("{} is read as {}", input_text(ir, i), shown(h)),
        _ => shown(h),
    };
    let result = v.f64();
    let zero_divisor = matches!(arena.node(h), Node::Binary(BinOp::Div, _, b) if value[&b] == 0.0);
    let no_value = matches!(arena.node(h), Node::Unary(UnOp::Log, _));
    Some(Cause {
        expression: text(ir, arena, h, 0),
        with_values,
        value: result,
        overflow: result.is_infinite() && !zero_divisor && !no_value,
        span,
    })
}

fn unary_name(op: UnOp) -> &'static str {
    match op {
        UnOp::Neg => "-",
        UnOp::Not => "!",
        UnOp::Abs => "abs",
        UnOp::Sqrt => "sqrt",
        UnOp::Floor => "floor",
        UnOp::Exp => "exp",
        UnOp::Log => "log",
        UnOp::Sin => "sin",
        UnOp::Cos => "cos",
        UnOp::Tanh => "tanh",
        UnOp::BoolToF64 => "",
    }
}

fn binary_symbol(op: BinOp) -> &'static str {
    match op {
        BinOp::Add => "+",
        BinOp::Sub => "-",
        BinOp::Mul => "*",
        BinOp::Div => "/",
        BinOp::Pow => "^",
        BinOp::Min => "min",
        BinOp::Max => "max",
        BinOp::Lt => "<",
        BinOp::Le => "<=",
        BinOp::Gt => ">",
        BinOp::Ge => ">=",
        BinOp::Eq => "==",
        BinOp::Ne => "!=",
        BinOp::And => "&&",
        BinOp::Or => "||",
    }
}

/// An input as a model names it (`u`, `cell.age`, `k`, `t`).
fn input_text(ir: &ModelIr, i: Input) -> String {
    let name = crate::ir::dump::input_name(ir, i);
    for prefix in ["node.", "param."] {
        if let Some(rest) = name.strip_prefix(prefix) {
            return rest.to_string();
        }
    }
    name
}

/// Deeper than this, a subexpression is shown as `...` (the message stays a line).
const SHOWN_DEPTH: usize = 8;

/// `h` written as in a model, with parentheses around every operation inside another.
fn text(ir: &ModelIr, arena: &Arena, h: Handle, depth: usize) -> String {
    if depth > SHOWN_DEPTH {
        return "...".into();
    }
    let inner = |x: Handle| {
        let t = text(ir, arena, x, depth + 1);
        match arena.node(x) {
            Node::Binary(op, ..) if !matches!(op, BinOp::Min | BinOp::Max) => format!("({t})"),
            _ => t,
        }
    };
    match arena.node(h) {
        Node::Const(bits) => crate::text::short(f64::from_bits(bits)),
        Node::Bool(b) => b.to_string(),
        Node::Input(i) => input_text(ir, i),
        Node::Unary(UnOp::BoolToF64, a) => text(ir, arena, a, depth),
        Node::Unary(UnOp::Neg, a) => format!("-{}", inner(a)),
        Node::Unary(UnOp::Not, a) => format!("!{}", inner(a)),
        Node::Unary(op, a) => format!("{}({})", unary_name(op), text(ir, arena, a, depth + 1)),
        Node::Binary(op @ (BinOp::Min | BinOp::Max), a, b) => format!(
            "{}({}, {})",
            binary_symbol(op),
            text(ir, arena, a, depth + 1),
            text(ir, arena, b, depth + 1)
        ),
        Node::Binary(op, a, b) => format!("{} {} {}", inner(a), binary_symbol(op), inner(b)),
        Node::Select(c, a, b) => format!(
            "if {} {{ {} }} else {{ {} }}",
            text(ir, arena, c, depth + 1),
            text(ir, arena, a, depth + 1),
            text(ir, arena, b, depth + 1)
        ),
        Node::Hill(x, k, n) => format!(
            "hill({}, {}, {})",
            text(ir, arena, x, depth + 1),
            text(ir, arena, k, depth + 1),
            text(ir, arena, n, depth + 1)
        ),
    }
}
