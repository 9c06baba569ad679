pub mod cells;
pub mod off;
pub mod vtk;
