//! fmi2GetDirectionalDerivative of hpfc.so through its C ABI: in Model Exchange against
//! central differences through fmi2SetContinuousStates / fmi2GetDerivatives and fmi2SetReal
//! / fmi2GetReal, in Co-Simulation (outputs against inputs) against fmi2SetReal /
//! fmi2GetReal, and the calls it refuses. The agreement of the derivatives themselves is
//! pinned tighter in fmu-core (`model::jacobian_tests`); here the value references, seeds
//! and the interface's rules are what is tested.

mod common;

use common::*;
use std::ptr;

/// The value references in the XML whose ScalarVariable has `attribute`, in table order.
fn vrs_with(attribute: &str) -> Vec<Vr> {
    api()
        .xml
        .split("<ScalarVariable ")
        .skip(1)
        .filter(|sv| sv.contains(attribute))
        .map(|sv| {
            let at = sv.find("valueReference=\"").unwrap() + 16;
            sv[at..at + sv[at..].find('"').unwrap()].parse().unwrap()
        })
        .collect()
}

fn outputs() -> Vec<Vr> {
    vrs_with("causality=\"output\"")
}

fn inputs() -> Vec<Vr> {
    vrs_with("causality=\"input\"")
}

/// The state derivatives in state order (the k-th derivative in the XML is that of state k).
fn derivatives() -> Vec<Vr> {
    vrs_with(" derivative=\"")
}

/// The continuous states, in order: the variables the derivatives name.
fn states() -> Vec<Vr> {
    api()
        .xml
        .split("<ScalarVariable ")
        .skip(1)
        .filter_map(|sv| {
            let at = sv.find(" derivative=\"")? + 13;
            let index: usize = sv[at..at + sv[at..].find('"').unwrap()].parse().unwrap();
            Some((index - 1) as Vr)
        })
        .collect()
}

fn directional(s: &Slave, unknowns: &[Vr], knowns: &[Vr], seed: &[f64]) -> (Status, Vec<f64>) {
    let mut out = vec![f64::NAN; unknowns.len()];
    let status = unsafe {
        (api().get_directional_derivative)(
            s.c,
            unknowns.as_ptr(),
            unknowns.len(),
            knowns.as_ptr(),
            knowns.len(),
            seed.as_ptr(),
            out.as_mut_ptr(),
        )
    };
    (status, out)
}

fn get(s: &Slave, vrs: &[Vr]) -> Vec<f64> {
    let mut out = vec![f64::NAN; vrs.len()];
    let status = unsafe { (api().get_real)(s.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
    assert_eq!(status, OK, "{}", s.last_message());
    out
}

fn set(s: &Slave, vr: Vr, v: f64) {
    assert_eq!(
        unsafe { (api().set_real)(s.c, &vr, 1, &v) },
        OK,
        "{}",
        s.last_message()
    );
}

/// Steps of the central differences, relative to a known's scale: where one is too long
/// for a curvature (FT-C's sig^alpha) or too short for the rounding of big terms (the
/// observer's gains), another fits. The fmu-core tests extrapolate properly; here a wrong
/// value reference or seed would miss at every step.
const STEPS: [f64; 6] = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8];

/// Worst disagreement of `exact` with central differences `(f(h) - f(-h)) / 2h` at the
/// [`STEPS`] times `scale`, each entry at its best step, relative to the larger of itself
/// and 1e-6 of the column's largest entry (which absorbs the rounding of big terms).
fn worst(exact: &[f64], scale: f64, mut f: impl FnMut(f64) -> Vec<f64>) -> f64 {
    let floor = 1e-6 * exact.iter().fold(0.0f64, |a, e| a.max(e.abs()));
    let mut best = vec![f64::INFINITY; exact.len()];
    for step in STEPS {
        let h = step * scale;
        let (plus, minus) = (f(h), f(-h));
        for (u, e) in exact.iter().enumerate() {
            let d = (plus[u] - minus[u]) / (2.0 * h);
            let r = (e - d).abs() / e.abs().max(d.abs()).max(floor).max(1e-300);
            best[u] = best[u].min(r);
        }
    }
    f(0.0);
    best.into_iter().fold(0.0, f64::max)
}

/// A Model Exchange instance 1 ms into a set-point step (an RK4 master over the ME
/// interface), in Continuous-Time Mode.
fn me_in_a_transient(observer: bool) -> Slave {
    let a = api();
    let s = Slave::of_type(0);
    assert_eq!(s.set_boolean("observer", observer), OK);
    s.initialize();
    assert_eq!(unsafe { (a.enter_continuous_time_mode)(s.c) }, OK);
    assert_eq!(s.set_reals(&[("P_ref", 1.2), ("Q_ref", -0.8)]), OK);
    let n = states().len();
    let mut x = vec![0.0; n];
    assert_eq!(
        unsafe { (a.get_continuous_states)(s.c, x.as_mut_ptr(), n) },
        OK
    );
    rk4_through_model_exchange(s.c, &mut x, 0.0, 2e-7, 5_000);
    unsafe {
        assert_eq!((a.set_time)(s.c, 1e-3), OK);
        assert_eq!((a.set_continuous_states)(s.c, x.as_ptr(), n), OK);
    }
    s
}

/// In Model Exchange every column (42 states, 7 inputs) of the derivatives and outputs
/// agrees with central differences through the state and input setters, in both modes;
/// and a seed of several knowns gives the sum of their columns.
#[test]
fn model_exchange_derivatives_and_outputs_agree_with_central_differences() {
    let a = api();
    let (states, inputs) = (states(), inputs());
    let unknowns: Vec<Vr> = derivatives().into_iter().chain(outputs()).collect();
    let n = states.len();
    let mut nominal = vec![0.0; n];
    for observer in [false, true] {
        let s = me_in_a_transient(observer);
        assert_eq!(
            unsafe { (a.get_nominals)(s.c, nominal.as_mut_ptr(), n) },
            OK
        );
        let mut x = vec![0.0; n];
        assert_eq!(
            unsafe { (a.get_continuous_states)(s.c, x.as_mut_ptr(), n) },
            OK
        );
        // The unknowns as fmi2GetDerivatives and fmi2GetReal give them.
        let read = |s: &Slave| {
            let mut d = vec![0.0; n];
            assert_eq!(unsafe { (a.get_derivatives)(s.c, d.as_mut_ptr(), n) }, OK);
            d.extend(get(s, &outputs()));
            d
        };
        let mut worst_state: f64 = 0.0;
        let mut columns = Vec::new();
        for k in 0..n {
            let (status, exact) = directional(&s, &unknowns, &[states[k]], &[1.0]);
            assert_eq!(status, OK, "{}", s.last_message());
            let at = |d: f64| {
                let mut y = x.clone();
                y[k] += d;
                assert_eq!(unsafe { (a.set_continuous_states)(s.c, y.as_ptr(), n) }, OK);
                read(&s)
            };
            worst_state = worst_state.max(worst(&exact, x[k].abs().max(nominal[k]), at));
            columns.push(exact);
        }
        let mut worst_input: f64 = 0.0;
        for &vr in &inputs {
            let (status, exact) = directional(&s, &unknowns, &[vr], &[1.0]);
            assert_eq!(status, OK, "{}", s.last_message());
            let v = get(&s, &[vr])[0];
            let at = |d: f64| {
                set(&s, vr, v + d);
                read(&s)
            };
            worst_input = worst_input.max(worst(&exact, v.abs().max(1.0), at));
        }
        eprintln!(
            "ME observer = {observer}: worst relative difference {worst_state:.1e} over the states, {worst_input:.1e} over the inputs"
        );
        assert!(worst_state < 1e-5, "{worst_state:e}");
        assert!(worst_input < 1e-5, "{worst_input:e}");
        // Linearity in the seed: 2 e_0 - 3 e_5 + 0.5 e_40.
        let (status, combined) = directional(
            &s,
            &unknowns,
            &[states[0], states[5], states[40]],
            &[2.0, -3.0, 0.5],
        );
        assert_eq!(status, OK);
        for (u, c) in combined.iter().enumerate() {
            let want = 2.0 * columns[0][u] - 3.0 * columns[5][u] + 0.5 * columns[40][u];
            assert!(
                (c - want).abs() <= 1e-12 * want.abs().max(1.0),
                "{u}: {c} vs {want}"
            );
        }
    }
}

/// In Co-Simulation the outputs' derivatives with respect to the inputs, at a point of
/// scenario 1, agree with central differences through fmi2SetReal and fmi2GetReal, for
/// every controller in both modes.
#[test]
fn co_simulation_outputs_agree_with_central_differences_in_the_inputs() {
    let (outputs, inputs) = (outputs(), inputs());
    for controller in 1..=4 {
        for observer in [false, true] {
            let s = Slave::new();
            assert_eq!(s.set_integer("controller", controller), OK);
            assert_eq!(s.set_boolean("observer", observer), OK);
            s.initialize();
            run_scenario1(&s, 0.0, 0.1003, 1e-4);
            let mut worst_input: f64 = 0.0;
            for &vr in &inputs {
                let (status, exact) = directional(&s, &outputs, &[vr], &[1.0]);
                assert_eq!(status, OK, "{}", s.last_message());
                let v = get(&s, &[vr])[0];
                let at = |d: f64| {
                    set(&s, vr, v + d);
                    get(&s, &outputs)
                };
                worst_input = worst_input.max(worst(&exact, v.abs().max(1.0), at));
            }
            eprintln!(
                "CS controller {controller} observer = {observer}: worst relative difference {worst_input:.1e}"
            );
            assert!(
                worst_input < 1e-5,
                "{controller} {observer}: {worst_input:e}"
            );
            // The FMU goes on stepping afterwards.
            assert_eq!(s.step(0.1003, 1e-4), OK, "{}", s.last_message());
        }
    }
}

/// A refused call is fmi2Error with a log line that says why, and never a crash.
#[test]
fn bad_directional_derivative_calls_are_errors_with_a_message() {
    let (p_r, p_ref) = (vr("P_r"), vr("P_ref"));
    let cases: [(&str, Vec<Vr>, Vec<Vr>, &str); 7] = [
        ("unknown VR", vec![9999], vec![p_ref], "9999"),
        ("unknown known VR", vec![p_r], vec![9999], "9999"),
        ("parameter as known", vec![p_r], vec![vr("mu")], "'mu'"),
        ("input as unknown", vec![p_ref], vec![p_ref], "'P_ref'"),
        (
            "Integer unknown",
            vec![vr("controller")],
            vec![p_ref],
            "Integer",
        ),
        (
            "a state in Co-Simulation",
            vec![p_r],
            vec![vr("state.i_d")],
            "Co-Simulation",
        ),
        (
            "a derivative in Co-Simulation",
            vec![vr("der(state.i_d)")],
            vec![p_ref],
            "Co-Simulation",
        ),
    ];
    for (what, unknowns, knowns, says) in cases {
        let s = Slave::new();
        s.initialize();
        let (status, _) = directional(&s, &unknowns, &knowns, &vec![1.0; knowns.len()]);
        assert_eq!(status, ERROR, "{what}");
        assert!(
            s.last_message().contains(says),
            "{what}: {}",
            s.last_message()
        );
    }
    // NULL arrays with non-zero sizes.
    for null in 0..4 {
        let s = Slave::new();
        s.initialize();
        let (u, k, seed, mut out) = ([p_r], [p_ref], [1.0], [0.0]);
        let status = unsafe {
            (api().get_directional_derivative)(
                s.c,
                if null == 0 { ptr::null() } else { u.as_ptr() },
                1,
                if null == 1 { ptr::null() } else { k.as_ptr() },
                1,
                if null == 2 {
                    ptr::null()
                } else {
                    seed.as_ptr()
                },
                if null == 3 {
                    ptr::null_mut()
                } else {
                    out.as_mut_ptr()
                },
            )
        };
        assert_eq!(status, ERROR, "NULL argument {null}");
        assert!(s.last_message().contains("NULL"), "{}", s.last_message());
    }
    // Empty requests are fine, with NULL arrays too.
    let s = Slave::new();
    s.initialize();
    let status = unsafe {
        (api().get_directional_derivative)(
            s.c,
            ptr::null(),
            0,
            ptr::null(),
            0,
            ptr::null(),
            ptr::null_mut(),
        )
    };
    assert_eq!(status, OK);
    // Before initialisation: illegal in Instantiated, not provided in Initialization Mode.
    let s = Slave::new();
    assert_eq!(directional(&s, &[p_r], &[p_ref], &[1.0]).0, ERROR);
    assert!(
        s.last_message().contains("illegal call sequence"),
        "{}",
        s.last_message()
    );
    let s = Slave::new();
    assert_eq!(s.setup(0.0), OK);
    assert_eq!(s.enter(), OK);
    assert_eq!(directional(&s, &[p_r], &[p_ref], &[1.0]).0, ERROR);
    assert!(
        s.last_message().contains("fmi2ExitInitializationMode"),
        "{}",
        s.last_message()
    );
    // The three-level model has none.
    let s = Slave::new();
    assert_eq!(s.set_integer("converter_model", 2), OK);
    s.initialize();
    assert_eq!(directional(&s, &[p_r], &[p_ref], &[1.0]).0, ERROR);
    assert!(
        s.last_message().contains("three-level"),
        "{}",
        s.last_message()
    );
    // In Model Exchange, states are knowns and derivatives unknowns, but a parameter is not.
    let s = me_in_a_transient(true);
    let (status, _) = directional(&s, &[vr("der(state.i_d)")], &[vr("state.i_q")], &[1.0]);
    assert_eq!(status, OK, "{}", s.last_message());
    let (status, _) = directional(&s, &[vr("der(state.i_d)")], &[vr("Kp1")], &[1.0]);
    assert_eq!(status, ERROR);
    assert!(
        s.last_message().contains("'Kp1'") && s.last_message().contains("Model Exchange"),
        "{}",
        s.last_message()
    );
}
