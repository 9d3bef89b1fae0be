//! hpfc.fmu's parameters and inputs: the first rows of its variable table ([`super::table`]),
//! each with its FMI name, unit, description and accessor.

use crate::{ControllerKind, ConverterModel, CoreError, Hpfc, SolverKind};
use fmi_model::{Access, Causality, Feedthrough, Variability, Variable};

const NONE: Feedthrough = Feedthrough::None;

macro_rules! param {
    ($name:literal, $var:ident, $unit:literal, $desc:literal, $($field:tt).+) => {
        Variable {
            name: $name,
            causality: Causality::Parameter,
            variability: Variability::$var,
            description: $desc,
            access: Access::Real {
                unit: $unit,
                display_unit: None,
                get: |m| m.params().$($field).+,
                set: Some(|m, v| m.set_params(|p| p.$($field).+ = v)),
            },
            feedthrough: Feedthrough::None,
            derivative_of: None,
        }
    };
}

macro_rules! input {
    ($name:literal, $unit:literal, $display:expr, $desc:literal, $field:ident) => {
        Variable {
            name: $name,
            causality: Causality::Input,
            variability: Variability::Continuous,
            description: $desc,
            access: Access::Real {
                unit: $unit,
                display_unit: $display,
                get: |m| m.inputs().$field,
                set: Some(|m, v| m.set_inputs(|i| i.$field = v)),
            },
            feedthrough: Feedthrough::None,
            derivative_of: None,
        }
    };
}

/// The parameters' and inputs' rows, in table order.
pub(super) fn parameter_rows() -> Vec<Variable<Hpfc>> {
    vec![
        // Plant (Table 1, +10 % column by default).
        param!(
            "plant.R_sh1",
            Fixed,
            "pu",
            "plant: VSC1 coupling resistance",
            plant.r_sh1
        ),
        param!(
            "plant.X_sh1",
            Fixed,
            "pu",
            "plant: VSC1 coupling reactance at f_nominal",
            plant.x_sh1
        ),
        param!(
            "plant.R_sh2",
            Fixed,
            "pu",
            "plant: VSC2 coupling resistance",
            plant.r_sh2
        ),
        param!(
            "plant.X_sh2",
            Fixed,
            "pu",
            "plant: VSC2 coupling reactance at f_nominal",
            plant.x_sh2
        ),
        param!(
            "plant.R_line",
            Fixed,
            "pu",
            "plant: line resistance (node 2 to bus r)",
            plant.r_line
        ),
        param!(
            "plant.X_line",
            Fixed,
            "pu",
            "plant: line reactance at f_nominal",
            plant.x_line
        ),
        param!(
            "plant.X_dc",
            Fixed,
            "pu",
            "plant: DC-link capacitor as 1/(w C_dc)",
            plant.x_dc
        ),
        param!(
            "plant.C_series",
            Fixed,
            "pu.s",
            "plant: series capacitance C in C dv_c/dt = i_c - w C j v_c",
            plant.c_series
        ),
        // Controller and observer model (Table 1, nominal column).
        param!(
            "nominal.R_sh1",
            Fixed,
            "pu",
            "controller model: VSC1 coupling resistance",
            nominal.r_sh1
        ),
        param!(
            "nominal.X_sh1",
            Fixed,
            "pu",
            "controller model: VSC1 coupling reactance",
            nominal.x_sh1
        ),
        param!(
            "nominal.R_sh2",
            Fixed,
            "pu",
            "controller model: VSC2 coupling resistance",
            nominal.r_sh2
        ),
        param!(
            "nominal.X_sh2",
            Fixed,
            "pu",
            "controller model: VSC2 coupling reactance",
            nominal.x_sh2
        ),
        param!(
            "nominal.R_line",
            Fixed,
            "pu",
            "controller and observer model: line resistance",
            nominal.r_line
        ),
        param!(
            "nominal.X_line",
            Fixed,
            "pu",
            "controller and observer model: line reactance",
            nominal.x_line
        ),
        param!(
            "nominal.X_dc",
            Fixed,
            "pu",
            "controller model: DC-link capacitor as 1/(w C_dc)",
            nominal.x_dc
        ),
        param!(
            "nominal.C_series",
            Fixed,
            "pu.s",
            "controller model: series capacitance, used by the capacitor-current estimate",
            nominal.c_series
        ),
        param!(
            "f_nominal",
            Fixed,
            "Hz",
            "nominal frequency f0; w = 2 pi f0 is the dq frame speed",
            f_nominal
        ),
        Variable {
            name: "controller",
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            description: "current controller: 1 FT-C (finite-time, tanh), 2 ECN-C (exponentially convergent, tanh), 3 DFT-C (finite-time, plain sign), 4 PI-C",
            access: Access::Integer {
                get: |m| m.params().controller as i32,
                set: Some(|m, v| match ControllerKind::from_code(v) {
                    Some(kind) => m.set_params(|p| p.controller = kind),
                    None => Err(CoreError::InvalidParameter {
                        name: "controller",
                        value: v as f64,
                        reason: "must be 1 (FT-C), 2 (ECN-C), 3 (DFT-C) or 4 (PI-C)",
                    }),
                }),
                min: 1,
                max: 4,
            },
            feedthrough: NONE,
            derivative_of: None,
        },
        Variable {
            name: "observer",
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            description: "true: decentralised, v_r estimated by the adaptive observer; false: centralised, v_r measured (optionally delayed by comm_delay)",
            access: Access::Boolean {
                get: |m| m.params().observer,
                set: Some(|m, v| m.set_params(|p| p.observer = v)),
            },
            feedthrough: NONE,
            derivative_of: None,
        },
        param!(
            "comm_delay",
            Fixed,
            "s",
            "centralised mode: communication delay tau_c of the measured v_r",
            comm_delay
        ),
        // Current controllers (Table 2).
        param!(
            "mu",
            Tunable,
            "pu",
            "linear error gain mu of FT-C, ECN-C, DFT-C",
            mu
        ),
        param!(
            "rho",
            Tunable,
            "1",
            "switching gain rho (times g_m) of FT-C, ECN-C, DFT-C",
            rho
        ),
        param!(
            "beta",
            Tunable,
            "pu",
            "finite-time gain beta of FT-C and DFT-C",
            beta
        ),
        param!(
            "alpha",
            Tunable,
            "1",
            "finite-time exponent alpha of FT-C and DFT-C, in (0, 1)",
            alpha
        ),
        param!(
            "eps",
            Tunable,
            "1",
            "tanh slope eps of the chattering-free switching term (per pu current)",
            eps
        ),
        param!(
            "g_m",
            Tunable,
            "pu",
            "disturbance bound g_m of the switching term",
            g_m
        ),
        param!("Kp1", Tunable, "pu", "PI-C proportional gain of VSC1", kp1),
        param!("Ki1", Tunable, "pu/s", "PI-C integral gain of VSC1", ki1),
        param!("Kp2", Tunable, "pu", "PI-C proportional gain of VSC2", kp2),
        param!("Ki2", Tunable, "pu/s", "PI-C integral gain of VSC2", ki2),
        param!(
            "u_max",
            Tunable,
            "pu",
            "converter voltage limit on |u| of each VSC; 0 = no limit",
            u_max
        ),
        param!(
            "i_max",
            Tunable,
            "pu",
            "converter current limit on |i*| of each VSC (VSC1 keeps its d part first, VSC2 is scaled); 0 = no limit",
            i_max
        ),
        param!(
            "v_dc_min",
            Tunable,
            "pu",
            "DC-link support: below v_dc_min + 0.2 v_dc_ref the line-current reference shrinks in proportion, to zero at v_dc_min; 0 = off",
            v_dc_min
        ),
        param!(
            "v_chopper",
            Tunable,
            "pu",
            "DC chopper threshold: above it a braking resistor takes 20 (v_dc - v_chopper) v_dc pu from the link; 0 = none",
            v_chopper
        ),
        // The three-level converters (docs/model.md section 2.2).
        Variable {
            name: "converter_model",
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            description: "converter model: 1 average (dq, continuous control), 2 three-level NPC converters with carrier PWM and a sampled controller (Co-Simulation only)",
            access: Access::Integer {
                get: |m| m.params().converter_model as i32,
                set: Some(|m, v| match ConverterModel::from_code(v) {
                    Some(kind) => m.set_params(|p| p.converter_model = kind),
                    None => Err(CoreError::InvalidParameter {
                        name: "converter_model",
                        value: v as f64,
                        reason: "must be 1 (average) or 2 (three-level NPC with PWM)",
                    }),
                }),
                min: 1,
                max: 2,
            },
            feedthrough: NONE,
            derivative_of: None,
        },
        param!(
            "f_carrier",
            Fixed,
            "Hz",
            "PWM carrier frequency of the three-level converters; the controller samples at its peaks and valleys",
            f_carrier
        ),
        param!(
            "k_np",
            Tunable,
            "1",
            "neutral-point balancing gain of the three-level modulator (zero-sequence pu per pu of v_np); 0 = off",
            k_np
        ),
        // Reference calculator (section 4).
        param!(
            "Kp_dc",
            Tunable,
            "1",
            "DC-voltage PI proportional gain (VSC1)",
            kp_dc
        ),
        param!(
            "Ki_dc",
            Tunable,
            "1/s",
            "DC-voltage PI integral gain (VSC1)",
            ki_dc
        ),
        param!(
            "v_dc_ref",
            Tunable,
            "pu",
            "DC-link voltage reference v_dc*",
            v_dc_ref
        ),
        param!(
            "k_ad",
            Tunable,
            "1",
            "active damping gain of the VSC2 reference",
            k_ad
        ),
        // Observer (Table 3).
        param!(
            "tau_f",
            Fixed,
            "s",
            "time constant of the low-pass filter on the observer estimate; 0 = no filter",
            tau_f
        ),
        param!(
            "rho_x",
            Fixed,
            "1/s",
            "observer forgetting factor rho_x",
            rho_x
        ),
        param!(
            "rho_th",
            Fixed,
            "1/s",
            "observer forgetting factor rho_theta",
            rho_th
        ),
        param!("m_obs", Fixed, "1", "observer gain m", m_obs),
        param!(
            "Vr_hat_start",
            Fixed,
            "pu",
            "observer start estimate theta_hat(0) = (Vr_hat_start, 0)",
            vr_hat_start
        ),
        // Measures and solver.
        param!(
            "metric_t_start",
            Fixed,
            "s",
            "start t_a of the window of the performance measures",
            metric_t_start
        ),
        param!(
            "metric_t_end",
            Fixed,
            "s",
            "end t_b of the window of the performance measures",
            metric_t_end
        ),
        param!(
            "solver_step",
            Fixed,
            "s",
            "solver base step: the fixed-grid RK4 step, DFT-C's sampling period, and the unit of the error-controlled steps solver_step 2^k (k = -4 ... 6)",
            solver_step
        ),
        param!(
            "solver_tolerance",
            Fixed,
            "1",
            "local error tolerance of the error-controlled solver (see solver), relative to each state's scale (1e-8 to 1e-3); 0 selects classical RK4 on the fixed grid solver_step (DFT-C and a communication delay always use that grid)",
            solver_tolerance
        ),
        Variable {
            name: "solver",
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            description: "error-controlled integrator of the average model in Co-Simulation: 1 explicit Dormand-Prince 5(4), 2 (default) the linearly implicit Rosenbrock-W method ROS34PW2, with Dormand-Prince through the transients after input changes (L-stable; its steps may pass communication points while the inputs are unchanged)",
            access: Access::Integer {
                get: |m| m.params().solver as i32,
                set: Some(|m, v| match SolverKind::from_code(v) {
                    Some(kind) => m.set_params(|p| p.solver = kind),
                    None => Err(CoreError::InvalidParameter {
                        name: "solver",
                        value: v as f64,
                        reason: "must be 1 (Dormand-Prince) or 2 (Rosenbrock)",
                    }),
                }),
                min: 1,
                max: 2,
            },
            feedthrough: NONE,
            derivative_of: None,
        },
        // Coupling transformers and the three-level converters' devices (docs/model.md 2.3).
        param!(
            "R_t1",
            Fixed,
            "pu",
            "VSC1 coupling transformer: leakage resistance added to R_sh1 (plant and controllers); 0: the paper's R_sh1 is all of it",
            r_t1
        ),
        param!(
            "X_t1",
            Fixed,
            "pu",
            "VSC1 coupling transformer: leakage reactance added to X_sh1 (plant and controllers); 0: the paper's X_sh1 is all of it",
            x_t1
        ),
        param!(
            "n_t1",
            Fixed,
            "1",
            "VSC1 coupling transformer: turns ratio, converter side to grid side (the voltage limit u_max and the modulator are on the converter side)",
            n_t1
        ),
        param!(
            "R_t2",
            Fixed,
            "pu",
            "VSC2 coupling transformer: leakage resistance added to R_sh2 (plant and controllers)",
            r_t2
        ),
        param!(
            "X_t2",
            Fixed,
            "pu",
            "VSC2 coupling transformer: leakage reactance added to X_sh2 (plant and controllers)",
            x_t2
        ),
        param!(
            "n_t2",
            Fixed,
            "1",
            "VSC2 coupling transformer: turns ratio, converter side to grid side",
            n_t2
        ),
        Variable {
            name: "transformers",
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            description: "three-level model: the coupling transformers' windings break the zero-sequence path through the shared DC link (true, as a delta or ungrounded winding does); false: no such transformers, and a common-mode current i_0 circulates VSC1 - series capacitor - VSC2",
            access: Access::Boolean {
                get: |m| m.params().transformers,
                set: Some(|m, v| m.set_params(|p| p.transformers = v)),
            },
            feedthrough: NONE,
            derivative_of: None,
        },
        Variable {
            name: "computation_delay",
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            description: "three-level model: the sampled controller's command applies one sample after it was sampled, as a digital controller's does (true); false applies it at once",
            access: Access::Boolean {
                get: |m| m.params().computation_delay,
                set: Some(|m, v| m.set_params(|p| p.computation_delay = v)),
            },
            feedthrough: NONE,
            derivative_of: None,
        },
        param!(
            "t_dead",
            Fixed,
            "s",
            "three-level model: dead time of a leg's commutation (at most 2.5 us, a tenth of the sampling period at the highest carrier); 0: none",
            t_dead
        ),
        param!(
            "v_on",
            Fixed,
            "pu",
            "three-level model: on-state voltage of one device (two conduct in every state of a leg); 0: ideal",
            v_on
        ),
        param!(
            "e_sw",
            Fixed,
            "pu.s",
            "three-level model: energy of one commutation per pu of voltage step and of current, taken from the DC half it switches across; 0: ideal",
            e_sw
        ),
        // Inputs.
        input!(
            "Vs_mag",
            "pu",
            None,
            "sending-bus voltage magnitude |v_s|",
            vs_mag
        ),
        input!(
            "Vs_angle",
            "rad",
            Some("deg"),
            "sending-bus voltage angle (the dq frame's reference; 0 in the paper)",
            vs_angle
        ),
        input!(
            "Vr_mag",
            "pu",
            None,
            "receiving-bus voltage magnitude |v_r|",
            vr_mag
        ),
        input!(
            "Vr_angle",
            "rad",
            Some("deg"),
            "receiving-bus voltage angle (-delta in the paper)",
            vr_angle
        ),
        input!(
            "P_ref",
            "pu",
            None,
            "active power reference P* at bus r",
            p_ref
        ),
        input!(
            "Q_ref",
            "pu",
            None,
            "reactive power reference Q* at bus r",
            q_ref
        ),
        input!(
            "Qsh1_ref",
            "pu",
            None,
            "reactive power that VSC1 delivers into bus s",
            qsh1_ref
        ),
    ]
}
