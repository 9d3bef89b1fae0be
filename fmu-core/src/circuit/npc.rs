//! The HPFC circuit with both VSCs as three-level neutral-point-clamped converters
//! (docs/model.md section 2.2), in instantaneous quantities.
//!
//! Three-wire, so no zero-sequence current flows and only the differential part of the leg
//! voltages drives currents: the AC side is integrated in the stationary alpha-beta frame
//! (amplitude-invariant Clarke transform), where the inductors and the series capacitor
//! have no cross-coupling terms. The DC link is split: the upper capacitor (P-O, v_C1)
//! carries the currents of the legs at +1, the lower one (O-N, v_C2) those at -1, the
//! neutral point those at 0. Each half has half the average model's C_dc, so that at
//! v_C1 = v_C2 = v_dc it stores the same energy; `v_dc = (v_C1 + v_C2) / 2`.
//!
//! With the switching states fixed the circuit is linear; the stepping integrates it from
//! one switching instant to the next.

use super::{Circuit, Elements, PlantState};
use crate::dual::Real;
use crate::facts::{ErrorScale, StateFact};
use nalgebra::{SVector, Vector2};

/// Number of states: line current, VSC1 and VSC2 currents and capacitor voltage (alpha-beta,
/// 8), the two DC capacitor voltages, the integrals of the instantaneous port powers P_r,
/// Q_r, P_s, Q_s (for their means over a carrier period) and of the power the six legs
/// deliver (for the energy balance), and of the capacitor voltage (for its mean over a
/// sampling interval: its ripple peaks where the currents' ripple crosses zero).
pub const N3: usize = 17;
pub type Npc = SVector<f64, N3>;

/// Positions in [`Npc`].
pub mod nx {
    pub const LINE: usize = 0;
    pub const SH1: usize = 2;
    pub const SH2: usize = 4;
    pub const VC: usize = 6;
    pub const C1: usize = 8;
    pub const C2: usize = 9;
    /// Integrals of P_r, Q_r, P_s, Q_s.
    pub const POWER: usize = 10;
    /// Integral of the legs' power.
    pub const LEGS: usize = 14;
    /// Integral of the capacitor voltage (alpha-beta).
    pub const VC_INTEGRAL: usize = 15;
}

const fn ac(name: &'static str, description: &'static str) -> StateFact {
    StateFact::bounded(name, "pu", "pu/s", description, ErrorScale::Magnitude)
}

const fn integral(name: &'static str, unit: &'static str, description: &'static str) -> StateFact {
    StateFact::quadrature(name, unit, "pu", description, 1e-3)
}

/// The circuit's states, in the order of [`nx`]: the error control weighs and the
/// divergence guard bounds the currents and voltages; the integrals are quadratures.
pub const NPC_STATES: [StateFact; N3] = [
    ac("i_alpha", "line current, alpha"),
    ac("i_beta", "line current, beta"),
    ac("i_sh1_alpha", "VSC1 current, alpha"),
    ac("i_sh1_beta", "VSC1 current, beta"),
    ac("i_sh2_alpha", "VSC2 current, alpha"),
    ac("i_sh2_beta", "VSC2 current, beta"),
    ac("v_c_alpha", "series capacitor voltage, alpha"),
    ac("v_c_beta", "series capacitor voltage, beta"),
    ac("v_C1", "upper DC capacitor voltage (P to O)"),
    ac("v_C2", "lower DC capacitor voltage (O to N)"),
    integral("int_P_r", "pu.s", "integral of the instantaneous P_r"),
    integral("int_Q_r", "pu.s", "integral of the instantaneous Q_r"),
    integral("int_P_s", "pu.s", "integral of the instantaneous P_s"),
    integral("int_Q_s", "pu.s", "integral of the instantaneous Q_s"),
    integral(
        "int_P_legs",
        "pu.s",
        "integral of the power the six legs deliver",
    ),
    integral(
        "int_v_c_alpha",
        "pu.s",
        "integral of the series capacitor voltage, alpha",
    ),
    integral(
        "int_v_c_beta",
        "pu.s",
        "integral of the series capacitor voltage, beta",
    ),
];

/// Switching states of the six legs, VSC1 a, b, c then VSC2 a, b, c: +1 connects the phase
/// to the positive rail P, 0 to the neutral point O, -1 to the negative rail N.
pub type Legs = [i8; 6];

const SQRT3_2: f64 = 0.866_025_403_784_438_6;

/// Amplitude-invariant Clarke transform of three phase quantities (the zero sequence drops).
pub fn clarke(p: &[f64; 3]) -> Vector2<f64> {
    Vector2::new(
        (2.0 * p[0] - p[1] - p[2]) / 3.0,
        (p[1] - p[2]) / (2.0 * SQRT3_2),
    )
}

/// Phase quantities a, b, c of an alpha-beta vector (no zero sequence).
pub fn phases<T: Real>(v: &Vector2<T>) -> [T; 3] {
    [v.x, v.x * -0.5 + v.y * SQRT3_2, v.x * -0.5 - v.y * SQRT3_2]
}

/// `v` turned by `angle`: dq to alpha-beta at frame angle `w t`, or back with `-w t`.
pub fn rotate<T: Real>(v: &Vector2<T>, angle: f64) -> Vector2<T> {
    let (s, c) = angle.sin_cos();
    Vector2::new(v.x * c - v.y * s, v.x * s + v.y * c)
}

/// Voltage of a leg relative to the neutral point O.
pub fn leg_voltage(state: i8, v_c1: f64, v_c2: f64) -> f64 {
    match state {
        1 => v_c1,
        -1 => -v_c2,
        _ => 0.0,
    }
}

/// The leg voltages of one converter (three legs).
pub fn leg_voltages(legs: &[i8], v_c1: f64, v_c2: f64) -> [f64; 3] {
    [
        leg_voltage(legs[0], v_c1, v_c2),
        leg_voltage(legs[1], v_c1, v_c2),
        leg_voltage(legs[2], v_c1, v_c2),
    ]
}

fn v2(y: &Npc, at: usize) -> Vector2<f64> {
    Vector2::new(y[at], y[at + 1])
}

/// Port powers `P = 1.5 v.i`, `Q = 1.5 (v_beta i_alpha - v_alpha i_beta)`: the same numbers
/// as in dq (both transforms are amplitude-invariant rotations of each other).
fn port(v: &Vector2<f64>, i: &Vector2<f64>) -> (f64, f64) {
    (1.5 * v.dot(i), 1.5 * (v.y * i.x - v.x * i.y))
}

/// Currents drawn from the rails by the legs of one converter with phase currents `i`
/// (out of the legs into the grid): (from P by the legs at +1, from N by those at -1).
fn rail_currents(legs: &[i8], i: &[f64; 3]) -> (f64, f64) {
    let (mut p, mut n) = (0.0, 0.0);
    for (s, ix) in legs.iter().zip(i) {
        match s {
            1 => p += ix,
            -1 => n += ix,
            _ => {}
        }
    }
    (p, n)
}

/// Time derivative of the circuit for bus voltages `v_s`, `v_r` (alpha-beta, instantaneous),
/// the legs' switching states and a DC chopper across the whole link with threshold
/// `v_chopper` (0: none).
pub fn derivative(
    c: &Elements,
    y: &Npc,
    v_s: &Vector2<f64>,
    v_r: &Vector2<f64>,
    legs: &Legs,
    v_chopper: f64,
) -> Npc {
    let (i, i_sh1, i_sh2, v_c) = (
        v2(y, nx::LINE),
        v2(y, nx::SH1),
        v2(y, nx::SH2),
        v2(y, nx::VC),
    );
    let (v_c1, v_c2) = (y[nx::C1], y[nx::C2]);
    let u1 = clarke(&leg_voltages(&legs[..3], v_c1, v_c2));
    let u2 = clarke(&leg_voltages(&legs[3..], v_c1, v_c2));
    let v_2 = v_s - v_c;
    let i_c = i - i_sh2;
    let di = (v_2 - v_r - c.r_line * i) / c.l_line;
    let di1 = (u1 - v_s - c.r_sh1 * i_sh1) / c.l_sh1;
    let di2 = (u2 - v_2 - c.r_sh2 * i_sh2) / c.l_sh2;
    let dvc = i_c / c.c_series;
    let (p1, n1) = rail_currents(&legs[..3], &phases(&i_sh1));
    let (p2, n2) = rail_currents(&legs[3..], &phases(&i_sh2));
    let c_half = half_capacitance(c);
    let (p_r, q_r) = port(v_r, &i);
    let (p_s, q_s) = port(v_s, &(i_c - i_sh1));
    let mut d = Npc::zeros();
    d.fixed_rows_mut::<2>(nx::LINE).copy_from(&di);
    d.fixed_rows_mut::<2>(nx::SH1).copy_from(&di1);
    d.fixed_rows_mut::<2>(nx::SH2).copy_from(&di2);
    d.fixed_rows_mut::<2>(nx::VC).copy_from(&dvc);
    // The chopper's current runs from P to N through both halves.
    let v_dc = 0.5 * (v_c1 + v_c2);
    let chopper = crate::params::chopper_power(v_chopper, v_dc);
    let i_chopper = if chopper > 0.0 {
        chopper / (2.0 * v_dc)
    } else {
        0.0
    };
    d[nx::C1] = -(p1 + p2 + i_chopper) / c_half;
    d[nx::C2] = (n1 + n2 - i_chopper) / c_half;
    d[nx::POWER] = p_r;
    d[nx::POWER + 1] = q_r;
    d[nx::POWER + 2] = p_s;
    d[nx::POWER + 3] = q_s;
    d[nx::LEGS] = 1.5 * (u1.dot(&i_sh1) + u2.dot(&i_sh2));
    d.fixed_rows_mut::<2>(nx::VC_INTEGRAL).copy_from(&v_c);
    d
}

/// The switching circuit: the converters' legs switch between the rails; a DC chopper with
/// threshold `v_chopper` (0: none) guards the whole link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NpcCircuit {
    pub elements: Elements,
    pub v_chopper: f64,
}

impl Circuit for NpcCircuit {
    type State = Npc;
    type Drive = Legs;
    const STATES: &'static [StateFact] = &NPC_STATES;

    fn derivative(&self, y: &Npc, v_s: &Vector2<f64>, v_r: &Vector2<f64>, legs: &Legs) -> Npc {
        derivative(&self.elements, y, v_s, v_r, legs, self.v_chopper)
    }

    /// The currents and the capacitor voltage turned into dq, the DC link by the energy
    /// both halves would store at their mean voltage.
    fn measure(&self, y: &Npc, angle: f64) -> PlantState {
        let dq = |at: usize| rotate(&v2(y, at), -angle);
        PlantState {
            line_current: dq(nx::LINE),
            shunt1_current: dq(nx::SH1),
            shunt2_current: dq(nx::SH2),
            capacitor_voltage: dq(nx::VC),
            dc_energy: self.elements.dc_energy(0.5 * (y[nx::C1] + y[nx::C2])),
        }
    }
}

/// Each DC half's capacitance: half the average model's C_dc, so that both together store
/// `C_dc v_dc^2 / 2` at `v_C1 = v_C2 = v_dc`.
pub fn half_capacitance(c: &Elements) -> f64 {
    0.5 * c.c_dc
}

/// Energy stored in the split DC link.
pub fn dc_energy(c: &Elements, v_c1: f64, v_c2: f64) -> f64 {
    0.5 * half_capacitance(c) * (v_c1 * v_c1 + v_c2 * v_c2)
}

/// Power the six legs deliver to the AC side: `sum of leg voltage times phase current`.
pub fn leg_power(y: &Npc, legs: &Legs) -> f64 {
    let (v_c1, v_c2) = (y[nx::C1], y[nx::C2]);
    let mut p = 0.0;
    for (k, at) in [(0, nx::SH1), (3, nx::SH2)] {
        let u = leg_voltages(&legs[k..k + 3], v_c1, v_c2);
        let i = phases(&v2(y, at));
        p += u[0] * i[0] + u[1] * i[1] + u[2] * i[2];
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::BranchParams;

    #[test]
    fn clarke_inverts_phases_and_keeps_power() {
        let v = Vector2::new(0.8, -0.3);
        let i = Vector2::new(0.2, 0.5);
        let (pv, pi) = (phases(&v), phases(&i));
        assert!((clarke(&pv) - v).norm() < 1e-15);
        // A zero sequence does not reach alpha-beta.
        assert!((clarke(&[pv[0] + 0.4, pv[1] + 0.4, pv[2] + 0.4]) - v).norm() < 1e-15);
        let p3: f64 = pv.iter().zip(&pi).map(|(a, b)| a * b).sum();
        assert!((p3 - 1.5 * v.dot(&i)).abs() < 1e-15);
        // dq -> alpha-beta -> dq.
        assert!((rotate(&rotate(&v, 0.7), -0.7) - v).norm() < 1e-15);
    }

    /// With every switching state combination the stored DC energy changes exactly by the
    /// power the legs deliver (docs/model.md section 2.2), and the neutral point carries the rest.
    #[test]
    fn the_dc_link_gives_exactly_the_power_the_legs_deliver() {
        let c = Elements::new(&BranchParams::PERTURBED, 50.0);
        let mut y = Npc::zeros();
        for (k, v) in [0.3, -0.1, 0.6, 0.2, -0.5, 0.4, 0.01, -0.02, 1.03, 0.97]
            .iter()
            .enumerate()
        {
            y[k] = *v;
        }
        let (v_s, v_r) = (Vector2::new(1.0, 0.1), Vector2::new(0.98, -0.05));
        for code in 0..729 {
            let mut legs = [0i8; 6];
            let mut n = code;
            for l in &mut legs {
                *l = (n % 3) as i8 - 1;
                n /= 3;
            }
            let d = derivative(&c, &y, &v_s, &v_r, &legs, 0.0);
            let ch = half_capacitance(&c);
            let de = ch * (y[nx::C1] * d[nx::C1] + y[nx::C2] * d[nx::C2]);
            let p = leg_power(&y, &legs);
            assert!(
                (de + p).abs() < 1e-12 * p.abs().max(1.0),
                "{legs:?}: {de} vs {p}"
            );
        }
    }
}
