//! Expressions of the typed IR: scalar nodes in one arena, referred to by [`Handle`].
//! Vectors are lowered to pairs of scalars by the checker, so every node is an `f64` or a
//! `bool`. Appending a node that already exists returns the old handle (hash-consing, i.e.
//! common subexpressions are shared), and a node whose operands are constants is folded with
//! the same arithmetic as the interpreter.

use super::ops;
use std::collections::HashMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Handle(pub u32);

impl Handle {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Ty {
    F64,
    Bool,
}

/// Which cell an attribute is read from: the cell in scope, or one of a contact pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CellRef {
    This,
    A,
    B,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CellAttr {
    Area,
    Perimeter,
    Type,
    Index,
    Age,
    CentroidX,
    CentroidY,
    Phase,
    TargetArea,
    /// A sampled or assigned attribute of the `cells` block (growth_rate and max_area first).
    Attr(u32),
    /// The cell's value of a kinetic coefficient.
    Kinetic(u32),
    /// The cell-averaged concentration of a species.
    Species(u32),
    /// The cell-averaged gradient of a species.
    GradX(u32),
    GradY(u32),
    /// The value of a cell state (`state NAME { ... }`).
    State(u32),
}

/// A value a kernel reads from its surroundings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Input {
    Time,
    X,
    Y,
    /// Whether the grid node lies inside a cell (bool).
    Inside,
    /// A param that an event may change while running (the others are folded).
    Param(u32),
    /// A species' concentration at the grid node.
    Species(u32),
    /// A kinetic coefficient's value at the grid node.
    Kinetic(u32),
    Cell(CellRef, CellAttr),
    /// The number of cells in the tissue.
    CellCount,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UnOp {
    Neg,
    Not,
    Abs,
    Sqrt,
    Floor,
    Exp,
    Log,
    Sin,
    Cos,
    Tanh,
    /// `true` to 1, `false` to 0.
    BoolToF64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Min,
    Max,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Node {
    /// An `f64` constant, by its bits (so that -0 and NaN hash and compare exactly).
    Const(u64),
    Bool(bool),
    Input(Input),
    Unary(UnOp, Handle),
    Binary(BinOp, Handle, Handle),
    /// `if c { a } else { b }`: both arms are pure, so both may be evaluated.
    Select(Handle, Handle, Handle),
    Hill(Handle, Handle, Handle),
}

impl UnOp {
    pub fn result(self) -> Ty {
        if self == UnOp::Not { Ty::Bool } else { Ty::F64 }
    }
    pub fn operand(self) -> Ty {
        match self {
            UnOp::Not | UnOp::BoolToF64 => Ty::Bool,
            _ => Ty::F64,
        }
    }
    pub fn eval(self, a: f64) -> f64 {
        match self {
            UnOp::Neg => -a,
            UnOp::Abs => a.abs(),
            UnOp::Sqrt => a.sqrt(),
            UnOp::Floor => a.floor(),
            UnOp::Exp => ops::exp(a),
            UnOp::Log => ops::log(a),
            UnOp::Sin => ops::sin(a),
            UnOp::Cos => ops::cos(a),
            UnOp::Tanh => ops::tanh(a),
            UnOp::Not | UnOp::BoolToF64 => unreachable!("bool operand"),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            UnOp::Neg => "neg",
            UnOp::Not => "not",
            UnOp::Abs => "abs",
            UnOp::Sqrt => "sqrt",
            UnOp::Floor => "floor",
            UnOp::Exp => "exp",
            UnOp::Log => "log",
            UnOp::Sin => "sin",
            UnOp::Cos => "cos",
            UnOp::Tanh => "tanh",
            UnOp::BoolToF64 => "to_f64",
        }
    }
}

impl BinOp {
    pub fn result(self) -> Ty {
        match self {
            BinOp::Add
            | BinOp::Sub
            | BinOp::Mul
            | BinOp::Div
            | BinOp::Pow
            | BinOp::Min
            | BinOp::Max => Ty::F64,
            _ => Ty::Bool,
        }
    }
    pub fn operand(self) -> Ty {
        match self {
            BinOp::And | BinOp::Or => Ty::Bool,
            _ => Ty::F64,
        }
    }
    pub fn eval_f64(self, a: f64, b: f64) -> f64 {
        match self {
            BinOp::Add => a + b,
            BinOp::Sub => a - b,
            BinOp::Mul => a * b,
            BinOp::Div => a / b,
            BinOp::Pow => ops::pow(a, b),
            BinOp::Min => ops::min(a, b),
            BinOp::Max => ops::max(a, b),
            _ => unreachable!("comparison"),
        }
    }
    pub fn eval_cmp(self, a: f64, b: f64) -> bool {
        match self {
            BinOp::Lt => a < b,
            BinOp::Le => a <= b,
            BinOp::Gt => a > b,
            BinOp::Ge => a >= b,
            BinOp::Eq => a == b,
            BinOp::Ne => a != b,
            _ => unreachable!("arithmetic"),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            BinOp::Add => "add",
            BinOp::Sub => "sub",
            BinOp::Mul => "mul",
            BinOp::Div => "div",
            BinOp::Pow => "pow",
            BinOp::Min => "min",
            BinOp::Max => "max",
            BinOp::Lt => "lt",
            BinOp::Le => "le",
            BinOp::Gt => "gt",
            BinOp::Ge => "ge",
            BinOp::Eq => "eq",
            BinOp::Ne => "ne",
            BinOp::And => "and",
            BinOp::Or => "or",
        }
    }
}

/// All expression nodes of one model. Handles are indices; an operand always has a smaller
/// handle than its user, so the arena's order is a valid evaluation order.
#[derive(Debug, Clone, Default)]
pub struct Arena {
    nodes: Vec<Node>,
    types: Vec<Ty>,
    index: HashMap<Node, Handle>,
}

impl Arena {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
    pub fn node(&self, h: Handle) -> Node {
        self.nodes[h.index()]
    }
    pub fn ty(&self, h: Handle) -> Ty {
        self.types[h.index()]
    }
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    pub fn as_const(&self, h: Handle) -> Option<f64> {
        match self.node(h) {
            Node::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }
    pub fn as_bool(&self, h: Handle) -> Option<bool> {
        match self.node(h) {
            Node::Bool(b) => Some(b),
            _ => None,
        }
    }

    fn push(&mut self, node: Node, ty: Ty) -> Handle {
        if let Some(&h) = self.index.get(&node) {
            return h;
        }
        let h = Handle(self.nodes.len() as u32);
        self.nodes.push(node);
        self.types.push(ty);
        self.index.insert(node, h);
        h
    }

    pub fn constant(&mut self, v: f64) -> Handle {
        self.push(Node::Const(v.to_bits()), Ty::F64)
    }
    pub fn boolean(&mut self, b: bool) -> Handle {
        self.push(Node::Bool(b), Ty::Bool)
    }
    pub fn input(&mut self, input: Input) -> Handle {
        let ty = if input == Input::Inside {
            Ty::Bool
        } else {
            Ty::F64
        };
        self.push(Node::Input(input), ty)
    }

    pub fn unary(&mut self, op: UnOp, a: Handle) -> Handle {
        debug_assert_eq!(self.ty(a), op.operand());
        match op {
            UnOp::Not => {
                if let Some(b) = self.as_bool(a) {
                    return self.boolean(!b);
                }
                if let Node::Unary(UnOp::Not, inner) = self.node(a) {
                    return inner;
                }
            }
            UnOp::BoolToF64 => {
                if let Some(b) = self.as_bool(a) {
                    return self.constant(if b { 1.0 } else { 0.0 });
                }
            }
            _ => {
                if let Some(v) = self.as_const(a) {
                    return self.constant(op.eval(v));
                }
            }
        }
        self.push(Node::Unary(op, a), op.result())
    }

    pub fn binary(&mut self, op: BinOp, a: Handle, b: Handle) -> Handle {
        debug_assert_eq!(self.ty(a), op.operand());
        debug_assert_eq!(self.ty(b), op.operand());
        match op {
            BinOp::And | BinOp::Or => {
                if let (Some(x), Some(y)) = (self.as_bool(a), self.as_bool(b)) {
                    return self.boolean(if op == BinOp::And { x && y } else { x || y });
                }
            }
            _ => {
                if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
                    return if op.result() == Ty::Bool {
                        self.boolean(op.eval_cmp(x, y))
                    } else {
                        self.constant(op.eval_f64(x, y))
                    };
                }
            }
        }
        if let Some(h) = self.identity(op, a, b) {
            return h;
        }
        self.push(Node::Binary(op, a, b), op.result())
    }

    /// Rewrites that give the same bits for every operand value (NaN, -0 and Inf included).
    fn identity(&mut self, op: BinOp, a: Handle, b: Handle) -> Option<Handle> {
        let (ca, cb) = (self.as_const(a), self.as_const(b));
        let is = |c: Option<f64>, v: f64| c.is_some_and(|c| c.to_bits() == v.to_bits());
        match op {
            BinOp::Mul if is(cb, 1.0) => Some(a),
            BinOp::Mul if is(ca, 1.0) => Some(b),
            BinOp::Div if is(cb, 1.0) => Some(a),
            BinOp::Sub if is(cb, 0.0) => Some(a),
            BinOp::Add if is(cb, -0.0) => Some(a),
            BinOp::Add if is(ca, -0.0) => Some(b),
            // A condition times a finite number: choose instead of multiplying (0 * c keeps
            // the sign of zero that the product would have).
            BinOp::Mul => {
                let (flag, c) = match (self.node(a), self.node(b)) {
                    (Node::Unary(UnOp::BoolToF64, f), _) if cb.is_some_and(f64::is_finite) => {
                        (f, b)
                    }
                    (_, Node::Unary(UnOp::BoolToF64, f)) if ca.is_some_and(f64::is_finite) => {
                        (f, a)
                    }
                    _ => return None,
                };
                let zero = self.constant(0.0 * self.as_const(c).unwrap());
                Some(self.select(flag, c, zero))
            }
            BinOp::And | BinOp::Or => {
                let and = op == BinOp::And;
                match (self.as_bool(a), self.as_bool(b)) {
                    (Some(x), _) => Some(if x == and { b } else { a }),
                    (_, Some(y)) => Some(if y == and { a } else { b }),
                    _ => None,
                }
            }
            _ => None,
        }
    }

    pub fn select(&mut self, c: Handle, a: Handle, b: Handle) -> Handle {
        debug_assert_eq!(self.ty(c), Ty::Bool);
        debug_assert_eq!(self.ty(a), self.ty(b));
        if let Some(cond) = self.as_bool(c) {
            return if cond { a } else { b };
        }
        if a == b {
            return a;
        }
        let ty = self.ty(a);
        self.push(Node::Select(c, a, b), ty)
    }

    pub fn hill(&mut self, x: Handle, k: Handle, n: Handle) -> Handle {
        if let (Some(x), Some(k), Some(n)) = (self.as_const(x), self.as_const(k), self.as_const(n))
        {
            return self.constant(ops::hill(x, k, n));
        }
        self.push(Node::Hill(x, k, n), Ty::F64)
    }

    /// The operands of a node.
    pub fn operands(&self, h: Handle) -> Vec<Handle> {
        match self.node(h) {
            Node::Const(_) | Node::Bool(_) | Node::Input(_) => vec![],
            Node::Unary(_, a) => vec![a],
            Node::Binary(_, a, b) => vec![a, b],
            Node::Select(a, b, c) | Node::Hill(a, b, c) => vec![a, b, c],
        }
    }

    /// Every node that `roots` depend on, in evaluation order (dead code left out).
    pub fn live(&self, roots: &[Handle]) -> Vec<Handle> {
        let mut mark = vec![false; self.nodes.len()];
        let mut stack: Vec<Handle> = roots.to_vec();
        while let Some(h) = stack.pop() {
            if !mark[h.index()] {
                mark[h.index()] = true;
                stack.extend(self.operands(h));
            }
        }
        (0..self.nodes.len())
            .filter(|&i| mark[i])
            .map(|i| Handle(i as u32))
            .collect()
    }

    /// The inputs that `roots` read, sorted.
    pub fn inputs(&self, roots: &[Handle]) -> Vec<Input> {
        let mut v: Vec<Input> = self
            .live(roots)
            .into_iter()
            .filter_map(|h| match self.node(h) {
                Node::Input(i) => Some(i),
                _ => None,
            })
            .collect();
        v.sort();
        v.dedup();
        v
    }
}
