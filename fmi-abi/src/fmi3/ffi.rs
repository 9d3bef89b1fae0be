//! The C types of FMI 3.0 (fmi3PlatformTypes.h, fmi3FunctionTypes.h), written from the
//! standard's text. `fmi3Boolean` is C's `bool`: one byte, declared here as `u8` so that a
//! byte the master leaves at another value than 0 or 1 is read as "true", not as an
//! invalid Rust `bool`.

#![allow(non_camel_case_types)]

use crate::ffi::fmi2Status;
use std::ffi::{c_char, c_void};

pub type fmi3Instance = *mut c_void;
pub type fmi3InstanceEnvironment = *mut c_void;
pub type fmi3FMUState = *mut c_void;
pub type fmi3ValueReference = u32;
pub type fmi3Float32 = f32;
pub type fmi3Float64 = f64;
pub type fmi3Int8 = i8;
pub type fmi3UInt8 = u8;
pub type fmi3Int16 = i16;
pub type fmi3UInt16 = u16;
pub type fmi3Int32 = i32;
pub type fmi3UInt32 = u32;
pub type fmi3Int64 = i64;
pub type fmi3UInt64 = u64;
pub type fmi3Boolean = u8;
pub type fmi3Char = c_char;
pub type fmi3String = *const fmi3Char;
pub type fmi3Byte = u8;
pub type fmi3Binary = *const fmi3Byte;
/// A clock's activation: a C `bool`.
pub type fmi3Clock = u8;

pub const FMI3_TRUE: fmi3Boolean = 1;
pub const FMI3_FALSE: fmi3Boolean = 0;

/// fmi3Status: fmi2Status without fmi2Pending, with the same values.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum fmi3Status {
    fmi3OK = 0,
    fmi3Warning = 1,
    fmi3Discard = 2,
    fmi3Error = 3,
    fmi3Fatal = 4,
}

/// The layer works in fmi2Status; this is the one place it becomes an fmi3Status.
/// fmi2Pending, which the layer never produces, would be an error.
pub fn status3(s: fmi2Status) -> fmi3Status {
    match s {
        fmi2Status::fmi2OK => fmi3Status::fmi3OK,
        fmi2Status::fmi2Warning => fmi3Status::fmi3Warning,
        fmi2Status::fmi2Discard => fmi3Status::fmi3Discard,
        fmi2Status::fmi2Error | fmi2Status::fmi2Pending => fmi3Status::fmi3Error,
        fmi2Status::fmi2Fatal => fmi3Status::fmi3Fatal,
    }
}

/// fmi3DependencyKind (a C enum: an int).
pub type fmi3DependencyKind = std::ffi::c_int;
/// fmi3IntervalQualifier (a C enum: an int).
pub type fmi3IntervalQualifier = std::ffi::c_int;

pub type fmi3LogMessageCallback =
    Option<unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String)>;
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        fmi3InstanceEnvironment,
        fmi3Float64,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Float64,
    ),
>;
pub type fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(fmi3InstanceEnvironment)>;
pub type fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;
pub type fmi3UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;
