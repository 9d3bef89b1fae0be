//! Numerical faults are contained at the C boundary: parameters that are each valid but make
//! the closed loop unstable, or time arguments the solver grid cannot resolve, end in
//! fmi2Error with a message naming the cause before any output becomes non-finite, and the
//! instance can be reset and used again. Every case runs under a watchdog, so a hang fails
//! the test instead of stalling it.

mod common;

use common::*;
use std::sync::mpsc;
use std::time::Duration;

/// Names of every output, from the FMU's modelDescription.xml.
fn outputs() -> Vec<String> {
    api()
        .xml
        .split("<ScalarVariable ")
        .skip(1)
        .filter(|sv| sv[..sv.find('>').unwrap_or(sv.len())].contains("causality=\"output\""))
        .map(|sv| {
            let start = sv.find("name=\"").unwrap() + 6;
            sv[start..start + sv[start..].find('"').unwrap()].to_string()
        })
        .collect()
}

/// Reads every output, asserting the read is OK and every value finite.
fn assert_outputs_finite(s: &Slave, when: &str) {
    let names = outputs();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    for (name, v) in refs.iter().zip(s.reals(&refs)) {
        assert!(v.is_finite(), "{when}: output {name} = {v}");
    }
}

/// Runs `f` on its own thread and fails if it takes longer than `limit`.
fn within<T: Send + 'static>(
    limit: Duration,
    what: &str,
    f: impl FnOnce() -> T + Send + 'static,
) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(limit)
        .unwrap_or_else(|_| panic!("{what}: no answer within {limit:?} (hang?)"))
}

/// How a run under bad parameters ended.
struct Fault {
    /// Simulation time of the failing fmi2DoStep (or of initialisation).
    at: f64,
    message: String,
    slave: Slave,
}

/// Instantiates, applies `before_init` (fixed and tunable parameters), initialises, then
/// steps with `h`, applying `at_step(k)` before step k, until a call fails or `t_end`.
/// After every successful step all outputs must be finite. Returns the failure.
fn run_to_fault(
    before_init: &[(&'static str, f64)],
    ints: &[(&'static str, i32)],
    bools: &[(&'static str, bool)],
    mid_run: &[(&'static str, f64)],
    h: f64,
    t_end: f64,
) -> Option<Fault> {
    let s = Slave::new();
    for &(name, v) in ints {
        assert_eq!(s.set_integer(name, v), OK, "{name}: {}", s.last_message());
    }
    for &(name, v) in bools {
        assert_eq!(s.set_boolean(name, v), OK, "{name}: {}", s.last_message());
    }
    assert_eq!(s.set_reals(before_init), OK, "{}", s.last_message());
    assert_eq!(s.setup(0.0), OK);
    assert_eq!(s.enter(), OK);
    if s.exit() != OK {
        let message = s.last_message();
        return Some(Fault {
            at: 0.0,
            message,
            slave: s,
        });
    }
    assert_outputs_finite(&s, "after initialisation");
    let n = (t_end / h).round() as usize;
    for k in 0..n {
        let t = k as f64 * h;
        if k == n / 10 && !mid_run.is_empty() {
            assert_eq!(s.set_reals(mid_run), OK, "{}", s.last_message());
        }
        match s.step(t, h) {
            OK => assert_outputs_finite(&s, &format!("after the step from t = {t}")),
            status => {
                assert_eq!(status, ERROR, "a failed step is an fmi2Error");
                let message = s.last_message();
                return Some(Fault {
                    at: t,
                    message,
                    slave: s,
                });
            }
        }
    }
    None
}

/// The checks every contained fault must pass: an error log line naming `cause`, outputs
/// still readable and finite in the Error state, and a reset instance that works again.
fn assert_contained(fault: Option<Fault>, case: &str, cause: &[&str]) {
    let f = fault.unwrap_or_else(|| panic!("{case}: expected the run to fail"));
    let logged = f.slave.messages();
    let last = logged.last().expect("a log line");
    assert_eq!(last.0, ERROR, "{case}: {last:?}");
    assert!(
        cause.iter().any(|c| f.message.contains(c)),
        "{case}: message at t = {} should name one of {cause:?}: {}",
        f.at,
        f.message
    );
    assert!(
        !f.message.contains("not finite"),
        "{case}: the step itself must fail, not a later read: {}",
        f.message
    );
    assert_outputs_finite(&f.slave, &format!("{case}: in state Error"));
    let s = f.slave;
    assert_eq!(unsafe { (api().reset)(s.c) }, OK);
    s.initialize();
    for k in 0..100 {
        assert_eq!(
            s.step(k as f64 * 1e-4, 1e-4),
            OK,
            "{case}: after reset: {}",
            s.last_message()
        );
    }
    assert_outputs_finite(&s, &format!("{case}: after reset"));
}

const DIVERGED: &[&str] = &["diverged", "DC-link voltage collapsed"];
/// A loop that blows up within one step: the error-controlled solver may notice first that
/// no step is short enough.
const UNSTABLE: &[&str] = &[
    "diverged",
    "DC-link voltage collapsed",
    "cannot meet solver_tolerance",
];

#[test]
fn pi_gains_far_beyond_the_stable_range_stop_with_an_error() {
    let fault = within(Duration::from_secs(60), "PI gains", || {
        // The error-controlled solver integrates this 0.5 us loop correctly (fmu-core's
        // tests check it against a fine grid); RK4 on the fixed 5 us grid cannot.
        run_to_fault(
            &[("Kp1", 1e3), ("Kp2", 1e3), ("solver_tolerance", 0.0)],
            &[("controller", 4)],
            &[],
            &[],
            1e-4,
            0.05,
        )
    });
    assert_contained(fault, "Kp = 1e3", DIVERGED);
}

#[test]
fn integral_gains_raised_mid_run_stop_with_an_error() {
    let fault = within(Duration::from_secs(60), "Ki mid-run", || {
        run_to_fault(
            &[],
            &[("controller", 4)],
            &[],
            &[("Ki1", 1e6), ("Ki2", 1e6), ("Kp1", 1e4)],
            1e-4,
            0.05,
        )
    });
    assert_contained(fault, "Ki = 1e6 mid-run", UNSTABLE);
}

#[test]
fn a_tiny_series_capacitor_without_active_damping_stops_with_an_error() {
    // The smallest capacitor the domain admits (smaller ones are refused when set).
    let c = 1e-9;
    let fault = within(Duration::from_secs(60), "tiny C", move || {
        run_to_fault(
            // Without active damping the fixed 5 us grid cannot follow the resonance of so
            // small a capacitor (the loop itself is stable at 1e-9, as a fine grid and the
            // error-controlled solver show).
            &[
                ("plant.C_series", c),
                ("nominal.C_series", c),
                ("k_ad", 0.0),
                ("solver_tolerance", 0.0),
            ],
            &[],
            &[],
            &[],
            1e-4,
            0.05,
        )
    });
    assert_contained(fault, &format!("C_series = {c:e}"), DIVERGED);
}

#[test]
fn huge_controller_observer_and_dc_link_values_stop_with_an_error() {
    // The largest values the domains admit.
    let cases: [&[(&str, f64)]; 4] = [
        &[("mu", 1e4), ("rho", 1e4)],
        &[("eps", 1e4), ("g_m", 10.0)],
        &[("Kp_dc", 1e4), ("Ki_dc", 1e6)],
        &[("plant.X_dc", 100.0), ("nominal.X_dc", 100.0)],
    ];
    for params in cases {
        let fault = within(Duration::from_secs(60), "huge gains", move || {
            run_to_fault(params, &[], &[], &[], 1e-4, 0.05)
        });
        assert_contained(fault, &format!("{params:?}"), UNSTABLE);
    }
}

#[test]
fn an_observer_too_stiff_to_integrate_stops_with_an_error_not_a_hang() {
    // tau_f lies in its domain [0, 1]; the observer's sub-steps would shrink to nothing
    // (found by the setters fuzz target: tau_f = 6e-320). The huge rho_x, rho_th and m_obs
    // of the same hunt are now refused when set.
    let cases: [&[(&str, f64)]; 1] = [&[("tau_f", 5.7e-320)]];
    for params in cases {
        let fault = within(Duration::from_secs(60), "stiff observer", move || {
            run_to_fault(params, &[], &[], &[], 1e-4, 0.05)
        });
        assert_contained(fault, &format!("{params:?}"), &["observer too stiff"]);
    }
}

#[test]
fn a_start_time_beyond_the_solver_grid_is_refused_not_a_hang() {
    let fault = within(Duration::from_secs(30), "huge start time", || {
        let s = Slave::new();
        assert_eq!(s.setup(1e12), OK);
        assert_eq!(s.enter(), OK);
        let status = match s.exit() {
            OK => s.step(1e12, 1e-4),
            other => other,
        };
        (status, s.last_message(), s)
    });
    let (status, message, s) = fault;
    assert_eq!(status, ERROR, "{message}");
    assert!(message.contains("grid"), "{message}");
    assert_eq!(unsafe { (api().reset)(s.c) }, OK);
    s.initialize();
    assert_eq!(s.step(0.0, 1e-4), OK);
}

#[test]
fn a_communication_step_too_long_to_compute_is_refused_not_a_hang() {
    for h in [1e300, 1e6] {
        let (status, message, s) = within(Duration::from_secs(30), "huge step", move || {
            let s = Slave::new();
            s.initialize();
            (s.step(0.0, h), s.last_message(), s)
        });
        assert_eq!(status, ERROR, "h = {h:e}: {message}");
        assert!(
            message.contains("internal steps")
                || message.contains("grid")
                || message.contains("the largest time this model can step to"),
            "{message}"
        );
        assert_outputs_finite(&s, "after a refused step");
        assert_eq!(unsafe { (api().reset)(s.c) }, OK);
        s.initialize();
        assert_eq!(s.step(0.0, 1e-4), OK);
    }
}

/// Values beyond a parameter's declared domain (its min and max in modelDescription.xml)
/// are refused when set, with fmi2Discard naming the range, and nothing changes. Each of
/// these was accepted once and failed only at the first step or not at all (the 1e300s of
/// an independent probe, the extremes of the fault tests above).
#[test]
fn values_beyond_their_domains_are_refused_when_set() {
    let cases: [(&str, f64); 16] = [
        ("plant.X_line", 1e300),
        ("plant.R_line", 1e300),
        ("plant.C_series", 1e300),
        ("plant.C_series", 1e-14),
        ("nominal.C_series", 1e-300),
        ("f_nominal", 1e300),
        ("v_dc_ref", 1e300),
        ("mu", 1e9),
        ("eps", 1e12),
        ("Ki_dc", 1e12),
        ("Vr_hat_start", 1e300),
        ("plant.X_dc", 1e6),
        ("rho_x", 1e300),
        ("rho_th", 1e15),
        ("m_obs", 1e15),
        ("alpha", 1e-9),
    ];
    for (name, value) in cases {
        let s = Slave::new();
        assert_eq!(s.setup(0.0), OK);
        assert_eq!(s.enter(), OK);
        let before = s.real(name);
        assert_eq!(s.set_reals(&[(name, value)]), DISCARD, "{name} = {value:e}");
        let message = s.last_message();
        assert!(
            message.contains(name) && message.contains("lie in ["),
            "{name}: {message}"
        );
        assert_eq!(s.real(name), before, "{name}: the refused value was taken");
        // The instance is unharmed: it initialises and steps with the value it kept.
        assert_eq!(s.exit(), OK, "{name}: {}", s.last_message());
        assert_eq!(s.step(0.0, 1e-4), OK, "{name}: {}", s.last_message());
    }
}

/// Data within their domains can still ask for an operating point no step could start
/// from: with Ki_dc = 1e-300 the DC-voltage integrator must hold about 1e297 to supply the
/// steady VSC1 current.
/// fmi2ExitInitializationMode refuses it with a message, and reading the states before
/// refuses too: no NaN or absurd value is handed out with fmi2OK.
#[test]
fn an_unusable_operating_point_is_refused_at_initialisation() {
    let configured = || {
        let s = Slave::new();
        assert_eq!(s.set_reals(&[("Ki_dc", 1e-300)]), OK);
        assert_eq!(s.setup(0.0), OK);
        assert_eq!(s.enter(), OK);
        s
    };
    let s = configured();
    let r = vr("v_dc");
    let mut v = 0.0;
    assert_eq!(unsafe { (api().get_real)(s.c, &r, 1, &mut v) }, ERROR);
    assert!(
        s.last_message().contains("operating point"),
        "{}",
        s.last_message()
    );
    let s = configured();
    assert_eq!(s.exit(), ERROR);
    assert!(
        s.last_message().contains("operating point"),
        "{}",
        s.last_message()
    );
    assert!(s.last_message().contains("x_dc"), "{}", s.last_message());
}
