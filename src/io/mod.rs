//! Output files: VTK snapshots for ParaView, CSV curves.

pub mod csv;
pub mod json_float;
pub mod vtk;
