//! The feed-forward power loop (MODEL.md section 4): current references for the line, VSC2
//! and VSC1.

use crate::dq::{current_for_power, j};
use crate::params::Parameters;
use crate::plant::{Circuit, PlantState};
use nalgebra::Vector2;

/// The three current references of one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct References {
    /// i*, paper Eq. 6.
    pub line: Vector2<f64>,
    /// i*_sh1: DC-voltage PI with power feed-forward plus the VSC1 reactive power.
    pub shunt1: Vector2<f64>,
    /// i*_sh2: paper Eq. 7 with the capacitor-current estimate and active damping.
    pub shunt2: Vector2<f64>,
}

/// What the reference calculator reads at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoints {
    pub p_ref: f64,
    pub q_ref: f64,
    pub qsh1_ref: f64,
}

/// Steady-state capacitor current `j w C_hat v_c` from the measured capacitor voltage.
pub fn capacitor_current_estimate(nominal: &Circuit, v_c: &Vector2<f64>) -> Vector2<f64> {
    nominal.w * nominal.c_series * j(v_c)
}

/// The DC-voltage PI's contribution along v_s: `Kp_dc (v_dc* - v_dc) + Ki_dc x_dc`.
pub fn dc_voltage_correction(p: &Parameters, v_dc: f64, x_dc: f64) -> f64 {
    p.kp_dc * (p.v_dc_ref - v_dc) + p.ki_dc * x_dc
}

/// Computes the references from local measurements and the receiving-end voltage `v_ru`
/// that the controller believes in (measured, delayed or estimated).
#[allow(clippy::too_many_arguments)]
pub fn references(
    nominal: &Circuit,
    p: &Parameters,
    x: &PlantState,
    v_s: &Vector2<f64>,
    v_ru: &Vector2<f64>,
    set: &Setpoints,
    v_dc: f64,
    x_dc: f64,
) -> References {
    let line = current_for_power(set.p_ref, set.q_ref, v_ru);

    // Deviation from Eq. 7 (MODEL.md section 4): the measured instantaneous i_c would close
    // an unstable loop; use its steady-state estimate plus active damping instead.
    let i_c = x.capacitor_current();
    let ic_hat = capacitor_current_estimate(nominal, &x.capacitor_voltage);
    let shunt2 = line - ic_hat + p.k_ad * (i_c - ic_hat);

    // VSC1 returns to bus s the power VSC2 delivers into node 2, corrected by the DC PI
    // along the direction of v_s (v_sq = 0 in the paper's frame).
    let v_2 = x.node2_voltage(v_s);
    let p_ff = 1.5 * v_2.dot(&x.shunt2_current);
    let along_vs = v_s / v_s.norm();
    let shunt1 = current_for_power(-p_ff, set.qsh1_ref, v_s)
        - dc_voltage_correction(p, v_dc, x_dc) * along_vs;

    References {
        line,
        shunt1,
        shunt2,
    }
}
