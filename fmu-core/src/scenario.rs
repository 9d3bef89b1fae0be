//! The paper's scenario 1 (MODEL.md section 8) as an input schedule, shared by the tests,
//! the examples and the input CSV bundled in the FMU.

use crate::error::CoreError;
use crate::model::{Hpfc, Inputs};

/// End of scenario 1 (s).
pub const SCENARIO1_END: f64 = 0.7;

/// Times (s) at which scenario 1's inputs step.
pub const SCENARIO1_EVENTS: [f64; 3] = [0.1, 0.3, 0.5];

/// Inputs of scenario 1 in force from time `t` on (right-continuous steps).
pub fn scenario1_inputs(t: f64) -> Inputs {
    let (p_ref, q_ref) = if t < 0.1 {
        (0.8, -0.5)
    } else if t < 0.3 {
        (1.2, -0.8)
    } else {
        (1.0, 0.0)
    };
    // delta = -5 deg, then +5 deg from 0.5 s; Vr_angle = -delta.
    let vr_angle = if t < 0.5 { 5f64 } else { -5f64 }.to_radians();
    Inputs {
        p_ref,
        q_ref,
        vr_angle,
        ..Inputs::default()
    }
}

/// Runs scenario 1 with the master's step `h` (inputs applied at each communication point),
/// calling `observe` after initialisation and after every step.
pub fn run_scenario1(
    model: &mut Hpfc,
    h: f64,
    mut observe: impl FnMut(&Hpfc),
) -> Result<(), CoreError> {
    model.set_inputs(|i| *i = scenario1_inputs(0.0))?;
    model.initialize(0.0)?;
    observe(model);
    let n = (SCENARIO1_END / h).round() as usize;
    for k in 0..n {
        let t = k as f64 * h;
        model.set_inputs(|i| *i = scenario1_inputs(t + 1e-12))?;
        model.advance_to((k + 1) as f64 * h)?;
        observe(model);
    }
    Ok(())
}
