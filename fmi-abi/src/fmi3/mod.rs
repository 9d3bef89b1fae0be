//! # The FMI 3.0 surface of the layer
//!
//! FMI 3.0 Co-Simulation and Model Exchange for any [`fmi_model::FmuModel`], on the
//! same core as FMI 2.0: the same [`crate::instance::Instance`] (variable lookups, the
//! domains a set is checked against, the fixed-parameter rule, the time checks of a step),
//! the same call-sequence table ([`crate::state`], whose rows FMI 3.0's functions map onto),
//! the same pointer checks and panic containment ([`crate::exports`]) and the same FMU-state
//! snapshots ([`crate::snapshot`]). What differs is only the C surface ([`ffi`],
//! [`exports`], [`crate::export_fmi3!`]): typed getters and setters with a value count,
//! Enumerations read and written as Int64, C `bool` Booleans, fmi3DoStep's four results,
//! fmi3UpdateDiscreteStates' six, the adjoint derivative (the transpose of the same exact
//! Jacobian), and the instantiation token in place of the GUID. An instance is made
//! through one standard and answers in its names.
//!
//! Not declared, and answered with fmi3Error and a log line saying so: Scheduled
//! Execution, clocks and their intervals and shifts, Configuration Mode (this FMU has no
//! structural parameters), event mode in Co-Simulation, intermediate updates, per-element
//! dependencies (the ModelStructure lists them), output derivatives, and the types this
//! FMU has no variable of (Float32, the 8/16/64-bit and unsigned integers, String, Binary:
//! a call naming one of their value references is an error, an empty call is fmi3OK).

mod export_macro;
pub mod exports;
pub mod ffi;
