//! The three-level model's departures from ideal converters (docs/model.md section 2.3):
//! coupling transformers and the zero-sequence path, the computation delay, the dead time
//! and the devices' losses; and the neutral point without balancing.

use super::three_level::probe;
use super::*;
use crate::circuit::npc::nx;
use crate::params::ControllerKind;
use crate::scenario::scenario1_inputs;

fn three_level(p: Parameters) -> Hpfc {
    let mut m = Hpfc::new(Parameters {
        converter_model: ConverterModel::ThreeLevel,
        observer: false,
        ..p
    });
    m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
    m.initialize(0.0).unwrap();
    m
}

/// Samples `pick` of the outputs every `dt` over [from, to).
fn sampled(m: &mut Hpfc, from: f64, to: f64, dt: f64, pick: impl Fn(&Outputs) -> f64) -> Vec<f64> {
    m.advance_to(from).unwrap();
    let n = ((to - from) / dt).round() as usize;
    (0..n)
        .map(|k| {
            m.advance_to(from + (k + 1) as f64 * dt).unwrap();
            pick(m.outputs())
        })
        .collect()
}

/// The phasor `(2/N) sum x e^{-j h w t}` of harmonic `h` of samples taken every `dt` from
/// `t0` over whole fundamental periods, as (re, im).
fn harmonic(x: &[f64], t0: f64, dt: f64, h: f64, w: f64) -> (f64, f64) {
    let n = x.len() as f64;
    x.iter().enumerate().fold((0.0, 0.0), |(re, im), (k, v)| {
        let angle = h * w * (t0 + (k + 1) as f64 * dt);
        (
            re + 2.0 * v * angle.cos() / n,
            im - 2.0 * v * angle.sin() / n,
        )
    })
}

/// With transformers that break it (the default) no zero-sequence current flows: the
/// phase currents of each converter sum to zero. Without them the two converters' common-
/// mode voltages drive one around VSC1 - series capacitor - VSC2 - DC link, and the phase
/// currents carry it.
#[test]
fn transformers_break_the_zero_sequence_path() {
    let sum = |o: &Outputs| o.i_sh1_abc.iter().sum::<f64>();
    let mut with = three_level(Parameters::default());
    let blocked = sampled(&mut with, 0.04, 0.06, 1e-5, sum);
    assert!(
        blocked.iter().all(|s| s.abs() < 1e-12),
        "{:?}",
        &blocked[..5]
    );
    assert_eq!(with.outputs().i_0, 0.0);

    let mut without = three_level(Parameters {
        transformers: false,
        ..Parameters::default()
    });
    let i0 = sampled(&mut without, 0.04, 0.06, 1e-5, |o| o.i_0);
    let sums = sampled(&mut without, 0.06, 0.061, 1e-5, |o| {
        o.i_sh1_abc.iter().sum::<f64>() - 3.0 * o.i_0
    });
    let rms = (i0.iter().map(|x| x * x).sum::<f64>() / i0.len() as f64).sqrt();
    assert!(rms > 1e-3, "zero-sequence current rms {rms}");
    assert!(sums.iter().all(|s| s.abs() < 1e-12), "{:?}", &sums[..5]);
}

/// In the average model a transformer is a series impedance: its leakage R_t, X_t gives
/// the same run as the plant's and the controllers' R_sh, X_sh raised by as much; with the
/// defaults (no leakage, ratio 1) the results are those of the model without transformers
/// (so Table 4 is unchanged). The turns ratio moves the voltage limit to the converter's
/// side: with u_max and n_t = 2 the grid-side voltage stops at u_max / 2.
#[test]
fn the_average_models_transformer_is_a_series_impedance() {
    let run = |p: Parameters| {
        let mut m = Hpfc::new(p);
        m.set_inputs(|i| *i = scenario1_inputs(0.0)).unwrap();
        m.initialize(0.0).unwrap();
        m.advance_to(0.05).unwrap();
        *m.outputs()
    };
    let leak = Parameters {
        x_t1: 0.05,
        r_t1: 0.004,
        x_t2: 0.03,
        ..Parameters::default()
    };
    let mut raised = Parameters::default();
    for b in [&mut raised.plant, &mut raised.nominal] {
        b.x_sh1 += 0.05;
        b.r_sh1 += 0.004;
        b.x_sh2 += 0.03;
    }
    let (a, b) = (run(leak), run(raised));
    assert!((a.p_r - b.p_r).abs() < 1e-12 && (a.u1[0] - b.u1[0]).abs() < 1e-12);
    assert_ne!(
        a.u1,
        run(Parameters::default()).u1,
        "the leakage changes the run"
    );

    let limited = run(Parameters {
        u_max: 1.2,
        n_t1: 2.0,
        n_t2: 2.0,
        ..Parameters::default()
    });
    for u in [limited.u1, limited.u2] {
        let magnitude = (u[0] * u[0] + u[1] * u[1]).sqrt();
        assert!(magnitude <= 0.6 + 1e-9, "|u| {magnitude}");
    }
}

/// The computation delay: a step of the power reference reaches the legs one sample later.
/// The step is set just after the sample at `at`; without the delay the half period from
/// the next sample is the first one it moves, with the delay the one after.
#[test]
fn the_computation_delay_holds_a_command_for_one_sample() {
    for delay in [false, true] {
        let p = Parameters {
            computation_delay: delay,
            ..Parameters::default()
        };
        let ts = 0.5 / p.f_carrier;
        let at = (0.02 / ts).round() * ts;
        let mut steady = three_level(p);
        steady.advance_to(at).unwrap();
        let mut stepped = steady.clone();
        stepped.set_inputs(|i| i.p_ref = 1.2).unwrap();
        // The half periods from `at`, `at + ts` and `at + 2 ts`: the same in both runs?
        let same: Vec<bool> = (0..3)
            .map(|k| {
                for m in [&mut steady, &mut stepped] {
                    m.advance_to(at + (k as f64 + 0.5) * ts).unwrap();
                }
                probe::half_period(&steady).m == probe::half_period(&stepped).m
            })
            .collect();
        let first_moved = 1 + usize::from(delay);
        let expected: Vec<bool> = (0..3).map(|k| k < first_moved).collect();
        assert_eq!(
            same, expected,
            "delay {delay}: which half periods the step left alone"
        );
    }
}

/// The dead time: a commutation that the current holds at the old level comes t_dead
/// late, which costs each phase `t_dead f_c v_C` of voltage against its current - a
/// square wave in phase with it, whose 5th and 7th harmonics are -(4/pi) a / 5 and
/// +(4/pi) a / 7 of cos(h theta). Through PI-C's loop (R_sh1 + Kp + j h w L_sh1 on VSC1,
/// into the stiff bus s) they appear in VSC1's phase current with that size (within
/// 30 %) and phase (within 35 degrees); without a dead time they are four times smaller.
#[test]
fn the_dead_time_brings_the_5th_and_7th_harmonics_with_their_size_and_sign() {
    let p = |t_dead: f64| Parameters {
        controller: ControllerKind::ProportionalIntegral,
        t_dead,
        e_sw: 0.0,
        v_on: 0.0,
        ..Parameters::default()
    };
    let t_dead = 2e-6;
    let (from, to, dt) = (0.06, 0.1, 5e-6);
    let mut with = three_level(p(t_dead));
    let mut without = three_level(p(0.0));
    let a = sampled(&mut with, from, to, dt, |o| o.i_sh1_abc[0]);
    let b = sampled(&mut without, from, to, dt, |o| o.i_sh1_abc[0]);
    let par = with.params().clone();
    let c = &with.core.plant_c;
    let w = c.w;
    // The fundamental's phase theta(t) = w t + phi of the current.
    let (re1, im1) = harmonic(&a, from, dt, 1.0, w);
    let phi = im1.atan2(re1);
    let amplitude = t_dead * par.f_carrier * par.v_dc_ref;
    for (h, sign) in [(5.0, -1.0), (7.0, 1.0)] {
        let (ra, ia) = harmonic(&a, from, dt, h, w);
        let (rb, ib) = harmonic(&b, from, dt, h, w);
        let (dr, di) = (ra - rb, ia - ib);
        let size = (dr * dr + di * di).sqrt();
        let z = ((c.r_sh1 + par.kp1).powi(2) + (h * w * c.l_sh1).powi(2)).sqrt();
        let z_angle = (h * w * c.l_sh1).atan2(c.r_sh1 + par.kp1);
        let expected = 4.0 / std::f64::consts::PI * amplitude / h / z;
        assert!(
            (size / expected - 1.0).abs() < 0.3,
            "harmonic {h}: {size:.3e} against {expected:.3e}"
        );
        let want = h * phi
            + if sign < 0.0 {
                std::f64::consts::PI
            } else {
                0.0
            }
            - z_angle;
        let off = (di.atan2(dr) - want + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(
            off.abs() < 35f64.to_radians(),
            "harmonic {h}: phase off by {off:.2} rad"
        );
        let ideal = rb.hypot(ib);
        assert!(
            ideal < expected / 4.0,
            "harmonic {h} without dead time: {ideal:.3e}"
        );
    }
}

/// The losses: two devices conduct in every state of a leg, so VSC1 loses about
/// `2 v_on sum |i_x|` by conduction, and `e_sw v_C |i_x|` per commutation (two per leg
/// per carrier period); the outputs' carrier-period means agree with that estimate from
/// the phase currents within 15 %, and the efficiency lies in (0, 1).
#[test]
fn the_losses_are_what_the_devices_dissipate() {
    let p = Parameters::default();
    let mut m = three_level(p.clone());
    let (from, to, dt) = (0.06, 0.08, 5e-6);
    let abs_sum = sampled(&mut m, from, to, dt, |o| {
        o.i_sh1_abc.iter().map(|x| x.abs()).sum::<f64>()
    });
    let mean = abs_sum.iter().sum::<f64>() / abs_sum.len() as f64;
    let estimate = 2.0 * p.v_on * mean + 2.0 * p.f_carrier * p.e_sw * p.v_dc_ref * mean;
    let losses = sampled(&mut m, to, to + 0.02, 1e-3, |o| o.p_loss[0]);
    let loss = losses.iter().sum::<f64>() / losses.len() as f64;
    assert!(
        (loss / estimate - 1.0).abs() < 0.15,
        "{loss:.4e} against {estimate:.4e}"
    );
    let o = m.outputs();
    assert!(
        o.p_loss[1] > 0.0 && o.efficiency > 0.0 && o.efficiency < 1.0,
        "{o:?}"
    );
    // Ideal devices lose nothing.
    let mut ideal = three_level(Parameters {
        v_on: 0.0,
        e_sw: 0.0,
        ..p
    });
    ideal.advance_to(0.03).unwrap();
    assert_eq!(ideal.outputs().p_loss, [0.0, 0.0]);
    assert_eq!(probe::circuit(&ideal)[nx::LOSS], 0.0);
}
