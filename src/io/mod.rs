pub mod off;
pub mod vtk;
pub mod cells;
