//! The flat ODE description an SBML model becomes: what [`super::flatten`] produces and the
//! lead's lowering reads.
//!
//! Evaluation at time `t` with state values `y`: the params hold their values; the
//! assignments are evaluated in order (each reads params, states, `t` and earlier
//! assignments); then each state's rate. Initial state values are expressions of the params
//! alone (SBML's initial values at `t = 0`, after initial assignments and assignment rules).

use super::error::Location;
use super::expr::{BinOp, Expr, Var};
use std::collections::BTreeMap;

/// What a species' variable holds: its amount or its concentration (amount per compartment
/// size). Other symbols hold their value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Value,
    Amount,
    Concentration,
}

/// A state variable: `d value / dt = rate`.
#[derive(Debug, Clone)]
pub struct State {
    /// The SBML id of the species, parameter or species reference.
    pub id: String,
    pub quantity: Quantity,
    /// The value at `t = 0`, an expression of the params only.
    pub initial: Expr,
    /// `d value / dt`, an expression of params, states, assignments and time.
    pub rate: Expr,
}

/// Where a param came from in the SBML file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// A compartment's `size`.
    Compartment,
    /// A global parameter's `value`.
    Parameter,
    /// A species that nothing changes: its `initialAmount` or `initialConcentration`.
    Species,
    /// A species reference's `stoichiometry` (its id is a symbol of the model).
    SpeciesReference,
}

/// A value fixed for the run, given by an attribute of the file (so that a user may set it).
#[derive(Debug, Clone)]
pub struct Param {
    pub id: String,
    pub value: f64,
    pub origin: Origin,
    pub quantity: Quantity,
}

/// Why an assignment exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// An assignment rule: the symbol's value at every time.
    Rule,
    /// A symbol that nothing changes but whose value is not one attribute: set by an initial
    /// assignment, or a species' amount from its initial concentration in a compartment whose
    /// size varies. Its value at `t = 0`, an expression of the params only, constant for the
    /// run.
    InitialValue,
    /// A reaction's kinetic law, its rate (extent per time), which SBML math may read by the
    /// reaction's id.
    Reaction,
}

/// A definition `id = expr`, evaluated before anything that reads it.
#[derive(Debug, Clone)]
pub struct Assignment {
    pub id: String,
    pub quantity: Quantity,
    pub source: Source,
    pub expr: Expr,
}

/// What an SBML id is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Compartment,
    Parameter,
    /// A species in its compartment, whose size is `compartment`. In math the species' id
    /// means its concentration, or its amount where `only_substance` (SBML's
    /// `hasOnlySubstanceUnits`).
    Species {
        compartment: Var,
        only_substance: bool,
    },
    SpeciesReference,
    Reaction,
}

/// What an SBML id became.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Symbol {
    pub kind: Kind,
    /// The variable that holds it; its [`Quantity`] is the state's, param's or assignment's.
    pub var: Var,
    pub at: Location,
}

/// An SBML model as a system of ODEs with SBML's meaning.
#[derive(Debug, Clone, Default)]
pub struct OdeSystem {
    pub model_id: String,
    pub level: u32,
    pub version: u32,
    pub states: Vec<State>,
    pub params: Vec<Param>,
    /// In evaluation order.
    pub assignments: Vec<Assignment>,
    /// Every compartment, species, parameter, reaction and species reference with an id.
    pub symbols: BTreeMap<String, Symbol>,
}

impl OdeSystem {
    /// What a variable holds.
    pub fn quantity(&self, var: Var) -> Quantity {
        match var {
            Var::State(i) => self.states[i as usize].quantity,
            Var::Param(i) => self.params[i as usize].quantity,
            Var::Assigned(i) => self.assignments[i as usize].quantity,
        }
    }

    /// The SBML id a variable stands for.
    pub fn name(&self, var: Var) -> &str {
        match var {
            Var::State(i) => &self.states[i as usize].id,
            Var::Param(i) => &self.params[i as usize].id,
            Var::Assigned(i) => &self.assignments[i as usize].id,
        }
    }

    /// A species' amount, as an expression of the system's variables.
    pub fn amount(&self, id: &str) -> Option<Expr> {
        let symbol = self.symbols.get(id)?;
        let Kind::Species { compartment, .. } = symbol.kind else {
            return None;
        };
        let v = Expr::Var(symbol.var);
        Some(match self.quantity(symbol.var) {
            Quantity::Concentration => Expr::binary(BinOp::Mul, v, Expr::Var(compartment)),
            _ => v,
        })
    }

    /// A species' concentration, as an expression of the system's variables.
    pub fn concentration(&self, id: &str) -> Option<Expr> {
        let symbol = self.symbols.get(id)?;
        let Kind::Species { compartment, .. } = symbol.kind else {
            return None;
        };
        let v = Expr::Var(symbol.var);
        Some(match self.quantity(symbol.var) {
            Quantity::Amount => Expr::binary(BinOp::Div, v, Expr::Var(compartment)),
            _ => v,
        })
    }

    /// What `id` means in SBML math: a species' concentration (its amount where it has only
    /// substance units), a reaction's rate, any other symbol's value.
    pub fn value(&self, id: &str) -> Option<Expr> {
        let symbol = self.symbols.get(id)?;
        match symbol.kind {
            Kind::Species {
                only_substance: true,
                ..
            } => self.amount(id),
            Kind::Species { .. } => self.concentration(id),
            _ => Some(Expr::Var(symbol.var)),
        }
    }

    /// The index of a param by SBML id.
    pub fn param(&self, id: &str) -> Option<usize> {
        self.params.iter().position(|p| p.id == id)
    }
}
