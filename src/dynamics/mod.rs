//! Systems of ODEs inside cells (a model's `state`s): the integrators, stepping a batch of
//! cells at once ([`step`]), an adaptive driver with tolerances ([`adaptive`]), the methods'
//! orders and stability ([`method`]), how stiff a model's system is ([`stiffness`]), and the
//! small dense linear algebra of the stiff method ([`dense`], [`tableau`]).

pub mod adaptive;
pub mod dense;
pub mod method;
pub mod step;
pub mod stiffness;
pub mod tableau;
