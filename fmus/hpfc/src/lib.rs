//! # hpfc: the shared library of hpfc.fmu
//!
//! The 44 fmi2* and 75 fmi3* symbols of [`fmi_abi`] for [`fmu_core::Hpfc`] (its variable table is
//! `fmu_core::fmi`). The FMI layer is re-exported under its usual module names
//! for in-process callers (the fuzz targets).

// The exported functions are the unsafe extern "C" functions of fmi_abi::export_fmi2!.
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(clippy::undocumented_unsafe_blocks)]

pub use fmi_abi::{ffi, fmi3, instance, model_exchange, snapshot, state};

/// The exported functions of this library.
pub mod exports {
    /// The model this library exports: the only line that names it.
    pub type Model = fmu_core::Hpfc;
    fmi_abi::export_fmi2!(Model);
    fmi_abi::export_fmi3!(Model);
}
