//! The HPFC circuit with both VSCs as three-level neutral-point-clamped converters
//! (docs/model.md section 2.2), in instantaneous quantities.
//!
//! The AC side is integrated in the stationary alpha-beta frame (amplitude-invariant Clarke
//! transform), where the inductors and the series capacitor have no cross-coupling terms,
//! and the zero sequence apart: the grid is three-wire, but both converters share one DC
//! link, so without transformers that break it (`transformers = false`) a common-mode
//! current i_0 circulates VSC1 - bus s - series capacitor - node 2 - VSC2 - DC link, driven
//! by the difference of the converters' common-mode voltages (docs/model.md section 2.3).
//! Each leg's terminal voltage is its rail's (or O's) less the on-state voltage of the two
//! devices that conduct in every state. The DC link is split: the upper capacitor (P-O, v_C1)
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
/// draw from the DC link (for the energy balance), of the capacitor voltage (for its mean
/// over a sampling interval: its ripple peaks where the currents' ripple crosses zero), the
/// zero-sequence current and capacitor voltage, and the integrals of each converter's
/// losses and of the power it delivers at its AC terminals.
pub const N3: usize = 23;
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
    /// Integral of the power the legs draw from the DC link.
    pub const LEGS: usize = 14;
    /// Integral of the capacitor voltage (alpha-beta).
    pub const VC_INTEGRAL: usize = 15;
    /// Zero-sequence current (VSC1 into bus s, through the series capacitor, out of VSC2)
    /// and the series capacitor's zero-sequence voltage.
    pub const I0: usize = 17;
    pub const VC0: usize = 18;
    /// Energy lost in VSC1 and VSC2 (conduction and switching), then the energy they
    /// delivered at their AC terminals.
    pub const LOSS: usize = 19;
    pub const TERMINAL: usize = 21;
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
    ac(
        "i_0",
        "zero-sequence current, VSC1 through the series capacitor to VSC2",
    ),
    ac("v_c0", "series capacitor voltage, zero sequence"),
    integral("loss_1", "pu.s", "energy lost in VSC1"),
    integral("loss_2", "pu.s", "energy lost in VSC2"),
    integral(
        "terminal_1",
        "pu.s",
        "energy VSC1 delivered at its AC terminals",
    ),
    integral(
        "terminal_2",
        "pu.s",
        "energy VSC2 delivered at its AC terminals",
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

/// The terminal voltages of one converter's legs relative to O: the rail's (or O's) less
/// the on-state voltage `v_on` of each of the two conducting devices, against the phase
/// currents `i` out of the legs.
pub fn terminal_voltages(legs: &[i8], i: &[f64; 3], v_c1: f64, v_c2: f64, v_on: f64) -> [f64; 3] {
    let drop = |ix: f64| {
        if ix > 0.0 {
            2.0 * v_on
        } else if ix < 0.0 {
            -2.0 * v_on
        } else {
            0.0
        }
    };
    [
        leg_voltage(legs[0], v_c1, v_c2) - drop(i[0]),
        leg_voltage(legs[1], v_c1, v_c2) - drop(i[1]),
        leg_voltage(legs[2], v_c1, v_c2) - drop(i[2]),
    ]
}

/// The switching circuit: the converters' legs switch between the rails; their devices
/// drop `v_on` each; a DC chopper with threshold `v_chopper` (0: none) guards the whole
/// link; `zero_sequence` opens the common-mode path (no transformers that break it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NpcCircuit {
    pub elements: Elements,
    pub v_chopper: f64,
    pub v_on: f64,
    pub zero_sequence: bool,
}

impl NpcCircuit {
    /// The phase currents out of the legs of VSC1 and VSC2 (converter side, zero sequence
    /// included).
    pub fn converter_currents(&self, y: &Npc) -> ([f64; 3], [f64; 3]) {
        let c = &self.elements;
        let i0 = y[nx::I0];
        (
            phases(&v2(y, nx::SH1)).map(|x| (x + i0) / c.n1),
            phases(&v2(y, nx::SH2)).map(|x| (x - i0) / c.n2),
        )
    }
}

impl Circuit for NpcCircuit {
    type State = Npc;
    type Drive = Legs;
    const STATES: &'static [StateFact] = &NPC_STATES;

    /// Time derivative of the circuit for bus voltages `v_s`, `v_r` (alpha-beta,
    /// instantaneous) and the legs' switching states.
    fn derivative(&self, y: &Npc, v_s: &Vector2<f64>, v_r: &Vector2<f64>, legs: &Legs) -> Npc {
        let c = &self.elements;
        let (i, i_sh1, i_sh2, v_c) = (
            v2(y, nx::LINE),
            v2(y, nx::SH1),
            v2(y, nx::SH2),
            v2(y, nx::VC),
        );
        let (v_c1, v_c2) = (y[nx::C1], y[nx::C2]);
        let (k1, k2) = self.converter_currents(y);
        let t1 = terminal_voltages(&legs[..3], &k1, v_c1, v_c2, self.v_on);
        let t2 = terminal_voltages(&legs[3..], &k2, v_c1, v_c2, self.v_on);
        // The grid side of the transformers.
        let u1 = clarke(&t1) / c.n1;
        let u2 = clarke(&t2) / c.n2;
        let v_2 = v_s - v_c;
        let i_c = i - i_sh2;
        let di = (v_2 - v_r - c.r_line * i) / c.l_line;
        let di1 = (u1 - v_s - c.r_sh1 * i_sh1) / c.l_sh1;
        let di2 = (u2 - v_2 - c.r_sh2 * i_sh2) / c.l_sh2;
        let dvc = i_c / c.c_series;
        let (p1, n1) = rail_currents(&legs[..3], &k1);
        let (p2, n2) = rail_currents(&legs[3..], &k2);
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
        let chopper = crate::params::chopper_power(self.v_chopper, v_dc);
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
        let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let ideal1 = leg_voltages(&legs[..3], v_c1, v_c2);
        let ideal2 = leg_voltages(&legs[3..], v_c1, v_c2);
        d[nx::LEGS] = dot(&ideal1, &k1) + dot(&ideal2, &k2);
        d.fixed_rows_mut::<2>(nx::VC_INTEGRAL).copy_from(&v_c);
        if self.zero_sequence {
            let common = |t: &[f64; 3], n: f64| (t[0] + t[1] + t[2]) / (3.0 * n);
            let (i0, v_c0) = (y[nx::I0], y[nx::VC0]);
            d[nx::I0] = (common(&t1, c.n1) - common(&t2, c.n2) - (c.r_sh1 + c.r_sh2) * i0 - v_c0)
                / (c.l_sh1 + c.l_sh2);
            d[nx::VC0] = i0 / c.c_series;
        }
        let conduction = |k: &[f64; 3]| 2.0 * self.v_on * (k[0].abs() + k[1].abs() + k[2].abs());
        d[nx::LOSS] = conduction(&k1);
        d[nx::LOSS + 1] = conduction(&k2);
        d[nx::TERMINAL] = dot(&t1, &k1);
        d[nx::TERMINAL + 1] = dot(&t2, &k2);
        d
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

/// Power the six legs draw from the DC link: `sum of leg voltage times phase current`
/// (converter side, zero sequence included).
pub fn leg_power(circuit: &NpcCircuit, y: &Npc, legs: &Legs) -> f64 {
    let (v_c1, v_c2) = (y[nx::C1], y[nx::C2]);
    let (k1, k2) = circuit.converter_currents(y);
    let mut p = 0.0;
    for (at, i) in [(0, k1), (3, k2)] {
        let u = leg_voltages(&legs[at..at + 3], v_c1, v_c2);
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
    /// power the legs draw (docs/model.md section 2.2), and the neutral point carries the
    /// rest; the legs' power is what their terminals deliver plus the conduction losses;
    /// with transformer ratios and a zero-sequence current too.
    #[test]
    fn the_dc_link_gives_exactly_the_power_the_legs_deliver() {
        let mut elements = Elements::new(&BranchParams::PERTURBED, 50.0);
        (elements.n1, elements.n2) = (1.1, 0.95);
        let c = NpcCircuit {
            elements,
            v_chopper: 0.0,
            v_on: 0.01,
            zero_sequence: true,
        };
        let mut y = Npc::zeros();
        for (k, v) in [0.3, -0.1, 0.6, 0.2, -0.5, 0.4, 0.01, -0.02, 1.03, 0.97]
            .iter()
            .enumerate()
        {
            y[k] = *v;
        }
        y[nx::I0] = 0.07;
        y[nx::VC0] = -0.01;
        let (v_s, v_r) = (Vector2::new(1.0, 0.1), Vector2::new(0.98, -0.05));
        for code in 0..729 {
            let mut legs = [0i8; 6];
            let mut n = code;
            for l in &mut legs {
                *l = (n % 3) as i8 - 1;
                n /= 3;
            }
            let d = c.derivative(&y, &v_s, &v_r, &legs);
            let ch = half_capacitance(&c.elements);
            let de = ch * (y[nx::C1] * d[nx::C1] + y[nx::C2] * d[nx::C2]);
            let p = leg_power(&c, &y, &legs);
            assert!(
                (de + p).abs() < 1e-12 * p.abs().max(1.0),
                "{legs:?}: {de} vs {p}"
            );
            assert!((d[nx::LEGS] - p).abs() < 1e-12, "{legs:?}");
            let delivered = d[nx::TERMINAL] + d[nx::TERMINAL + 1];
            let lost = d[nx::LOSS] + d[nx::LOSS + 1];
            assert!(lost > 0.0);
            assert!(
                (p - delivered - lost).abs() < 1e-12,
                "{legs:?}: {p} = {delivered} + {lost}"
            );
        }
    }
}
