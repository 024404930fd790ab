//! Output files: VTK snapshots for ParaView, CSV curves.

pub mod csv;
pub mod vtk;
pub mod json_float;
