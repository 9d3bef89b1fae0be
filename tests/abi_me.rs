//! The Model Exchange side of hpfc.so through its C ABI: the ME state table, the
//! continuous-state interface, and an ME integration that follows co-simulation.

mod common;

use common::*;
use std::ffi::{c_int, c_void};
use std::ptr;

const INSTANTIATED: &str = "Instantiated";
const INIT: &str = "InitializationMode";
const EVENT: &str = "EventMode";
const CONTINUOUS: &str = "ContinuousTimeMode";
const TERMINATED: &str = "Terminated";
const ERROR_STATE: &str = "Error";
const STATES: [&str; 6] = [
    INSTANTIATED,
    INIT,
    EVENT,
    CONTINUOUS,
    TERMINATED,
    ERROR_STATE,
];

fn n_states() -> usize {
    api().xml.matches(" derivative=\"").count()
}

fn in_state(state: &str) -> Slave {
    let a = api();
    let s = Slave::of_type(0);
    let go = |f: unsafe extern "C" fn(Comp) -> Status| {
        assert_eq!(unsafe { f(s.c) }, OK, "{}", s.last_message())
    };
    if state == INSTANTIATED {
        return s;
    }
    assert_eq!(s.setup(0.0), OK);
    go(a.enter_initialization_mode);
    match state {
        INIT => {}
        EVENT => go(a.exit_initialization_mode),
        CONTINUOUS => {
            go(a.exit_initialization_mode);
            go(a.enter_continuous_time_mode);
        }
        TERMINATED => {
            go(a.exit_initialization_mode);
            go(a.terminate);
        }
        ERROR_STATE => {
            go(a.exit_initialization_mode);
            assert_eq!(unsafe { (a.set_time)(s.c, f64::NAN) }, ERROR);
        }
        _ => unreachable!(),
    }
    s
}

/// FMI 2.0.x Model Exchange state table (section 3.2.3), written out from the standard.
fn standard_allows(f: &str) -> &'static [&'static str] {
    const ALL: &[&str] = &STATES;
    const READ: &[&str] = &[INIT, EVENT, CONTINUOUS, TERMINATED, ERROR_STATE];
    match f {
        "fmi2SetDebugLogging" | "fmi2Reset" | "fmi2GetFMUstate" | "fmi2FreeFMUstate" => ALL,
        "fmi2SetupExperiment" | "fmi2EnterInitializationMode" => &[INSTANTIATED],
        "fmi2ExitInitializationMode" => &[INIT],
        "fmi2Terminate" | "fmi2EnterEventMode" | "fmi2SetTime" => &[EVENT, CONTINUOUS],
        "fmi2GetReal" | "fmi2GetBoolean" | "fmi2GetEventIndicators" | "fmi2GetContinuousStates" => {
            READ
        }
        "fmi2SetReal" => &[INSTANTIATED, INIT, EVENT, CONTINUOUS],
        "fmi2SetInteger" => &[INSTANTIATED, INIT, EVENT],
        "fmi2NewDiscreteStates" | "fmi2EnterContinuousTimeMode" => &[EVENT],
        "fmi2CompletedIntegratorStep" | "fmi2SetContinuousStates" => &[CONTINUOUS],
        "fmi2GetDerivatives" => &[EVENT, CONTINUOUS, TERMINATED, ERROR_STATE],
        "fmi2GetNominalsOfContinuousStates" => {
            &[INSTANTIATED, EVENT, CONTINUOUS, TERMINATED, ERROR_STATE]
        }
        "fmi2DoStep" => &[],
        _ => panic!("unknown function {f}"),
    }
}

fn call(f: &str, s: &Slave) -> Status {
    let a = api();
    let c = s.c;
    let n = n_states();
    let mut x = vec![0.0; n];
    let mut b: c_int = 0;
    let mut b2: c_int = 0;
    let mut info = EventInfo::default();
    unsafe {
        match f {
            "fmi2SetDebugLogging" => (a.set_debug_logging)(c, 0, 0, ptr::null()),
            "fmi2Reset" => (a.reset)(c),
            "fmi2GetFMUstate" => {
                let mut st: *mut c_void = ptr::null_mut();
                let r = (a.get_fmu_state)(c, &mut st);
                if !st.is_null() {
                    (a.free_fmu_state)(c, &mut st);
                }
                r
            }
            "fmi2FreeFMUstate" => {
                let mut st: *mut c_void = ptr::null_mut();
                (a.free_fmu_state)(c, &mut st)
            }
            "fmi2SetupExperiment" => (a.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0),
            "fmi2EnterInitializationMode" => (a.enter_initialization_mode)(c),
            "fmi2ExitInitializationMode" => (a.exit_initialization_mode)(c),
            "fmi2Terminate" => (a.terminate)(c),
            "fmi2EnterEventMode" => (a.enter_event_mode)(c),
            "fmi2SetTime" => (a.set_time)(c, 0.0),
            "fmi2GetReal" => (a.get_real)(c, &vr("P_r"), 1, x.as_mut_ptr()),
            "fmi2GetBoolean" => (a.get_boolean)(c, &vr("observer"), 1, &mut b),
            "fmi2GetEventIndicators" => (a.get_event_indicators)(c, ptr::null_mut(), 0),
            "fmi2GetContinuousStates" => (a.get_continuous_states)(c, x.as_mut_ptr(), n),
            "fmi2SetReal" => (a.set_real)(c, &vr("P_ref"), 1, &0.8),
            "fmi2SetInteger" => (a.set_integer)(c, ptr::null(), 0, ptr::null()),
            "fmi2NewDiscreteStates" => (a.new_discrete_states)(c, &mut info),
            "fmi2EnterContinuousTimeMode" => (a.enter_continuous_time_mode)(c),
            "fmi2CompletedIntegratorStep" => (a.completed_integrator_step)(c, 1, &mut b, &mut b2),
            "fmi2SetContinuousStates" => {
                // States of another instance, so that no other call touches this one.
                let donor = in_state(EVENT);
                let mut x0 = vec![0.0; n];
                assert_eq!((a.get_continuous_states)(donor.c, x0.as_mut_ptr(), n), OK);
                (a.set_continuous_states)(c, x0.as_ptr(), n)
            }
            "fmi2GetDerivatives" => (a.get_derivatives)(c, x.as_mut_ptr(), n),
            "fmi2GetNominalsOfContinuousStates" => (a.get_nominals)(c, x.as_mut_ptr(), n),
            "fmi2DoStep" => (a.do_step)(c, 0.0, 1e-4, 1),
            _ => panic!("unknown function {f}"),
        }
    }
}

const FUNCTIONS: [&str; 24] = [
    "fmi2SetDebugLogging",
    "fmi2Reset",
    "fmi2GetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2EnterEventMode",
    "fmi2SetTime",
    "fmi2GetReal",
    "fmi2GetBoolean",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetNominalsOfContinuousStates",
    "fmi2DoStep",
    "fmi2Terminate",
];

#[test]
fn model_exchange_call_sequences_follow_the_standard() {
    for state in STATES {
        for f in FUNCTIONS {
            let s = in_state(state);
            let before = s.messages().len();
            let status = call(f, &s);
            let new: Vec<_> = s.messages()[before..].to_vec();
            let illegal = new.iter().any(|m| m.2.contains("illegal call sequence"));
            if standard_allows(f).contains(&state) {
                assert!(!illegal, "{f} in {state} is legal but was refused: {new:?}");
                assert!(
                    status <= DISCARD,
                    "{f} in {state}: status {status}, {new:?}"
                );
            } else {
                let want = format!("illegal call sequence: {f} in state {state}");
                assert_eq!(status, ERROR, "{f} in {state} must be refused");
                assert!(new.iter().any(|m| m.2 == want), "{f} in {state}: {new:?}");
            }
        }
    }
}

#[test]
fn continuous_state_interface_checks_its_arguments() {
    let a = api();
    let n = n_states();
    assert_eq!(n, 42);
    let s = in_state(CONTINUOUS);
    let mut x = vec![0.0; n];
    assert_eq!(
        unsafe { (a.get_continuous_states)(s.c, x.as_mut_ptr(), n - 1) },
        ERROR
    );
    assert!(s.last_message().contains("42"), "{}", s.last_message());

    let s = in_state(CONTINUOUS);
    assert_eq!(
        unsafe { (a.get_continuous_states)(s.c, x.as_mut_ptr(), n) },
        OK
    );
    let mut bad = x.clone();
    bad[3] = f64::NAN;
    assert_eq!(
        unsafe { (a.set_continuous_states)(s.c, bad.as_ptr(), n) },
        ERROR
    );
    assert!(s.last_message().contains("i_sh1q"), "{}", s.last_message());

    let s = in_state(CONTINUOUS);
    let mut nominal = vec![0.0; n];
    assert_eq!(
        unsafe { (a.get_nominals)(s.c, nominal.as_mut_ptr(), n) },
        OK
    );
    assert!(nominal.iter().all(|v| *v > 0.0));
    assert!(nominal.contains(&1e-10), "S_theta's nominal");

    let s = in_state(EVENT);
    let mut info = EventInfo::default();
    assert_eq!(unsafe { (a.new_discrete_states)(s.c, &mut info) }, OK);
    assert_eq!(info.next_event_time_defined, 1);
    assert_eq!(
        info.next_event_time, 0.3,
        "the metric window opens at 0.3 s"
    );
}

#[test]
fn dft_c_and_the_communication_delay_are_refused_in_model_exchange() {
    let a = api();
    let s = Slave::of_type(0);
    assert_eq!(s.set_integer("controller", 3), OK);
    assert_eq!(s.setup(0.0), OK);
    assert_eq!(s.enter(), OK);
    assert_eq!(unsafe { (a.exit_initialization_mode)(s.c) }, ERROR);
    assert!(s.last_message().contains("DFT-C"), "{}", s.last_message());

    let s = Slave::of_type(0);
    assert_eq!(s.set_boolean("observer", false), OK);
    assert_eq!(s.set_reals(&[("comm_delay", 0.01)]), OK);
    assert_eq!(s.setup(0.0), OK);
    assert_eq!(s.enter(), OK);
    assert_eq!(unsafe { (a.exit_initialization_mode)(s.c) }, ERROR);
    assert!(
        s.last_message().contains("comm_delay"),
        "{}",
        s.last_message()
    );
}

/// A minimal ME master (fixed-step RK4 over fmi2GetDerivatives) follows the co-simulation
/// result over the first 10 ms after a set-point step.
#[test]
fn an_rk4_master_over_the_me_interface_follows_co_simulation() {
    let a = api();
    let n = n_states();
    let me = in_state(EVENT);
    assert_eq!(unsafe { (a.enter_continuous_time_mode)(me.c) }, OK);
    assert_eq!(me.set_reals(&[("P_ref", 1.2), ("Q_ref", -0.8)]), OK);
    let cs = Slave::new();
    cs.initialize();
    assert_eq!(cs.set_reals(&[("P_ref", 1.2), ("Q_ref", -0.8)]), OK);
    assert_eq!(cs.step(0.0, 0.01), OK);

    let mut x = vec![0.0; n];
    assert_eq!(
        unsafe { (a.get_continuous_states)(me.c, x.as_mut_ptr(), n) },
        OK
    );
    let deriv = |x: &[f64], t: f64| {
        let mut d = vec![0.0; n];
        unsafe {
            assert_eq!((a.set_time)(me.c, t), OK);
            assert_eq!((a.set_continuous_states)(me.c, x.as_ptr(), n), OK);
            assert_eq!((a.get_derivatives)(me.c, d.as_mut_ptr(), n), OK);
        }
        d
    };
    let h = 2e-7;
    let axpy =
        |x: &[f64], d: &[f64], s: f64| x.iter().zip(d).map(|(a, b)| a + s * b).collect::<Vec<_>>();
    for k in 0..50_000 {
        let t = k as f64 * h;
        let k1 = deriv(&x, t);
        let k2 = deriv(&axpy(&x, &k1, h / 2.0), t + h / 2.0);
        let k3 = deriv(&axpy(&x, &k2, h / 2.0), t + h / 2.0);
        let k4 = deriv(&axpy(&x, &k3, h), t + h);
        for i in 0..n {
            x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
    }
    unsafe {
        assert_eq!((a.set_time)(me.c, 0.01), OK);
        assert_eq!((a.set_continuous_states)(me.c, x.as_ptr(), n), OK);
    }
    let (p_me, q_me) = (me.real("P_r"), me.real("Q_r"));
    let (p_cs, q_cs) = (cs.real("P_r"), cs.real("Q_r"));
    assert!(
        (p_me - p_cs).abs() < 1e-4 && (q_me - q_cs).abs() < 1e-4,
        "ME {p_me} {q_me} vs CS {p_cs} {q_cs}"
    );
}
