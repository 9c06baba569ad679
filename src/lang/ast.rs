//! The syntax tree of a `.pm` file. Every node keeps the byte span of its source text so that
//! the checker (and everything after it) can point at what the user wrote.

/// Byte offsets `[start, end)` into the model's source text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }
    pub fn to(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnOp {
    Neg,
    Not,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinOp {
    Or,
    And,
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl BinOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Or => "||",
            BinOp::And => "&&",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    Number(f64),
    Name(Ident),
    /// `base.field`, e.g. `cell.area`, `grad(c).x`, `a.type`.
    Member(Box<Expr>, Ident),
    Call(Call),
    Unary(UnOp, Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    If(Box<Expr>, Box<Expr>, Box<Expr>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Call {
    pub name: Ident,
    pub args: Vec<Arg>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: Expr,
    pub span: Span,
}

/// `key = value`
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    pub key: Ident,
    pub value: Expr,
    pub span: Span,
}

/// `key = [a, b, c]`
#[derive(Debug, Clone, PartialEq)]
pub struct ListSetting {
    pub key: Ident,
    pub items: Vec<Ident>,
    pub span: Span,
}

/// `x = -15 .. 15`
#[derive(Debug, Clone, PartialEq)]
pub struct RangeSetting {
    pub key: Ident,
    pub lo: Expr,
    pub hi: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum AttrValue {
    /// `name ~ lognormal(mean: 1, cv: 0.3)`: drawn once, at the cell's birth.
    Sampled(Call),
    /// `name = expr`
    Assigned(Expr),
}

#[derive(Debug, Clone, PartialEq)]
pub struct AttrDef {
    pub name: Ident,
    pub value: AttrValue,
    pub span: Span,
}

/// A coefficient that is either one value everywhere or given per region (inside/outside).
#[derive(Debug, Clone, PartialEq)]
pub enum RegionValue {
    Uniform(Expr),
    Regions(Vec<AttrDef>, Span),
}

#[derive(Debug, Clone, PartialEq)]
pub enum TissueSource {
    Load { path: String, span: Span },
    Generator(Call),
    None(Span),
}

#[derive(Debug, Clone, PartialEq)]
pub enum SpeciesItem {
    Diffusivity(RegionValue, Span),
    Boundary {
        side: Ident,
        condition: Call,
        span: Span,
    },
    Setting(Setting),
}

#[derive(Debug, Clone, PartialEq)]
pub enum Trigger {
    At(Expr),
    When(Expr),
}

#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    Remove {
        condition: Option<Expr>,
        span: Span,
    },
    Set {
        param: Ident,
        value: Expr,
        span: Span,
    },
    /// `set cell.NAME = value`: a cell state, in every cell.
    SetState {
        state: Ident,
        value: Expr,
        span: Span,
    },
}

/// One line of a `state` block.
#[derive(Debug, Clone, PartialEq)]
pub enum StateItem {
    /// `initial = ...`, `initial ~ ...`, `rate = ...`, `division = copy`.
    Setting(AttrDef),
    /// `exchange SPECIES = flux`.
    Exchange {
        species: Ident,
        flux: Expr,
        span: Span,
    },
}

/// One name in `cell types { ... }`, with the colour pictures draw it in (`blue: "#1f77b4"`):
/// the text between the quotes and its span.
#[derive(Debug, Clone, PartialEq)]
pub struct CellTypeDecl {
    pub name: Ident,
    pub colour: Option<(String, Span)>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ItemKind {
    Param {
        name: Ident,
        value: Expr,
    },
    Time(Vec<Setting>),
    Domain {
        ranges: Vec<RangeSetting>,
        settings: Vec<Setting>,
    },
    Tissue(Option<TissueSource>),
    CellTypes(Vec<CellTypeDecl>),
    Cells(Vec<AttrDef>),
    Kinetic {
        name: Ident,
        value: RegionValue,
    },
    Species {
        name: Ident,
        items: Vec<SpeciesItem>,
    },
    State {
        name: Ident,
        items: Vec<StateItem>,
    },
    Rules(Vec<Setting>),
    Contact(Vec<Setting>),
    Mechanics(Vec<Setting>),
    Numerics(Vec<Setting>),
    Event {
        name: Ident,
        trigger: Trigger,
        actions: Vec<Action>,
    },
    Output {
        settings: Vec<Setting>,
        lists: Vec<ListSetting>,
    },
    /// Something at the top level that is not a known block.
    Unknown(Ident),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    pub kind: ItemKind,
    /// The keyword that opens the item (`species`, `time`, ...).
    pub head: Span,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: Option<Ident>,
    pub items: Vec<Item>,
}
