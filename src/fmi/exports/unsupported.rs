//! The functions of interfaces this FMU does not have (model exchange, scheduled execution,
//! event and configuration modes, clocks, derivatives): each logs why and returns fmi3Error.

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use super::with;
use crate::fmi::framework::Failure;
use fmi_sys::fmi3::*;

/// An unsupported call on an instance: log why, return fmi3Error.
macro_rules! unsupported {
    ($fname:ident, $why:literal $(, $arg:ident : $t:ty)*) => {
        #[no_mangle]
        pub unsafe extern "C" fn $fname(instance: fmi3Instance $(, $arg: $t)*) -> fmi3Status {
            $(let _ = $arg;)*
            with(instance, stringify!($fname), |_| Err(Failure::error($why)))
        }
    };
}

unsupported!(fmi3GetBinary, "the FMU has no Binary variables",
    a: *const fmi3ValueReference, b: usize, c: *mut usize, d: *mut fmi3Binary, e: usize);
unsupported!(fmi3SetBinary, "the FMU has no Binary variables",
    a: *const fmi3ValueReference, b: usize, c: *const usize, d: *const fmi3Binary, e: usize);
unsupported!(fmi3GetClock, "the FMU has no clocks",
    a: *const fmi3ValueReference, b: usize, c: *mut fmi3Clock);
unsupported!(fmi3SetClock, "the FMU has no clocks",
    a: *const fmi3ValueReference, b: usize, c: *const fmi3Clock);
unsupported!(fmi3GetNumberOfVariableDependencies,
    "variable dependencies are not provided (ModelStructure lists none)",
    a: fmi3ValueReference, b: *mut usize);
unsupported!(fmi3GetVariableDependencies,
    "variable dependencies are not provided (ModelStructure lists none)",
    a: fmi3ValueReference, b: *mut usize, c: *mut fmi3ValueReference, d: *mut usize,
    e: *mut fmi3DependencyKind, f: usize);
unsupported!(fmi3GetDirectionalDerivative,
    "directional derivatives are not provided (providesDirectionalDerivatives is false)",
    a: *const fmi3ValueReference, b: usize, c: *const fmi3ValueReference, d: usize,
    e: *const fmi3Float64, f: usize, g: *mut fmi3Float64, i: usize);
unsupported!(fmi3GetAdjointDerivative,
    "adjoint derivatives are not provided (providesAdjointDerivatives is false)",
    a: *const fmi3ValueReference, b: usize, c: *const fmi3ValueReference, d: usize,
    e: *const fmi3Float64, f: usize, g: *mut fmi3Float64, i: usize);
unsupported!(
    fmi3EnterConfigurationMode,
    "the FMU has no structural parameters"
);
unsupported!(
    fmi3ExitConfigurationMode,
    "the FMU has no structural parameters"
);
unsupported!(fmi3GetIntervalDecimal, "the FMU has no clocks",
    a: *const fmi3ValueReference, b: usize, c: *mut fmi3Float64, d: *mut fmi3IntervalQualifier);
unsupported!(fmi3GetIntervalFraction, "the FMU has no clocks",
    a: *const fmi3ValueReference, b: usize, c: *mut fmi3UInt64, d: *mut fmi3UInt64,
    e: *mut fmi3IntervalQualifier);
unsupported!(fmi3GetShiftDecimal, "the FMU has no clocks",
    a: *const fmi3ValueReference, b: usize, c: *mut fmi3Float64);
unsupported!(fmi3GetShiftFraction, "the FMU has no clocks",
    a: *const fmi3ValueReference, b: usize, c: *mut fmi3UInt64, d: *mut fmi3UInt64);
unsupported!(fmi3SetIntervalDecimal, "the FMU has no clocks",
    a: *const fmi3ValueReference, b: usize, c: *const fmi3Float64);
unsupported!(fmi3SetIntervalFraction, "the FMU has no clocks",
    a: *const fmi3ValueReference, b: usize, c: *const fmi3UInt64, d: *const fmi3UInt64);
unsupported!(fmi3SetShiftDecimal, "the FMU has no clocks",
    a: *const fmi3ValueReference, b: usize, c: *const fmi3Float64);
unsupported!(fmi3SetShiftFraction, "the FMU has no clocks",
    a: *const fmi3ValueReference, b: usize, c: *const fmi3UInt64, d: *const fmi3UInt64);
unsupported!(fmi3EvaluateDiscreteStates, "the FMU has no event mode");
unsupported!(fmi3UpdateDiscreteStates, "the FMU has no event mode",
    a: *mut fmi3Boolean, b: *mut fmi3Boolean, c: *mut fmi3Boolean, d: *mut fmi3Boolean,
    e: *mut fmi3Boolean, f: *mut fmi3Float64);
unsupported!(
    fmi3EnterEventMode,
    "the FMU has no event mode (hasEventMode is false)"
);
unsupported!(
    fmi3EnterStepMode,
    "the FMU has no event mode, so it never leaves step mode"
);
unsupported!(
    fmi3EnterContinuousTimeMode,
    "model exchange is not supported"
);
unsupported!(fmi3CompletedIntegratorStep, "model exchange is not supported",
    a: fmi3Boolean, b: *mut fmi3Boolean, c: *mut fmi3Boolean);
unsupported!(fmi3SetTime, "model exchange is not supported", a: fmi3Float64);
unsupported!(fmi3SetContinuousStates, "model exchange is not supported",
    a: *const fmi3Float64, b: usize);
unsupported!(fmi3GetContinuousStateDerivatives, "model exchange is not supported",
    a: *mut fmi3Float64, b: usize);
unsupported!(fmi3GetEventIndicators, "model exchange is not supported",
    a: *mut fmi3Float64, b: usize);
unsupported!(fmi3GetContinuousStates, "model exchange is not supported",
    a: *mut fmi3Float64, b: usize);
unsupported!(fmi3GetNominalsOfContinuousStates, "model exchange is not supported",
    a: *mut fmi3Float64, b: usize);
unsupported!(fmi3GetNumberOfEventIndicators, "model exchange is not supported", a: *mut usize);
unsupported!(fmi3GetNumberOfContinuousStates, "model exchange is not supported", a: *mut usize);
unsupported!(fmi3GetOutputDerivatives,
    "output derivatives are not provided (maxOutputDerivativeOrder is 0)",
    a: *const fmi3ValueReference, b: usize, c: *const fmi3Int32, d: *mut fmi3Float64, e: usize);
unsupported!(fmi3ActivateModelPartition, "scheduled execution is not supported",
    a: fmi3ValueReference, b: fmi3Float64);
