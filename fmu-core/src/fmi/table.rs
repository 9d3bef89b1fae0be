//! The variable table of hpfc.fmu. Value reference = position in [`VARIABLES`].

use crate::{ControllerKind, ConverterModel, CoreError, Hpfc, Outputs, SolverKind};
use fmi_model::{Access, Causality, Feedthrough, Item, Variability, Variable};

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

macro_rules! output {
    ($name:literal, $unit:literal, $deps:expr, $desc:literal, |$o:ident| $value:expr) => {
        Variable {
            name: $name,
            causality: Causality::Output,
            variability: Variability::Continuous,
            description: $desc,
            access: Access::Real {
                unit: $unit,
                display_unit: None,
                get: |m| {
                    let $o = m.outputs();
                    $value
                },
                set: None,
            },
            feedthrough: $deps,
            derivative_of: None,
        }
    };
}

macro_rules! state_var {
    ($name:literal, $k:literal, $unit:literal, $desc:literal) => {
        Variable {
            name: $name,
            causality: Causality::Local,
            variability: Variability::Continuous,
            description: concat!("continuous state: ", $desc),
            access: Access::Real {
                unit: $unit,
                display_unit: None,
                get: |m| m.continuous_states()[$k],
                set: None,
            },
            feedthrough: Feedthrough::None,
            derivative_of: None,
        }
    };
}

macro_rules! derivative_var {
    ($state:literal, $k:literal, $unit:literal) => {
        Variable {
            name: concat!("der(", $state, ")"),
            causality: Causality::Local,
            variability: Variability::Continuous,
            description: concat!("time derivative of ", $state),
            access: Access::Real {
                unit: $unit,
                display_unit: None,
                get: |m| m.derivatives()[$k],
                set: None,
            },
            feedthrough: Feedthrough::None,
            derivative_of: Some($state),
        }
    };
}

/// The field of [`Outputs`] an output row reads: how a directional derivative picks it from
/// the derivatives of all outputs.
macro_rules! output_field {
    ($name:literal, $unit:literal, $deps:expr, $desc:literal, |$o:ident| $value:expr) => {
        |$o: &Outputs| -> f64 { $value }
    };
}

/// The table: the listed variables, the outputs, then each continuous state followed by its
/// derivative.
macro_rules! table {
    ([$($row:expr),* $(,)?]
     outputs [$(output!($($out:tt)*)),* $(,)?]
     states [$(($name:literal, $k:literal, $unit:literal, $dunit:literal, $desc:literal)),* $(,)?]) => {
        /// The table. Value reference = position; append new rows at the end of their group.
        pub static VARIABLES: &[Variable<Hpfc>] = &[
            $($row,)*
            $(output!($($out)*),)*
            $(state_var!($name, $k, $unit, $desc), derivative_var!($name, $k, $dunit),)*
        ];

        /// The outputs' fields, in table order.
        pub(super) static OUTPUT_FIELDS: &[fn(&Outputs) -> f64] = &[$(output_field!($($out)*)),*];
    };
}

const VS: Feedthrough = Feedthrough::Inputs(&["Vs_mag", "Vs_angle"]);
const VR: Feedthrough = Feedthrough::Inputs(&["Vr_mag", "Vr_angle"]);
const ALL: Feedthrough = Feedthrough::Inputs(&[
    "Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "P_ref", "Q_ref", "Qsh1_ref",
]);
const NONE: Feedthrough = Feedthrough::None;

table! {[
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
    // The three-level converters (MODEL.md section 10).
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
] outputs [
    // Port powers.
    output!(
        "P_r",
        "pu",
        VR,
        "active power delivered into bus r, 1.5 v_r.i",
        |o| o.p_r
    ),
    output!(
        "Q_r",
        "pu",
        VR,
        "reactive power delivered into bus r",
        |o| o.q_r
    ),
    output!(
        "P_s",
        "pu",
        VS,
        "active power the HPFC branch draws from bus s, current i_c - i_sh1",
        |o| o.p_s
    ),
    output!(
        "Q_s",
        "pu",
        VS,
        "reactive power the HPFC branch draws from bus s",
        |o| o.q_s
    ),
    // Plant states.
    output!(
        "i_d",
        "pu",
        NONE,
        "line current i (node 2 to bus r), d axis",
        |o| o.i[0]
    ),
    output!("i_q", "pu", NONE, "line current i, q axis", |o| o.i[1]),
    output!(
        "i_sh1d",
        "pu",
        NONE,
        "VSC1 current into bus s, d axis",
        |o| o.i_sh1[0]
    ),
    output!(
        "i_sh1q",
        "pu",
        NONE,
        "VSC1 current into bus s, q axis",
        |o| o.i_sh1[1]
    ),
    output!(
        "i_sh2d",
        "pu",
        NONE,
        "VSC2 current into node 2, d axis",
        |o| o.i_sh2[0]
    ),
    output!(
        "i_sh2q",
        "pu",
        NONE,
        "VSC2 current into node 2, q axis",
        |o| o.i_sh2[1]
    ),
    output!(
        "v_cd",
        "pu",
        NONE,
        "series capacitor voltage v_c = v_s - v_2, d axis",
        |o| o.v_c[0]
    ),
    output!(
        "v_cq",
        "pu",
        NONE,
        "series capacitor voltage, q axis",
        |o| o.v_c[1]
    ),
    output!("v_dc", "pu", NONE, "DC-link voltage", |o| o.v_dc),
    // Converter voltages and node voltage.
    output!("u1_d", "pu", ALL, "VSC1 terminal voltage u1, d axis", |o| o
        .u1[0]),
    output!("u1_q", "pu", ALL, "VSC1 terminal voltage u1, q axis", |o| o
        .u1[1]),
    output!("u2_d", "pu", ALL, "VSC2 terminal voltage u2, d axis", |o| o
        .u2[0]),
    output!("u2_q", "pu", ALL, "VSC2 terminal voltage u2, q axis", |o| o
        .u2[1]),
    output!("v2_d", "pu", VS, "node 2 voltage v_2, d axis", |o| o.v_2[0]),
    output!("v2_q", "pu", VS, "node 2 voltage v_2, q axis", |o| o.v_2[1]),
    // References.
    output!(
        "i_ref_d",
        "pu",
        ALL,
        "line current reference i* (Eq. 6), d axis",
        |o| o.i_ref[0]
    ),
    output!(
        "i_ref_q",
        "pu",
        ALL,
        "line current reference i*, q axis",
        |o| o.i_ref[1]
    ),
    output!(
        "i_sh1_ref_d",
        "pu",
        ALL,
        "VSC1 current reference, d axis",
        |o| o.i_sh1_ref[0]
    ),
    output!(
        "i_sh1_ref_q",
        "pu",
        ALL,
        "VSC1 current reference, q axis",
        |o| o.i_sh1_ref[1]
    ),
    output!(
        "i_sh2_ref_d",
        "pu",
        ALL,
        "VSC2 current reference, d axis",
        |o| o.i_sh2_ref[0]
    ),
    output!(
        "i_sh2_ref_q",
        "pu",
        ALL,
        "VSC2 current reference, q axis",
        |o| o.i_sh2_ref[1]
    ),
    // Observer.
    output!(
        "vr_hat_d",
        "pu",
        NONE,
        "adaptive observer estimate theta_hat of v_r, d axis (runs as a monitor in centralised mode)",
        |o| o.vr_hat[0]
    ),
    output!(
        "vr_hat_q",
        "pu",
        NONE,
        "adaptive observer estimate theta_hat of v_r, q axis",
        |o| o.vr_hat[1]
    ),
    output!(
        "vr_u_d",
        "pu",
        VR,
        "v_r^u used by the reference calculator (filtered estimate, or measured and delayed v_r), d axis",
        |o| o.vr_used[0]
    ),
    output!(
        "vr_u_q",
        "pu",
        VR,
        "v_r^u used by the reference calculator, q axis",
        |o| o.vr_used[1]
    ),
    output!(
        "vr_err_d",
        "pu",
        VR,
        "estimation error theta_hat - v_r, d axis",
        |o| o.vr_error[0]
    ),
    output!(
        "vr_err_q",
        "pu",
        VR,
        "estimation error theta_hat - v_r, q axis",
        |o| o.vr_error[1]
    ),
    output!(
        "V_lyapunov",
        "pu",
        ALL,
        "Lyapunov function V = sum of L_hat |e| over the four current channels (Eq. 15)",
        |o| o.lyapunov
    ),
    // Performance measures (Eq. 32).
    output!(
        "MISE_P",
        "pu2",
        NONE,
        "mean integral of the squared P error over [metric_t_start, metric_t_end] (accumulated so far, divided by the window length)",
        |o| o.mise_p
    ),
    output!(
        "MIAE_P",
        "pu",
        NONE,
        "mean integral of |P error| over the window",
        |o| o.miae_p
    ),
    output!(
        "MITAE_P",
        "pu.s",
        NONE,
        "mean integral of (t - t_a)|P error| over the window",
        |o| o.mitae_p
    ),
    output!(
        "MISE_Q",
        "pu2",
        NONE,
        "mean integral of the squared Q error over the window",
        |o| o.mise_q
    ),
    output!(
        "MIAE_Q",
        "pu",
        NONE,
        "mean integral of |Q error| over the window",
        |o| o.miae_q
    ),
    output!(
        "MITAE_Q",
        "pu.s",
        NONE,
        "mean integral of (t - t_a)|Q error| over the window",
        |o| o.mitae_q
    ),
    output!(
        "effort_u1_d",
        "pu2",
        NONE,
        "control effort (1/t_d) int u1_d^2 dt over the window",
        |o| o.effort[0]
    ),
    output!(
        "effort_u1_q",
        "pu2",
        NONE,
        "control effort (1/t_d) int u1_q^2 dt over the window",
        |o| o.effort[1]
    ),
    output!(
        "effort_u2_d",
        "pu2",
        NONE,
        "control effort (1/t_d) int u2_d^2 dt over the window",
        |o| o.effort[2]
    ),
    output!(
        "effort_u2_q",
        "pu2",
        NONE,
        "control effort (1/t_d) int u2_q^2 dt over the window",
        |o| o.effort[3]
    ),
    // Three-phase quantities (MODEL.md 10.4); in the average model, those of the dq vectors.
    output!("u1_a", "pu", ALL, "VSC1 leg voltage, phase a, relative to the DC neutral point (three-level: +v_C1, 0 or -v_C2)", |o| o.u1_abc[0]),
    output!("u1_b", "pu", ALL, "VSC1 leg voltage, phase b, relative to the DC neutral point", |o| o.u1_abc[1]),
    output!("u1_c", "pu", ALL, "VSC1 leg voltage, phase c, relative to the DC neutral point", |o| o.u1_abc[2]),
    output!("u2_a", "pu", ALL, "VSC2 leg voltage, phase a, relative to the DC neutral point (three-level: +v_C1, 0 or -v_C2)", |o| o.u2_abc[0]),
    output!("u2_b", "pu", ALL, "VSC2 leg voltage, phase b, relative to the DC neutral point", |o| o.u2_abc[1]),
    output!("u2_c", "pu", ALL, "VSC2 leg voltage, phase c, relative to the DC neutral point", |o| o.u2_abc[2]),
    output!("i_a", "pu", NONE, "line current, phase a (node 2 to bus r)", |o| o.i_abc[0]),
    output!("i_b", "pu", NONE, "line current, phase b", |o| o.i_abc[1]),
    output!("i_c", "pu", NONE, "line current, phase c", |o| o.i_abc[2]),
    output!("i_sh1_a", "pu", NONE, "VSC1 phase current a (into bus s)", |o| o.i_sh1_abc[0]),
    output!("i_sh1_b", "pu", NONE, "VSC1 phase current b", |o| o.i_sh1_abc[1]),
    output!("i_sh1_c", "pu", NONE, "VSC1 phase current c", |o| o.i_sh1_abc[2]),
    output!("i_sh2_a", "pu", NONE, "VSC2 phase current a (into node 2)", |o| o.i_sh2_abc[0]),
    output!("i_sh2_b", "pu", NONE, "VSC2 phase current b", |o| o.i_sh2_abc[1]),
    output!("i_sh2_c", "pu", NONE, "VSC2 phase current c", |o| o.i_sh2_abc[2]),
    output!("v_C1", "pu", NONE, "upper DC capacitor voltage (P to O); average model: v_dc", |o| o.v_c1),
    output!("v_C2", "pu", NONE, "lower DC capacitor voltage (O to N); average model: v_dc", |o| o.v_c2),
    output!("v_np", "pu", NONE, "neutral-point voltage (v_C1 - v_C2) / 2", |o| o.v_np),
    output!("P_r_inst", "pu", VR, "instantaneous active power into bus r (P_r is its carrier-period mean in the three-level model)", |o| o.p_r_inst),
    output!("Q_r_inst", "pu", VR, "instantaneous reactive power into bus r", |o| o.q_r_inst),
    output!("P_s_inst", "pu", VS, "instantaneous active power drawn from bus s", |o| o.p_s_inst),
    output!("Q_s_inst", "pu", VS, "instantaneous reactive power drawn from bus s", |o| o.q_s_inst),
] states [
    ("state.i_d", 0, "pu", "pu/s", "line current, d"),
    ("state.i_q", 1, "pu", "pu/s", "line current, q"),
    ("state.i_sh1d", 2, "pu", "pu/s", "VSC1 current, d"),
    ("state.i_sh1q", 3, "pu", "pu/s", "VSC1 current, q"),
    ("state.i_sh2d", 4, "pu", "pu/s", "VSC2 current, d"),
    ("state.i_sh2q", 5, "pu", "pu/s", "VSC2 current, q"),
    ("state.v_cd", 6, "pu", "pu/s", "capacitor voltage, d"),
    ("state.v_cq", 7, "pu", "pu/s", "capacitor voltage, q"),
    ("state.dc_energy", 8, "pu.s", "pu", "DC-link energy C_dc v_dc^2 / 2"),
    ("state.x_dc", 9, "pu.s", "pu", "DC-voltage PI integrator"),
    ("state.x_pi_sh1d", 10, "pu.s", "pu", "PI-C integrator, VSC1 d"),
    ("state.x_pi_sh1q", 11, "pu.s", "pu", "PI-C integrator, VSC1 q"),
    ("state.x_pi_sh2d", 12, "pu.s", "pu", "PI-C integrator, VSC2 d"),
    ("state.x_pi_sh2q", 13, "pu.s", "pu", "PI-C integrator, VSC2 q"),
    ("state.int_eP2", 14, "pu2.s", "pu2", "integral of e_P^2 over the metric window"),
    ("state.int_abs_eP", 15, "pu.s", "pu", "integral of |e_P|"),
    ("state.int_t_abs_eP", 16, "pu.s2", "pu.s", "integral of (t - t_a)|e_P|"),
    ("state.int_eQ2", 17, "pu2.s", "pu2", "integral of e_Q^2"),
    ("state.int_abs_eQ", 18, "pu.s", "pu", "integral of |e_Q|"),
    ("state.int_t_abs_eQ", 19, "pu.s2", "pu.s", "integral of (t - t_a)|e_Q|"),
    ("state.int_u1d2", 20, "pu2.s", "pu2", "integral of u1_d^2"),
    ("state.int_u1q2", 21, "pu2.s", "pu2", "integral of u1_q^2"),
    ("state.int_u2d2", 22, "pu2.s", "pu2", "integral of u2_d^2"),
    ("state.int_u2q2", 23, "pu2.s", "pu2", "integral of u2_q^2"),
    ("state.S_x11", 24, "1", "1/s", "observer matrix S_x, entry 11"),
    ("state.S_x21", 25, "1", "1/s", "observer matrix S_x, entry 21"),
    ("state.S_x12", 26, "1", "1/s", "observer matrix S_x, entry 12"),
    ("state.S_x22", 27, "1", "1/s", "observer matrix S_x, entry 22"),
    ("state.Lambda11", 28, "1", "1/s", "observer matrix Lambda, entry 11"),
    ("state.Lambda21", 29, "1", "1/s", "observer matrix Lambda, entry 21"),
    ("state.Lambda12", 30, "1", "1/s", "observer matrix Lambda, entry 12"),
    ("state.Lambda22", 31, "1", "1/s", "observer matrix Lambda, entry 22"),
    ("state.S_th11", 32, "1", "1/s", "observer matrix S_theta, entry 11"),
    ("state.S_th21", 33, "1", "1/s", "observer matrix S_theta, entry 21"),
    ("state.S_th12", 34, "1", "1/s", "observer matrix S_theta, entry 12"),
    ("state.S_th22", 35, "1", "1/s", "observer matrix S_theta, entry 22"),
    ("state.z_hat_d", 36, "pu", "pu/s", "observer estimate of the line current, d"),
    ("state.z_hat_q", 37, "pu", "pu/s", "observer estimate of the line current, q"),
    ("state.theta_hat_d", 38, "pu", "pu/s", "observer estimate of v_r, d"),
    ("state.theta_hat_q", 39, "pu", "pu/s", "observer estimate of v_r, q"),
    ("state.vr_u_d", 40, "pu", "pu/s", "filtered estimate v_r^u, d"),
    ("state.vr_u_q", 41, "pu", "pu/s", "filtered estimate v_r^u, q"),
]}

/// The items of the Integer parameters that choose among named options (FMI 3.0
/// Enumerations, [`fmi_model::FmuModel::items`]).
pub fn items(name: &str) -> &'static [Item] {
    match name {
        "controller" => CONTROLLER_ITEMS,
        "converter_model" => CONVERTER_MODEL_ITEMS,
        "solver" => SOLVER_ITEMS,
        _ => &[],
    }
}

/// The controller parameter's items.
const CONTROLLER_ITEMS: &[Item] = &[
    Item {
        value: ControllerKind::FiniteTime as i32,
        name: "FT-C",
        description: "finite-time controller with the tanh switching term",
    },
    Item {
        value: ControllerKind::ExponentialConvergent as i32,
        name: "ECN-C",
        description: "exponentially convergent nonlinear controller with tanh",
    },
    Item {
        value: ControllerKind::DiscontinuousFiniteTime as i32,
        name: "DFT-C",
        description: "finite-time controller with the plain sign",
    },
    Item {
        value: ControllerKind::ProportionalIntegral as i32,
        name: "PI-C",
        description: "decoupled PI current controller",
    },
];

/// The converter_model parameter's items.
const CONVERTER_MODEL_ITEMS: &[Item] = &[
    Item {
        value: ConverterModel::Average as i32,
        name: "average",
        description: "average dq model, continuous control",
    },
    Item {
        value: ConverterModel::ThreeLevel as i32,
        name: "three-level",
        description: "three-level NPC converters with carrier PWM and a sampled controller (Co-Simulation only)",
    },
];

/// The solver parameter's items.
const SOLVER_ITEMS: &[Item] = &[
    Item {
        value: SolverKind::DormandPrince as i32,
        name: "Dormand-Prince",
        description: "explicit Dormand-Prince 5(4)",
    },
    Item {
        value: SolverKind::Rosenbrock as i32,
        name: "ROS34PW2",
        description: "linearly implicit Rosenbrock-W method ROS34PW2 (default)",
    },
];
