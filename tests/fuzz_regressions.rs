//! Inputs that made a fuzz target (fuzz/fuzz_targets) crash or hang, replayed through the
//! C ABI of the packaged FMU. Each file in tests/fuzz_regressions/ is named
//! `<target>-<what>-<hash>`; its bytes are decoded as that target decodes them. Every
//! replay runs under a watchdog, so a hang fails instead of stalling.

mod common;

use common::*;
use std::ffi::{c_char, c_void};
use std::ptr;
use std::sync::mpsc;
use std::time::Duration;

fn replay_within(name: &str, limit: Duration, f: impl FnOnce() + Send + 'static) {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        f();
        let _ = tx.send(());
    });
    match rx.recv_timeout(limit) {
        Ok(()) => {}
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("{name}: no answer within {limit:?}"),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("{name}: the replay panicked"),
    }
}

fn check(status: Status) -> Status {
    assert!((OK..=ERROR).contains(&status), "status {status}");
    status
}

fn read_outputs(s: &Slave) {
    let names: Vec<String> = api()
        .xml
        .split("<ScalarVariable ")
        .skip(1)
        .filter(|sv| sv[..sv.find('>').unwrap_or(sv.len())].contains("causality=\"output\""))
        .map(|sv| {
            let start = sv.find("name=\"").unwrap() + 6;
            sv[start..start + sv[start..].find('"').unwrap()].to_string()
        })
        .collect();
    let vrs: Vec<Vr> = names.iter().map(|n| vr(n)).collect();
    let mut out = vec![f64::NAN; vrs.len()];
    let status = check(unsafe { (api().get_real)(s.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) });
    if status == OK {
        for (n, v) in names.iter().zip(&out) {
            assert!(v.is_finite(), "{n} = {v} with fmi2OK");
        }
    }
}

fn time(s: &Slave) -> f64 {
    let mut t = 0.0;
    if unsafe { (api().get_real_status)(s.c, 2, &mut t) } == OK {
        t
    } else {
        0.0
    }
}

/// What fuzz/src/lib.rs `exercise` does after the target's own calls.
fn exercise(s: &Slave) {
    read_outputs(s);
    for _ in 0..2 {
        check(s.step(time(s), 1e-5));
        read_outputs(s);
    }
}

/// fuzz_targets/setters.rs: a phase byte, then records of value reference (4), type (1)
/// and value (8) bytes.
fn setters(data: &[u8]) {
    let Some((&phase, records)) = data.split_first() else {
        return;
    };
    let s = Slave::new();
    let a = api();
    unsafe {
        if phase & 8 != 0 {
            check((a.set_debug_logging)(s.c, 1, 0, std::ptr::null()));
        }
        match phase % 3 {
            0 => {}
            1 => {
                check(s.setup(0.0));
                check(s.enter());
            }
            _ => {
                check(s.setup(0.0));
                check(s.enter());
                check(s.exit());
            }
        }
        let known = a.vrs.len() as u32;
        for r in records.chunks_exact(13) {
            let raw = u32::from_le_bytes(r[0..4].try_into().unwrap());
            let vr = if raw & 0x8000_0000 != 0 {
                raw
            } else {
                raw % known
            };
            let bits: [u8; 8] = r[5..13].try_into().unwrap();
            let int = i32::from_le_bytes(bits[..4].try_into().unwrap());
            let status = match r[4] % 3 {
                0 => (a.set_real)(s.c, &vr, 1, &f64::from_le_bytes(bits)),
                1 => (a.set_integer)(s.c, &vr, 1, &int),
                _ => (a.set_boolean)(s.c, &vr, 1, &int),
            };
            if check(status) != OK {
                assert!(!s.messages().is_empty(), "a refusal is logged");
            }
        }
        if phase % 3 != 2 {
            check(s.setup(0.0));
            check(s.enter());
            read_outputs(&s);
            check(s.exit());
        }
    }
    exercise(&s);
}

/// What fuzz/src/lib.rs `valid_blob` serialises: centralised mode with a delay line, two
/// steps in.
fn valid_blob() -> Vec<u8> {
    let a = api();
    let s = Slave::new();
    assert_eq!(s.set_boolean("observer", false), OK);
    assert_eq!(s.set_reals(&[("comm_delay", 1e-4)]), OK);
    s.initialize();
    assert_eq!(s.step(0.0, 2e-4), OK);
    let mut st: *mut c_void = ptr::null_mut();
    let mut n = 0;
    unsafe {
        assert_eq!((a.get_fmu_state)(s.c, &mut st), OK);
        assert_eq!((a.serialized_fmu_state_size)(s.c, st, &mut n), OK);
        let mut buf = vec![0u8; n];
        assert_eq!(
            (a.serialize_fmu_state)(s.c, st, buf.as_mut_ptr() as *mut c_char, n),
            OK
        );
        assert_eq!((a.free_fmu_state)(s.c, &mut st), OK);
        buf
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// fuzz_targets/deserialize.rs: an odd first byte edits the payload of the valid blob
/// (4-byte edits: operation, position, value) and reseals it; an even one passes the bytes.
fn deserialize(data: &[u8]) {
    let a = api();
    let bytes = match data.split_first() {
        Some((mode, rest)) if mode % 2 == 1 => {
            let blob = valid_blob();
            let guid_len = u16::from_le_bytes([blob[10], blob[11]]) as usize;
            let head = 12 + guid_len;
            let mut p = blob[head + 8..blob.len() - 8].to_vec();
            for e in rest.chunks_exact(4) {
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
            let mut out = blob[..head].to_vec();
            out.extend_from_slice(&(p.len() as u64).to_le_bytes());
            out.extend_from_slice(&p);
            let sum = fnv1a(&out);
            out.extend_from_slice(&sum.to_le_bytes());
            out
        }
        _ => data.to_vec(),
    };
    let s = Slave::new();
    s.initialize();
    let mut st: *mut c_void = ptr::null_mut();
    let status = check(unsafe {
        (a.deserialize_fmu_state)(s.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut st)
    });
    if status != OK {
        assert!(st.is_null());
        return;
    }
    check(unsafe { (a.set_fmu_state)(s.c, st) });
    exercise(&s);
    check(unsafe { (a.reset)(s.c) });
    assert_eq!(unsafe { (a.free_fmu_state)(s.c, &mut st) }, OK);
}

#[test]
fn every_recorded_fuzz_input_replays_cleanly() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions");
    let mut replayed = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let data = std::fs::read(&path).unwrap();
        let target = name.split('-').next().unwrap().to_string();
        let replay: fn(&[u8]) = match target.as_str() {
            "setters" => setters,
            "deserialize" => deserialize,
            other => panic!("{name}: no replayer for fuzz target {other}"),
        };
        replay_within(&name, Duration::from_secs(30), move || replay(&data));
        replayed += 1;
    }
    assert!(replayed > 0, "no inputs in {}", dir.display());
}
