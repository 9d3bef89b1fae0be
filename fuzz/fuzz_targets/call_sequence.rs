//! A byte-coded sequence of calls over the instance functions on two instances, with
//! arguments taken from the following bytes: any order, any state, NULL and foreign
//! pointers, bad lengths, arbitrary numbers. Nothing may crash, hang, return fmi2Fatal or
//! read a non-finite value with fmi2OK; saved states are freed at the end.

#![no_main]

use hpfc::exports::*;
use hpfc::ffi::*;
use hpfc_fuzz::*;
use libfuzzer_sys::fuzz_target;
use std::ffi::c_char;
use std::ptr;

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let (&b, rest) = self.0.split_first().unwrap_or((&0, &[]));
        self.0 = rest;
        b
    }
    fn f64(&mut self) -> f64 {
        // A few meaningful values, else raw bits.
        match self.u8() % 8 {
            0 => 0.0,
            1 => 1e-4,
            2 => 1e-5 * (1 + self.u8() as u32) as f64,
            3 => -1.0,
            _ => f64::from_bits(u64::from_le_bytes(std::array::from_fn(|_| self.u8()))),
        }
    }
    fn vr(&mut self) -> u32 {
        let b = self.u8();
        if b == 255 {
            u32::MAX
        } else {
            b as u32 % (n_variables() + 4)
        }
    }
}

const SLOTS: usize = 4;

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let fmus = [Fmu::new(false), Fmu::new(true)];
    let mut slots: [[fmi2FMUstate; SLOTS]; 2] = [[ptr::null_mut(); SLOTS]; 2];
    let mut blob: Vec<u8> = Vec::new();
    let foreign = vec![0u64; 8192];
    let mut calls = 0;
    while !b.0.is_empty() && calls < 400 {
        calls += 1;
        let op = b.u8();
        let k = (op >> 7) as usize;
        let c = match b.u8() % 16 {
            14 => ptr::null_mut(),
            15 => foreign.as_ptr() as fmi2Component,
            _ => fmus[k].c,
        };
        let slot = b.u8() as usize % SLOTS;
        unsafe {
            let s = match op % 24 {
                0 => fmi2SetupExperiment(
                    c,
                    b.u8() as i32 % 2,
                    b.f64(),
                    b.f64(),
                    b.u8() as i32 % 2,
                    b.f64(),
                ),
                1 => fmi2EnterInitializationMode(c),
                2 => fmi2ExitInitializationMode(c),
                3 => fmi2Terminate(c),
                4 => fmi2Reset(c),
                5 | 6 => {
                    let t = fmus[k].time().unwrap_or(0.0);
                    let t = if b.u8() % 4 == 0 { b.f64() } else { t };
                    let h = b.f64();
                    // Keep each input cheap: at most 0.01 s of simulated time per step.
                    let h = if h.is_finite() && h > 1e-2 && h < 1e3 {
                        1e-2
                    } else {
                        h
                    };
                    fmi2DoStep(c, t, h, 1)
                }
                7 => {
                    let vrs = [b.vr(), b.vr()];
                    let vals = [b.f64(), b.f64()];
                    fmi2SetReal(c, vrs.as_ptr(), (b.u8() % 3) as usize, vals.as_ptr())
                }
                8 => {
                    let vrs = [b.vr(), b.vr(), b.vr()];
                    let mut out = [f64::NAN; 3];
                    let n = (b.u8() % 4) as usize;
                    let s = fmi2GetReal(c, vrs.as_ptr(), n.min(3), out.as_mut_ptr());
                    if s == OK {
                        for v in &out[..n.min(3)] {
                            assert!(v.is_finite(), "GetReal OK with {v}");
                        }
                    }
                    s
                }
                9 => {
                    let vr = b.vr();
                    let v = i32::from_le_bytes(std::array::from_fn(|_| b.u8()));
                    if b.u8() % 2 == 0 {
                        fmi2SetInteger(c, &vr, 1, &v)
                    } else {
                        fmi2SetBoolean(c, &vr, 1, &v)
                    }
                }
                10 => {
                    let vr = b.vr();
                    let mut v = 0;
                    if b.u8() % 2 == 0 {
                        fmi2GetInteger(c, &vr, 1, &mut v)
                    } else {
                        fmi2GetBoolean(c, &vr, 1, &mut v)
                    }
                }
                11 => fmi2GetFMUstate(c, &mut slots[k][slot]),
                12 => fmi2SetFMUstate(c, slots[k][slot]),
                13 => fmi2FreeFMUstate(c, &mut slots[k][slot]),
                14 => {
                    let mut n = 0;
                    let s = fmi2SerializedFMUstateSize(c, slots[k][slot], &mut n);
                    if s == OK {
                        let size = n.saturating_sub((b.u8() % 2) as usize);
                        blob = vec![0u8; size];
                        fmi2SerializeFMUstate(
                            c,
                            slots[k][slot],
                            blob.as_mut_ptr() as *mut c_char,
                            size,
                        )
                    } else {
                        s
                    }
                }
                15 => {
                    let cut = b.u8() as usize;
                    let n = blob
                        .len()
                        .saturating_sub(if cut < 200 { 0 } else { cut - 199 });
                    if !slots[k][slot].is_null() {
                        fmi2FreeFMUstate(c, &mut slots[k][slot]);
                    }
                    fmi2DeSerializeFMUstate(
                        c,
                        blob.as_ptr() as *const fmi2Byte,
                        n,
                        &mut slots[k][slot],
                    )
                }
                16 => {
                    let on = b.u8() as i32 % 2;
                    let cats = [
                        c"logCalls".as_ptr(),
                        c"logStatusError".as_ptr(),
                        c"nonsense".as_ptr(),
                    ];
                    fmi2SetDebugLogging(c, on, (b.u8() % 4) as usize, cats.as_ptr())
                }
                17 => {
                    let mut v = f64::NAN;
                    fmi2GetRealStatus(c, b.u8() as i32 % 5, &mut v)
                }
                18 => {
                    let mut v = 0;
                    fmi2GetBooleanStatus(c, b.u8() as i32 % 5, &mut v)
                }
                19 => {
                    let mut v = fmi2Status::fmi2OK;
                    fmi2GetStatus(c, b.u8() as i32 % 5, &mut v)
                }
                20 => fmi2CancelStep(c),
                21 => {
                    let vrs = [b.vr()];
                    let mut out = [0.0];
                    fmi2GetDirectionalDerivative(
                        c,
                        vrs.as_ptr(),
                        1,
                        vrs.as_ptr(),
                        1,
                        out.as_ptr(),
                        out.as_mut_ptr(),
                    )
                }
                22 => fmi2GetReal(c, ptr::null(), 1 + b.u8() as usize, ptr::null_mut()),
                _ => fmi2SetReal(
                    c,
                    [b.vr()].as_ptr(),
                    1usize << (20 + b.u8() % 40),
                    ptr::null(),
                ),
            };
            check(s);
        }
    }
    for (k, fmu) in fmus.iter().enumerate() {
        fmu.read_outputs();
        for st in slots[k].iter_mut() {
            if !st.is_null() {
                assert_eq!(unsafe { fmi2FreeFMUstate(fmu.c, st) }, OK);
            }
        }
    }
});
