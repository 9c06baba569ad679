//! The checked model: every name resolved, every value typed and in range, every expression
//! lowered to scalar IR in the model's one [`Arena`]. Later stages (plan, JIT, engine) read
//! only this, never the syntax tree.

use super::expr::{Arena, Handle};
use crate::lang::ast::Span;
use std::path::PathBuf;

#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    pub name: String,
    pub value: f64,
    /// An event changes it while running, so expressions read it instead of folding it.
    pub mutable: bool,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Time {
    pub dt: f64,
    pub end: f64,
    pub steps: u64,
    pub frames: u64,
    /// Steps between output frames.
    pub every: u64,
}

/// The largest divisor of `n` that is at most `k` (frame intervals, chemistry intervals), by
/// trial division up to sqrt(n): at most 3.2e7 trials for the 1e15 steps a run may take.
pub fn largest_divisor_at_most(n: u64, k: u64) -> u64 {
    let mut best = 1;
    let mut i: u64 = 1;
    while i.saturating_mul(i) <= n {
        if n.is_multiple_of(i) {
            for d in [i, n / i] {
                if d <= k && d > best {
                    best = d;
                }
            }
        }
        i += 1;
    }
    best
}

#[derive(Debug, Clone, PartialEq)]
pub struct Domain {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
    pub dx: f64,
    pub dy: f64,
    pub nx: usize,
    pub ny: usize,
}

impl Domain {
    pub fn nodes(&self) -> usize {
        self.nx * self.ny
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum Tissue {
    None,
    Load {
        path: PathBuf,
        cells: usize,
        vertices: usize,
    },
    /// One circular cell centred on (x, y).
    Circle {
        radius: f64,
        vertices: usize,
        x: f64,
        y: f64,
    },
    /// A sheet of rows x cols pointy-top hexagons of circumradius `size`, every other row
    /// shifted by half a cell, centred on (x, y).
    Hexagonal {
        rows: usize,
        cols: usize,
        size: f64,
        x: f64,
        y: f64,
    },
}

impl Tissue {
    /// The cells it starts with.
    pub fn cells(&self) -> usize {
        match *self {
            Tissue::None => 0,
            Tissue::Load { cells, .. } => cells,
            Tissue::Circle { .. } => 1,
            Tissue::Hexagonal { rows, cols, .. } => rows.saturating_mul(cols),
        }
    }

    /// About how many vertices it has once remeshing has cut every edge to at most `lmax`
    /// (before the first step): a generated outline has perimeter / lmax of them. A loaded
    /// tissue keeps the count of its file (its edges are not known here).
    pub fn remeshed_vertices(&self, lmax: f64) -> f64 {
        match *self {
            Tissue::None => 0.0,
            Tissue::Load { vertices, .. } => vertices as f64,
            Tissue::Circle {
                radius, vertices, ..
            } => (vertices as f64).max(2.0 * std::f64::consts::PI * radius / lmax),
            Tissue::Hexagonal {
                rows, cols, size, ..
            } => rows as f64 * cols as f64 * (6.0f64).max(6.0 * size / lmax),
        }
    }
}

/// A random (or fixed) value drawn once per cell, at its birth.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    Constant(f64),
    /// Mean and coefficient of variation; values above `max` are redrawn.
    LogNormal {
        mean: f64,
        cv: f64,
        max: Option<f64>,
    },
    /// Mean and standard deviation, redrawn outside `[min, max]`.
    Normal {
        mean: f64,
        sd: f64,
        min: Option<f64>,
        max: Option<f64>,
    },
    Uniform {
        min: f64,
        max: f64,
    },
}

impl Distribution {
    pub fn mean(&self) -> f64 {
        match *self {
            Distribution::Constant(v) => v,
            Distribution::LogNormal { mean, .. } | Distribution::Normal { mean, .. } => mean,
            Distribution::Uniform { min, max } => 0.5 * (min + max),
        }
    }
    /// The largest value a draw can take; for unbounded distributions the one-in-a-million
    /// upper quantile (and `false`).
    pub fn upper(&self) -> (f64, bool) {
        // z with P(Z > z) = 1e-6 for the standard normal.
        const Z: f64 = 4.753_424_308_822_899;
        match *self {
            Distribution::Constant(v) => (v, true),
            Distribution::Uniform { max, .. } => (max, true),
            Distribution::LogNormal { mean, cv, max } => match max {
                Some(m) => (m, true),
                None => {
                    let s2 = (1.0 + cv * cv).ln();
                    ((mean.ln() - 0.5 * s2 + Z * s2.sqrt()).exp(), false)
                }
            },
            Distribution::Normal { mean, sd, max, .. } => match max {
                Some(m) => (m, true),
                None => (mean + Z * sd, false),
            },
        }
    }
    pub fn lower(&self) -> f64 {
        match *self {
            Distribution::Constant(v) => v,
            Distribution::Uniform { min, .. } => min,
            Distribution::LogNormal { .. } => 0.0,
            Distribution::Normal { mean, sd, min, .. } => min.unwrap_or(mean - 4.753 * sd),
        }
    }
}

impl std::fmt::Display for Distribution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Distribution::Constant(v) => write!(f, "{v}"),
            Distribution::LogNormal { mean, cv, max } => {
                write!(f, "lognormal(mean: {mean}, cv: {cv}")?;
                if let Some(m) = max {
                    write!(f, ", max: {m}")?;
                }
                write!(f, ")")
            }
            Distribution::Normal { mean, sd, min, max } => {
                write!(f, "normal(mean: {mean}, sd: {sd}")?;
                if let Some(m) = min {
                    write!(f, ", min: {m}")?;
                }
                if let Some(m) = max {
                    write!(f, ", max: {m}")?;
                }
                write!(f, ")")
            }
            Distribution::Uniform { min, max } => write!(f, "uniform(min: {min}, max: {max})"),
        }
    }
}

/// A per-cell attribute of the `cells` block.
#[derive(Debug, Clone, PartialEq)]
pub struct CellAttrDef {
    pub name: String,
    pub init: CellValue,
}

/// The value of a coefficient inside a cell.
#[derive(Debug, Clone, PartialEq)]
pub enum CellValue {
    /// Drawn at the cell's birth.
    Sampled(Distribution),
    /// An expression of the cell's attributes (cell scope without species), re-evaluated as
    /// the cell changes.
    Expr(Handle),
}

/// A coefficient with a value inside cells and a background value outside.
#[derive(Debug, Clone, PartialEq)]
pub struct Coefficient {
    pub name: String,
    pub inside: CellValue,
    pub outside: f64,
    pub span: Span,
}

impl Coefficient {
    pub fn is_uniform(&self) -> bool {
        matches!(self.inside, CellValue::Sampled(Distribution::Constant(v)) if v == self.outside)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    West,
    East,
    South,
    North,
}

impl Side {
    pub const ALL: [Side; 4] = [Side::West, Side::East, Side::South, Side::North];
    pub fn name(self) -> &'static str {
        match self {
            Side::West => "west",
            Side::East => "east",
            Side::South => "south",
            Side::North => "north",
        }
    }
}

/// A boundary condition; values are boundary-scope expressions (x, y, t, params).
#[derive(Debug, Clone, PartialEq)]
pub enum Boundary {
    ZeroFlux,
    Dirichlet(Handle),
    /// The outward normal derivative.
    Neumann(Handle),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Species {
    pub name: String,
    pub diffusivity: Coefficient,
    pub anisotropy: f64,
    /// In the order of [`Side::ALL`].
    pub boundaries: [Boundary; 4],
    pub initial: Handle,
    pub advection: bool,
    pub reaction: Handle,
    pub reaction_span: Option<Span>,
    pub span: Span,
}

/// A rule's value: one scalar, or a vector as two scalars.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rule {
    pub x: Handle,
    pub y: Option<Handle>,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellRuleKind {
    Acceleration,
    Type,
    GrowthRate,
    MaxArea,
    AreaStiffness,
    LineTension,
    Contractility,
    BendingStiffness,
}

impl CellRuleKind {
    pub const ALL: [CellRuleKind; 8] = [
        CellRuleKind::Acceleration,
        CellRuleKind::Type,
        CellRuleKind::GrowthRate,
        CellRuleKind::MaxArea,
        CellRuleKind::AreaStiffness,
        CellRuleKind::LineTension,
        CellRuleKind::Contractility,
        CellRuleKind::BendingStiffness,
    ];
    pub fn name(self) -> &'static str {
        match self {
            CellRuleKind::Acceleration => "acceleration",
            CellRuleKind::Type => "type",
            CellRuleKind::GrowthRate => "growth_rate",
            CellRuleKind::MaxArea => "max_area",
            CellRuleKind::AreaStiffness => "area_stiffness",
            CellRuleKind::LineTension => "line_tension",
            CellRuleKind::Contractility => "contractility",
            CellRuleKind::BendingStiffness => "bending_stiffness",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PairRuleKind {
    Adhesion,
    Friction,
}

impl PairRuleKind {
    pub const ALL: [PairRuleKind; 2] = [PairRuleKind::Adhesion, PairRuleKind::Friction];
    pub fn name(self) -> &'static str {
        match self {
            PairRuleKind::Adhesion => "adhesion",
            PairRuleKind::Friction => "friction",
        }
    }
}

/// The mechanical constants of physics.md, by readable name, with its defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct Mechanics {
    pub values: Vec<(&'static str, f64)>,
}

/// (name, default, symbol in physics.md, what it is)
pub const MECHANICS: &[(&str, f64, &str, &str)] = &[
    ("area_stiffness", 1e5, "ka", "area elasticity"),
    ("contractility", 1e4, "kl", "edge contractility"),
    ("line_tension", 1e4, "gamma", "line tension"),
    (
        "shape_factor",
        1.0,
        "C",
        "target shape factor of the contractility",
    ),
    ("bending_stiffness", 0.0, "kb", "bending stiffness"),
    ("edge_gravity", 0.0, "gl", "gravity on edges"),
    (
        "density",
        0.0,
        "rho",
        "fluid density (hydrostatics and drag)",
    ),
    (
        "gravity",
        0.0,
        "g",
        "gravitational acceleration (hydrostatics)",
    ),
    ("damping", 20.0, "cv", "viscous damping"),
    ("drag", 0.0, "cd", "drag coefficient"),
    ("edge_thickness", 0.01, "h", "edge thickness"),
    ("hardening_zone", 0.01, "sh", "adhesion hardening zone"),
    ("softening_zone", 0.01, "ss", "adhesion softening zone"),
    ("repulsion_stiffness", 1e7, "kr", "contact repulsion"),
    ("adhesion", 1e6, "kh", "adhesion stiffness"),
    ("friction", 0.0, "mu", "Coulomb friction coefficient"),
    ("collision_damping", 30.0, "cc", "collision damping"),
    ("wall_stiffness", 1e7, "kd", "domain wall stiffness"),
    ("max_edge_length", 0.2, "lmax", "remeshing: longest edge"),
    ("min_edge_length", 0.02, "lmin", "remeshing: shortest edge"),
    (
        "growth_threshold",
        0.8,
        "beta",
        "grow only while A > beta A0",
    ),
    ("min_area", 0.0, "Amin", "cells below this area are removed"),
];

impl Mechanics {
    pub fn get(&self, name: &str) -> f64 {
        self.values
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, v)| v)
            .unwrap_or_else(|| panic!("unknown mechanics constant {name}"))
    }
}

/// A setting the language gives as a bare word: the words, as a model spells them, shared by
/// the checker (which reads them) and `polymorph check` (which prints them back).
pub trait Choice: Copy + PartialEq + 'static {
    const CHOICES: &'static [(&'static str, Self)];

    fn word(self) -> &'static str {
        Self::CHOICES
            .iter()
            .find(|(_, v)| *v == self)
            .map(|&(w, _)| w)
            .expect("every choice has a word")
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiffusionScheme {
    /// Forward Euler, as the seed's program.
    Explicit,
    /// Locally one-dimensional implicit splitting with a tridiagonal solve: stable for any dt.
    Lod,
    /// Alternating-direction implicit (Peaceman-Rachford).
    Adi,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiffusionForm {
    /// div(D grad c) with harmonic-mean face diffusivities.
    Conservative,
    /// D times the 5-point Laplacian (the seed's program).
    Pointwise,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdvectionScheme {
    Upwind,
    VanLeer,
    Minmod,
    Central,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReactionScheme {
    Explicit,
    /// Exact exponential update of the linear decay part.
    Exponential,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VelocityOutside {
    Idw,
    Bilinear,
    Zero,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Numerics {
    pub diffusion: DiffusionScheme,
    pub diffusion_form: DiffusionForm,
    pub advection: AdvectionScheme,
    pub reaction: ReactionScheme,
    /// The chemistry's own time step (the mechanics' dt if not set).
    pub chemistry_dt: f64,
    /// Whether an unstable explicit step may be split into stable sub-steps automatically.
    pub substep: bool,
    pub velocity_outside: VelocityOutside,
    /// Cutoff radius of the exterior IDW velocity interpolation.
    pub idw_radius: Option<f64>,
    /// The integrator of the cell states, and its step (dt times or divided by a whole
    /// number).
    pub cell_method: CellMethod,
    pub cell_dt: f64,
}

impl Choice for DiffusionScheme {
    const CHOICES: &'static [(&'static str, Self)] = &[
        ("explicit", Self::Explicit),
        ("lod", Self::Lod),
        ("adi", Self::Adi),
    ];
}

impl Choice for DiffusionForm {
    const CHOICES: &'static [(&'static str, Self)] = &[
        ("conservative", Self::Conservative),
        ("pointwise", Self::Pointwise),
    ];
}

impl Choice for AdvectionScheme {
    const CHOICES: &'static [(&'static str, Self)] = &[
        ("upwind", Self::Upwind),
        ("van_leer", Self::VanLeer),
        ("minmod", Self::Minmod),
        ("central", Self::Central),
    ];
}

impl Choice for ReactionScheme {
    const CHOICES: &'static [(&'static str, Self)] = &[
        ("explicit", Self::Explicit),
        ("exponential", Self::Exponential),
    ];
}

impl Choice for VelocityOutside {
    const CHOICES: &'static [(&'static str, Self)] = &[
        ("idw", Self::Idw),
        ("bilinear", Self::Bilinear),
        ("zero", Self::Zero),
    ];
}

/// What the daughters of a division get of a cell state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Division {
    /// Both get the mother's value: the state is a concentration (its amount is the value
    /// times the cell's area).
    Copy,
    /// The mother's value is shared in proportion to the daughters' areas: the state is an
    /// amount, and the sum over the daughters is the mother's.
    Split,
}

impl Choice for Division {
    const CHOICES: &'static [(&'static str, Self)] =
        &[("copy", Self::Copy), ("split", Self::Split)];
}

/// How the cell states are integrated in time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellMethod {
    /// Explicit Euler: first order, stable while |1 + h lambda| <= 1.
    Euler,
    /// The classical fourth-order Runge-Kutta method.
    Rk4,
    /// RODAS4, an L-stable Rosenbrock method of order 4 (Hairer & Wanner, Solving ODEs II,
    /// sec. IV.7), for stiff systems.
    Rosenbrock,
}

impl Choice for CellMethod {
    const CHOICES: &'static [(&'static str, Self)] = &[
        ("euler", Self::Euler),
        ("rk4", Self::Rk4),
        ("rosenbrock", Self::Rosenbrock),
    ];
}

/// A flux of amount from a cell state into a species on the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Exchange {
    pub species: u32,
    /// Amount per unit time leaving the cell for the grid (negative: uptake); cell rule scope.
    pub flux: Handle,
    pub span: Span,
}

/// A state of every cell with its own time derivative.
#[derive(Debug, Clone, PartialEq)]
pub struct CellState {
    pub name: String,
    /// At the birth of a starting cell (daughters follow `division`).
    pub initial: CellValue,
    /// d state / dt as the model writes it (cell rule scope).
    pub rate: Handle,
    /// `rate` less what the exchanges carry out (divided by the area for a concentration):
    /// what the integrator follows.
    pub net_rate: Handle,
    pub division: Division,
    pub exchanges: Vec<Exchange>,
    pub span: Span,
}

/// The Jacobian of the cell system: for each row (the states' net rates, then every
/// exchange's flux in state order) its derivatives by each state and by `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct CellJacobian {
    /// Row-major: `d_states[row * states + j]` = d row / d state j.
    pub d_states: Vec<Handle>,
    pub d_time: Vec<Handle>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Trigger {
    At(f64),
    /// Global-scope condition; the event fires the first time it holds.
    When(Handle),
}

#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Remove every cell for which the cell-scope condition holds (all cells if `None`).
    Remove(Option<Handle>),
    /// Give a mutable param a new value (a global-scope expression).
    Set { param: u32, value: Handle },
    /// Give a cell state a new value in every cell (a cell-rule-scope expression).
    SetState { state: u32, value: Handle },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    pub name: String,
    pub trigger: Trigger,
    pub actions: Vec<Action>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    pub cells: Vec<String>,
    pub grid: Vec<String>,
}

#[derive(Debug, Clone)]
pub struct ModelIr {
    pub name: String,
    pub file: PathBuf,
    pub arena: Arena,
    pub params: Vec<Param>,
    pub time: Time,
    pub domain: Domain,
    pub tissue: Tissue,
    pub cell_types: Vec<String>,
    /// The colour pictures draw each cell type in, as the model names it (`cell types {
    /// blue: "#1f77b4" }`); `None`: the renderer's colour-blind-safe palette.
    pub cell_type_colours: Vec<Option<[u8; 3]>>,
    /// `growth_rate` and `max_area` first, then the model's own attributes.
    pub cell_attrs: Vec<CellAttrDef>,
    pub kinetics: Vec<Coefficient>,
    pub species: Vec<Species>,
    pub states: Vec<CellState>,
    /// d (net rates, fluxes) / d (states, t); empty rows when the model has no states.
    pub cell_jacobian: CellJacobian,
    /// Cell rules that the model sets; in the order of [`CellRuleKind::ALL`].
    pub cell_rules: Vec<(CellRuleKind, Rule)>,
    pub pair_rules: Vec<(PairRuleKind, Rule)>,
    pub mechanics: Mechanics,
    pub numerics: Numerics,
    pub events: Vec<Event>,
    pub output: Output,
}

impl ModelIr {
    /// The cell types as reports list them: each name, with its colour when the model names
    /// one (`blue (#1f77b4)`).
    pub fn cell_type_labels(&self) -> Vec<String> {
        self.cell_types
            .iter()
            .enumerate()
            .map(
                |(i, name)| match self.cell_type_colours.get(i).copied().flatten() {
                    Some(c) => format!("{name} ({})", crate::text::colour_hex(c)),
                    None => name.clone(),
                },
            )
            .collect()
    }

    /// Cutoff radius of the exterior IDW velocity interpolation: the model's, or 4 sqrt(mean
    /// Amax) (physics.md §5), with Amax = pi when the division area is not drawn.
    pub fn idw_radius(&self) -> f64 {
        self.numerics.idw_radius.unwrap_or_else(|| {
            let mean_max_area = match &self.cell_attrs[1].init {
                CellValue::Sampled(d) => d.mean(),
                CellValue::Expr(_) => std::f64::consts::PI,
            };
            4.0 * mean_max_area.sqrt()
        })
    }

    pub fn cell_rule(&self, kind: CellRuleKind) -> Option<&Rule> {
        self.cell_rules
            .iter()
            .find(|(k, _)| *k == kind)
            .map(|(_, r)| r)
    }
    pub fn pair_rule(&self, kind: PairRuleKind) -> Option<&Rule> {
        self.pair_rules
            .iter()
            .find(|(k, _)| *k == kind)
            .map(|(_, r)| r)
    }
}
