//! The FMI 3.0 co-simulation FMU: `ConeCrusher.fmu`. modelDescription.xml (repo root) is the
//! interface; [`variables`] is generated from it. [`framework`] is the model-agnostic part
//! (the state machine as allowed-mode masks, statuses, value counts, the declared ranges),
//! [`model`] the crusher behind the variables (per-variable get and set, initialization, the
//! step, the outputs); [`state`] serializes an FMU state, [`logger`] calls the importer's log
//! callback, [`exports`] is the C ABI (every function of fmi3Functions.h, each under
//! `catch_unwind`), and [`pack`] writes the archive.

pub mod exports;
pub mod fast;
pub mod framework;
pub mod logger;
pub mod model;
pub mod pack;
pub mod plant;
pub mod settings;
pub mod state;
pub mod variables;
