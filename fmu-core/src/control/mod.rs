//! The HPFC's controller (docs/model.md sections 3-4): the feed-forward power loop and the
//! DC-voltage PI that set the current references ([`reference`]), one of the four current
//! laws FT-C, ECN-C, DFT-C and PI-C ([`laws`]), the converters' voltage limit, and the
//! integrators' rates.
//!
//! Both circuits feed it the same [`Measurements`]: the average model at every evaluation
//! of its right-hand side (a continuous controller), the three-level model at the carrier's
//! peaks and valleys (a sampled one, whose integrators advance by the held rates). Its own
//! state is DFT-C's sampled sign; its integrators are states of the closed loop
//! ([`crate::model::LOOP_STATES`]), integrated with the circuit or per sample.

use crate::circuit::{Elements, PlantState};
use crate::dual::Real;
use crate::facts::{ErrorScale, StateFact};
use crate::params::{ControllerKind, Parameters};
use laws::Converter;
use nalgebra::Vector2;
use reference::{References, Setpoints};
use serde::{Deserialize, Serialize};

pub mod laws;
pub mod reference;

/// What the controller measures of a circuit, in the dq frame of v_s: the line, VSC1 and
/// VSC2 currents, the series capacitor's voltage and the DC link's energy.
pub type Measurements<T = f64> = PlantState<T>;

/// Scale of the integrators in the error norm: their effect on a current reference is Ki
/// times their error, with Ki ~ 10.
const INTEGRATOR_SCALE: f64 = 0.1;

const fn integrator(name: &'static str, description: &'static str) -> StateFact {
    StateFact::bounded(
        name,
        "pu.s",
        "pu",
        description,
        ErrorScale::Fixed(INTEGRATOR_SCALE),
    )
}

/// The integrators' states, in the order of [`Integrators`].
pub const INTEGRATOR_STATES: [StateFact; 5] = [
    integrator("x_dc", "DC-voltage PI integrator"),
    integrator("x_pi_sh1d", "PI-C integrator, VSC1 d"),
    integrator("x_pi_sh1q", "PI-C integrator, VSC1 q"),
    integrator("x_pi_sh2d", "PI-C integrator, VSC2 d"),
    integrator("x_pi_sh2q", "PI-C integrator, VSC2 q"),
];

/// The controller's integrators: the DC-voltage PI's and PI-C's four (zero for the other
/// laws).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Integrators<T: Real = f64> {
    pub x_dc: T,
    pub pi1: Vector2<T>,
    pub pi2: Vector2<T>,
}

/// The algebraic signals of the closed loop at one instant.
pub struct Signals<T: Real = f64> {
    pub refs: References<T>,
    /// The converter voltages after the limit, and before it.
    pub u1: Vector2<T>,
    pub u2: Vector2<T>,
    pub u1_unlimited: Vector2<T>,
    pub u2_unlimited: Vector2<T>,
    pub limited1: bool,
    pub limited2: bool,
    /// The DC voltage the controller measured.
    pub v_dc: T,
}

/// The controller's own state: DFT-C's sign of the four channel errors (sh1 d/q, sh2 d/q),
/// sampled on the solver grid (or at the three-level model's samples) and held in between,
/// as a digital controller at 1/h would apply it. A sign that flipped inside RK4's stages
/// would make the chattering - and so every measure - hinge on rounding and on where the
/// master puts its communication points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    dft_sign: [f64; 4],
}

/// The two converters' nominal coupling inductors and PI-C gains.
pub fn converters(p: &Parameters, nominal: &Elements) -> (Converter, Converter) {
    (
        Converter {
            r_hat: nominal.r_sh1,
            l_hat: nominal.l_sh1,
            w: nominal.w,
            kp: p.kp1,
            ki: p.ki1,
        },
        Converter {
            r_hat: nominal.r_sh2,
            l_hat: nominal.l_sh2,
            w: nominal.w,
            kp: p.kp2,
            ki: p.ki2,
        },
    )
}

impl Controller {
    /// References and converter voltages for measurements `x` (with the DC voltage `v_dc`
    /// derived from them), integrators `xi`, bus voltage `v_s`, the receiving voltage
    /// `v_ru` the references believe in and the set-points.
    #[allow(clippy::too_many_arguments)]
    pub fn signals<T: Real>(
        &self,
        p: &Parameters,
        nominal: &Elements,
        x: &Measurements<T>,
        v_dc: T,
        xi: &Integrators<T>,
        v_s: &Vector2<T>,
        v_ru: &Vector2<T>,
        set: &Setpoints<T>,
    ) -> Signals<T> {
        let refs = reference::references(nominal, p, x, v_s, v_ru, set, v_dc, xi.x_dc);
        let (c1, c2) = converters(p, nominal);
        let kind = p.controller;
        let v_2 = x.node2_voltage(v_s);
        let sign = &self.dft_sign;
        let u1_unlimited = laws::converter_voltage(
            kind,
            p,
            &c1,
            &x.shunt1_current,
            &refs.shunt1,
            v_s,
            &xi.pi1,
            &Vector2::new(sign[0], sign[1]),
        );
        let u2_unlimited = laws::converter_voltage(
            kind,
            p,
            &c2,
            &x.shunt2_current,
            &refs.shunt2,
            &v_2,
            &xi.pi2,
            &Vector2::new(sign[2], sign[3]),
        );
        // The limit is the converter's, on the far side of its transformer.
        let (u1, limited1) = laws::limit_voltage(u1_unlimited, p.u_max / nominal.n1);
        let (u2, limited2) = laws::limit_voltage(u2_unlimited, p.u_max / nominal.n2);
        Signals {
            refs,
            u1,
            u2,
            u1_unlimited,
            u2_unlimited,
            limited1,
            limited2,
            v_dc,
        }
    }

    /// The integrators' rates under the signals `s`: the DC PI holds while its part of
    /// i*_sh1 is limited, PI-C's integrate with conditional anti-windup (the other laws
    /// have none). `limited` overrides the voltage limit's flags (the three-level model's
    /// modulator clamps on its own).
    pub fn integrator_rates<T: Real>(
        &self,
        p: &Parameters,
        x: &Measurements<T>,
        s: &Signals<T>,
        limited: [bool; 2],
    ) -> Integrators<T> {
        let x_dc = if s.refs.dc_limited {
            T::zero()
        } else {
            T::from(p.v_dc_ref) - s.v_dc
        };
        let (mut pi1, mut pi2) = (Vector2::zeros(), Vector2::zeros());
        if p.controller == ControllerKind::ProportionalIntegral {
            let e1 = x.shunt1_current - s.refs.shunt1;
            let e2 = x.shunt2_current - s.refs.shunt2;
            pi1 = laws::pi_integrator_rate(&e1, &s.u1_unlimited, limited[0]);
            pi2 = laws::pi_integrator_rate(&e2, &s.u2_unlimited, limited[1]);
        }
        Integrators { x_dc, pi1, pi2 }
    }

    /// Samples DFT-C's error signs from the measurements `x` and references `refs`.
    pub fn sample_sign(&mut self, x: &Measurements, refs: &References) {
        let e1 = x.shunt1_current - refs.shunt1;
        let e2 = x.shunt2_current - refs.shunt2;
        let sgn = |e: f64| laws::switching(ControllerKind::DiscontinuousFiniteTime, 0.0, e);
        self.dft_sign = [sgn(e1.x), sgn(e1.y), sgn(e2.x), sgn(e2.y)];
    }

    /// The converter current loops' time constant from their linear gains: how fast an
    /// error in the current references reaches the currents.
    pub fn current_loop_time_constant(p: &Parameters, nominal: &Elements) -> f64 {
        let (c1, c2) = converters(p, nominal);
        let gain = |c: &Converter| match p.controller {
            ControllerKind::ProportionalIntegral => c.kp,
            _ => p.mu + p.rho * p.g_m * p.eps,
        };
        // Zero gains leave the loop open; the plant's own R/L then sets the pace.
        (c1.l_hat / (gain(&c1) + c1.r_hat)).min(c2.l_hat / (gain(&c2) + c2.r_hat))
    }
}
