//! A byte-coded sequence of calls over the instance functions on two instances, with
//! arguments taken from the following bytes: any order, any state, NULL and foreign
//! pointers, bad lengths, arbitrary numbers. Nothing may crash, hang, return fmi2Fatal or
//! read a non-finite value with fmi2OK; saved states are freed at the end. Bit 4 of the
//! first byte chooses the standard both instances are made through and driven in; FMI
//! 3.0 has no fmi2SetupExperiment (its Initialization Mode takes those arguments), no
//! status getters and no fmi2CancelStep, and reads the time as the variable `time`.

#![no_main]

use hpfc::exports::*;
use hpfc::ffi::*;
use hpfc_fuzz::*;
use libfuzzer_sys::fuzz_target;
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
    let std = Standard::from_mode(b.u8());
    let fmus = [Fmu::new(std, false), Fmu::new(std, true)];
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
                0 => std.setup(
                    c,
                    b.u8() % 2 == 1,
                    b.f64(),
                    b.f64(),
                    b.u8() % 2 == 1,
                    b.f64(),
                ),
                1 => std.enter_initialization(c),
                2 => std.exit_initialization(c),
                3 => std.terminate(c),
                4 => std.reset(c),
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
                    std.do_step(c, t, h)
                }
                7 => {
                    let vrs = [b.vr(), b.vr()];
                    let vals = [b.f64(), b.f64()];
                    std.set_real(c, vrs.as_ptr(), (b.u8() % 3) as usize, vals.as_ptr())
                }
                8 => {
                    let vrs = [b.vr(), b.vr(), b.vr()];
                    let mut out = [f64::NAN; 3];
                    let n = ((b.u8() % 4) as usize).min(3);
                    let s = std.get_real(c, vrs.as_ptr(), n, out.as_mut_ptr());
                    if s == OK {
                        for v in &out[..n] {
                            assert!(v.is_finite(), "GetReal OK with {v}");
                        }
                    }
                    s
                }
                9 => {
                    let vr = b.vr();
                    let v = i32::from_le_bytes(std::array::from_fn(|_| b.u8()));
                    if b.u8() % 2 == 0 {
                        std.set_integer(c, vr, v)
                    } else {
                        std.set_boolean(c, vr, v)
                    }
                }
                10 => {
                    let vr = b.vr();
                    if b.u8() % 2 == 0 {
                        std.get_integer(c, vr)
                    } else {
                        std.get_boolean(c, vr)
                    }
                }
                11 => std.get_state(c, &mut slots[k][slot]),
                12 => std.set_state(c, slots[k][slot]),
                13 => std.free_state(c, &mut slots[k][slot]),
                14 => {
                    let mut n = 0;
                    let s = std.state_size(c, slots[k][slot], &mut n);
                    if s == OK {
                        blob = vec![0u8; n.saturating_sub((b.u8() % 2) as usize)];
                        std.serialize(c, slots[k][slot], &mut blob)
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
                        std.free_state(c, &mut slots[k][slot]);
                    }
                    std.deserialize(c, &blob[..n], &mut slots[k][slot])
                }
                16 => {
                    let on = b.u8() % 2 == 1;
                    let cats = [
                        c"logCalls".as_ptr(),
                        c"logStatusError".as_ptr(),
                        c"nonsense".as_ptr(),
                    ];
                    std.set_debug_logging(c, on, (b.u8() % 4) as usize, cats.as_ptr())
                }
                17 if std == Standard::Fmi2 => {
                    let mut v = f64::NAN;
                    fmi2GetRealStatus(c, b.u8() as i32 % 5, &mut v)
                }
                18 if std == Standard::Fmi2 => {
                    let mut v = 0;
                    fmi2GetBooleanStatus(c, b.u8() as i32 % 5, &mut v)
                }
                19 if std == Standard::Fmi2 => {
                    let mut v = fmi2Status::fmi2OK;
                    fmi2GetStatus(c, b.u8() as i32 % 5, &mut v)
                }
                20 if std == Standard::Fmi2 => fmi2CancelStep(c),
                17..=20 => std.time(c).0,
                21 => std.derivative(c, b.vr(), b.u8() % 2 == 1),
                22 => std.get_real_into_null(c, 1 + b.u8() as usize),
                _ => std.set_real_huge(c, b.vr(), 1usize << (20 + b.u8() % 40)),
            };
            check(s);
        }
    }
    for (k, fmu) in fmus.iter().enumerate() {
        fmu.read_outputs();
        for st in slots[k].iter_mut() {
            if !st.is_null() {
                assert_eq!(unsafe { std.free_state(fmu.c, st) }, OK);
            }
        }
    }
});
