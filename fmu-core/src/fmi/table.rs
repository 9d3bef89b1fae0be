//! The variable table of hpfc.fmu. Value reference = position in [`VARIABLES`].

use crate::model::{LOOP_STATES, N_CONTINUOUS};
use crate::observer::PACKED_STATES;
use crate::{Hpfc, Outputs};
use fmi_model::{Access, Causality, Feedthrough, Variability, Variable};
use std::sync::LazyLock;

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
                get: |m: &Hpfc| {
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

macro_rules! output_field {
    ($name:literal, $unit:literal, $deps:expr, $desc:literal, |$o:ident| $value:expr) => {
        |$o: &Outputs| -> f64 { $value }
    };
}

/// The table: the listed variables, the outputs, then each continuous state followed by its
/// derivative.
macro_rules! table {
    (outputs [$(output!($($out:tt)*)),* $(,)?]) => {
        /// The parameters', inputs' and outputs' rows, in table order.
        fn leading_rows() -> Vec<Variable<Hpfc>> {
            let mut rows = super::parameters::parameter_rows();
            rows.extend([$(output!($($out)*),)*]);
            rows
        }

        /// The outputs' fields, in table order.
        pub(super) static OUTPUT_FIELDS: &[fn(&Outputs) -> f64] = &[$(output_field!($($out)*)),*];
    };
}

/// `[|m| m.$read()[0], |m| m.$read()[1], ...]` for the positions listed.
macro_rules! readers {
    ($read:ident; $($k:literal)*) => {
        [$(|m: &Hpfc| m.$read()[$k]),*]
    };
}

/// The continuous states' values and derivatives by position (the facts of each state are
/// in [`crate::model::LOOP_STATES`] and [`crate::observer::PACKED_STATES`]).
const STATE_VALUES: [fn(&Hpfc) -> f64; N_CONTINUOUS] = readers!(continuous_states;
    0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23
    24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41);
const STATE_RATES: [fn(&Hpfc) -> f64; N_CONTINUOUS] = readers!(derivatives;
    0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23
    24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41);

/// A name or description made once for the process's table.
fn made(text: String) -> &'static str {
    Box::leak(text.into_boxed_str())
}

/// The table. Value reference = position; append new rows at the end of their group. The
/// continuous states and their derivatives come last, one pair per state, named and
/// described by the states' facts.
pub static VARIABLES: LazyLock<Vec<Variable<Hpfc>>> = LazyLock::new(|| {
    let mut rows = leading_rows();
    let facts = LOOP_STATES.iter().chain(&PACKED_STATES);
    for (k, fact) in facts.enumerate() {
        let name = made(format!("state.{}", fact.name));
        rows.push(Variable {
            name,
            causality: Causality::Local,
            variability: Variability::Continuous,
            description: made(format!("continuous state: {}", fact.description)),
            access: Access::Real {
                unit: fact.unit,
                display_unit: None,
                get: STATE_VALUES[k],
                set: None,
            },
            feedthrough: Feedthrough::None,
            derivative_of: None,
        });
        rows.push(Variable {
            name: made(format!("der({name})")),
            causality: Causality::Local,
            variability: Variability::Continuous,
            description: made(format!("time derivative of {name}")),
            access: Access::Real {
                unit: fact.rate_unit,
                display_unit: None,
                get: STATE_RATES[k],
                set: None,
            },
            feedthrough: Feedthrough::None,
            derivative_of: Some(name),
        });
    }
    rows
});

const VS: Feedthrough = Feedthrough::Inputs(&["Vs_mag", "Vs_angle"]);
const VR: Feedthrough = Feedthrough::Inputs(&["Vr_mag", "Vr_angle"]);
const ALL: Feedthrough = Feedthrough::Inputs(&[
    "Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "P_ref", "Q_ref", "Qsh1_ref",
]);
const NONE: Feedthrough = Feedthrough::None;

table! {outputs [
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
    // Three-phase quantities (docs/model.md section 2.2); in the average model, those of the dq vectors.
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
    // Losses and the zero sequence (docs/model.md 2.3); in the average model 0, 1 and 0.
    output!("P_loss1", "pu", NONE, "VSC1 losses, conduction and switching (carrier-period mean)", |o| o.p_loss[0]),
    output!("P_loss2", "pu", NONE, "VSC2 losses, conduction and switching (carrier-period mean)", |o| o.p_loss[1]),
    output!("efficiency", "1", NONE, "active power the converters deliver at their AC terminals over what they draw there (carrier-period means; 1 while neither draws any)", |o| o.efficiency),
    output!("i_0", "pu", NONE, "zero-sequence current VSC1 - series capacitor - VSC2 (transformers = false; else 0)", |o| o.i_0),
]}
