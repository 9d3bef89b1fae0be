//! The FMI 2.0 co-simulation call-sequence rules (FMI 2.0.x section 4.2.4) as data: one
//! bit mask of allowed states per function, checked in one place.

use serde::{Deserialize, Serialize};

/// The states of the co-simulation state machine. `StepInProgress` and `StepCanceled` are
/// unreachable here (fmi2DoStep is synchronous) but kept so the masks read like the standard.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FmiState {
    Instantiated = 1 << 1,
    InitializationMode = 1 << 2,
    /// Model Exchange only.
    EventMode = 1 << 10,
    /// Model Exchange only.
    ContinuousTimeMode = 1 << 11,
    StepComplete = 1 << 3,
    StepInProgress = 1 << 4,
    StepFailed = 1 << 5,
    StepCanceled = 1 << 6,
    Terminated = 1 << 7,
    Error = 1 << 8,
    Fatal = 1 << 9,
}

impl FmiState {
    pub fn name(self) -> &'static str {
        match self {
            FmiState::Instantiated => "Instantiated",
            FmiState::InitializationMode => "InitializationMode",
            FmiState::EventMode => "EventMode",
            FmiState::ContinuousTimeMode => "ContinuousTimeMode",
            FmiState::StepComplete => "StepComplete",
            FmiState::StepInProgress => "StepInProgress",
            FmiState::StepFailed => "StepFailed",
            FmiState::StepCanceled => "StepCanceled",
            FmiState::Terminated => "Terminated",
            FmiState::Error => "Error",
            FmiState::Fatal => "Fatal",
        }
    }
}

/// Every FMI function that takes an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Call {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
    EnterEventMode,
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetEventIndicators,
    GetContinuousStates,
    GetDerivatives,
    GetNominalsOfContinuousStates,
}

use FmiState::*;

const fn mask(states: &[FmiState]) -> u32 {
    let mut m = 0;
    let mut k = 0;
    while k < states.len() {
        m |= states[k] as u32;
        k += 1;
    }
    m
}

/// Model Exchange's two running modes.
const ME_RUNNING: u32 = mask(&[EventMode, ContinuousTimeMode]);
const LIVE: u32 = mask(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
]) | ME_RUNNING;
const READABLE: u32 = mask(&[
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
]) | ME_RUNNING;
const SETTABLE: u32 = mask(&[Instantiated, InitializationMode, StepComplete]);

impl Call {
    /// fmi2 function name, for log lines.
    pub fn name(self) -> &'static str {
        match self {
            Call::SetDebugLogging => "fmi2SetDebugLogging",
            Call::FreeInstance => "fmi2FreeInstance",
            Call::SetupExperiment => "fmi2SetupExperiment",
            Call::EnterInitializationMode => "fmi2EnterInitializationMode",
            Call::ExitInitializationMode => "fmi2ExitInitializationMode",
            Call::Terminate => "fmi2Terminate",
            Call::Reset => "fmi2Reset",
            Call::GetReal => "fmi2GetReal",
            Call::GetInteger => "fmi2GetInteger",
            Call::GetBoolean => "fmi2GetBoolean",
            Call::GetString => "fmi2GetString",
            Call::SetReal => "fmi2SetReal",
            Call::SetInteger => "fmi2SetInteger",
            Call::SetBoolean => "fmi2SetBoolean",
            Call::SetString => "fmi2SetString",
            Call::GetFMUstate => "fmi2GetFMUstate",
            Call::SetFMUstate => "fmi2SetFMUstate",
            Call::FreeFMUstate => "fmi2FreeFMUstate",
            Call::SerializedFMUstateSize => "fmi2SerializedFMUstateSize",
            Call::SerializeFMUstate => "fmi2SerializeFMUstate",
            Call::DeSerializeFMUstate => "fmi2DeSerializeFMUstate",
            Call::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Call::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Call::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Call::DoStep => "fmi2DoStep",
            Call::CancelStep => "fmi2CancelStep",
            Call::GetStatus => "fmi2GetStatus",
            Call::GetRealStatus => "fmi2GetRealStatus",
            Call::GetIntegerStatus => "fmi2GetIntegerStatus",
            Call::GetBooleanStatus => "fmi2GetBooleanStatus",
            Call::GetStringStatus => "fmi2GetStringStatus",
            Call::EnterEventMode => "fmi2EnterEventMode",
            Call::NewDiscreteStates => "fmi2NewDiscreteStates",
            Call::EnterContinuousTimeMode => "fmi2EnterContinuousTimeMode",
            Call::CompletedIntegratorStep => "fmi2CompletedIntegratorStep",
            Call::SetTime => "fmi2SetTime",
            Call::SetContinuousStates => "fmi2SetContinuousStates",
            Call::GetEventIndicators => "fmi2GetEventIndicators",
            Call::GetContinuousStates => "fmi2GetContinuousStates",
            Call::GetDerivatives => "fmi2GetDerivatives",
            Call::GetNominalsOfContinuousStates => "fmi2GetNominalsOfContinuousStates",
        }
    }

    /// The states in which the standard allows the call.
    pub fn allowed(self) -> u32 {
        match self {
            Call::SetDebugLogging => LIVE | StepInProgress as u32,
            // Freeing is always honoured, even after a fatal error: the master's memory
            // must be released whatever happened.
            Call::FreeInstance => LIVE | Fatal as u32,
            Call::SetupExperiment | Call::EnterInitializationMode => Instantiated as u32,
            Call::ExitInitializationMode => InitializationMode as u32,
            Call::Terminate => mask(&[StepComplete, StepFailed]) | ME_RUNNING,
            Call::Reset => LIVE,
            Call::GetReal | Call::GetInteger | Call::GetBoolean | Call::GetString => READABLE,
            Call::SetReal => SETTABLE | ME_RUNNING,
            Call::SetInteger | Call::SetBoolean | Call::SetString => SETTABLE | EventMode as u32,
            Call::GetFMUstate
            | Call::SetFMUstate
            | Call::FreeFMUstate
            | Call::SerializedFMUstateSize
            | Call::SerializeFMUstate
            | Call::DeSerializeFMUstate => LIVE,
            Call::GetDirectionalDerivative => READABLE,
            Call::SetRealInputDerivatives => SETTABLE,
            Call::GetRealOutputDerivatives => {
                mask(&[StepComplete, StepFailed, StepCanceled, Terminated, Error])
            }
            Call::DoStep => StepComplete as u32,
            Call::CancelStep => StepInProgress as u32,
            Call::GetStatus
            | Call::GetRealStatus
            | Call::GetIntegerStatus
            | Call::GetBooleanStatus
            | Call::GetStringStatus => {
                mask(&[StepComplete, StepInProgress, StepFailed, Terminated])
            }
            Call::EnterEventMode | Call::SetTime => ME_RUNNING,
            Call::NewDiscreteStates | Call::EnterContinuousTimeMode => EventMode as u32,
            Call::CompletedIntegratorStep | Call::SetContinuousStates => ContinuousTimeMode as u32,
            Call::GetEventIndicators | Call::GetContinuousStates => mask(&[
                InitializationMode,
                EventMode,
                ContinuousTimeMode,
                Terminated,
                Error,
            ]),
            Call::GetDerivatives => mask(&[EventMode, ContinuousTimeMode, Terminated, Error]),
            Call::GetNominalsOfContinuousStates => mask(&[
                Instantiated,
                EventMode,
                ContinuousTimeMode,
                Terminated,
                Error,
            ]),
        }
    }

    pub fn is_allowed_in(self, state: FmiState) -> bool {
        self.allowed() & state as u32 != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The co-simulation state table of FMI 2.0.x section 4.2.4, written out from the
    /// standard, cell by cell: columns Instantiated, InitializationMode, StepComplete,
    /// StepInProgress, StepFailed, StepCanceled, Terminated, Error, Fatal. One deliberate
    /// difference: fmi2FreeInstance is also honoured after fmi2Fatal, so that the master's
    /// memory is always released.
    #[test]
    fn every_cell_of_the_co_simulation_table() {
        const STATES: [FmiState; 9] = [
            Instantiated,
            InitializationMode,
            StepComplete,
            StepInProgress,
            StepFailed,
            StepCanceled,
            Terminated,
            Error,
            Fatal,
        ];
        let table: [(Call, &str); 31] = [
            (Call::SetDebugLogging, "xxxxxxxx."),
            (Call::FreeInstance, "xxx.xxxxx"),
            (Call::SetupExperiment, "x........"),
            (Call::EnterInitializationMode, "x........"),
            (Call::ExitInitializationMode, ".x......."),
            (Call::Terminate, "..x.x...."),
            (Call::Reset, "xxx.xxxx."),
            (Call::GetReal, ".xx.xxxx."),
            (Call::GetInteger, ".xx.xxxx."),
            (Call::GetBoolean, ".xx.xxxx."),
            (Call::GetString, ".xx.xxxx."),
            (Call::SetReal, "xxx......"),
            (Call::SetInteger, "xxx......"),
            (Call::SetBoolean, "xxx......"),
            (Call::SetString, "xxx......"),
            (Call::GetFMUstate, "xxx.xxxx."),
            (Call::SetFMUstate, "xxx.xxxx."),
            (Call::FreeFMUstate, "xxx.xxxx."),
            (Call::SerializedFMUstateSize, "xxx.xxxx."),
            (Call::SerializeFMUstate, "xxx.xxxx."),
            (Call::DeSerializeFMUstate, "xxx.xxxx."),
            (Call::GetDirectionalDerivative, ".xx.xxxx."),
            (Call::SetRealInputDerivatives, "xxx......"),
            (Call::GetRealOutputDerivatives, "..x.xxxx."),
            (Call::DoStep, "..x......"),
            (Call::CancelStep, "...x....."),
            (Call::GetStatus, "..xxx.x.."),
            (Call::GetRealStatus, "..xxx.x.."),
            (Call::GetIntegerStatus, "..xxx.x.."),
            (Call::GetBooleanStatus, "..xxx.x.."),
            (Call::GetStringStatus, "..xxx.x.."),
        ];
        for (call, row) in table {
            for (state, cell) in STATES.iter().zip(row.chars()) {
                assert_eq!(
                    call.is_allowed_in(*state),
                    cell == 'x',
                    "{} in {}",
                    call.name(),
                    state.name()
                );
            }
        }
    }

    #[test]
    fn masks_follow_the_standard_table() {
        assert!(Call::DoStep.is_allowed_in(StepComplete));
        assert!(!Call::DoStep.is_allowed_in(InitializationMode));
        assert!(!Call::GetReal.is_allowed_in(Instantiated));
        assert!(Call::GetReal.is_allowed_in(Error));
        assert!(!Call::SetReal.is_allowed_in(Terminated));
        assert!(!Call::Terminate.is_allowed_in(Terminated));
        assert!(Call::Reset.is_allowed_in(Error));
        assert!(!Call::Reset.is_allowed_in(Fatal));
        assert!(Call::FreeInstance.is_allowed_in(Fatal));
        assert!(!Call::CancelStep.is_allowed_in(StepComplete));
        assert!(Call::SetContinuousStates.is_allowed_in(ContinuousTimeMode));
        assert!(!Call::SetContinuousStates.is_allowed_in(EventMode));
        assert!(!Call::DoStep.is_allowed_in(ContinuousTimeMode));
        assert!(!Call::SetInteger.is_allowed_in(ContinuousTimeMode));
    }
}
