//! # fmi-abi: the FMI 2.0 C ABI of hpfc.fmu
//!
//! A `cdylib` exporting the 34 fmi2* functions of co-simulation and the 10 that Model
//! Exchange adds ([`model_exchange`]). It is generic glue over
//! [`model_description::FmuModel`]: pointer and length checks, the call-sequence state
//! machine ([`state`]), logging through the master's callback only, panic containment,
//! and FMU-state snapshots with a versioned byte format ([`snapshot`]). It holds no physics
//! (that is fmu-core) and no variable list (that is model-description). There is no global
//! mutable state: every instance is independent and may be stepped from its own thread.
//!
//! Not provided, answered with fmi2Error and a log line: directional derivatives, input
//! and output derivatives, asynchronous stepping (fmi2CancelStep), event indicators (the
//! model has none). In Model Exchange, DFT-C and the communication delay are refused at
//! fmi2ExitInitializationMode with the reason.

pub mod exports;
pub mod ffi;
pub mod instance;
pub mod model_exchange;
pub mod snapshot;
pub mod state;
