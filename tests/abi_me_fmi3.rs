//! The Model Exchange tests of the C ABI (tests/common/me.rs) on hpfc-fmi3.fmu's FMI 3.0
//! library, as tests/abi_me.rs runs them on hpfc.fmu through FMI 2.0.

mod common;

use common::*;
use std::ffi::{c_int, c_void};
use std::ptr;

me_tests!(select_fmu(hpfc_fmu::FMI3_FMU_PATH));
