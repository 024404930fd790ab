//! Output files: VTK snapshots for ParaView, CSV curves.

pub mod csv;
pub mod vtk;
