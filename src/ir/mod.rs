//! The typed intermediate representation: scalar expression nodes in an arena, and the
//! checked model that refers to them.

pub mod deriv;
pub mod dump;
pub mod expr;
pub mod model;
pub mod ops;

pub use expr::{Arena, Handle, Input, Node, Ty};
pub use model::ModelIr;
