//! # hpfc-fmu
//!
//! The workspace's root package. Its build script packages `target/fmu/hpfc.fmu`,
//! `target/fmu/twobus.fmu`, their FMI 3.0 versions `hpfc-fmi3.fmu` and `twobus-fmi3.fmu`,
//! and `target/fmu/scenario2.ssp` (see `build.rs`); its `tests/`
//! drive the FMUs' shared libraries through the C ABI exactly as a master would. The
//! physics lives in `fmu-core` and `twobus`, each with its variable table (`fmu_core::fmi`,
//! `twobus::table`) behind `fmi-model`'s trait, the generic C ABI in `fmi-abi`, the two
//! libraries in `fmus/`.

/// Where `cargo build` left the FMU.
pub const FMU_PATH: &str = env!("HPFC_FMU_PATH");
/// Where `cargo build` left the two-bus network FMU of scenario 2.
pub const TWOBUS_FMU_PATH: &str = env!("TWOBUS_FMU_PATH");
/// Where `cargo build` left scenario 2's system of both FMUs.
pub const SCENARIO2_SSP_PATH: &str = env!("SCENARIO2_SSP_PATH");
/// Where `cargo build` left the FMI 3.0 FMU of the HPFC.
pub const FMI3_FMU_PATH: &str = env!("HPFC_FMI3_FMU_PATH");
/// Where `cargo build` left the FMI 3.0 FMU of the two-bus network.
pub const TWOBUS_FMI3_FMU_PATH: &str = env!("TWOBUS_FMI3_FMU_PATH");

pub mod master;
