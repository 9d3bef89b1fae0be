//! The two C surfaces of the library - FMI 2.0's fmi2* and FMI 3.0's fmi3* functions - as
//! one set of calls, so that every target drives either standard from the same bytes.
//! Each call takes the instance pointer as given (a target may pass NULL or a foreign
//! pointer) and answers in fmi2Status, whose values FMI 3.0's status shares.

use fmi_model::FmuModel;
use hpfc::exports::*;
use hpfc::ffi::*;
use hpfc::fmi3::ffi::*;
use std::ffi::{c_char, c_void};
use std::ptr;

/// The standard an instance is made through and driven in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Standard {
    Fmi2,
    Fmi3,
}

/// fmi3Status as the fmi2Status of the same value.
fn s2(s: fmi3Status) -> fmi2Status {
    match s {
        fmi3Status::fmi3OK => fmi2Status::fmi2OK,
        fmi3Status::fmi3Warning => fmi2Status::fmi2Warning,
        fmi3Status::fmi3Discard => fmi2Status::fmi2Discard,
        fmi3Status::fmi3Error => fmi2Status::fmi2Error,
        fmi3Status::fmi3Fatal => fmi2Status::fmi2Fatal,
    }
}

/// Whether `vr` is an Enumeration in the FMI 3.0 description (read and set as Int64).
fn is_enumeration(vr: u32) -> bool {
    Model::variables()
        .get(vr as usize)
        .is_some_and(|v| !Model::items(v.name).is_empty())
}

impl Standard {
    /// Bit 4 of a target's mode byte chooses the standard.
    pub fn from_mode(mode: u8) -> Standard {
        if mode & 16 != 0 {
            Standard::Fmi3
        } else {
            Standard::Fmi2
        }
    }

    /// FMI 2.0: fmi2SetupExperiment; FMI 3.0, which has no such call, enters
    /// Initialization Mode with these arguments.
    pub unsafe fn setup(
        self,
        c: *mut c_void,
        tol_defined: bool,
        tol: f64,
        start: f64,
        stop_defined: bool,
        stop: f64,
    ) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2SetupExperiment(
                    c,
                    tol_defined as i32,
                    tol,
                    start,
                    stop_defined as i32,
                    stop,
                ),
                Standard::Fmi3 => s2(fmi3EnterInitializationMode(
                    c,
                    tol_defined as u8,
                    tol,
                    start,
                    stop_defined as u8,
                    stop,
                )),
            }
        }
    }

    /// Initialization Mode from t = 0 without a stop time.
    pub unsafe fn enter_initialization(self, c: *mut c_void) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2EnterInitializationMode(c),
                Standard::Fmi3 => s2(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0)),
            }
        }
    }

    pub unsafe fn exit_initialization(self, c: *mut c_void) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2ExitInitializationMode(c),
                Standard::Fmi3 => s2(fmi3ExitInitializationMode(c)),
            }
        }
    }

    pub unsafe fn terminate(self, c: *mut c_void) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2Terminate(c),
                Standard::Fmi3 => s2(fmi3Terminate(c)),
            }
        }
    }

    pub unsafe fn reset(self, c: *mut c_void) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2Reset(c),
                Standard::Fmi3 => s2(fmi3Reset(c)),
            }
        }
    }

    /// A step; FMI 3.0's results must be false (no events, no early return) on fmi3OK.
    pub unsafe fn do_step(self, c: *mut c_void, t: f64, h: f64) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2DoStep(c, t, h, FMI2_TRUE),
                Standard::Fmi3 => {
                    let (mut event, mut terminate, mut early) = (7u8, 7u8, 7u8);
                    let mut last = f64::NAN;
                    let s = s2(fmi3DoStep(
                        c,
                        t,
                        h,
                        FMI3_TRUE,
                        &mut event,
                        &mut terminate,
                        &mut early,
                        &mut last,
                    ));
                    if s == fmi2Status::fmi2OK {
                        assert_eq!((event, terminate, early), (0, 0, 0), "fmi3DoStep results");
                        assert!(last.is_finite(), "lastSuccessfulTime {last} with fmi3OK");
                    }
                    s
                }
            }
        }
    }

    /// The FMU's time, if it answers (FMI 3.0: the independent variable `time`).
    pub unsafe fn time(self, c: *mut c_void) -> (fmi2Status, f64) {
        let mut t = f64::NAN;
        let s = unsafe {
            match self {
                Standard::Fmi2 => fmi2GetRealStatus(c, FMI2_LAST_SUCCESSFUL_TIME, &mut t),
                Standard::Fmi3 => {
                    let vr = fmi_model::xml3::time_value_reference::<Model>();
                    s2(fmi3GetFloat64(c, &vr, 1, &mut t, 1))
                }
            }
        };
        (s, t)
    }

    pub unsafe fn set_real(
        self,
        c: *mut c_void,
        vr: *const u32,
        n: usize,
        v: *const f64,
    ) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2SetReal(c, vr, n, v),
                Standard::Fmi3 => s2(fmi3SetFloat64(c, vr, n, v, n)),
            }
        }
    }

    pub unsafe fn get_real(
        self,
        c: *mut c_void,
        vr: *const u32,
        n: usize,
        v: *mut f64,
    ) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2GetReal(c, vr, n, v),
                Standard::Fmi3 => s2(fmi3GetFloat64(c, vr, n, v, n)),
            }
        }
    }

    /// An Integer (FMI 3.0: Int64 for an Enumeration, else Int32).
    pub unsafe fn set_integer(self, c: *mut c_void, vr: u32, v: i32) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2SetInteger(c, &vr, 1, &v),
                Standard::Fmi3 if is_enumeration(vr) => s2(fmi3SetInt64(c, &vr, 1, &(v as i64), 1)),
                Standard::Fmi3 => s2(fmi3SetInt32(c, &vr, 1, &v, 1)),
            }
        }
    }

    pub unsafe fn get_integer(self, c: *mut c_void, vr: u32) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2GetInteger(c, &vr, 1, &mut 0),
                Standard::Fmi3 if is_enumeration(vr) => s2(fmi3GetInt64(c, &vr, 1, &mut 0, 1)),
                Standard::Fmi3 => s2(fmi3GetInt32(c, &vr, 1, &mut 0, 1)),
            }
        }
    }

    /// A Boolean from any 32 bits (FMI 3.0's C bool: their low byte).
    pub unsafe fn set_boolean(self, c: *mut c_void, vr: u32, v: i32) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2SetBoolean(c, &vr, 1, &v),
                Standard::Fmi3 => s2(fmi3SetBoolean(c, &vr, 1, &(v as u8), 1)),
            }
        }
    }

    pub unsafe fn get_boolean(self, c: *mut c_void, vr: u32) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2GetBoolean(c, &vr, 1, &mut 0),
                Standard::Fmi3 => s2(fmi3GetBoolean(c, &vr, 1, &mut 0, 1)),
            }
        }
    }

    pub unsafe fn get_state(self, c: *mut c_void, st: *mut *mut c_void) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2GetFMUstate(c, st),
                Standard::Fmi3 => s2(fmi3GetFMUState(c, st)),
            }
        }
    }

    pub unsafe fn set_state(self, c: *mut c_void, st: *mut c_void) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2SetFMUstate(c, st),
                Standard::Fmi3 => s2(fmi3SetFMUState(c, st)),
            }
        }
    }

    pub unsafe fn free_state(self, c: *mut c_void, st: *mut *mut c_void) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2FreeFMUstate(c, st),
                Standard::Fmi3 => s2(fmi3FreeFMUState(c, st)),
            }
        }
    }

    pub unsafe fn state_size(self, c: *mut c_void, st: *mut c_void, n: &mut usize) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2SerializedFMUstateSize(c, st, n),
                Standard::Fmi3 => s2(fmi3SerializedFMUStateSize(c, st, n)),
            }
        }
    }

    pub unsafe fn serialize(self, c: *mut c_void, st: *mut c_void, out: &mut [u8]) -> fmi2Status {
        let (p, n) = (out.as_mut_ptr(), out.len());
        unsafe {
            match self {
                Standard::Fmi2 => fmi2SerializeFMUstate(c, st, p as *mut c_char, n),
                Standard::Fmi3 => s2(fmi3SerializeFMUState(c, st, p, n)),
            }
        }
    }

    pub unsafe fn deserialize(
        self,
        c: *mut c_void,
        bytes: &[u8],
        st: *mut *mut c_void,
    ) -> fmi2Status {
        let (p, n) = (bytes.as_ptr(), bytes.len());
        unsafe {
            match self {
                Standard::Fmi2 => fmi2DeSerializeFMUstate(c, p as *const c_char, n, st),
                Standard::Fmi3 => s2(fmi3DeserializeFMUState(c, p, n, st)),
            }
        }
    }

    pub unsafe fn set_debug_logging(
        self,
        c: *mut c_void,
        on: bool,
        n: usize,
        cats: *const *const c_char,
    ) -> fmi2Status {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2SetDebugLogging(c, on as i32, n, cats),
                Standard::Fmi3 => s2(fmi3SetDebugLogging(c, on as u8, n, cats)),
            }
        }
    }

    /// One directional derivative (FMI 3.0: the adjoint when `adjoint`).
    pub unsafe fn derivative(self, c: *mut c_void, vr: u32, adjoint: bool) -> fmi2Status {
        let (seed, mut out) = ([1.0], [f64::NAN]);
        let s = unsafe {
            match self {
                Standard::Fmi2 => {
                    fmi2GetDirectionalDerivative(c, &vr, 1, &vr, 1, seed.as_ptr(), out.as_mut_ptr())
                }
                Standard::Fmi3 if adjoint => s2(fmi3GetAdjointDerivative(
                    c,
                    &vr,
                    1,
                    &vr,
                    1,
                    seed.as_ptr(),
                    1,
                    out.as_mut_ptr(),
                    1,
                )),
                Standard::Fmi3 => s2(fmi3GetDirectionalDerivative(
                    c,
                    &vr,
                    1,
                    &vr,
                    1,
                    seed.as_ptr(),
                    1,
                    out.as_mut_ptr(),
                    1,
                )),
            }
        };
        if s == fmi2Status::fmi2OK {
            assert!(out[0].is_finite(), "derivative {} with OK", out[0]);
        }
        s
    }

    /// A call with a NULL array and a count that is not zero.
    pub unsafe fn get_real_into_null(self, c: *mut c_void, n: usize) -> fmi2Status {
        unsafe { self.get_real(c, ptr::null(), n, ptr::null_mut()) }
    }

    /// A set with a huge count and a NULL value array.
    pub unsafe fn set_real_huge(self, c: *mut c_void, vr: u32, n: usize) -> fmi2Status {
        unsafe { self.set_real(c, &vr, n, ptr::null()) }
    }

    pub unsafe fn free_instance(self, c: *mut c_void) {
        unsafe {
            match self {
                Standard::Fmi2 => fmi2FreeInstance(c),
                Standard::Fmi3 => fmi3FreeInstance(c),
            }
        }
    }
}
