//! Errors of the engine: values with messages that name the body and the cause.

use std::fmt;

/// Why a step could not be taken or completed.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum DemError {
    /// A position, velocity, force or orientation became NaN or infinite.
    NonFinite {
        /// Body index.
        body: usize,
        /// Which quantity (e.g. "velocity").
        quantity: &'static str,
        /// Step number at which it was found.
        step: u64,
    },
    /// Total energy grew with no work put in: the scheme is unstable.
    EnergyGrowth {
        /// The body with the largest kinetic energy at detection.
        body: usize,
        /// Energy gained, J.
        gain_j: f64,
        /// Energy scale of the run, J.
        reference_j: f64,
        /// Step number.
        step: u64,
        /// Time step in use, s.
        dt: f64,
        /// Estimated critical time step, s.
        dt_crit: f64,
    },
    /// The requested time step exceeds the estimated critical one.
    UnstableTimeStep {
        /// Requested, s.
        dt: f64,
        /// Critical estimate, s.
        dt_crit: f64,
    },
    /// Bad input (scene, material, settings).
    Invalid(String),
}

impl fmt::Display for DemError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DemError::NonFinite { body, quantity, step } => {
                write!(f, "non-finite {quantity} of body {body} at step {step}: the simulation is unstable (reduce the time step)")
            }
            DemError::EnergyGrowth {
                body,
                gain_j,
                reference_j,
                step,
                dt,
                dt_crit,
            } => write!(
                f,
                "energy grew by {gain_j:.3e} J (run scale {reference_j:.3e} J) with no work put in, at step {step}; \
                 fastest body {body}; dt = {dt:.3e} s against an estimated critical {dt_crit:.3e} s: the integration is unstable"
            ),
            DemError::UnstableTimeStep { dt, dt_crit } => write!(
                f,
                "time step {dt:.3e} s exceeds the estimated critical time step {dt_crit:.3e} s ({:.2}×); use a safety fraction below 1",
                dt / dt_crit
            ),
            DemError::Invalid(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for DemError {}

impl From<String> for DemError {
    fn from(s: String) -> Self {
        DemError::Invalid(s)
    }
}
