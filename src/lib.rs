//! # hpfc-fmu
//!
//! The workspace's root package. Its build script packages `target/fmu/hpfc.fmu` (see
//! `build.rs`); its `tests/` drive that FMU's shared library through the C ABI exactly as a
//! master would. The physics lives in `fmu-core`, the variable table in
//! `modelDescription`, the C ABI in `fmi-abi`.

/// Where `cargo build` left the FMU.
pub const FMU_PATH: &str = env!("HPFC_FMU_PATH");

pub mod master;
