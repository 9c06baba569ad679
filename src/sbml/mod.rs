//! SBML front end: an SBML file (Level 3 Versions 1 and 2, Level 2 Version 4) read into a
//! validated, flat system of ODEs ([`OdeSystem`]) whose expressions ([`Expr`]) map onto the
//! IR's nodes. Nothing here evaluates or integrates: the engine lowers the system and
//! JIT-compiles it like any other.
//!
//! The stages, one file each: [`document`] reads the XML (with `roxmltree`) into the model as
//! written, refusing what is not supported; [`mathml`] reads MathML into expressions and
//! inlines function definitions; [`flatten`] gives the model SBML's meaning as ODEs (its
//! `initial` part the values at `t = 0`), [`order`] sorts the assignments;
//! [`system`] is the result; [`expr`] the expression type; [`error`] the located errors.
//!
//! # How SBML maps
//!
//! | SBML | becomes |
//! |---|---|
//! | compartment | a param (its `size`); an assignment if an assignment rule or initial assignment sets it; a state with a rate rule. `constant="false"` alone changes nothing (there are no events) |
//! | species changed by reactions | a state holding its **amount**: `d n / dt = Σ_r ν_r v_r`, products `+`, reactants `-` |
//! | species with a rate or assignment rule | a state or assignment holding its **concentration**, or its amount if `hasOnlySubstanceUnits` (a rate rule is `d[S]/dt`, even where the compartment varies) |
//! | species that nothing changes (boundary, constant, or in no reaction) | a param with its `initialAmount` or `initialConcentration`; its amount (constant) as an assignment where an initial assignment sets it or its compartment's size varies |
//! | a species' id in math | its concentration `n / V` (its amount if `hasOnlySubstanceUnits`), converting from what its variable holds |
//! | parameter | a param (`value`); a state with a rate rule; an assignment with an assignment rule or initial assignment |
//! | local parameter (L3 `listOfLocalParameters`, L2 kinetic law `listOfParameters`) | its number, inlined in its kinetic law, where it shadows global ids |
//! | reaction | an assignment of its kinetic law `v_r` (extent per time), which math may read by the reaction's id; `reversible` changes nothing (the law is the net rate) |
//! | species reference with an id (L3) | its stoichiometry as a symbol: a param, or an assignment or state if an initial assignment or rule sets it; `ν_r` is then that variable |
//! | rate rule | a state `d x / dt = math` on the quantity its variable holds |
//! | assignment rule | an assignment, sorted by dependency (a cycle is an error) |
//! | initial assignment | the symbol's value at `t = 0`; values at `t = 0` are evaluated in dependency order together with the assignment rules, so each state's initial value is an expression of the params |
//! | function definition | inlined at each call, with its arguments substituted |
//! | `time`, `avogadro` csymbols | [`Expr::Time`], the number 6.02214179e23 |
//! | units | ignored: values are taken as given |
//!
//! Refused, each with a located [`SbmlError::Unsupported`]: events, constraints, delays,
//! `rateOf`, algebraic rules, fast reactions, stoichiometry math, conversion factors,
//! 0-dimensional compartments, required packages (and comp and fbc), reactions without
//! kinetic law, elements and MathML the reader does not know.

pub mod document;
pub mod error;
pub mod expr;
pub mod flatten;
pub mod mathml;
pub mod order;
pub mod system;

pub use error::{Element, Location, SbmlError};
pub use expr::{BinOp, Expr, Ty, UnOp, Var};
pub use system::{Assignment, Kind, OdeSystem, Origin, Param, Quantity, Source, State, Symbol};

/// Reads SBML text into its ODE system.
pub fn read_str(text: &str) -> Result<OdeSystem, SbmlError> {
    let model = document::read_model(text)?;
    flatten::flatten(&model)
}

/// Reads an SBML file into its ODE system.
pub fn read_file(path: &std::path::Path) -> Result<OdeSystem, SbmlError> {
    let text = std::fs::read_to_string(path).map_err(|source| SbmlError::Io {
        path: path.display().to_string(),
        source,
    })?;
    read_str(&text)
}
