//! Typed errors of the simulation core; the FMI layer turns them into a logged status.

use std::fmt;

/// Everything that can go wrong inside the model, with the name and value a user needs
/// to act on it.
#[derive(Debug, Clone, PartialEq)]
pub enum CoreError {
    /// A parameter value outside its domain (checked on every set and before initialisation).
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// An input value that cannot be used (non-finite, or a zero voltage where one divides by it).
    InvalidInput {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The parameter cannot be changed in the current phase (fixed after initialisation).
    NotTunable { name: &'static str },
    /// The t = 0 operating point of MODEL.md section 8 does not exist for these values.
    NoSteadyState { reason: String },
    /// A state became non-finite or left the physically meaningful range.
    Diverged {
        variable: &'static str,
        value: f64,
        time: f64,
    },
    /// The DC-link voltage reached zero: the converters can no longer be modelled.
    DcLinkCollapsed { energy: f64, time: f64 },
    /// The requested end time lies before the current time.
    TimeReversal { now: f64, requested: f64 },
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CoreError::InvalidParameter {
                name,
                value,
                reason,
            } => {
                write!(f, "parameter {name} = {value:e} rejected: {reason}")
            }
            CoreError::InvalidInput {
                name,
                value,
                reason,
            } => {
                write!(f, "input {name} = {value:e} rejected: {reason}")
            }
            CoreError::NotTunable { name } => write!(
                f,
                "parameter {name} is fixed after initialisation; set it before fmi2ExitInitializationMode or reset the instance"
            ),
            CoreError::NoSteadyState { reason } => {
                write!(
                    f,
                    "no steady operating point for the t = 0 inputs: {reason}"
                )
            }
            CoreError::Diverged {
                variable,
                value,
                time,
            } => write!(
                f,
                "simulation diverged at t = {time:.9} s: {variable} = {value:e} (closed loop unstable for these parameters?)"
            ),
            CoreError::DcLinkCollapsed { energy, time } => write!(
                f,
                "DC-link voltage collapsed (v_dc <= 0, stored energy {energy:e} pu s) at t = {time:.9} s"
            ),
            CoreError::TimeReversal { now, requested } => write!(
                f,
                "cannot integrate backwards from t = {now} s to t = {requested} s"
            ),
        }
    }
}

impl std::error::Error for CoreError {}
