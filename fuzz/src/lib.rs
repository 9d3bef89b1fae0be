//! Helpers shared by the fuzz targets: an instance of the FMU driven through its exported
//! C functions (the `hpfc` rlib of fmi-abi) in either standard ([`surface`]), a logger
//! that reads every message it gets, and the checks every target makes after every call:
//! no fatal status (a panic inside the FMU; libFuzzer's panic hook already aborts on it),
//! statuses in range, and finite values whenever a getter says OK.

#![allow(clippy::missing_safety_doc)]

pub mod surface;

use fmi_model::{Causality, FmuModel};
use hpfc::exports::*;
use hpfc::ffi::*;
use hpfc::fmi3::ffi::fmi3Status;
use std::ffi::{CStr, CString, c_char, c_void};
use std::ptr;
use std::sync::OnceLock;
pub use surface::Standard;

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

/// FMI 3.0's logger: reads every string of a message.
unsafe extern "C" fn read_message3(
    env: *mut c_void,
    status: fmi3Status,
    category: *const c_char,
    message: *const c_char,
) {
    let count = unsafe { &mut *(env as *mut usize) };
    *count += 1;
    assert!((status as i32) < 4, "log line with status {status:?}");
    for s in [category, message] {
        assert!(!s.is_null());
        let _ = unsafe { CStr::from_ptr(s) }.to_bytes().len();
    }
}

/// One instance with its callbacks, made through one standard; freed on drop.
pub struct Fmu {
    pub c: fmi2Component,
    pub standard: Standard,
    pub messages: Box<usize>,
    _callbacks: Box<fmi2CallbackFunctions>,
}

pub fn guid() -> &'static CString {
    static GUID: OnceLock<CString> = OnceLock::new();
    GUID.get_or_init(|| CString::new(fmi_model::guid::<Model>()).unwrap())
}

pub fn instantiation_token() -> &'static CString {
    static TOKEN: OnceLock<CString> = OnceLock::new();
    TOKEN.get_or_init(|| CString::new(fmi_model::instantiation_token::<Model>()).unwrap())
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
    pub fn new(standard: Standard, logging_on: bool) -> Fmu {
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
        let env = &mut *messages as *mut usize as *mut c_void;
        let c = unsafe {
            match standard {
                Standard::Fmi2 => fmi2Instantiate(
                    c"fuzz".as_ptr(),
                    FMI2_CO_SIMULATION,
                    guid().as_ptr(),
                    ptr::null(),
                    &*callbacks,
                    FMI2_FALSE,
                    logging_on as fmi2Boolean,
                ),
                Standard::Fmi3 => fmi3InstantiateCoSimulation(
                    c"fuzz".as_ptr(),
                    instantiation_token().as_ptr(),
                    ptr::null(),
                    0,
                    logging_on as u8,
                    0,
                    0,
                    ptr::null(),
                    0,
                    env,
                    Some(read_message3),
                    None,
                ),
            }
        };
        assert!(!c.is_null());
        Fmu {
            c,
            standard,
            messages,
            _callbacks: callbacks,
        }
    }

    /// Initialization Mode from t = 0 and out of it; returns the status of the exit.
    pub fn initialise(&self) -> fmi2Status {
        unsafe {
            if self.standard == Standard::Fmi2 {
                check(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0));
            }
            check(self.standard.enter_initialization(self.c));
            check(self.standard.exit_initialization(self.c))
        }
    }

    /// The FMU's time, if it answers.
    pub fn time(&self) -> Option<f64> {
        let (s, t) = unsafe { self.standard.time(self.c) };
        (check(s) == OK).then_some(t)
    }

    /// Reads all outputs; when the FMU says OK, every one must be finite.
    pub fn read_outputs(&self) -> fmi2Status {
        let vrs = outputs();
        let mut out = vec![f64::NAN; vrs.len()];
        let s = unsafe {
            check(
                self.standard
                    .get_real(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
            )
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
        unsafe { check(self.standard.do_step(self.c, t, h)) }
    }

    /// Serialises the current state; None if any call fails.
    pub fn serialize(&self) -> Option<Vec<u8>> {
        let std = self.standard;
        unsafe {
            let mut st: fmi2FMUstate = ptr::null_mut();
            if check(std.get_state(self.c, &mut st)) != OK {
                return None;
            }
            let mut n = 0usize;
            let mut out = None;
            if check(std.state_size(self.c, st, &mut n)) == OK {
                let mut buf = vec![0u8; n];
                if check(std.serialize(self.c, st, &mut buf)) == OK {
                    out = Some(buf);
                }
            }
            assert_eq!(check(std.free_state(self.c, &mut st)), OK);
            assert!(st.is_null());
            out
        }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { self.standard.free_instance(self.c) };
    }
}

/// A serialised state of an initialised instance of `standard` that has stepped a
/// little, with the centralised mode's delay line in use.
pub fn valid_blob(standard: Standard) -> &'static [u8] {
    static BLOBS: [OnceLock<Vec<u8>>; 2] = [OnceLock::new(), OnceLock::new()];
    BLOBS[standard as usize].get_or_init(|| {
        let fmu = Fmu::new(standard, false);
        unsafe {
            assert_eq!(standard.set_boolean(fmu.c, vr("observer"), 0), OK);
            assert_eq!(standard.set_real(fmu.c, &vr("comm_delay"), 1, &1e-4), OK);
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
