//! The FMI 3.0 co-simulation FMU: `ConeCrusher.fmu`. modelDescription.xml (repo root) is the
//! interface; [`variables`] is generated from it, [`instance`] is the state machine and the
//! crusher behind the variables, [`state`] serializes an FMU state, [`logger`] calls the
//! importer's log callback, [`exports`] is the C ABI (every function of fmi3Functions.h, each
//! under `catch_unwind`), and [`pack`] writes the archive.

pub mod exports;
pub mod instance;
pub mod logger;
pub mod pack;
pub mod state;
pub mod variables;
