//! The C ABI of the FMU: every function declared in fmi3Functions.h, with the types of
//! `fmi-sys`. Each runs under `catch_unwind`: a panic becomes fmi3Fatal and a log message,
//! never an unwind into the importer. Functions of interfaces this FMU does not implement
//! (model exchange, scheduled execution, event and configuration modes, clocks, derivatives)
//! log why and return fmi3Error.

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

mod fmu_state;
mod resident;
mod unsupported;
mod values;

use super::framework::{Failure, Outcome, Severity};
use super::logger::Logger;
use super::model::Instance;
use fmi_sys::fmi3::*;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// What an `fmi3Instance` points to.
pub struct Handle {
    /// The instance.
    pub inst: Instance,
    /// The importer's logger.
    pub log: Logger,
    /// Strings returned by the last fmi3GetString (valid until the next call).
    strings: Vec<CString>,
}

const OK: fmi3Status = fmi3Status_fmi3OK;
const WARNING: fmi3Status = fmi3Status_fmi3Warning;
const ERROR: fmi3Status = fmi3Status_fmi3Error;
const FATAL: fmi3Status = fmi3Status_fmi3Fatal;

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

/// Run `f` on the instance behind `instance`, catching panics, logging failures.
fn with(
    instance: fmi3Instance,
    call: &str,
    f: impl FnOnce(&mut Handle) -> Outcome<()>,
) -> fmi3Status {
    if instance.is_null() {
        return ERROR;
    }
    let ptr = instance as *mut Handle;
    // SAFETY: a non-null fmi3Instance is a Handle this library made and has not freed.
    let r = catch_unwind(AssertUnwindSafe(|| f(unsafe { &mut *ptr })));
    // SAFETY: as above; the closure's borrow has ended.
    let h = unsafe { &mut *ptr };
    match r {
        Ok(Ok(())) => OK,
        Ok(Err(fail)) => report(h, call, &fail),
        Err(p) => {
            h.inst.set_fatal();
            let msg = format!("{call}: internal error: {}", panic_text(p.as_ref()));
            h.log.log(FATAL, "logStatusFatal", &msg);
            FATAL
        }
    }
}

fn report(h: &mut Handle, call: &str, fail: &Failure) -> fmi3Status {
    let status = match fail.severity {
        Severity::Warning => WARNING,
        Severity::Error => ERROR,
        Severity::Fatal => {
            h.inst.set_fatal();
            FATAL
        }
    };
    let msg = format!("{}: {call}: {}", h.inst.name, fail.message);
    h.log.log(status, Logger::category(status), &msg);
    status
}

/// A slice from a C array (empty when `n` is 0; an error when the pointer is null).
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Outcome<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Failure::error(format!("{what} is NULL")));
    }
    // SAFETY: the importer passes `n` valid elements at `p` (FMI 3.0 calling convention).
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A mutable slice from a C array.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Outcome<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(Failure::error(format!("{what} is NULL")));
    }
    // SAFETY: as for `slice`, writable.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A C string, or an error naming it.
unsafe fn text(p: fmi3String, what: &str) -> Result<String, String> {
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    // SAFETY: the importer passes a NUL-terminated string.
    Ok(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

static VERSION: &[u8] = b"3.0\0";

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    VERSION.as_ptr() as *const c_char
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    with(instance, "fmi3SetDebugLogging", |h| {
        let cats = unsafe { slice(categories, nCategories, "categories") }?;
        let mut names = Vec::new();
        for &c in cats {
            let name = unsafe { text(c, "category") }.map_err(Failure::error)?;
            if !super::logger::CATEGORIES.contains(&name.as_str()) {
                return Err(Failure::error(format!(
                    "unknown log category '{name}' (known: {})",
                    super::logger::CATEGORIES.join(", ")
                )));
            }
            names.push(name);
        }
        h.log.on = loggingOn;
        h.log.enabled = if names.is_empty() {
            super::logger::CATEGORIES
                .iter()
                .map(|c| c.to_string())
                .collect()
        } else {
            names
        };
        Ok(())
    })
}

/// Log through a callback that has no instance yet.
fn log_without_instance(log: fmi3LogMessageCallback, env: fmi3InstanceEnvironment, msg: &str) {
    Logger::new(log, env, true).log(ERROR, "logStatusError", msg);
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    log_without_instance(
        logMessage,
        instanceEnvironment,
        "ConeCrusher is a co-simulation FMU: model exchange is not supported",
    );
    std::ptr::null_mut()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _clockUpdate: fmi3ClockUpdateCallback,
    _lockPreemption: fmi3LockPreemptionCallback,
    _unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    log_without_instance(
        logMessage,
        instanceEnvironment,
        "ConeCrusher is a co-simulation FMU: scheduled execution is not supported",
    );
    std::ptr::null_mut()
}

/// The resources folder from the importer's `resourcePath` (a path, or a file URI as some
/// importers of FMI 2.0 habit pass).
fn resources_dir(p: &str) -> PathBuf {
    let p = p.strip_prefix("file://").unwrap_or(p);
    PathBuf::from(p)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    _earlyReturnAllowed: fmi3Boolean,
    _requiredIntermediateVariables: *const fmi3ValueReference,
    _nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    let made = catch_unwind(AssertUnwindSafe(|| -> Result<Box<Handle>, String> {
        let name = unsafe { text(instanceName, "instanceName") }?;
        let token = unsafe { text(instantiationToken, "instantiationToken") }?;
        let res = unsafe { text(resourcePath, "resourcePath") }
            .map_err(|e| format!("{e}: the FMU needs its resources folder for the scene"))?;
        if eventModeUsed {
            return Err("event mode is not supported (hasEventMode is false)".into());
        }
        let inst = Instance::new(&name, &token, &resources_dir(&res))
            .map_err(|e| format!("{name}: {e}"))?;
        let log = Logger::new(logMessage, instanceEnvironment, loggingOn);
        if let Err(e) = resident::pin() {
            log.log(WARNING, Logger::category(WARNING), &format!("{name}: {e}"));
        }
        log.event(&format!(
            "{name}: instantiated with scene {}",
            inst.model().settings.scene
        ));
        Ok(Box::new(Handle {
            inst,
            log,
            strings: Vec::new(),
        }))
    }));
    match made {
        Ok(Ok(h)) => Box::into_raw(h) as fmi3Instance,
        Ok(Err(msg)) => {
            log_without_instance(logMessage, instanceEnvironment, &msg);
            std::ptr::null_mut()
        }
        Err(p) => {
            let msg = format!(
                "fmi3InstantiateCoSimulation: internal error: {}",
                panic_text(p.as_ref())
            );
            Logger::new(logMessage, instanceEnvironment, true).log(FATAL, "logStatusFatal", &msg);
            std::ptr::null_mut()
        }
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    if instance.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: made by Box::into_raw in fmi3InstantiateCoSimulation, freed once.
        drop(unsafe { Box::from_raw(instance as *mut Handle) });
    }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    _toleranceDefined: fmi3Boolean,
    _tolerance: fmi3Float64,
    startTime: fmi3Float64,
    _stopTimeDefined: fmi3Boolean,
    _stopTime: fmi3Float64,
) -> fmi3Status {
    with(instance, "fmi3EnterInitializationMode", |h| {
        h.inst.enter_initialization(startTime)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    with(instance, "fmi3ExitInitializationMode", |h| {
        let done = h.inst.exit_initialization();
        h.log.event(&format!(
            "{}: initialized, step mode, backend {}",
            h.inst.name,
            h.inst.model().backend_in_use()
        ));
        done
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    with(instance, "fmi3Terminate", |h| h.inst.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    with(instance, "fmi3Reset", |h| h.inst.reset())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    with(instance, "fmi3DoStep", |h| {
        let r = h
            .inst
            .do_step(currentCommunicationPoint, communicationStepSize);
        let reached = h.inst.time();
        // SAFETY: each output pointer is either NULL or points to one writable value.
        unsafe {
            if !eventHandlingNeeded.is_null() {
                *eventHandlingNeeded = false;
            }
            if !terminateSimulation.is_null() {
                *terminateSimulation = false;
            }
            if !earlyReturn.is_null() {
                *earlyReturn = false;
            }
            if !lastSuccessfulTime.is_null() {
                *lastSuccessfulTime = reached;
            }
        }
        r.map(|_| ())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    static SEEN: Mutex<Vec<(fmi3Status, String)>> = Mutex::new(Vec::new());

    unsafe extern "C" fn collect(
        _env: fmi3InstanceEnvironment,
        status: fmi3Status,
        _category: fmi3String,
        message: fmi3String,
    ) {
        let m = unsafe { CStr::from_ptr(message) }
            .to_string_lossy()
            .into_owned();
        if let Ok(mut v) = SEEN.lock() {
            v.push((status, m));
        }
    }

    #[test]
    fn a_panic_becomes_fatal_and_a_log_message_and_only_free_is_left() -> Result<(), String> {
        let res = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("resources");
        let inst = Instance::new("p", super::super::variables::INSTANTIATION_TOKEN, &res)
            .map_err(|e| format!("instance: {e:?}"))?;
        let h = Box::new(Handle {
            inst,
            log: Logger::new(Some(collect), std::ptr::null_mut(), false),
            strings: Vec::new(),
        });
        let ptr = Box::into_raw(h) as fmi3Instance;
        let status = with(ptr, "fmi3Test", |_| {
            let empty: Vec<u8> = std::hint::black_box(Vec::new());
            // Indexing past the end panics (the panic under test).
            let _byte = empty[3];
            Ok(())
        });
        assert_eq!(status, FATAL);
        let seen = SEEN.lock().map(|v| v.clone()).unwrap_or_default();
        assert!(
            seen.iter()
                .any(|(s, m)| *s == FATAL && m.contains("index out of bounds")),
            "{seen:?}"
        );
        // After the fatal error nothing but free works.
        let st = unsafe { fmi3EnterInitializationMode(ptr, false, 0.0, 0.0, false, 0.0) };
        assert_eq!(st, ERROR);
        unsafe { fmi3FreeInstance(ptr) };
        Ok(())
    }
}
