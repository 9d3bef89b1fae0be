//! hpfc-fmi3.fmu's library driven through its FMI 3.0 C ABI by the generic tests of the FMI
//! layer (tests/common/generic.rs: call sequences, bad values and pointers, time
//! arguments, saved and serialised states, threads), the same ones tests/abi.rs runs on
//! hpfc.fmu through FMI 2.0; tests/common/fmi3.rs maps each call.

mod common;

use common::generic::{self, Probe};
use common::probes::HPFC;
use common::*;

fn setup() -> &'static Probe {
    select_fmu(hpfc_fmu::FMI3_FMU_PATH);
    &HPFC
}

generic_tests!(setup());

/// The FMI 3.0 FMU answers in FMI 3.0's version and reads its Enumerations as Int64.
#[test]
fn version_and_enumerations() {
    setup();
    let version = unsafe { std::ffi::CStr::from_ptr((api().get_version)()) };
    assert_eq!(version.to_str().unwrap(), "3.0");
    assert!(api().xml.contains("<Enumeration name=\"controller\""));
    let s = Slave::new();
    assert_eq!(s.set_integer("controller", 4), OK, "{}", s.last_message());
    assert_eq!(s.set_integer("controller", 9), DISCARD);
    assert!(
        s.last_message().contains("controller"),
        "{}",
        s.last_message()
    );
    assert_eq!(s.setup(0.0), OK);
    assert_eq!(s.enter(), OK);
    assert_eq!(s.integer("controller"), 4);
    // An Enumeration is no Int32 (the harness reads it as Int64).
    let mut i = 0;
    let vr = vr("controller");
    let int32 = common::fmi3::Fmi3::get_int32_of;
    assert_eq!(unsafe { int32(s.c, &vr, 1, &mut i, 1) }, ERROR);
    assert!(
        s.last_message().contains("Enumeration"),
        "{}",
        s.last_message()
    );
    assert!(
        s.last_message().contains("controller"),
        "{}",
        s.last_message()
    );
}
