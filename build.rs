//! Packages the FMUs of this workspace and the system of scenario 2 into `target/fmu/`:
//! builds each FMU's thin cdylib crate and the packager (`packaging/`, release) with one
//! nested cargo into their own target directory - one compilation of the physics serves
//! the libraries and the packager, and this script needs none - then runs the packager,
//! which writes `hpfc.fmu`, `twobus.fmu` and `scenario2.ssp`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// What the nested build makes: both FMUs' libraries and the packager.
const PACKAGES: [&str; 3] = ["fmu-hpfc", "fmu-twobus", "fmu-packager"];

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    for watched in [
        "fmu-core",
        "fmi-abi",
        "modelDescription",
        "fmus",
        "twobus",
        "packaging",
        "Cargo.toml",
        "Cargo.lock",
        "build.rs",
    ] {
        println!("cargo:rerun-if-changed={}", root.join(watched).display());
    }
    let target = root.join("target");
    let release = build(&root, &target.join("fmu-build"));
    let out = target.join("fmu");
    let status = Command::new(release.join("fmu-packager"))
        .arg(&release)
        .arg(&out)
        .status()
        .expect("cannot run fmu-packager");
    assert!(status.success(), "packaging the FMUs failed");
    for (var, file) in [
        ("HPFC_FMU_PATH", "hpfc.fmu"),
        ("TWOBUS_FMU_PATH", "twobus.fmu"),
        ("SCENARIO2_SSP_PATH", "scenario2.ssp"),
    ] {
        println!("cargo:rustc-env={var}={}", out.join(file).display());
    }
}

/// Builds [`PACKAGES`] with the same cargo, in a separate target directory (the outer build
/// holds the lock on the main one), and returns the directory of the release artefacts.
fn build(root: &Path, target_dir: &Path) -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(root)
        .args(["build", "--release", "--locked"]);
    for p in PACKAGES {
        cmd.args(["-p", p]);
    }
    let status = cmd
        .arg("--target-dir")
        .arg(target_dir)
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("RUSTC_WORKSPACE_WRAPPER")
        .status()
        .expect("cannot run cargo to build the FMU libraries");
    assert!(status.success(), "building the FMU libraries failed");
    target_dir.join("release")
}
