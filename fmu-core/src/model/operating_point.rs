//! The operating point an instance starts from (docs/model.md section 7): the plant in the
//! steady state of the t = 0 references with the true v_r, the integrators where they
//! hold it, the observer and the delay line at rest.

use super::closed_loop::{ClosedLoop, Frame, State, put};
use super::states::{LOOP_STATES, STATE_NAMES, ix};
use crate::circuit::average;
use crate::control::{converters, laws};
use crate::delay::DelayLine;
use crate::dq::{current_for_power, j};
use crate::error::CoreError;
use crate::facts::{DIVERGENCE_LIMIT, first_implausible};
use crate::observer::AdaptiveObserver;
use crate::params::ControllerKind;
use nalgebra::Vector2;

impl ClosedLoop {
    /// The closed loop's states at the operating point for inputs `f` at `t_start`. Sets
    /// the time, the observer and the delay line to their starting values on the way (the
    /// integrators' starting values depend on the references they give).
    pub(super) fn operating_point(&mut self, f: &Frame, t_start: f64) -> Result<State, CoreError> {
        let (pc, p) = (self.plant_c, &self.params);

        let i = current_for_power(f.set.p_ref, f.set.q_ref, &f.v_r);
        let v_2 = f.v_r + pc.r_line * i + pc.w * pc.l_line * j(&i);
        let v_c = f.v_s - v_2;
        let i_c = pc.w * pc.c_series * j(&v_c);
        let i_sh2 = i - i_c;
        let u2 = v_2 + pc.r_sh2 * i_sh2 + pc.w * pc.l_sh2 * j(&i_sh2);
        let p_sh2 = average::converter_power(&u2, &i_sh2);

        // VSC1: reactive part fixed by Q_sh1*, active part `a` along v_s from the DC balance
        // 1.5 (|v_s| a + R_sh1 |i_sh1|^2) = -P_sh2, the root near zero.
        let vs_abs = f.v_s.norm();
        let along = f.v_s / vs_abs;
        let across = Vector2::new(along.y, -along.x);
        let b = (2.0 / 3.0) * f.set.qsh1_ref / vs_abs;
        let c = pc.r_sh1 * b * b + p_sh2 / 1.5;
        let disc = vs_abs * vs_abs - 4.0 * pc.r_sh1 * c;
        if disc < 0.0 {
            return Err(CoreError::NoSteadyState {
                reason: format!(
                    "VSC1 cannot return P_sh2 = {p_sh2:.4} pu through R_sh1 = {} pu at |v_s| = {vs_abs:.4} pu",
                    pc.r_sh1
                ),
            });
        }
        let a = -2.0 * c / (vs_abs + disc.sqrt());
        let i_sh1 = a * along + b * across;
        let u1 = f.v_s + pc.r_sh1 * i_sh1 + pc.w * pc.l_sh1 * j(&i_sh1);

        let mut y = State::zeros();
        put(&mut y, ix::LINE, &i);
        put(&mut y, ix::SH1, &i_sh1);
        put(&mut y, ix::SH2, &i_sh2);
        put(&mut y, ix::VC, &v_c);
        y[ix::W] = pc.dc_energy(p.v_dc_ref);

        self.time = t_start;
        self.steps = 0;
        let theta0 = Vector2::new(p.vr_hat_start, 0.0);
        self.observer = AdaptiveObserver::new(i, theta0);
        self.delay = DelayLine::new(
            if p.observer { 0.0 } else { p.comm_delay },
            p.solver_step,
            f.v_r,
        );

        // x_dc so that i*_sh1 along v_s equals the steady `a`.
        let v_ru = self.v_ru_now(f);
        let refs = self.closed_loop(f, &y, &v_ru).refs;
        if self.params.ki_dc > 0.0 {
            y[ix::XDC] = (refs.shunt1.dot(&along) - a) / self.params.ki_dc;
        }
        // PI integrators so that PI-C's u equals the steady u (no start-up kick).
        let (c1, c2) = converters(&self.params, &self.nominal_c);
        let refs = self.closed_loop(f, &y, &v_ru).refs;
        for (conv, at, i_k, i_ref, v_t, u_ss) in [
            (c1, ix::XPI1, i_sh1, refs.shunt1, f.v_s, u1),
            (c2, ix::XPI2, i_sh2, refs.shunt2, v_2, u2),
        ] {
            if conv.ki > 0.0 {
                let unintegrated = laws::converter_voltage(
                    ControllerKind::ProportionalIntegral,
                    &self.params,
                    &conv,
                    &i_k,
                    &i_ref,
                    &v_t,
                    &Vector2::zeros(),
                    &Vector2::zeros(),
                );
                put(&mut y, at, &((unintegrated - u_ss) / conv.ki));
            }
        }
        // Extreme (if valid) data can still give an operating point no step could start
        // from: refuse it here, where the master can still change the parameters.
        if let Some(k) = first_implausible(&LOOP_STATES, y.as_slice()) {
            return Err(CoreError::NoSteadyState {
                reason: format!(
                    "the operating point has {} = {:e}, not a finite value below {DIVERGENCE_LIMIT:e}",
                    STATE_NAMES[k], y[k]
                ),
            });
        }
        Ok(y)
    }
}
