//! Soak test of the packaged FMU through its C ABI: one instance stepped a million times
//! with random in-range inputs and random step sizes, then 10,000 instantiate/free cycles,
//! and 10,000 more that leave three FMU states each for fmi2FreeInstance to free.
//! Every output must stay finite and the resident set (VmRSS of /proc/self/status) flat.
//!
//! Minutes long, so it only runs when asked:
//! `HPFC_SOAK=1 cargo test --release --test soak -- --nocapture`
//! (HPFC_SOAK_STEPS and HPFC_SOAK_CYCLES change the counts). Otherwise it runs a sample of
//! 20,000 steps and 300 cycles with the same checks.

mod common;

use common::*;
use std::ffi::c_void;
use std::ptr;
use std::time::Instant;

/// xorshift64*: deterministic, good enough to draw inputs.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// Resident set size in kB.
fn rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

fn count(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn output_refs() -> Vec<(String, Vr)> {
    api()
        .xml
        .split("<ScalarVariable ")
        .skip(1)
        .filter(|sv| sv[..sv.find('>').unwrap_or(sv.len())].contains("causality=\"output\""))
        .map(|sv| {
            let start = sv.find("name=\"").unwrap() + 6;
            let name = sv[start..start + sv[start..].find('"').unwrap()].to_string();
            let v = vr(&name);
            (name, v)
        })
        .collect()
}

/// The inputs and the ranges they are drawn from.
const INPUTS: [(&str, f64, f64); 7] = [
    ("Vs_mag", 0.95, 1.05),
    ("Vs_angle", -0.05, 0.05),
    ("Vr_mag", 0.95, 1.05),
    ("Vr_angle", -0.15, 0.15),
    ("P_ref", 0.2, 1.2),
    ("Q_ref", -0.8, 0.3),
    ("Qsh1_ref", -0.2, 0.2),
];

fn stepping(steps: usize, rng: &mut Rng) {
    let a = api();
    let outs = output_refs();
    let out_vrs: Vec<Vr> = outs.iter().map(|o| o.1).collect();
    let in_vrs: Vec<Vr> = INPUTS.iter().map(|i| vr(i.0)).collect();
    let mut values = vec![0.0; out_vrs.len()];
    let s = Slave::new();
    s.initialize();
    let mut t = 0.0;
    let mut step = |k: usize, t: &mut f64, rng: &mut Rng| {
        let inputs: Vec<f64> = INPUTS.iter().map(|i| rng.range(i.1, i.2)).collect();
        let status = unsafe { (a.set_real)(s.c, in_vrs.as_ptr(), in_vrs.len(), inputs.as_ptr()) };
        assert_eq!(status, OK, "step {k}: {}", s.last_message());
        let h = rng.range(1e-6, 2e-5);
        assert_eq!(
            s.step(*t, h),
            OK,
            "step {k} at t = {t}: {}",
            s.last_message()
        );
        *t += h;
        let status =
            unsafe { (a.get_real)(s.c, out_vrs.as_ptr(), out_vrs.len(), values.as_mut_ptr()) };
        assert_eq!(status, OK, "step {k}: {}", s.last_message());
        if let Some(j) = values.iter().position(|v| !v.is_finite()) {
            panic!("step {k} at t = {t}: {} = {}", outs[j].0, values[j]);
        }
    };
    let warm_up = 1000.min(steps);
    for k in 0..warm_up {
        step(k, &mut t, rng);
    }
    let before = rss_kb();
    let started = Instant::now();
    for k in warm_up..steps {
        step(k, &mut t, rng);
    }
    let after = rss_kb();
    eprintln!(
        "soak: {steps} steps to t = {t:.4} s in {:.1} s, VmRSS {before} kB -> {after} kB",
        started.elapsed().as_secs_f64()
    );
    assert!(
        after <= before + 4096,
        "RSS grew from {before} kB to {after} kB over {steps} steps"
    );
}

fn cycles(n: usize) {
    let a = api();
    let p_r = vr("P_r");
    let cycle = || {
        let s = Slave::new();
        s.initialize();
        assert_eq!(s.step(0.0, 1e-4), OK);
        let mut state: *mut c_void = ptr::null_mut();
        assert_eq!(unsafe { (a.get_fmu_state)(s.c, &mut state) }, OK);
        let mut size = 0;
        assert_eq!(
            unsafe { (a.serialized_fmu_state_size)(s.c, state, &mut size) },
            OK
        );
        assert_eq!(unsafe { (a.free_fmu_state)(s.c, &mut state) }, OK);
        let mut x = f64::NAN;
        assert_eq!(unsafe { (a.get_real)(s.c, &p_r, 1, &mut x) }, OK);
        assert!(x.is_finite());
        // A refused instantiation costs nothing either.
        let (c, _log, _cb) = Slave::instantiate_with("{bad}", 1, false);
        assert!(c.is_null());
    };
    let warm_up = 100.min(n);
    for _ in 0..warm_up {
        cycle();
    }
    let before = rss_kb();
    let started = Instant::now();
    for _ in warm_up..n {
        cycle();
    }
    let after = rss_kb();
    eprintln!(
        "soak: {n} instantiate/initialise/step/state/free cycles in {:.1} s, VmRSS {before} kB -> {after} kB",
        started.elapsed().as_secs_f64()
    );
    assert!(
        after <= before + 4096,
        "RSS grew from {before} kB to {after} kB over {n} cycles"
    );
}

/// Instances freed with FMU states the master never freed: fmi2FreeInstance frees them
/// (FMI 2.0: everything the FMU allocated for the instance). They used to stay, about
/// 44 KiB a cycle.
fn unfreed_states(n: usize) {
    let a = api();
    let cycle = || {
        let s = Slave::new();
        s.initialize();
        assert_eq!(s.step(0.0, 1e-4), OK);
        for _ in 0..3 {
            let mut state: *mut c_void = ptr::null_mut();
            assert_eq!(unsafe { (a.get_fmu_state)(s.c, &mut state) }, OK);
        }
    };
    let warm_up = 100.min(n);
    for _ in 0..warm_up {
        cycle();
    }
    let before = rss_kb();
    for _ in warm_up..n {
        cycle();
    }
    let after = rss_kb();
    eprintln!(
        "soak: {n} instantiate/3 x fmi2GetFMUstate/free cycles, VmRSS {before} kB -> {after} kB ({:.2} kB a cycle)",
        (after as f64 - before as f64) / (n - warm_up).max(1) as f64
    );
    assert!(
        after <= before + 4096,
        "RSS grew from {before} kB to {after} kB over {n} cycles that left their states to fmi2FreeInstance"
    );
}

/// One test, so that nothing else runs in the process while RSS is measured.
#[test]
fn a_million_steps_and_ten_thousand_instances_keep_memory_flat_and_outputs_finite() {
    // The full soak is minutes long; without HPFC_SOAK=1 the same checks run on a sample
    // small enough for every `cargo test`.
    let full = std::env::var("HPFC_SOAK").as_deref() == Ok("1");
    let (steps, cycles_n) = if full {
        (1_000_000, 10_000)
    } else {
        (20_000, 300)
    };
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    eprintln!("soak: VmRSS at start {} kB", rss_kb());
    stepping(count("HPFC_SOAK_STEPS", steps), &mut rng);
    cycles(count("HPFC_SOAK_CYCLES", cycles_n));
    unfreed_states(count("HPFC_SOAK_CYCLES", cycles_n));
}
