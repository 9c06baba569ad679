pub mod off;
pub mod vtk;
