//! The variables of each FMU that the generic tests use ([`super::generic::Probe`]): one
//! per model, for its FMI 2.0 and its FMI 3.0 FMU alike.

use super::generic::Probe;
use super::*;

/// hpfc.fmu's variables for the generic tests of the FMI layer.
pub const HPFC: Probe = Probe {
    output: "P_r",
    input: "P_ref",
    input_value: 0.8,
    integer: "controller",
    integer_bad: 7,
    boolean: "observer",
    fixed: "plant.R_line",
    fixed_value: 0.06,
    fixed_integer: ("controller", 2),
    fixed_boolean: Some("observer"),
    drive: |s, from, to, h| {
        run_scenario1(s, from, to, h)
            .into_iter()
            .map(|(t, p, q)| vec![t, p, q])
            .collect()
    },
    span: (0.0, 0.35, 0.7),
    summary: "MISE_P",
};

/// twobus.fmu's variables for the generic tests.
pub const TWOBUS: Probe = Probe {
    output: "Vs_mag",
    input: "P_s",
    input_value: 1.0,
    integer: "injection",
    integer_bad: 7,
    boolean: "fault_on",
    fixed: "R_line",
    fixed_value: 0.05,
    fixed_integer: ("input_lag", 0),
    fixed_boolean: None,
    drive: |s, from, to, h| {
        let n = ((to - from) / h).round() as usize;
        (0..n)
            .map(|k| {
                let t = from + k as f64 * h;
                let w = (2.0 * std::f64::consts::PI * 50.0 * t).sin();
                let inputs = [
                    ("P_s", 1.06 + 0.1 * w),
                    ("Q_s", 0.05 * w),
                    ("P_r", 1.0 + 0.1 * w),
                ];
                assert_eq!(s.set_reals(&inputs), OK);
                assert_eq!(s.step(t, h), OK, "step at {t}: {}", s.last_message());
                s.reals(&["Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "P_Es"])
            })
            .collect()
    },
    // Across the fault (0.2-0.3 s).
    span: (0.0, 0.25, 0.32),
    summary: "Vm_mag",
};
