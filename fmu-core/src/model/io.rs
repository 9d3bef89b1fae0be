//! What the master sees of an instance: its inputs, its outputs and its phase.

use crate::error::CoreError;
use serde::{Deserialize, Serialize};

/// The master's inputs: bus voltage phasors and the set-points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    pub vs_mag: f64,
    pub vs_angle: f64,
    pub vr_mag: f64,
    pub vr_angle: f64,
    pub p_ref: f64,
    pub q_ref: f64,
    pub qsh1_ref: f64,
}

impl Default for Inputs {
    fn default() -> Self {
        Inputs {
            vs_mag: 1.0,
            vs_angle: 0.0,
            vr_mag: 1.0,
            vr_angle: 5f64.to_radians(),
            p_ref: 0.8,
            q_ref: -0.5,
            qsh1_ref: 0.0,
        }
    }
}

/// An input change below this, relative to max(|value|, 1), counts as rounding (pu, rad).
const NEGLIGIBLE_INPUT_CHANGE: f64 = 1e-12;

/// The inputs' FMU names, in the order of [`Inputs::as_array`].
pub const INPUT_NAMES: [&str; 7] = [
    "Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "P_ref", "Q_ref", "Qsh1_ref",
];

impl Inputs {
    /// The inputs in the order of [`INPUT_NAMES`].
    pub fn as_array(&self) -> [f64; 7] {
        [
            self.vs_mag,
            self.vs_angle,
            self.vr_mag,
            self.vr_angle,
            self.p_ref,
            self.q_ref,
            self.qsh1_ref,
        ]
    }

    /// Whether every input of `other` lies within rounding of this one's.
    pub(super) fn differs_negligibly_from(&self, other: &Inputs) -> bool {
        self.as_array()
            .iter()
            .zip(other.as_array())
            .all(|(a, b)| (a - b).abs() <= NEGLIGIBLE_INPUT_CHANGE * a.abs().max(1.0))
    }

    /// Rejects values outside their domains ([`crate::params::domain`]).
    pub fn validate(&self) -> Result<(), CoreError> {
        use crate::params::domain::{ANGLE, POWER, VOLTAGE};
        let ranges = [VOLTAGE, ANGLE, VOLTAGE, ANGLE, POWER, POWER, POWER];
        for ((name, v), range) in INPUT_NAMES.into_iter().zip(self.as_array()).zip(ranges) {
            if !range.contains(v) {
                return Err(CoreError::OutOfRange {
                    input: true,
                    name,
                    value: v,
                    min: range.min,
                    max: range.max,
                });
            }
        }
        Ok(())
    }
}

/// Everything a user can read, computed from the state at the current time (of duals: with
/// their derivatives, see [`jacobian`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Outputs<T = f64> {
    pub p_r: T,
    pub q_r: T,
    pub p_s: T,
    pub q_s: T,
    pub i: [T; 2],
    pub i_sh1: [T; 2],
    pub i_sh2: [T; 2],
    pub v_c: [T; 2],
    pub v_dc: T,
    pub u1: [T; 2],
    pub u2: [T; 2],
    pub v_2: [T; 2],
    pub i_ref: [T; 2],
    pub i_sh1_ref: [T; 2],
    pub i_sh2_ref: [T; 2],
    /// Observer estimate theta_hat.
    pub vr_hat: [T; 2],
    /// The v_r^u the reference calculator uses.
    pub vr_used: [T; 2],
    /// theta_hat - v_r.
    pub vr_error: [T; 2],
    /// Lyapunov function V = sum L_hat |e| over the four current channels.
    pub lyapunov: T,
    pub mise_p: T,
    pub miae_p: T,
    pub mitae_p: T,
    pub mise_q: T,
    pub miae_q: T,
    pub mitae_q: T,
    /// Control effort (1/t_d) int u^2 dt of u1_d, u1_q, u2_d, u2_q.
    pub effort: [T; 4],
    /// Leg voltages of VSC1 and VSC2, phases a, b, c, relative to the DC neutral point
    /// (three-level model: +v_C1, 0 or -v_C2; average model: the phase voltages of u).
    pub u1_abc: [T; 3],
    pub u2_abc: [T; 3],
    /// Phase currents of the line, VSC1 and VSC2.
    pub i_abc: [T; 3],
    pub i_sh1_abc: [T; 3],
    pub i_sh2_abc: [T; 3],
    /// The zero-sequence current VSC1 - series capacitor - VSC2 (three-level model without
    /// transformers that break its path; else 0).
    pub i_0: T,
    /// Upper and lower DC capacitor voltages and the neutral point's (v_C1 - v_C2) / 2.
    pub v_c1: T,
    pub v_c2: T,
    pub v_np: T,
    /// Instantaneous port powers (P_r ... are carrier-period means in the three-level model).
    pub p_r_inst: T,
    pub q_r_inst: T,
    pub p_s_inst: T,
    pub q_s_inst: T,
    /// Losses of VSC1 and VSC2, conduction and switching (carrier-period means; 0 in the
    /// average model).
    pub p_loss: [T; 2],
    /// Power the converters deliver at their AC terminals over what they draw there
    /// (carrier-period means; 1 while neither draws any, and in the average model).
    pub efficiency: T,
}

impl<T: Copy> Outputs<T> {
    /// Every value through `f`, field by field in declaration order (the derivative parts of
    /// outputs of duals, for instance).
    pub fn map<U>(&self, mut f: impl FnMut(T) -> U) -> Outputs<U> {
        Outputs {
            p_r: f(self.p_r),
            q_r: f(self.q_r),
            p_s: f(self.p_s),
            q_s: f(self.q_s),
            i: self.i.map(&mut f),
            i_sh1: self.i_sh1.map(&mut f),
            i_sh2: self.i_sh2.map(&mut f),
            v_c: self.v_c.map(&mut f),
            v_dc: f(self.v_dc),
            u1: self.u1.map(&mut f),
            u2: self.u2.map(&mut f),
            v_2: self.v_2.map(&mut f),
            i_ref: self.i_ref.map(&mut f),
            i_sh1_ref: self.i_sh1_ref.map(&mut f),
            i_sh2_ref: self.i_sh2_ref.map(&mut f),
            vr_hat: self.vr_hat.map(&mut f),
            vr_used: self.vr_used.map(&mut f),
            vr_error: self.vr_error.map(&mut f),
            lyapunov: f(self.lyapunov),
            mise_p: f(self.mise_p),
            miae_p: f(self.miae_p),
            mitae_p: f(self.mitae_p),
            mise_q: f(self.mise_q),
            miae_q: f(self.miae_q),
            mitae_q: f(self.mitae_q),
            effort: self.effort.map(&mut f),
            u1_abc: self.u1_abc.map(&mut f),
            u2_abc: self.u2_abc.map(&mut f),
            i_abc: self.i_abc.map(&mut f),
            i_sh1_abc: self.i_sh1_abc.map(&mut f),
            i_sh2_abc: self.i_sh2_abc.map(&mut f),
            i_0: f(self.i_0),
            v_c1: f(self.v_c1),
            v_c2: f(self.v_c2),
            v_np: f(self.v_np),
            p_r_inst: f(self.p_r_inst),
            q_r_inst: f(self.q_r_inst),
            p_s_inst: f(self.p_s_inst),
            q_s_inst: f(self.q_s_inst),
            p_loss: self.p_loss.map(&mut f),
            efficiency: f(self.efficiency),
        }
    }
}

/// Where the instance is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Parameters and inputs may be set; no state exists yet.
    Configuring,
    /// Initialised; stepping.
    Running,
    /// A step failed; only a reset helps.
    Failed,
}
