//! fmi2SetReal, fmi2SetInteger and fmi2SetBoolean with arbitrary bytes as values, in the
//! states where setting is legal, then initialisation, output reads and steps. Records of
//! 13 bytes: value reference (4), type (1), value (8). Bit 4 of the first byte chooses the
//! standard (fmi2SetReal/Integer/Boolean or fmi3SetFloat64/Int32 or Int64/Boolean).

#![no_main]

use hpfc_fuzz::*;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&phase, records)) = data.split_first() else {
        return;
    };
    let standard = Standard::from_mode(phase);
    let fmu = Fmu::new(standard, phase & 8 != 0);
    unsafe {
        match phase % 3 {
            0 => {}
            1 => {
                check(standard.setup(fmu.c, false, 0.0, 0.0, false, 0.0));
                if standard == Standard::Fmi2 {
                    check(standard.enter_initialization(fmu.c));
                }
            }
            _ => {
                fmu.initialise();
            }
        }
    }
    // Mostly known references, sometimes any 32-bit value.
    let known = n_variables();
    for r in records.chunks_exact(13) {
        let raw = u32::from_le_bytes(r[0..4].try_into().unwrap());
        let vr = if raw & 0x8000_0000 != 0 {
            raw
        } else {
            raw % known
        };
        let bits: [u8; 8] = r[5..13].try_into().unwrap();
        let int = i32::from_le_bytes(bits[..4].try_into().unwrap());
        let s = unsafe {
            match r[4] % 3 {
                0 => standard.set_real(fmu.c, &vr, 1, &f64::from_le_bytes(bits)),
                1 => standard.set_integer(fmu.c, vr, int),
                _ => standard.set_boolean(fmu.c, vr, int),
            }
        };
        if check(s) != OK {
            assert!(*fmu.messages > 0, "a refusal is logged");
        }
    }
    if phase % 3 != 2 {
        unsafe {
            if phase % 3 == 0 || standard == Standard::Fmi2 {
                check(standard.setup(fmu.c, false, 0.0, 0.0, false, 0.0));
            }
            if standard == Standard::Fmi2 {
                check(standard.enter_initialization(fmu.c));
            }
            fmu.read_outputs();
            check(standard.exit_initialization(fmu.c));
        }
    }
    exercise(&fmu);
});
