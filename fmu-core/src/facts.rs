//! What is known of a state besides its value: one row per state, written once, from which
//! the error control, the divergence guard, the Model Exchange nominals, the error messages
//! and the FMU's variable table are derived.

/// How the error control weighs a state's local error estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ErrorScale {
    /// Relative to `max(|y0|, |y1|, 1)` over the step.
    Magnitude,
    /// Relative to the DC-link energy at v_dc* (the state is an energy near it).
    DcEnergyAtReference,
    /// Relative to a fixed scale (an integrator whose effect is its gain times its error).
    Fixed(f64),
    /// Not weighed: a quadrature that feeds back into nothing, or a state integrated by a
    /// method without error control.
    Unweighed,
}

/// The facts of one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateFact {
    /// Short name (the FMU variable is `state.<name>`).
    pub name: &'static str,
    pub unit: &'static str,
    /// Unit of its time derivative.
    pub rate_unit: &'static str,
    pub description: &'static str,
    pub scale: ErrorScale,
    /// Its nominal magnitude (fmi2GetNominalsOfContinuousStates).
    pub nominal: f64,
    /// A magnitude beyond this means the closed loop has gone unstable; `None`: any finite
    /// value is plausible.
    pub bound: Option<f64>,
}

impl StateFact {
    /// Whether `v` passes the divergence guard: finite, and within the bound if there is one.
    pub fn plausible(&self, v: f64) -> bool {
        v.is_finite() && self.bound.is_none_or(|b| v.abs() <= b)
    }
}

/// The names of a table's states, in order.
pub const fn names<const N: usize>(facts: &[StateFact; N]) -> [&'static str; N] {
    let mut out = [""; N];
    let mut k = 0;
    while k < N {
        out[k] = facts[k].name;
        k += 1;
    }
    out
}
