//! The machine around the engine: a cone crusher's geometry and gyration, feed, discharge and
//! the revolution-averaged responses (power, pressure, throughput, PSD), read from a scene
//! file. [`Crusher`] is the narrow API the CLI and the FMU use.

pub mod accuracy;
pub mod backend;
pub mod capacity;
pub mod chart;
pub mod checkpoint;
pub mod discharge;
pub mod feed;
pub mod feed_psd;
pub mod input_step;
pub mod machine;
pub mod on_device;
pub mod preset;
pub mod psd;
pub mod replicates;
pub mod report;
pub mod resolution;
pub mod scene;
pub mod sensors;
pub mod sim;
pub mod sweep_chart;

pub use backend::{Backend, BackendChoice, Selection};
pub use machine::Machine;
pub use scene::Scene;
pub use sim::{Crusher, Outputs};
