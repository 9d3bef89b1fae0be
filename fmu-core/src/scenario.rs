//! The paper's scenario 1 (docs/model.md section 9) as an input schedule, shared by the tests,
//! the examples and the input CSV bundled in the FMU.

use crate::error::CoreError;
use crate::model::{Hpfc, Inputs};
use crate::params::Parameters;

/// End of scenario 1 (s).
pub const SCENARIO1_END: f64 = 0.7;

/// Times (s) at which scenario 1's inputs step.
pub const SCENARIO1_EVENTS: [f64; 3] = [0.1, 0.3, 0.5];

/// Inputs of scenario 1 in force from time `t` on (right-continuous steps).
pub fn scenario1_inputs(t: f64) -> Inputs {
    let (p_ref, q_ref) = if t < 0.1 {
        (0.8, -0.5)
    } else if t < 0.3 {
        (1.2, -0.8)
    } else {
        (1.0, 0.0)
    };
    // delta = -5 deg, then +5 deg from 0.5 s; Vr_angle = -delta.
    let vr_angle = if t < 0.5 { 5f64 } else { -5f64 }.to_radians();
    Inputs {
        p_ref,
        q_ref,
        vr_angle,
        ..Inputs::default()
    }
}

/// Runs scenario 1 with the master's step `h` (inputs applied at each communication point),
/// calling `observe` after initialisation and after every step.
pub fn run_scenario1(
    model: &mut Hpfc,
    h: f64,
    mut observe: impl FnMut(&Hpfc),
) -> Result<(), CoreError> {
    model.set_inputs(|i| *i = scenario1_inputs(0.0))?;
    model.initialize(0.0)?;
    observe(model);
    let n = (SCENARIO1_END / h).round() as usize;
    for k in 0..n {
        let t = k as f64 * h;
        model.set_inputs(|i| *i = scenario1_inputs(t + 1e-12))?;
        model.advance_to((k + 1) as f64 * h)?;
        observe(model);
    }
    Ok(())
}

/// Scenario 1 as an fmpy input table: a row before and after every step (equal times mark
/// a discontinuity; the later row applies from that time on).
pub fn scenario1_csv() -> String {
    let mut out = String::from("time,Vs_mag,Vs_angle,Vr_mag,Vr_angle,P_ref,Q_ref,Qsh1_ref\n");
    let row = |t: f64, i: &Inputs| {
        format!(
            "{t:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}\n",
            i.vs_mag, i.vs_angle, i.vr_mag, i.vr_angle, i.p_ref, i.q_ref, i.qsh1_ref
        )
    };
    out.push_str(&row(0.0, &scenario1_inputs(0.0)));
    for t in SCENARIO1_EVENTS {
        out.push_str(&row(t, &scenario1_inputs(t - 1e-9)));
        out.push_str(&row(t, &scenario1_inputs(t)));
    }
    out.push_str(&row(SCENARIO1_END, &scenario1_inputs(SCENARIO1_END)));
    out
}

/// The fault ride-through protections of scenario 2, all off by default (scenario 1's
/// transients reach 2.4 pu of current, 3.5 pu of converter voltage and v_dc = 0.79 with the
/// paper's controllers, so any of them would change its published measures): converter
/// currents limited to 1.5 pu (2.25 times the currents of P* = 1) and voltages to 1.15 pu
/// (about the three-level modulator's linear range at v_dc = 1), the DC-link support from
/// 0.95 down to 0.75 pu, a chopper above 1.1 pu, and a tolerance of 1e-6: the limits' kinks
/// hold the error control's shortest step to 1e-6 of relative error.
pub fn with_ride_through(p: Parameters) -> Parameters {
    Parameters {
        i_max: 1.5,
        u_max: 1.15,
        v_dc_min: 0.75,
        v_chopper: 1.1,
        solver_tolerance: 1e-6,
        ..p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/model.md section 9, written out: P* 0.8, 1.2 from 0.1 s, 1.0 from 0.3 s; Q* -0.5,
    /// -0.8, 0; Vr_angle = -delta = +5 degrees, -5 from 0.5 s; |v_s| = |v_r| = 1, th_s = 0.
    #[test]
    fn scenario1_follows_the_specification() {
        let deg = 5f64.to_radians();
        for (t, p, q, angle) in [
            (0.0, 0.8, -0.5, deg),
            (0.099, 0.8, -0.5, deg),
            (0.1, 1.2, -0.8, deg),
            (0.299, 1.2, -0.8, deg),
            (0.3, 1.0, 0.0, deg),
            (0.499, 1.0, 0.0, deg),
            (0.5, 1.0, 0.0, -deg),
            (0.7, 1.0, 0.0, -deg),
        ] {
            let i = scenario1_inputs(t);
            assert_eq!((i.p_ref, i.q_ref, i.vr_angle), (p, q, angle), "t = {t}");
            assert_eq!((i.vs_mag, i.vs_angle, i.vr_mag), (1.0, 0.0, 1.0));
        }
    }

    #[test]
    fn csv_steps_where_the_schedule_steps() {
        let csv = scenario1_csv();
        let rows: Vec<Vec<f64>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 2 + 2 * SCENARIO1_EVENTS.len());
        for r in &rows {
            let i = scenario1_inputs(r[0]);
            if rows.iter().filter(|q| q[0] == r[0]).count() == 1 {
                assert_eq!((r[5], r[6], r[4]), (i.p_ref, i.q_ref, i.vr_angle));
            }
        }
        let last = rows.last().unwrap();
        assert_eq!((last[5], last[6]), (1.0, 0.0));
        assert!(
            last[4] < 0.0,
            "delta = +5 deg after 0.5 s means Vr_angle = -5 deg"
        );
    }
}
