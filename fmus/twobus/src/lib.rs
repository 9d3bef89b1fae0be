//! # twobus_fmu: the shared library of twobus.fmu
//!
//! The 44 fmi2* symbols of [`fmi_abi`] for [`twobus::TwoBus`].

// The exported functions are the unsafe extern "C" functions of fmi_abi::export_fmi2!.
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(clippy::undocumented_unsafe_blocks)]

/// The exported functions of this library.
pub mod exports {
    /// The model this library exports: the only line that names it.
    pub type Model = twobus::TwoBus;
    fmi_abi::export_fmi2!(Model);
    fmi_abi::export_fmi3!(Model);
}
