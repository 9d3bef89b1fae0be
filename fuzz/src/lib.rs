//! Helpers shared by the fuzz targets: an instance of the FMU driven through its exported
//! C functions (the `hpfc` rlib of fmi-abi), a logger that reads every message it gets,
//! and the checks every target makes after every call: no fmi2Fatal (a panic inside the
//! FMU; libFuzzer's panic hook already aborts on it), statuses in range, and finite values
//! whenever fmi2GetReal says OK.

#![allow(clippy::missing_safety_doc)]

use hpfc::exports::*;
use hpfc::ffi::*;
use fmi_model::{Causality, FmuModel};
use std::ffi::{CStr, CString, c_char, c_void};
use std::ptr;
use std::sync::OnceLock;

pub use hpfc::ffi::fmi2Status::{fmi2Discard as DISCARD, fmi2Error as ERROR, fmi2OK as OK};

type VariadicLogger = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    ...
);
type FixedLogger = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    *const c_char,
);

/// Reads every string of a message, so that a bad pointer shows up under the sanitizer.
/// The FMU always logs with the format "%s" and one string argument, which on x86-64
/// System V arrives where this fixed-arity function reads its sixth parameter.
unsafe extern "C" fn read_message(
    env: fmi2ComponentEnvironment,
    name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    arg: *const c_char,
) {
    let count = unsafe { &mut *(env as *mut usize) };
    *count += 1;
    assert!((status as i32) < 4, "log line with status {status:?}");
    for s in [name, category, format] {
        assert!(!s.is_null());
        let _ = unsafe { CStr::from_ptr(s) }.to_bytes().len();
    }
    let format = unsafe { CStr::from_ptr(format) };
    assert_eq!(format.to_bytes(), b"%s", "messages are never formats");
    assert!(!arg.is_null());
    let _ = unsafe { CStr::from_ptr(arg) }.to_bytes().len();
}

/// One instance with its callbacks; freed on drop.
pub struct Fmu {
    pub c: fmi2Component,
    pub messages: Box<usize>,
    _callbacks: Box<fmi2CallbackFunctions>,
}

pub fn guid() -> &'static CString {
    static GUID: OnceLock<CString> = OnceLock::new();
    GUID.get_or_init(|| CString::new(fmi_model::guid::<Model>()).unwrap())
}

/// Value references of the outputs.
pub fn outputs() -> &'static [fmi2ValueReference] {
    static OUT: OnceLock<Vec<fmi2ValueReference>> = OnceLock::new();
    OUT.get_or_init(|| {
        Model::variables()
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Output)
            .map(|(k, _)| k as fmi2ValueReference)
            .collect()
    })
}

/// The value reference of a variable by name.
pub fn vr(name: &str) -> fmi2ValueReference {
    Model::variables()
        .iter()
        .position(|v| v.name == name)
        .expect("known variable") as u32
}

/// Number of variables (value references 0..n are known).
pub fn n_variables() -> u32 {
    Model::variables().len() as u32
}

/// Fails on anything a correct FMU never returns.
pub fn check(status: fmi2Status) -> fmi2Status {
    assert!(
        matches!(status, OK | fmi2Status::fmi2Warning | DISCARD | ERROR),
        "unexpected status {status:?}"
    );
    status
}

impl Fmu {
    pub fn new(logging_on: bool) -> Fmu {
        let mut messages = Box::new(0usize);
        let logger: FixedLogger = read_message;
        let callbacks = Box::new(fmi2CallbackFunctions {
            // SAFETY: see read_message.
            logger: Some(unsafe { std::mem::transmute::<FixedLogger, VariadicLogger>(logger) }),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: &mut *messages as *mut usize as *mut c_void,
        });
        let c = unsafe {
            fmi2Instantiate(
                c"fuzz".as_ptr(),
                FMI2_CO_SIMULATION,
                guid().as_ptr(),
                ptr::null(),
                &*callbacks,
                FMI2_FALSE,
                logging_on as fmi2Boolean,
            )
        };
        assert!(!c.is_null());
        Fmu {
            c,
            messages,
            _callbacks: callbacks,
        }
    }

    /// setup(0) + enter + exit; returns the status of the exit.
    pub fn initialise(&self) -> fmi2Status {
        unsafe {
            check(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0));
            check(fmi2EnterInitializationMode(self.c));
            check(fmi2ExitInitializationMode(self.c))
        }
    }

    /// The FMU's time, if it answers.
    pub fn time(&self) -> Option<f64> {
        let mut t = f64::NAN;
        (unsafe { check(fmi2GetRealStatus(self.c, FMI2_LAST_SUCCESSFUL_TIME, &mut t)) } == OK)
            .then_some(t)
    }

    /// Reads all outputs; when the FMU says OK, every one must be finite.
    pub fn read_outputs(&self) -> fmi2Status {
        let vrs = outputs();
        let mut out = vec![f64::NAN; vrs.len()];
        let s = unsafe {
            check(fmi2GetReal(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                out.as_mut_ptr(),
            ))
        };
        if s == OK {
            for (vr, v) in vrs.iter().zip(&out) {
                assert!(v.is_finite(), "output {vr} = {v} with fmi2OK");
            }
        }
        s
    }

    /// A step of `h` from the FMU's own time, if it is stepping.
    pub fn step(&self, h: f64) -> fmi2Status {
        let t = self.time().unwrap_or(0.0);
        unsafe { check(fmi2DoStep(self.c, t, h, FMI2_TRUE)) }
    }

    /// Serialises the current state; None if any call fails.
    pub fn serialize(&self) -> Option<Vec<u8>> {
        unsafe {
            let mut st: fmi2FMUstate = ptr::null_mut();
            if check(fmi2GetFMUstate(self.c, &mut st)) != OK {
                return None;
            }
            let mut n = 0usize;
            let mut out = None;
            if check(fmi2SerializedFMUstateSize(self.c, st, &mut n)) == OK {
                let mut buf = vec![0u8; n];
                if check(fmi2SerializeFMUstate(
                    self.c,
                    st,
                    buf.as_mut_ptr() as *mut c_char,
                    n,
                )) == OK
                {
                    out = Some(buf);
                }
            }
            assert_eq!(check(fmi2FreeFMUstate(self.c, &mut st)), OK);
            assert!(st.is_null());
            out
        }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

/// A serialised state of an initialised instance that has stepped a little, with the
/// centralised mode's delay line in use.
pub fn valid_blob() -> &'static [u8] {
    static BLOB: OnceLock<Vec<u8>> = OnceLock::new();
    BLOB.get_or_init(|| {
        let fmu = Fmu::new(false);
        let observer = [vr("observer")];
        let delay = [vr("comm_delay")];
        unsafe {
            assert_eq!(fmi2SetBoolean(fmu.c, observer.as_ptr(), 1, &FMI2_FALSE), OK);
            assert_eq!(fmi2SetReal(fmu.c, delay.as_ptr(), 1, &1e-4), OK);
        }
        assert_eq!(fmu.initialise(), OK);
        assert_eq!(fmu.step(2e-4), OK);
        fmu.serialize().expect("serialise")
    })
}

/// FNV-1a, the checksum of the serialised format (fmi-abi/src/snapshot.rs).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Splits a blob of the documented format into (header, payload); None if malformed.
pub fn split(blob: &[u8]) -> Option<(&[u8], &[u8])> {
    let guid_len = u16::from_le_bytes(blob.get(10..12)?.try_into().ok()?) as usize;
    let head = 12 + guid_len + 8;
    let len = u64::from_le_bytes(blob.get(head - 8..head)?.try_into().ok()?) as usize;
    Some((&blob[..head - 8], blob.get(head..head + len)?))
}

/// A blob with `payload` behind `header`, with a correct length and checksum: what a
/// master that corrupts the payload itself (not in transit) would hand over.
pub fn reseal(header: &[u8], payload: &[u8]) -> Vec<u8> {
    let mut out = header.to_vec();
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// Applies edits from `data` to `payload`: each 4 bytes are (operation, position, value).
pub fn edit(payload: &[u8], data: &[u8]) -> Vec<u8> {
    let mut p = payload.to_vec();
    for e in data.chunks_exact(4) {
        if p.is_empty() {
            p.push(e[3]);
            continue;
        }
        let at = u16::from_le_bytes([e[1], e[2]]) as usize % p.len();
        match e[0] % 4 {
            0 => p[at] ^= e[3],
            1 => p[at] = e[3],
            2 => p.insert(at, e[3]),
            _ => {
                p.remove(at);
            }
        }
    }
    p
}

/// Calls that probe a restored or freshly set instance.
pub fn exercise(fmu: &Fmu) {
    fmu.read_outputs();
    for _ in 0..2 {
        fmu.step(1e-5);
        fmu.read_outputs();
    }
    let _ = fmu.serialize();
}
