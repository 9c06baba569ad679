//! The constants of physics.md sections 2-4 and the per-cell and per-pair values a step needs.

use crate::ir::model::Mechanics;

/// Mechanical constants (physics.md, names as there).
#[derive(Debug, Clone, PartialEq)]
pub struct MechParams {
    /// Edge thickness h.
    pub h: f64,
    /// Adhesion hardening zone sh.
    pub sh: f64,
    /// Adhesion softening zone ss.
    pub ss: f64,
    /// Repulsion stiffness kr.
    pub kr: f64,
    /// Collision damping cc.
    pub cc: f64,
    /// Domain wall stiffness kd.
    pub kd: f64,
    /// Shape factor C of the contractility.
    pub shape_factor: f64,
    /// Edge gravity gl.
    pub gl: f64,
    /// Fluid density rho and gravity g (hydrostatics and drag).
    pub rho: f64,
    pub g: f64,
    /// Viscous damping cv and drag coefficient cd.
    pub cv: f64,
    pub cd: f64,
    pub lmax: f64,
    pub lmin: f64,
    /// Grow only while A > beta A0 (or when shrinking).
    pub beta: f64,
    pub min_area: f64,
}

impl Default for MechParams {
    fn default() -> Self {
        MechParams {
            h: 0.01,
            sh: 0.01,
            ss: 0.01,
            kr: 1e7,
            cc: 30.0,
            kd: 1e7,
            shape_factor: 1.0,
            gl: 0.0,
            rho: 0.0,
            g: 0.0,
            cv: 20.0,
            cd: 0.0,
            lmax: 0.2,
            lmin: 0.02,
            beta: 0.8,
            min_area: 0.0,
        }
    }
}

impl MechParams {
    pub fn from_model(m: &Mechanics) -> Self {
        MechParams {
            h: m.get("edge_thickness"),
            sh: m.get("hardening_zone"),
            ss: m.get("softening_zone"),
            kr: m.get("repulsion_stiffness"),
            cc: m.get("collision_damping"),
            kd: m.get("wall_stiffness"),
            shape_factor: m.get("shape_factor"),
            gl: m.get("edge_gravity"),
            rho: m.get("density"),
            g: m.get("gravity"),
            cv: m.get("damping"),
            cd: m.get("drag"),
            lmax: m.get("max_edge_length"),
            lmin: m.get("min_edge_length"),
            beta: m.get("growth_threshold"),
            min_area: m.get("min_area"),
        }
    }
    /// The explicit mechanics' stability number 2 dt sqrt(max(kr, kd)) and whether it is within
    /// [`MECHANICS_LIMIT`]. Semi-implicit Euler on x'' = -w^2 x is stable for w dt < 2; a vertex
    /// pressed against an edge feels up to about 2 kr through the edge's reaction and two
    /// contacts at once, so w^2 <= 4 kr (walls likewise with kd).
    pub fn stability_number(&self, dt: f64) -> (f64, bool) {
        let n = 2.0 * dt * self.kr.max(self.kd).sqrt();
        (n, n <= MECHANICS_LIMIT)
    }
    /// The largest stable time step by [`MechParams::stability_number`].
    pub fn stable_dt(&self) -> f64 {
        MECHANICS_LIMIT / (2.0 * self.kr.max(self.kd).sqrt())
    }
    /// Interaction range h + sh + ss.
    pub fn drmax(&self) -> f64 {
        self.h + self.sh + self.ss
    }
}

/// The limit of [`MechParams::stability_number`].
pub const MECHANICS_LIMIT: f64 = 2.0;

/// A per-cell value: one number for all cells, or one per cell.
#[derive(Debug, Clone, Copy)]
pub enum Field<'a> {
    Uniform(f64),
    PerCell(&'a [f64]),
}

impl Field<'_> {
    #[inline]
    pub fn get(&self, p: usize) -> f64 {
        match self {
            Field::Uniform(v) => *v,
            Field::PerCell(a) => a[p],
        }
    }
    /// Whether it is zero for every cell (the force it scales can be skipped).
    pub fn is_zero(&self) -> bool {
        match self {
            Field::Uniform(v) => *v == 0.0,
            Field::PerCell(a) => a.iter().all(|&v| v == 0.0),
        }
    }
}

/// A value per pair of cells in contact.
pub enum PairField<'a> {
    Uniform(f64),
    /// By the two cells' types: `table[type_a * types + type_b]`.
    ByType {
        table: &'a [f64],
        types: usize,
    },
    /// Any function of the two cell indices (must be symmetric to conserve momentum).
    Fn(&'a (dyn Fn(usize, usize) -> f64 + Sync)),
}

impl PairField<'_> {
    #[inline]
    pub fn get(&self, a: usize, b: usize, cell_type: &[u32]) -> f64 {
        match self {
            PairField::Uniform(v) => *v,
            PairField::ByType { table, types } => {
                table[cell_type[a] as usize * types + cell_type[b] as usize]
            }
            PairField::Fn(f) => f(a, b),
        }
    }
    pub fn is_zero(&self) -> bool {
        match self {
            PairField::Uniform(v) => *v == 0.0,
            PairField::ByType { table, .. } => table.iter().all(|&v| v == 0.0),
            PairField::Fn(_) => false,
        }
    }
}

/// What the model sets per cell and per pair for one step (from rules, attributes or
/// constants).
pub struct CellInputs<'a> {
    pub area_stiffness: Field<'a>,
    pub contractility: Field<'a>,
    pub line_tension: Field<'a>,
    pub bending_stiffness: Field<'a>,
    pub growth_rate: Field<'a>,
    pub max_area: Field<'a>,
    /// A model-defined acceleration per cell (e.g. chemotaxis), the same for all its vertices.
    pub acceleration: Option<(&'a [f64], &'a [f64])>,
    pub adhesion: PairField<'a>,
    pub friction: PairField<'a>,
}

impl CellInputs<'static> {
    /// physics.md's defaults, with the given growth rate and division area for every cell.
    pub fn defaults(growth_rate: f64, max_area: f64) -> Self {
        CellInputs {
            area_stiffness: Field::Uniform(1e5),
            contractility: Field::Uniform(1e4),
            line_tension: Field::Uniform(1e4),
            bending_stiffness: Field::Uniform(0.0),
            growth_rate: Field::Uniform(growth_rate),
            max_area: Field::Uniform(max_area),
            acceleration: None,
            adhesion: PairField::Uniform(1e6),
            friction: PairField::Uniform(0.0),
        }
    }
}
