pub mod cells;
pub mod off;
pub mod render;
pub mod vtk;
pub mod vtk_read;
