//! The Model Exchange side of hpfc.so through its C ABI: the ME state table, the
//! continuous-state interface, and an ME integration that follows co-simulation.

mod common;

use common::*;
use std::ffi::{c_int, c_void};
use std::ptr;

me_tests!(select_fmu(hpfc_fmu::FMU_PATH));
