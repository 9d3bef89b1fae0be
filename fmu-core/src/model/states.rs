//! The closed loop's states as the solvers and the Model Exchange form see them: the
//! average circuit (docs/model.md section 2.1), the controllers' integrators (sections 3-4)
//! and the performance integrals (section 7), with their facts.

use crate::facts::{ErrorScale, StateFact};

/// Number of states of the closed loop: plant (9), DC PI (1), PI-C integrators (4) and the
/// performance-measure integrals (10).
pub const N: usize = 24;

/// A plant current or voltage beyond this (pu) means the closed loop has gone unstable.
pub(crate) const DIVERGENCE_LIMIT: f64 = 1e3;

/// Positions in the closed loop's state vector (rows of [`LOOP_STATES`]).
pub(crate) mod ix {
    pub const LINE: usize = 0;
    pub const SH1: usize = 2;
    pub const SH2: usize = 4;
    pub const VC: usize = 6;
    pub const W: usize = 8;
    pub const XDC: usize = 9;
    pub const XPI1: usize = 10;
    pub const XPI2: usize = 12;
    /// Integrals of e_P^2, |e_P|, (t - t_a)|e_P|, the same for Q, then u^2 of u1_d, u1_q, u2_d, u2_q.
    pub const MET: usize = 14;
}

/// Scale of the DC-voltage and PI integrator states in the error norm: their effect on a
/// current reference is Ki times their error, with Ki ~ 10.
const INTEGRATOR_SCALE: f64 = 0.1;

const fn plant(
    name: &'static str,
    unit: &'static str,
    rate_unit: &'static str,
    description: &'static str,
    scale: ErrorScale,
) -> StateFact {
    StateFact {
        name,
        unit,
        rate_unit,
        description,
        scale,
        nominal: 1.0,
        bound: Some(DIVERGENCE_LIMIT),
    }
}

const fn ac(name: &'static str, description: &'static str) -> StateFact {
    plant(name, "pu", "pu/s", description, ErrorScale::Magnitude)
}

const fn integrator(name: &'static str, description: &'static str) -> StateFact {
    plant(
        name,
        "pu.s",
        "pu",
        description,
        ErrorScale::Fixed(INTEGRATOR_SCALE),
    )
}

const fn measure(
    name: &'static str,
    unit: &'static str,
    rate_unit: &'static str,
    description: &'static str,
) -> StateFact {
    StateFact {
        name,
        unit,
        rate_unit,
        description,
        scale: ErrorScale::Unweighed,
        nominal: 1e-3,
        bound: None,
    }
}

/// The closed loop's states, in the order of [`ix`].
pub const LOOP_STATES: [StateFact; N] = [
    ac("i_d", "line current, d"),
    ac("i_q", "line current, q"),
    ac("i_sh1d", "VSC1 current, d"),
    ac("i_sh1q", "VSC1 current, q"),
    ac("i_sh2d", "VSC2 current, d"),
    ac("i_sh2q", "VSC2 current, q"),
    ac("v_cd", "capacitor voltage, d"),
    ac("v_cq", "capacitor voltage, q"),
    plant(
        "dc_energy",
        "pu.s",
        "pu",
        "DC-link energy C_dc v_dc^2 / 2",
        ErrorScale::DcEnergyAtReference,
    ),
    integrator("x_dc", "DC-voltage PI integrator"),
    integrator("x_pi_sh1d", "PI-C integrator, VSC1 d"),
    integrator("x_pi_sh1q", "PI-C integrator, VSC1 q"),
    integrator("x_pi_sh2d", "PI-C integrator, VSC2 d"),
    integrator("x_pi_sh2q", "PI-C integrator, VSC2 q"),
    measure(
        "int_eP2",
        "pu2.s",
        "pu2",
        "integral of e_P^2 over the metric window",
    ),
    measure("int_abs_eP", "pu.s", "pu", "integral of |e_P|"),
    measure(
        "int_t_abs_eP",
        "pu.s2",
        "pu.s",
        "integral of (t - t_a)|e_P|",
    ),
    measure("int_eQ2", "pu2.s", "pu2", "integral of e_Q^2"),
    measure("int_abs_eQ", "pu.s", "pu", "integral of |e_Q|"),
    measure(
        "int_t_abs_eQ",
        "pu.s2",
        "pu.s",
        "integral of (t - t_a)|e_Q|",
    ),
    measure("int_u1d2", "pu2.s", "pu2", "integral of u1_d^2"),
    measure("int_u1q2", "pu2.s", "pu2", "integral of u1_q^2"),
    measure("int_u2d2", "pu2.s", "pu2", "integral of u2_d^2"),
    measure("int_u2q2", "pu2.s", "pu2", "integral of u2_q^2"),
];

/// Names of the closed loop's states, for error messages.
pub(crate) const STATE_NAMES: [&str; N] = crate::facts::names(&LOOP_STATES);

#[cfg(test)]
mod tests {
    use super::*;

    /// The positions of `ix` name the rows they mean, and only the quadratures are left
    /// out of the error norm and the divergence guard.
    #[test]
    fn the_positions_point_at_their_rows() {
        for (at, name) in [
            (ix::LINE, "i_d"),
            (ix::SH1, "i_sh1d"),
            (ix::SH2, "i_sh2d"),
            (ix::VC, "v_cd"),
            (ix::W, "dc_energy"),
            (ix::XDC, "x_dc"),
            (ix::XPI1, "x_pi_sh1d"),
            (ix::XPI2, "x_pi_sh2d"),
            (ix::MET, "int_eP2"),
        ] {
            assert_eq!(LOOP_STATES[at].name, name);
        }
        for (k, f) in LOOP_STATES.iter().enumerate() {
            assert_eq!(f.scale == ErrorScale::Unweighed, k >= ix::MET, "{}", f.name);
            assert_eq!(f.bound.is_none(), k >= ix::MET, "{}", f.name);
        }
    }
}
