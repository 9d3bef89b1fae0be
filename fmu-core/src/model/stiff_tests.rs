//! The stiff solver (solver = 2): accuracy against a fine fixed grid, independence of the
//! master's splitting of time, steps that pass communication points, and save/restore
//! and input changes in the middle of a step.

use super::closed_loop::ClosedLoop;
use super::states::{STATE_NAMES, ix};
use super::*;
use crate::params::{ControllerKind, SolverKind};
use crate::scenario::{SCENARIO1_END, scenario1_inputs};
#[allow(unused_imports)]
use nalgebra::{SVector, Vector2};

fn params(solver: SolverKind, observer: bool) -> Parameters {
    Parameters {
        solver,
        observer,
        ..Parameters::default()
    }
}

/// P_r after every call of scenario 1 run with calls of `h`, the inputs set before each
/// call (`set_inputs` with unchanged values changes nothing), and the steps taken.
fn scenario1(p: &Parameters, h: f64) -> (Vec<f64>, u64) {
    let mut m = Hpfc::new(p.clone());
    m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
    m.initialize(0.0).unwrap();
    let n = (SCENARIO1_END / h).round() as usize;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        m.set_inputs(|i| *i = scenario1_inputs(k as f64 * h + 1e-12))
            .unwrap();
        m.advance_to((k + 1) as f64 * h).unwrap();
        out.push(m.outputs().p_r);
    }
    (out, m.steps())
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Scenario 1 against RK4 on a fixed grid of 1e-6 s: the stiff solver is as accurate as
/// Dormand-Prince at the same tolerance, with fewer steps.
#[test]
fn the_stiff_solver_matches_a_fine_fixed_grid_through_scenario_1() {
    for observer in [false, true] {
        let fine = Parameters {
            solver_tolerance: 0.0,
            solver_step: 1e-6,
            ..params(SolverKind::DormandPrince, observer)
        };
        let (reference, _) = scenario1(&fine, 1e-4);
        let (stiff, stiff_steps) = scenario1(&params(SolverKind::Rosenbrock, observer), 1e-4);
        let (explicit, explicit_steps) =
            scenario1(&params(SolverKind::DormandPrince, observer), 1e-4);
        let (ds, de) = (
            max_diff(&stiff, &reference),
            max_diff(&explicit, &reference),
        );
        // Measured: 1.5e-6 / 1.5e-6 centralised, 8.3e-7 / 8.3e-7 decentralised.
        assert!(ds < 3e-6, "observer {observer}: stiff max |dP_r| {ds:e}");
        assert!(
            ds < 1.5 * de + 1e-7,
            "observer {observer}: {ds:e} vs {de:e}"
        );
        assert!(
            stiff_steps * 4 < explicit_steps * 3,
            "observer {observer}: {stiff_steps} steps against {explicit_steps}"
        );
    }
}

/// The master's communication step changes P_r by less than the tolerance's effect
/// (Dormand-Prince at the same tolerance: 5.8e-7 and 2.0e-7).
#[test]
fn stiff_results_do_not_depend_on_the_communication_step() {
    for observer in [false, true] {
        let p = params(SolverKind::Rosenbrock, observer);
        let (coarse, _) = scenario1(&p, 1e-3);
        let (mid, _) = scenario1(&p, 1e-4);
        let (fine, _) = scenario1(&p, 1e-5);
        let mut worst: f64 = 0.0;
        for (k, c) in coarse.iter().enumerate() {
            worst = worst.max((c - mid[10 * k + 9]).abs());
            worst = worst.max((c - fine[100 * k + 99]).abs());
        }
        assert!(worst < 1e-6, "observer {observer}: {worst:e}");
    }
}

/// With the inputs held, the steps pass the communication points: 10 s at rest in calls
/// of 10 ms take a few hundred steps (Dormand-Prince: 84,000), about the same whatever the
/// calls (the Dormand-Prince steps of the first milliseconds stop at them: 410 steps in
/// 1000 calls, 430 in 100), and end where Dormand-Prince ends.
#[test]
fn steps_pass_communication_points_while_the_inputs_hold() {
    for observer in [false, true] {
        let run = |solver, calls: usize| {
            let mut m = Hpfc::new(params(solver, observer));
            m.initialize(0.0).unwrap();
            for k in 1..=calls {
                m.advance_to(k as f64 * 10.0 / calls as f64).unwrap();
            }
            (m.outputs().p_r, m.outputs().vr_hat, m.steps())
        };
        let (p_1000, vr_1000, steps_1000) = run(SolverKind::Rosenbrock, 1000);
        let (p_100, vr_100, steps_100) = run(SolverKind::Rosenbrock, 100);
        let (p_dp, vr_dp, steps_dp) = run(SolverKind::DormandPrince, 1000);
        assert!(steps_1000 < 2000, "observer {observer}: {steps_1000} steps");
        assert!(steps_dp > 40 * steps_1000, "{steps_dp} vs {steps_1000}");
        assert!(
            steps_100.abs_diff(steps_1000) * 10 <= steps_1000,
            "{steps_100} vs {steps_1000}"
        );
        for (p, vr) in [(p_100, vr_100), (p_dp, vr_dp)] {
            assert!(
                (p - p_1000).abs() < 1e-7,
                "observer {observer}: P_r {p} vs {p_1000}"
            );
            assert!((vr[0] - vr_1000[0]).abs() < 1e-7 && (vr[1] - vr_1000[1]).abs() < 1e-7);
        }
    }
}

/// Runs until a step is in flight past the current time.
fn in_flight(observer: bool) -> Hpfc {
    let mut m = Hpfc::new(params(SolverKind::Rosenbrock, observer));
    m.initialize(0.0).unwrap();
    let mut t = 0.0;
    while !m.in_flight().0 {
        t += 1e-4;
        m.advance_to(t).unwrap();
        assert!(t < 0.5, "no step passed a communication point by 0.5 s");
    }
    m
}

/// A state saved while a step is in flight continues bit for bit, in process and through
/// serialisation.
#[test]
fn a_state_saved_in_flight_continues_identically() {
    for observer in [false, true] {
        let mut m = in_flight(observer);
        let saved = m.clone();
        let bytes = encode(&m);
        let t = m.time();
        let trace = |m: &mut Hpfc| {
            (1..=300)
                .map(|k| {
                    m.advance_to(t + k as f64 * 1e-4).unwrap();
                    (m.outputs().p_r, m.outputs().vr_hat, m.steps())
                })
                .collect::<Vec<_>>()
        };
        let a = trace(&mut m);
        let b = trace(&mut saved.clone());
        let mut restored: Hpfc = decode(&bytes);
        let c = trace(&mut restored);
        assert_eq!(a, b, "observer {observer}: clone");
        assert_eq!(a, c, "observer {observer}: serialised");
    }
}

/// An input change while a step is in flight restarts from the interpolated state at the
/// change: the state there is the dense output's, and the result follows a reference run
/// of Dormand-Prince, which never passes a communication point, within its tolerance.
#[test]
fn an_input_change_in_flight_restarts_from_the_interpolated_point() {
    for observer in [false, true] {
        let mut m = in_flight(observer);
        let t = m.time();
        let x = m.continuous_states();
        m.set_inputs(|i| i.p_ref = 1.1).unwrap();
        assert!(!m.in_flight().0);
        assert_eq!(m.time(), t);
        assert_eq!(m.continuous_states(), x);
        let mut reference = Hpfc::new(params(SolverKind::DormandPrince, observer));
        reference.initialize(0.0).unwrap();
        reference.advance_to(t).unwrap();
        let xr = reference.continuous_states();
        for k in 0..ix::MET {
            assert!(
                (x[k] - xr[k]).abs() < 1e-6,
                "{}: {} vs {}",
                STATE_NAMES[k],
                x[k],
                xr[k]
            );
        }
        reference.set_inputs(|i| i.p_ref = 1.1).unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..=200 {
            let tk = t + k as f64 * 1e-4;
            m.advance_to(tk).unwrap();
            reference.advance_to(tk).unwrap();
            worst = worst.max((m.outputs().p_r - reference.outputs().p_r).abs());
        }
        assert!(worst < 3e-6, "observer {observer}: {worst:e}");
    }
}

fn encode(m: &Hpfc) -> Vec<u8> {
    bincode::serialize(m).unwrap()
}

fn decode(bytes: &[u8]) -> Hpfc {
    bincode::deserialize(bytes).unwrap()
}

/// fmpy interpolates inputs between equal table values and hands them back an ulp off:
/// that keeps the step in flight; a change beyond rounding ends it.
#[test]
fn an_input_wobble_of_an_ulp_keeps_the_step_in_flight() {
    let mut m = in_flight(true);
    let angle = m.inputs().vr_angle;
    m.set_inputs(|i| i.vr_angle = f64::from_bits(angle.to_bits() + 1))
        .unwrap();
    assert!(m.in_flight().0 && m.in_flight().1);
    m.set_inputs(|i| i.vr_angle = angle * (1.0 + 1e-9)).unwrap();
    assert!(!m.in_flight().0 && !m.in_flight().1);
}

/// The performance integrals read at points inside steps never fall (fmpy records them
/// at every communication point).
#[test]
fn the_measures_read_inside_steps_never_fall() {
    for kind in [
        ControllerKind::FiniteTime,
        ControllerKind::ProportionalIntegral,
    ] {
        let mut m = Hpfc::new(Parameters {
            controller: kind,
            observer: false,
            ..params(SolverKind::Rosenbrock, false)
        });
        let mut last = [0.0; 10];
        crate::scenario::run_scenario1(&mut m, 1e-5, |m| {
            let o = m.outputs();
            let now = [
                o.mise_p,
                o.miae_p,
                o.mitae_p,
                o.mise_q,
                o.miae_q,
                o.mitae_q,
                o.effort[0],
                o.effort[1],
                o.effort[2],
                o.effort[3],
            ];
            for k in 0..10 {
                assert!(
                    now[k] >= last[k],
                    "{kind:?} measure {k} fell at t = {}: {} -> {} (implicit {}, in flight {})",
                    m.time(),
                    last[k],
                    now[k],
                    m.in_flight().1,
                    m.in_flight().0
                );
            }
            last = now;
        })
        .unwrap();
    }
}

/// Without the observer's filter (tau_f = 0) v_r^u is theta_hat itself: the stiff system
/// carries it as a copy of theta_hat's ODE, and the references see theta_hat. (In a run
/// the loop then chatters at microseconds for both solvers, 213,000 Dormand-Prince steps in
/// 0.3 s, and the implicit method is never accepted: this checks the right-hand side.)
#[test]
fn without_the_filter_v_ru_is_theta_hat_in_the_stiff_system() {
    let mut m = Hpfc::new(Parameters {
        tau_f: 0.0,
        ..params(SolverKind::Rosenbrock, true)
    });
    m.initialize(0.0).unwrap();
    m.advance_to(2e-3).unwrap();
    assert!(m.core.observer.is_frozen());
    let f = m.core.frame();
    let mut e = m.core.observer.estimates();
    // A filtered value that differs from theta_hat must not be what the references see.
    e[4] += 0.01;
    e[5] -= 0.01;
    let z = ClosedLoop::stiff_state(&m.core.y, &e);
    let d = m.core.stiff_rate(&f, &z, m.time(), false);
    let (dy, de) = ClosedLoop::split(&d);
    assert_eq!((de[4], de[5]), (de[2], de[3]));
    let theta = Vector2::new(e[2], e[3]);
    let filtered = Vector2::new(e[4], e[5]);
    assert_eq!(dy, m.core.rate(&f, &m.core.y, &theta, m.time(), false));
    assert_ne!(dy, m.core.rate(&f, &m.core.y, &filtered, m.time(), false));
}
