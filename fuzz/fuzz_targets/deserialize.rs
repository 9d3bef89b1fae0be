//! fmi2DeSerializeFMUstate on arbitrary bytes. An odd first byte edits the payload of a
//! valid blob and reseals it (correct length and checksum), so that the decoder and the
//! restored model see content no transport corruption would produce; an even one passes
//! the bytes as they are. A state that is accepted is restored and stepped. Bit 4 of the
//! first byte chooses the standard (fmi2DeSerializeFMUstate or fmi3DeserializeFMUState).

#![no_main]

use hpfc::ffi::*;
use hpfc_fuzz::*;
use libfuzzer_sys::fuzz_target;
use std::ptr;

fuzz_target!(|data: &[u8]| {
    let standard = Standard::from_mode(data.first().copied().unwrap_or(0));
    let blob = valid_blob(standard);
    let bytes = match data.split_first() {
        Some((mode, rest)) if mode % 2 == 1 => {
            let (header, payload) = split(blob).expect("valid blob");
            reseal(header, &edit(payload, rest))
        }
        _ => data.to_vec(),
    };
    let fmu = Fmu::new(standard, data.first().is_some_and(|m| m & 2 != 0));
    assert_eq!(fmu.initialise(), OK);
    let mut state: fmi2FMUstate = ptr::null_mut();
    let s = check(unsafe { standard.deserialize(fmu.c, &bytes, &mut state) });
    if s != OK {
        assert!(state.is_null());
        assert!(*fmu.messages > 0, "a refusal is logged");
        return;
    }
    check(unsafe { standard.set_state(fmu.c, state) });
    exercise(&fmu);
    unsafe { standard.reset(fmu.c) };
    exercise(&fmu);
    assert_eq!(unsafe { standard.free_state(fmu.c, &mut state) }, OK);
});
