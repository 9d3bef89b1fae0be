//! The C declarations a master needs to load the FMU's shared library: the status and
//! handle types and the callback struct of fmi2Instantiate. Shared by the C-ABI tests and
//! the benchmarks, which each add their own logger.

#![allow(non_camel_case_types)]

use std::ffi::{c_char, c_int, c_uint, c_void};

pub type Status = c_int;
pub const OK: Status = 0;
pub const WARNING: Status = 1;
pub const DISCARD: Status = 2;
pub const ERROR: Status = 3;
pub const FATAL: Status = 4;

/// fmi2Component.
pub type Comp = *mut c_void;
/// fmi2ValueReference.
pub type Vr = c_uint;

/// fmi2CallbackLogger as the standard declares it: C-variadic.
pub type VariadicLogger =
    unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, ...);

/// A logger that stable Rust can define. The FMU always logs with the format "%s" and one
/// string argument, which on x86-64 System V arrives in the same register as a sixth
/// pointer parameter, so a fixed-arity function reads it correctly.
pub type FixedLogger = unsafe extern "C" fn(
    *mut c_void,
    *const c_char,
    Status,
    *const c_char,
    *const c_char,
    *const c_char,
);

/// fmi2CallbackFunctions.
#[repr(C)]
pub struct Callbacks {
    logger: Option<VariadicLogger>,
    allocate: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: *const c_void,
    env: *mut c_void,
}

impl Callbacks {
    /// Callbacks with `logger` (called with `env` as its first argument), no memory
    /// functions (the FMU allocates with Rust's allocator and never calls them) and no
    /// step-finished callback.
    pub fn new(logger: FixedLogger, env: *mut c_void) -> Callbacks {
        Callbacks {
            // SAFETY: see FixedLogger; the FMU only ever passes one "%s" argument.
            logger: Some(unsafe { std::mem::transmute::<FixedLogger, VariadicLogger>(logger) }),
            allocate: None,
            free: None,
            step_finished: std::ptr::null(),
            env,
        }
    }

    /// The logger these callbacks carry (the FMI 3.0 test harness hands each logMessage on
    /// to it).
    pub fn logger(&self) -> Option<VariadicLogger> {
        self.logger
    }

    /// The environment the logger is called with.
    pub fn env(&self) -> *mut c_void {
        self.env
    }
}
