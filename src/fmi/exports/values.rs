//! fmi3Get{Type} and fmi3Set{Type}: the value arrays of the importer handed to the instance,
//! and the types the FMU has no variables of.

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use super::{slice, slice_mut, text, with};
use crate::fmi::framework::Failure;
use fmi_sys::fmi3::*;
use std::ffi::CString;

macro_rules! getter {
    ($fname:ident, $t:ty, $method:ident) => {
        #[no_mangle]
        pub unsafe extern "C" fn $fname(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut $t,
            nValues: usize,
        ) -> fmi3Status {
            with(instance, stringify!($fname), |h| {
                let vrs = unsafe { slice(valueReferences, nValueReferences, "valueReferences") }?;
                let out = unsafe { slice_mut(values, nValues, "values") }?;
                h.inst.$method(vrs, out)
            })
        }
    };
}

macro_rules! setter {
    ($fname:ident, $t:ty, $method:ident) => {
        #[no_mangle]
        pub unsafe extern "C" fn $fname(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const $t,
            nValues: usize,
        ) -> fmi3Status {
            with(instance, stringify!($fname), |h| {
                let vrs = unsafe { slice(valueReferences, nValueReferences, "valueReferences") }?;
                let vals = unsafe { slice(values, nValues, "values") }?;
                h.inst.$method(vrs, vals)
            })
        }
    };
}

getter!(fmi3GetFloat64, fmi3Float64, get_f64);
setter!(fmi3SetFloat64, fmi3Float64, set_f64);
getter!(fmi3GetBoolean, fmi3Boolean, get_bool);
getter!(fmi3GetUInt64, fmi3UInt64, get_u64);
setter!(fmi3SetUInt64, fmi3UInt64, set_u64);
getter!(fmi3GetInt32, fmi3Int32, get_i32);
setter!(fmi3SetInt32, fmi3Int32, set_i32);

/// Get/Set of a type the FMU has no variables of: any value reference is an error.
macro_rules! absent_type {
    ($get:ident, $set:ident, $t:ty, $name:literal) => {
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            _values: *mut $t,
            _nValues: usize,
        ) -> fmi3Status {
            with(instance, stringify!($get), |_| {
                let vrs = unsafe { slice(valueReferences, nValueReferences, "valueReferences") }?;
                if vrs.is_empty() {
                    Ok(())
                } else {
                    Err(Failure::error(concat!(
                        "the FMU has no ",
                        $name,
                        " variables"
                    )))
                }
            })
        }

        #[no_mangle]
        pub unsafe extern "C" fn $set(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            _values: *const $t,
            _nValues: usize,
        ) -> fmi3Status {
            with(instance, stringify!($set), |_| {
                let vrs = unsafe { slice(valueReferences, nValueReferences, "valueReferences") }?;
                if vrs.is_empty() {
                    Ok(())
                } else {
                    Err(Failure::error(concat!(
                        "the FMU has no ",
                        $name,
                        " variables"
                    )))
                }
            })
        }
    };
}

absent_type!(fmi3GetFloat32, fmi3SetFloat32, fmi3Float32, "Float32");
absent_type!(fmi3GetInt8, fmi3SetInt8, fmi3Int8, "Int8");
absent_type!(fmi3GetUInt8, fmi3SetUInt8, fmi3UInt8, "UInt8");
absent_type!(fmi3GetInt16, fmi3SetInt16, fmi3Int16, "Int16");
absent_type!(fmi3GetUInt16, fmi3SetUInt16, fmi3UInt16, "UInt16");
absent_type!(fmi3GetUInt32, fmi3SetUInt32, fmi3UInt32, "UInt32");
absent_type!(fmi3GetInt64, fmi3SetInt64, fmi3Int64, "Int64");

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *const fmi3Boolean,
    _nValues: usize,
) -> fmi3Status {
    with(instance, "fmi3SetBoolean", |_| {
        let vrs = unsafe { slice(valueReferences, nValueReferences, "valueReferences") }?;
        if vrs.is_empty() {
            Ok(())
        } else {
            Err(Failure::error(
                "the only Boolean variable, choked, is an output",
            ))
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetString(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3String,
    nValues: usize,
) -> fmi3Status {
    with(instance, "fmi3GetString", |h| {
        let vrs = unsafe { slice(valueReferences, nValueReferences, "valueReferences") }?;
        let out = unsafe { slice_mut(values, nValues, "values") }?;
        if out.len() != vrs.len() {
            return Err(Failure::error(format!(
                "nValues is {} but {} String variables were asked for",
                out.len(),
                vrs.len()
            )));
        }
        let got = h.inst.get_string(vrs)?;
        h.strings = got
            .into_iter()
            .map(|s| CString::new(s.replace('\0', " ")).unwrap_or_default())
            .collect();
        for (o, s) in out.iter_mut().zip(&h.strings) {
            *o = s.as_ptr();
        }
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetString(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3String,
    nValues: usize,
) -> fmi3Status {
    with(instance, "fmi3SetString", |h| {
        let vrs = unsafe { slice(valueReferences, nValueReferences, "valueReferences") }?;
        let vals = unsafe { slice(values, nValues, "values") }?;
        let strs = vals
            .iter()
            .map(|&p| unsafe { text(p, "value") })
            .collect::<Result<Vec<_>, _>>()
            .map_err(Failure::error)?;
        h.inst.set_string(vrs, &strs)?;
        h.log
            .event(&format!("{}: strings set: {strs:?}", h.inst.name));
        Ok(())
    })
}
