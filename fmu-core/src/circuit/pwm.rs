//! Phase-disposition carrier PWM of the three-level converters with regular sampling
//! (docs/model.md section 2.2): what the modulator makes of the controller's voltage commands.
//!
//! Two level-shifted triangular carriers, in [0, 1] and [-1, 0], in phase, at `f_carrier`,
//! at a valley at t = 0. The modulating signals are computed at the carriers' peaks and
//! valleys and held for the half period that follows. Within a half period each leg then
//! switches at most once, at an instant that follows from its held signal and the
//! triangle's slope: [`HalfPeriod::switching_fraction`] gives it, so an integrator steps to
//! it instead of searching for it.

use super::npc::{Legs, phases};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// The largest zero-sequence voltage the neutral-point balancing may add (pu).
pub const MAX_BALANCING: f64 = 0.1;

/// The modulating signals of one half carrier period, held from the sample at its start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HalfPeriod {
    /// Start of the carrier's half period (a peak or a valley).
    pub start: f64,
    /// Its length, `1 / (2 f_carrier)`.
    pub length: f64,
    /// The carriers rise over it (it starts at a valley).
    pub rising: bool,
    /// Modulating signals of the six legs (VSC1 a, b, c, VSC2 a, b, c), in [-1, 1].
    pub m: [f64; 6],
}

/// What the modulator made of a sample: the held signals and whether it had to clamp a
/// converter's signals (its PI integrators must then not wind up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Modulation {
    pub half: HalfPeriod,
    pub clamped: [bool; 2],
}

impl HalfPeriod {
    /// The leg's state before and after its switching instant, and that instant as a
    /// fraction of the half period (0 or 1: it does not switch in this half period).
    ///
    /// Rising carriers: a positive m is at +1 until the upper carrier passes it, a negative
    /// m at 0 until the lower carrier passes it, then at -1. Falling carriers mirror this.
    pub fn leg_schedule(&self, leg: usize) -> (i8, f64, i8) {
        let m = self.m[leg];
        match (self.rising, m >= 0.0) {
            (true, true) => (1, m, 0),
            (true, false) => (0, 1.0 + m, -1),
            (false, true) => (0, 1.0 - m, 1),
            (false, false) => (-1, -m, 0),
        }
    }

    /// The switching instant of a leg, as a fraction of the half period.
    pub fn switching_fraction(&self, leg: usize) -> f64 {
        self.leg_schedule(leg).1
    }

    /// The switching states at fraction `tau` of the half period (right-continuous: at a
    /// switching instant the leg is already in its new state).
    pub fn legs_at(&self, tau: f64) -> Legs {
        let mut legs = [0i8; 6];
        for (k, l) in legs.iter_mut().enumerate() {
            let (before, at, after) = self.leg_schedule(k);
            *l = if tau < at { before } else { after };
        }
        legs
    }

    /// The fraction of the half period at absolute time `t`.
    pub fn fraction(&self, t: f64) -> f64 {
        (t - self.start) / self.length
    }

    /// The leg's average voltage over the half period relative to O, for half-link
    /// voltages `v_c1`, `v_c2`: what the modulator was asked for, unless clamped.
    pub fn average_leg_voltage(&self, leg: usize, v_c1: f64, v_c2: f64) -> f64 {
        let m = self.m[leg];
        if m >= 0.0 { m * v_c1 } else { m * v_c2 }
    }
}

/// The modulating signals of both converters for the commands `u1`, `u2` (alpha-beta, pu)
/// over the half period from `start`.
///
/// Per converter: the phase references, plus the min-max zero sequence (it centres them
/// between the rails: the linear range reaches 2/sqrt(3) of the half-link voltage), plus
/// the neutral-point balancing term, divided by the half-link voltage on the side they lie
/// (v_C1 above O, v_C2 below), clamped to [-1, 1].
///
/// Balancing: over a half period a leg draws `(1 - |m|)` of its current from O, so a common
/// offset `delta` of the three references changes the neutral-point current by about
/// `-delta sum(sign(u_x) i_x) / v_C`. The offset `k_np v_np sign(sum(sign(u_x) i_x))`
/// therefore drains the neutral-point voltage `v_np = (v_C1 - v_C2) / 2` towards zero;
/// it is limited to [`MAX_BALANCING`].
#[allow(clippy::too_many_arguments)]
pub fn modulate(
    start: f64,
    length: f64,
    rising: bool,
    u: [Vector2<f64>; 2],
    currents: [Vector2<f64>; 2],
    v_c1: f64,
    v_c2: f64,
    k_np: f64,
) -> Modulation {
    let v_np = 0.5 * (v_c1 - v_c2);
    let mut m = [0.0; 6];
    let mut clamped = [false; 2];
    for k in 0..2 {
        let mut refs = phases(&u[k]);
        let (hi, lo) = refs
            .iter()
            .fold((f64::MIN, f64::MAX), |(h, l), &x| (h.max(x), l.min(x)));
        let centre = -0.5 * (hi + lo);
        let i = phases(&currents[k]);
        let s: f64 = refs
            .iter()
            .zip(&i)
            .map(|(r, ix)| if *r + centre >= 0.0 { *ix } else { -*ix })
            .sum();
        let balance = if s == 0.0 {
            0.0
        } else {
            (k_np * v_np * s.signum()).clamp(-MAX_BALANCING, MAX_BALANCING)
        };
        for (x, r) in refs.iter_mut().enumerate() {
            let v = *r + centre + balance;
            let raw = if v >= 0.0 { v / v_c1 } else { v / v_c2 };
            let mx = raw.clamp(-1.0, 1.0);
            clamped[k] |= mx != raw;
            m[3 * k + x] = mx;
        }
    }
    Modulation {
        half: HalfPeriod {
            start,
            length,
            rising,
            m,
        },
        clamped,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::circuit::npc::clarke;

    fn half(rising: bool, m: f64) -> HalfPeriod {
        HalfPeriod {
            start: 1.0,
            length: 0.25,
            rising,
            m: [m, -m, 0.0, 1.0, -1.0, m],
        }
    }

    /// The legs' states against the carriers, evaluated point by point, and the average of
    /// each leg over the half period against m times its half-link voltage.
    #[test]
    fn legs_follow_the_carriers_and_average_to_the_signal() {
        for rising in [true, false] {
            for m in [0.0, 0.3, 0.77, -0.42, 1.0, -1.0] {
                let h = half(rising, m);
                for leg in 0..6 {
                    let mut avg = 0.0;
                    let n = 100_000;
                    for j in 0..n {
                        let tau = (j as f64 + 0.5) / n as f64;
                        let upper = if rising { tau } else { 1.0 - tau };
                        let lower = upper - 1.0;
                        let mj = h.m[leg];
                        let want = if mj > upper {
                            1
                        } else if mj < lower {
                            -1
                        } else {
                            0
                        };
                        let got = h.legs_at(tau)[leg];
                        assert_eq!(got, want, "rising {rising} m {mj} tau {tau}");
                        avg += crate::circuit::npc::leg_voltage(got, 1.1, 0.9) / n as f64;
                    }
                    let expect = h.average_leg_voltage(leg, 1.1, 0.9);
                    assert!((avg - expect).abs() < 1e-4, "{avg} vs {expect}");
                }
            }
        }
    }

    #[test]
    fn min_max_injection_reaches_the_linear_range_and_clamps_beyond() {
        let amp = 2.0 / 3f64.sqrt();
        let none = [Vector2::zeros(); 2];
        let mut clamped_beyond = false;
        for k in 0..360 {
            let angle = (k as f64).to_radians();
            let u = Vector2::new(angle.cos(), angle.sin()) * (amp * (1.0 - 1e-9));
            let m = modulate(0.0, 1e-4, true, [u, u * 0.5], none, 1.0, 1.0, 0.0);
            assert!(!m.clamped[0] && !m.clamped[1], "{angle}: {:?}", m.half.m);
            // The differential part is what was asked for.
            let got = clarke(&[m.half.m[0], m.half.m[1], m.half.m[2]]);
            assert!((got - u).norm() < 1e-12);
            let over = modulate(0.0, 1e-4, true, [u * 1.05, u * 0.9], none, 1.0, 1.0, 0.0);
            assert!(!over.clamped[1]);
            clamped_beyond |= over.clamped[0];
        }
        assert!(clamped_beyond);
    }

    /// The balancing offset moves the neutral-point current against v_np.
    #[test]
    fn balancing_drains_the_neutral_point_voltage() {
        let u = [Vector2::new(0.9, 0.2), Vector2::new(1.0, -0.1)];
        let i = [Vector2::new(-0.7, 0.05), Vector2::new(0.66, 0.06)];
        let neutral_current = |m: &Modulation| -> f64 {
            (0..2)
                .map(|k| {
                    let ix = phases(&i[k]);
                    (0..3)
                        .map(|x| (1.0 - m.half.m[3 * k + x].abs()) * ix[x])
                        .sum::<f64>()
                })
                .sum()
        };
        for v_np in [0.02, -0.03] {
            let (v_c1, v_c2) = (1.0 + v_np, 1.0 - v_np);
            let off = modulate(0.0, 1e-4, true, u, i, v_c1, v_c2, 0.0);
            let on = modulate(0.0, 1e-4, true, u, i, v_c1, v_c2, 1.0);
            // dv_np/dt is proportional to the neutral-point current.
            let change = neutral_current(&on) - neutral_current(&off);
            assert!(change * v_np < 0.0, "v_np {v_np}: change {change}");
        }
    }
}
