//! fmi2DeSerializeFMUstate on arbitrary bytes. An odd first byte edits the payload of a
//! valid blob and reseals it (correct length and checksum), so that the decoder and the
//! restored model see content no transport corruption would produce; an even one passes
//! the bytes as they are. A state that is accepted is restored and stepped.

#![no_main]

use hpfc::exports::*;
use hpfc::ffi::*;
use hpfc_fuzz::*;
use libfuzzer_sys::fuzz_target;
use std::ptr;

fuzz_target!(|data: &[u8]| {
    let blob = valid_blob();
    let bytes = match data.split_first() {
        Some((mode, rest)) if mode % 2 == 1 => {
            let (header, payload) = split(blob).expect("valid blob");
            reseal(header, &edit(payload, rest))
        }
        _ => data.to_vec(),
    };
    let fmu = Fmu::new(data.first().is_some_and(|m| m & 2 != 0));
    assert_eq!(fmu.initialise(), OK);
    let mut state: fmi2FMUstate = ptr::null_mut();
    let s = check(unsafe {
        fmi2DeSerializeFMUstate(
            fmu.c,
            bytes.as_ptr() as *const fmi2Byte,
            bytes.len(),
            &mut state,
        )
    });
    if s != OK {
        assert!(state.is_null());
        assert!(*fmu.messages > 0, "a refusal is logged");
        return;
    }
    check(unsafe { fmi2SetFMUstate(fmu.c, state) });
    exercise(&fmu);
    unsafe { fmi2Reset(fmu.c) };
    exercise(&fmu);
    assert_eq!(unsafe { fmi2FreeFMUstate(fmu.c, &mut state) }, OK);
});
