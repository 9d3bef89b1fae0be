//! Parameters of MODEL.md sections 3-7 with their defaults and their domains.

use crate::error::CoreError;
use serde::{Deserialize, Serialize};

/// The electrical data of Table 1, in per unit. The plant and the controllers each have a set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BranchParams {
    pub r_sh1: f64,
    pub x_sh1: f64,
    pub r_sh2: f64,
    pub x_sh2: f64,
    pub r_line: f64,
    pub x_line: f64,
    /// `1/(w C_dc)` of the DC link.
    pub x_dc: f64,
    /// Series capacitor `C` (pu s), used directly in `C dv_c/dt = i_c + w C j v_c`.
    pub c_series: f64,
}

impl BranchParams {
    /// Table 1, nominal column: what the controllers and the observer assume.
    pub const NOMINAL: BranchParams = BranchParams {
        r_sh1: 0.015,
        x_sh1: 0.15,
        r_sh2: 0.015,
        x_sh2: 0.15,
        r_line: 0.05,
        x_line: 0.25,
        x_dc: 0.5,
        c_series: 3e-6,
    };

    /// Table 1 with every value 10 % above nominal: the default plant of the robustness study.
    pub const PERTURBED: BranchParams = BranchParams {
        r_sh1: 0.0165,
        x_sh1: 0.165,
        r_sh2: 0.0165,
        x_sh2: 0.165,
        r_line: 0.055,
        x_line: 0.275,
        x_dc: 0.55,
        c_series: 3.3e-6,
    };

    fn validate(&self, set: &'static [&'static str; 8]) -> Result<(), CoreError> {
        let values = [
            self.r_sh1,
            self.x_sh1,
            self.r_sh2,
            self.x_sh2,
            self.r_line,
            self.x_line,
            self.x_dc,
            self.c_series,
        ];
        for (k, (&name, &value)) in set.iter().zip(values.iter()).enumerate() {
            let is_resistance = matches!(k, 0 | 2 | 4);
            if is_resistance {
                non_negative(name, value)?;
            } else {
                positive(name, value)?;
            }
        }
        Ok(())
    }
}

/// Names of the [`BranchParams`] fields as the FMU exposes them.
pub const PLANT_NAMES: [&str; 8] = [
    "plant.R_sh1",
    "plant.X_sh1",
    "plant.R_sh2",
    "plant.X_sh2",
    "plant.R_line",
    "plant.X_line",
    "plant.X_dc",
    "plant.C_series",
];
/// Names of the nominal (controller-side) [`BranchParams`] fields.
pub const NOMINAL_NAMES: [&str; 8] = [
    "nominal.R_sh1",
    "nominal.X_sh1",
    "nominal.R_sh2",
    "nominal.X_sh2",
    "nominal.R_line",
    "nominal.X_line",
    "nominal.X_dc",
    "nominal.C_series",
];

/// The current controller of MODEL.md section 5, one per run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ControllerKind {
    /// Finite-time controller, Eq. 23 with the tanh switching term of Eq. 28.
    FiniteTime = 1,
    /// Exponentially convergent nonlinear controller, Eq. 14 with tanh (Eq. 28).
    ExponentialConvergent = 2,
    /// Discontinuous finite-time controller, Eq. 23 with the plain sign.
    DiscontinuousFiniteTime = 3,
    /// Decoupled PI current controller.
    ProportionalIntegral = 4,
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 4] = [
        ControllerKind::FiniteTime,
        ControllerKind::ExponentialConvergent,
        ControllerKind::DiscontinuousFiniteTime,
        ControllerKind::ProportionalIntegral,
    ];

    /// The FMU's Integer code (1 FT-C, 2 ECN-C, 3 DFT-C, 4 PI-C).
    pub fn from_code(code: i32) -> Option<ControllerKind> {
        ControllerKind::ALL.into_iter().find(|k| *k as i32 == code)
    }

    /// The paper's short name.
    pub fn label(self) -> &'static str {
        match self {
            ControllerKind::FiniteTime => "FT-C",
            ControllerKind::ExponentialConvergent => "ECN-C",
            ControllerKind::DiscontinuousFiniteTime => "DFT-C",
            ControllerKind::ProportionalIntegral => "PI-C",
        }
    }
}

/// Every parameter of the model. Defaults are MODEL.md's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Parameters {
    pub plant: BranchParams,
    pub nominal: BranchParams,
    /// Nominal frequency f0 (Hz).
    pub f_nominal: f64,
    pub controller: ControllerKind,
    /// true: decentralised (adaptive observer estimates v_r); false: centralised (v_r measured).
    pub observer: bool,
    /// Communication delay tau_c of the centralised mode (s).
    pub comm_delay: f64,
    // Section 5, Table 2.
    pub mu: f64,
    pub rho: f64,
    pub beta: f64,
    pub alpha: f64,
    pub eps: f64,
    pub g_m: f64,
    pub kp1: f64,
    pub ki1: f64,
    pub kp2: f64,
    pub ki2: f64,
    /// Converter voltage limit on |u| of each converter (pu); 0 means no limit.
    pub u_max: f64,
    // Section 4.
    pub kp_dc: f64,
    pub ki_dc: f64,
    pub v_dc_ref: f64,
    pub k_ad: f64,
    // Section 6, Table 3.
    pub tau_f: f64,
    pub rho_x: f64,
    pub rho_th: f64,
    pub m_obs: f64,
    /// theta_hat(0) = (Vr_hat_start, 0).
    pub vr_hat_start: f64,
    // Section 7.
    pub metric_t_start: f64,
    pub metric_t_end: f64,
    /// The solver's base step (s): the step of the fixed-grid solver, DFT-C's sampling
    /// period, and the smallest step of the error-controlled solver, whose steps are
    /// `solver_step 2^k`.
    pub solver_step: f64,
    /// Local error tolerance of the error-controlled solver (relative to each state's
    /// scale); 0 selects classical RK4 on the fixed grid `solver_step`.
    pub solver_tolerance: f64,
}

impl Default for Parameters {
    fn default() -> Self {
        Parameters {
            plant: BranchParams::PERTURBED,
            nominal: BranchParams::NOMINAL,
            f_nominal: 50.0,
            controller: ControllerKind::FiniteTime,
            observer: true,
            comm_delay: 0.0,
            mu: 1.0,
            rho: 1.0,
            beta: 1.0,
            alpha: 7.0 / 9.0,
            eps: 30.0,
            g_m: 0.1,
            kp1: 0.27,
            ki1: 6.13,
            kp2: 0.3,
            ki2: 6.56,
            u_max: 0.0,
            kp_dc: 0.5,
            ki_dc: 10.0,
            v_dc_ref: 1.0,
            k_ad: 1.0,
            tau_f: 1e-3,
            rho_x: 1e6,
            rho_th: 1e6,
            m_obs: 100.0,
            vr_hat_start: 1.0,
            metric_t_start: 0.3,
            metric_t_end: 0.7,
            solver_step: 5e-6,
            solver_tolerance: 1e-7,
        }
    }
}

fn finite(name: &'static str, value: f64) -> Result<(), CoreError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(CoreError::InvalidParameter {
            name,
            value,
            reason: "must be finite",
        })
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<(), CoreError> {
    finite(name, value)?;
    if value < 0.0 {
        return Err(CoreError::InvalidParameter {
            name,
            value,
            reason: "must be >= 0",
        });
    }
    Ok(())
}

fn positive(name: &'static str, value: f64) -> Result<(), CoreError> {
    finite(name, value)?;
    if value <= 0.0 {
        return Err(CoreError::InvalidParameter {
            name,
            value,
            reason: "must be > 0",
        });
    }
    Ok(())
}

impl Parameters {
    /// Checks every value against its domain; the error names the first bad parameter.
    pub fn validate(&self) -> Result<(), CoreError> {
        self.plant.validate(&PLANT_NAMES)?;
        self.nominal.validate(&NOMINAL_NAMES)?;
        positive("f_nominal", self.f_nominal)?;
        non_negative("comm_delay", self.comm_delay)?;
        if self.comm_delay > 10.0 {
            return Err(CoreError::InvalidParameter {
                name: "comm_delay",
                value: self.comm_delay,
                reason: "must be <= 10 s",
            });
        }
        for (name, v) in [
            ("mu", self.mu),
            ("rho", self.rho),
            ("beta", self.beta),
            ("eps", self.eps),
            ("g_m", self.g_m),
            ("Kp1", self.kp1),
            ("Ki1", self.ki1),
            ("Kp2", self.kp2),
            ("Ki2", self.ki2),
            ("u_max", self.u_max),
            ("Kp_dc", self.kp_dc),
            ("Ki_dc", self.ki_dc),
            ("k_ad", self.k_ad),
            ("tau_f", self.tau_f),
            ("rho_x", self.rho_x),
            ("rho_th", self.rho_th),
        ] {
            non_negative(name, v)?;
        }
        finite("alpha", self.alpha)?;
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(CoreError::InvalidParameter {
                name: "alpha",
                value: self.alpha,
                reason: "must lie in (0, 1)",
            });
        }
        positive("m_obs", self.m_obs)?;
        positive("v_dc_ref", self.v_dc_ref)?;
        positive("Vr_hat_start", self.vr_hat_start)?;
        non_negative("metric_t_start", self.metric_t_start)?;
        finite("metric_t_end", self.metric_t_end)?;
        if self.metric_t_end <= self.metric_t_start {
            return Err(CoreError::InvalidParameter {
                name: "metric_t_end",
                value: self.metric_t_end,
                reason: "must be greater than metric_t_start",
            });
        }
        positive("solver_step", self.solver_step)?;
        if !(1e-8..=1e-4).contains(&self.solver_step) {
            return Err(CoreError::InvalidParameter {
                name: "solver_step",
                value: self.solver_step,
                reason: "must lie in [1e-8, 1e-4] s (the 3.3 kHz resonance needs at most 1e-4)",
            });
        }
        finite("solver_tolerance", self.solver_tolerance)?;
        // Below 1e-8 the kinks of sig^alpha at e = 0 and the observer's response to a jump
        // of the inputs need steps shorter than the shortest (solver_step / 16).
        if self.solver_tolerance != 0.0 && !(1e-8..=1e-3).contains(&self.solver_tolerance) {
            return Err(CoreError::InvalidParameter {
                name: "solver_tolerance",
                value: self.solver_tolerance,
                reason: "must be 0 (fixed-grid RK4) or lie in [1e-8, 1e-3]",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        Parameters::default().validate().unwrap();
    }

    #[test]
    fn bad_values_name_the_parameter() {
        type Edit = fn(&mut Parameters);
        let cases: [(&str, Edit); 15] = [
            ("plant.R_line", |p| p.plant.r_line = -0.1),
            ("plant.X_sh1", |p| p.plant.x_sh1 = 0.0),
            ("nominal.X_line", |p| p.nominal.x_line = -1.0),
            ("nominal.C_series", |p| p.nominal.c_series = f64::NAN),
            ("alpha", |p| p.alpha = 1.0),
            ("alpha", |p| p.alpha = 0.0),
            ("mu", |p| p.mu = f64::INFINITY),
            ("f_nominal", |p| p.f_nominal = 0.0),
            ("v_dc_ref", |p| p.v_dc_ref = 0.0),
            ("Vr_hat_start", |p| p.vr_hat_start = 0.0),
            ("metric_t_end", |p| p.metric_t_end = 0.1),
            ("solver_step", |p| p.solver_step = 1e-3),
            ("solver_tolerance", |p| p.solver_tolerance = 0.01),
            ("solver_tolerance", |p| p.solver_tolerance = -1e-6),
            ("solver_tolerance", |p| p.solver_tolerance = 1e-9),
        ];
        for (name, edit) in cases {
            let mut p = Parameters::default();
            edit(&mut p);
            match p.validate() {
                Err(CoreError::InvalidParameter { name: got, .. }) => assert_eq!(got, name),
                other => panic!("{name}: expected InvalidParameter, got {other:?}"),
            }
        }
    }
}
