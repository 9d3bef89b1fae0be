//! Packages the FMUs of this workspace and the system of scenario 2 into `target/fmu/`:
//! builds each FMU's thin cdylib crate and the packager (`packaging/`, release) with one
//! nested cargo into their own target directory - one compilation of the physics serves
//! the libraries and the packager, and this script needs none - then runs the packager,
//! which writes `hpfc.fmu`, `twobus.fmu` and `scenario2.ssp`.
//!
//! The win64 libraries are not built here (they need a cross toolchain): `scripts/build-win64`
//! leaves them in `target/win64/<MODEL_IDENTIFIER>.dll`, and each one that is newer than the
//! sources it is built from goes to the packager as `binaries/win64/`; without them the FMUs
//! are linux64 only, and one cargo warning says how to add win64. The same libraries
//! serve the FMI 3.0 FMUs (`binaries/x86_64-windows/`), and `scripts/build-aarch64`'s
//! `target/aarch64/<MODEL_IDENTIFIER>.so` go into those as `binaries/aarch64-linux/`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::SystemTime;

/// What the nested build makes: both FMUs' libraries and the packager.
const PACKAGES: [&str; 3] = ["fmu-hpfc", "fmu-twobus", "fmu-packager"];

/// What the FMUs' libraries are built from (relative to the workspace root).
const LIBRARY_SOURCES: [&str; 7] = [
    "fmu-core",
    "fmi-abi",
    "fmi-model",
    "fmus",
    "twobus",
    "Cargo.toml",
    "Cargo.lock",
];

/// The win64 libraries `scripts/build-win64` leaves, `<MODEL_IDENTIFIER>.dll` of each FMU
/// (the packager refuses a name that is no model's identifier).
const WIN64_LIBRARIES: [&str; 2] = ["hpfc.dll", "twobus.dll"];

/// The aarch64-linux libraries `scripts/build-aarch64` leaves, `<MODEL_IDENTIFIER>.so`:
/// packaged into the FMI 3.0 FMUs only (FMI 2.0 has no platform name for them).
const AARCH64_LIBRARIES: [&str; 2] = ["hpfc.so", "twobus.so"];

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    for watched in LIBRARY_SOURCES.iter().chain(&["packaging", "build.rs"]) {
        println!("cargo:rerun-if-changed={}", root.join(watched).display());
    }
    let target = root.join("target");
    // The cross builds' output folders are watched too, so that the next cargo build
    // packages libraries `scripts/build-win64` or `scripts/build-aarch64` just left even
    // when no source changed. Made empty if missing: a path that does not exist would
    // rerun this script on every build.
    for cross in ["win64", "aarch64"] {
        let dir = target.join(cross);
        fs::create_dir_all(&dir).expect("create the cross builds' folder");
        println!("cargo:rerun-if-changed={}", dir.display());
    }
    let release = build(&root, &target.join("fmu-build"));
    let win64 = fresh_libraries(
        &root,
        &target.join("win64"),
        &WIN64_LIBRARIES,
        "binaries/win64 left out of the FMUs",
        "scripts/build-win64 adds them",
    );
    let aarch64 = fresh_libraries(
        &root,
        &target.join("aarch64"),
        &AARCH64_LIBRARIES,
        "binaries/aarch64-linux left out of the FMI 3.0 FMUs",
        "scripts/build-aarch64 adds them",
    );
    let out = target.join("fmu");
    let mut packager = Command::new(release.join("fmu-packager"));
    packager.arg(&release).arg(&out);
    for dll in &win64 {
        packager.arg("--win64").arg(dll);
    }
    for so in &aarch64 {
        packager.arg("--aarch64").arg(so);
    }
    let status = packager.status().expect("cannot run fmu-packager");
    assert!(status.success(), "packaging the FMUs failed");
    for (var, file) in [
        ("HPFC_FMU_PATH", "hpfc.fmu"),
        ("TWOBUS_FMU_PATH", "twobus.fmu"),
        ("SCENARIO2_SSP_PATH", "scenario2.ssp"),
        ("HPFC_FMI3_FMU_PATH", "hpfc-fmi3.fmu"),
        ("TWOBUS_FMI3_FMU_PATH", "twobus-fmi3.fmu"),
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

/// The cross-built libraries `names` in `dir` that are newer than every file they are
/// built from; one cargo warning names those left out, and why.
fn fresh_libraries(
    root: &Path,
    dir: &Path,
    names: &[&str],
    left_out: &str,
    remedy: &str,
) -> Vec<PathBuf> {
    // Watched as a directory (cargo scans it), so it must exist: a missing path would rerun
    // this script on every build.
    fs::create_dir_all(dir).unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    println!("cargo:rerun-if-changed={}", dir.display());
    let sources = LIBRARY_SOURCES
        .iter()
        .map(|p| newest(&root.join(p)))
        .max()
        .unwrap_or(SystemTime::UNIX_EPOCH);
    let (mut fresh, mut missing, mut stale) = (Vec::new(), Vec::new(), Vec::new());
    for &name in names {
        let path = dir.join(name);
        match fs::metadata(&path).and_then(|m| m.modified()) {
            Ok(t) if t > sources => fresh.push(path),
            Ok(_) => stale.push(name),
            Err(_) => missing.push(name),
        }
    }
    let mut why = Vec::new();
    if !missing.is_empty() {
        why.push(format!("no {}", missing.join(", ")));
    }
    if !stale.is_empty() {
        why.push(format!("{} older than the sources", stale.join(", ")));
    }
    if !why.is_empty() {
        println!(
            "cargo:warning={left_out} ({} in {}): {remedy}",
            why.join("; "),
            dir.display()
        );
    }
    fresh
}

/// The newest modification time of a file, or of any file under a directory.
fn newest(path: &Path) -> SystemTime {
    let Ok(meta) = fs::metadata(path) else {
        return SystemTime::UNIX_EPOCH;
    };
    let own = meta.modified().unwrap_or(SystemTime::UNIX_EPOCH);
    if !meta.is_dir() {
        return own;
    }
    fs::read_dir(path)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| newest(&e.path()))
        .fold(own, std::cmp::max)
}
