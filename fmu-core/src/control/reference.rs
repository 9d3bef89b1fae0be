//! The feed-forward power loop (docs/model.md section 3): current references for the line, VSC2
//! and VSC1.

use crate::circuit::{Elements, PlantState};
use crate::dq::{current_for_power, j, norm, scale};
use crate::dual::Real;
use crate::params::Parameters;
use nalgebra::Vector2;

/// The three current references of one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct References<T: Real = f64> {
    /// i*, paper Eq. 6.
    pub line: Vector2<T>,
    /// i*_sh1: DC-voltage PI with power feed-forward plus the VSC1 reactive power.
    pub shunt1: Vector2<T>,
    /// i*_sh2: paper Eq. 7 with the capacitor-current estimate and active damping.
    pub shunt2: Vector2<T>,
    /// The DC-voltage PI's part of i*_sh1 was cut by the current limit in the direction
    /// its integrator moves it: the integrator holds (anti-windup).
    pub dc_limited: bool,
}

/// `i` with magnitude at most `i_max` (0: no limit): its component along the unit vector
/// `along` kept first, the perpendicular part gets what is left.
pub fn limit_with_priority<T: Real>(i: Vector2<T>, along: &Vector2<T>, i_max: f64) -> Vector2<T> {
    if i_max <= 0.0 || norm(&i).value() <= i_max {
        return i;
    }
    let a = i.dot(along).clamp(-i_max, i_max);
    let perp = i - along * i.dot(along);
    let room = (T::from(i_max * i_max) - a * a).max(T::zero()).sqrt();
    let p = norm(&perp);
    let perp = if p.value() > room.value() {
        perp * (room / p)
    } else {
        perp
    };
    along * a + perp
}

/// `i` scaled to magnitude at most `i_max` (0: no limit).
pub fn limit_magnitude<T: Real>(i: Vector2<T>, i_max: f64) -> Vector2<T> {
    let n = norm(&i);
    if i_max <= 0.0 || n.value() <= i_max {
        i
    } else {
        i * (T::from(i_max) / n)
    }
}

/// What the reference calculator reads at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoints<T: Real = f64> {
    pub p_ref: T,
    pub q_ref: T,
    pub qsh1_ref: T,
}

/// Steady-state capacitor current `j w C_hat v_c` from the measured capacitor voltage.
pub fn capacitor_current_estimate<T: Real>(nominal: &Elements, v_c: &Vector2<T>) -> Vector2<T> {
    scale(&j(v_c), nominal.w * nominal.c_series)
}

/// The DC-voltage PI's contribution along v_s: `Kp_dc (v_dc* - v_dc) + Ki_dc x_dc`.
pub fn dc_voltage_correction<T: Real>(p: &Parameters, v_dc: T, x_dc: T) -> T {
    (T::from(p.v_dc_ref) - v_dc) * p.kp_dc + x_dc * p.ki_dc
}

/// Computes the references from local measurements and the receiving-end voltage `v_ru`
/// that the controller believes in (measured, delayed or estimated).
#[allow(clippy::too_many_arguments)]
pub fn references<T: Real>(
    nominal: &Elements,
    p: &Parameters,
    x: &PlantState<T>,
    v_s: &Vector2<T>,
    v_ru: &Vector2<T>,
    set: &Setpoints<T>,
    v_dc: T,
    x_dc: T,
) -> References<T> {
    // DC-link support: VSC2 carries the line current and draws its power from the link;
    // when VSC1 cannot return it (a sag at bus s), the link's voltage falls and the line's
    // share of the schedule with it.
    let support = if p.v_dc_min > 0.0 {
        ((v_dc - p.v_dc_min) / (0.2 * p.v_dc_ref)).clamp(0.0, 1.0)
    } else {
        T::one()
    };
    let line = current_for_power(set.p_ref, set.q_ref, v_ru) * support;

    // Deviation from Eq. 7 (docs/model.md section 3): the measured instantaneous i_c would close
    // an unstable loop; use its steady-state estimate plus active damping instead.
    let i_c = x.capacitor_current();
    let ic_hat = capacitor_current_estimate(nominal, &x.capacitor_voltage);
    let shunt2 = limit_magnitude(line - ic_hat + scale(&(i_c - ic_hat), p.k_ad), p.i_max);

    // VSC1 returns to bus s the power VSC2 delivers into node 2, corrected by the DC PI
    // along the direction of v_s (v_sq = 0 in the paper's frame).
    let v_2 = x.node2_voltage(v_s);
    let p_ff = v_2.dot(&x.shunt2_current) * 1.5;
    let along_vs = v_s / norm(v_s);
    let shunt1 = current_for_power(-p_ff, set.qsh1_ref, v_s)
        - along_vs * dc_voltage_correction(p, v_dc, x_dc);
    let limited = limit_with_priority(shunt1, &along_vs, p.i_max);
    // The integrator moves i*_sh1 along v_s by -Ki_dc (v_dc* - v_dc) per second: it winds
    // up when the limit cut the d part and that motion points further out.
    let cut = (shunt1 - limited).dot(&along_vs).value();
    // While the support holds the line back, the link's voltage is low on purpose: its
    // integral would wind up and overshoot after the sag.
    let v_dc = v_dc.value();
    let dc_limited = (cut != 0.0 && cut * (p.v_dc_ref - v_dc) < 0.0)
        || (support.value() < 1.0 && v_dc < p.v_dc_ref);

    References {
        line,
        shunt1: limited,
        shunt2,
        dc_limited,
    }
}
