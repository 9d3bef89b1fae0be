//! Packages `target/fmu/hpfc.fmu`: builds the fmi-abi cdylib (release) with a nested cargo
//! into its own target directory, generates modelDescription.xml and the documentation
//! from the variable table, adds scenario 1's input table, and zips it all.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    for watched in [
        "fmu-core",
        "fmi-abi",
        "modelDescription",
        "Cargo.toml",
        "Cargo.lock",
        "build.rs",
    ] {
        println!("cargo:rerun-if-changed={}", root.join(watched).display());
    }
    let target = root.join("target");
    let library = build_library(&root, &target.join("fmu-build"));
    let fmu = target.join("fmu").join("hpfc.fmu");
    package(&library, &fmu).unwrap_or_else(|e| panic!("packaging {} failed: {e}", fmu.display()));
    println!("cargo:rustc-env=HPFC_FMU_PATH={}", fmu.display());
}

/// Builds the cdylib with the same cargo, in a separate target directory (the outer build
/// holds the lock on the main one), and returns the path of the shared library.
fn build_library(root: &Path, target_dir: &Path) -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(root)
        .args([
            "build",
            "--release",
            "--locked",
            "-p",
            "fmi-abi",
            "--target-dir",
        ])
        .arg(target_dir)
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("RUSTC_WORKSPACE_WRAPPER")
        .status()
        .expect("cannot run cargo to build the FMU library");
    assert!(status.success(), "building the fmi-abi library failed");
    target_dir.join("release").join("libhpfc.so")
}

fn package(library: &Path, fmu: &Path) -> Result<(), Box<dyn std::error::Error>> {
    use fmu_core::Hpfc;
    use zip::write::SimpleFileOptions;

    fs::create_dir_all(fmu.parent().unwrap())?;
    let partial = fmu.with_extension("fmu.partial");
    let mut zip = zip::ZipWriter::new(fs::File::create(&partial)?);
    let opts = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let mut add = |name: &str, bytes: &[u8]| -> zip::result::ZipResult<()> {
        zip.start_file(name, opts)?;
        zip.write_all(bytes)?;
        Ok(())
    };
    add(
        "modelDescription.xml",
        model_description::xml::model_description_xml::<Hpfc>().as_bytes(),
    )?;
    add("binaries/linux64/hpfc.so", &fs::read(library)?)?;
    add(
        "documentation/index.html",
        model_description::docs::documentation_html::<Hpfc>().as_bytes(),
    )?;
    add(
        "resources/scenario1_input.csv",
        fmu_core::scenario::scenario1_csv().as_bytes(),
    )?;
    zip.finish()?;
    fs::rename(&partial, fmu)?;
    Ok(())
}
