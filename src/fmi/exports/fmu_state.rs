//! fmi3Get/Set/FreeFMUState and their serialization: complete copies of the instance's state,
//! handed to the importer as opaque pointers.

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use super::{slice, slice_mut, with};
use crate::fmi::framework::Failure;
use crate::fmi::model::Core;
use crate::fmi::state;
use fmi_sys::fmi3::*;

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    with(instance, "fmi3GetFMUState", |h| {
        if FMUState.is_null() {
            return Err(Failure::error("FMUState is NULL"));
        }
        let core = h.inst.get_state()?;
        // SAFETY: FMUState points to a writable fmi3FMUState, NULL or one made here.
        unsafe {
            let old = *FMUState;
            if old.is_null() {
                *FMUState = Box::into_raw(Box::new(core)) as fmi3FMUState;
            } else {
                *(old as *mut Core) = core;
            }
        }
        h.log.event(&format!(
            "{}: state saved at {} s",
            h.inst.name,
            h.inst.time()
        ));
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
) -> fmi3Status {
    with(instance, "fmi3SetFMUState", |h| {
        if FMUState.is_null() {
            return Err(Failure::error("FMUState is NULL"));
        }
        // SAFETY: a state made by fmi3GetFMUState or fmi3DeserializeFMUState.
        let core = unsafe { &*(FMUState as *const Core) };
        h.inst.set_state(core)?;
        h.log.event(&format!(
            "{}: state restored at {} s",
            h.inst.name, core.time
        ));
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    with(instance, "fmi3FreeFMUState", |_| {
        if FMUState.is_null() {
            return Ok(());
        }
        // SAFETY: FMUState points to a state made here (or NULL); it is freed once and
        // cleared.
        unsafe {
            let s = *FMUState;
            if !s.is_null() {
                drop(Box::from_raw(s as *mut Core));
                *FMUState = std::ptr::null_mut();
            }
        }
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    with(instance, "fmi3SerializedFMUStateSize", |_| {
        if FMUState.is_null() || size.is_null() {
            return Err(Failure::error("FMUState or size is NULL"));
        }
        // SAFETY: a state made here; `size` is writable.
        let core = unsafe { &*(FMUState as *const Core) };
        let bytes = state::to_bytes(core).map_err(Failure::error)?;
        unsafe { *size = bytes.len() };
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    serializedState: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    with(instance, "fmi3SerializeFMUState", |_| {
        if FMUState.is_null() {
            return Err(Failure::error("FMUState is NULL"));
        }
        // SAFETY: a state made here.
        let core = unsafe { &*(FMUState as *const Core) };
        let bytes = state::to_bytes(core).map_err(Failure::error)?;
        if bytes.len() != size {
            return Err(Failure::error(format!(
                "size is {size} bytes, the state needs {} (ask fmi3SerializedFMUStateSize)",
                bytes.len()
            )));
        }
        let out = unsafe { slice_mut(serializedState, size, "serializedState") }?;
        out.copy_from_slice(&bytes);
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    serializedState: *const fmi3Byte,
    size: usize,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    with(instance, "fmi3DeserializeFMUState", |_| {
        if FMUState.is_null() {
            return Err(Failure::error("FMUState is NULL"));
        }
        let bytes = unsafe { slice(serializedState, size, "serializedState") }?;
        let core = state::from_bytes(bytes).map_err(Failure::error)?;
        // SAFETY: FMUState points to a writable fmi3FMUState, NULL or one made here.
        unsafe {
            let old = *FMUState;
            if old.is_null() {
                *FMUState = Box::into_raw(Box::new(core)) as fmi3FMUState;
            } else {
                *(old as *mut Core) = core;
            }
        }
        Ok(())
    })
}
