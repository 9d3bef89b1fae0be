//! The closed loop's states as the solvers and the Model Exchange form see them: the
//! average circuit (docs/model.md section 2.1), the controllers' integrators (sections 3-4)
//! and the performance integrals (section 7), with their facts.

use crate::facts::StateFact;

/// Number of states of the closed loop: plant (9), DC PI (1), PI-C integrators (4) and the
/// performance-measure integrals (10).
pub const N: usize = 24;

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

const fn measure(
    name: &'static str,
    unit: &'static str,
    rate_unit: &'static str,
    description: &'static str,
) -> StateFact {
    StateFact::quadrature(name, unit, rate_unit, description, 1e-3)
}

/// The performance integrals of docs/model.md section 7.
const MEASURE_STATES: [StateFact; 10] = [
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

/// The closed loop's states, in the order of [`ix`]: the average circuit's, the
/// controller's integrators, the performance integrals.
pub const LOOP_STATES: [StateFact; N] = crate::facts::concat(
    &crate::circuit::average::PLANT_STATES,
    &crate::control::INTEGRATOR_STATES,
    &MEASURE_STATES,
);

/// Names of the closed loop's states, for error messages.
pub(crate) const STATE_NAMES: [&str; N] = crate::facts::names(&LOOP_STATES);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::facts::ErrorScale;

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
