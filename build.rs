//! Packages the FMUs of this workspace and the system of scenario 2 into `target/fmu/`:
//! builds each FMU's thin cdylib crate (release) with a nested cargo into its own target
//! directory, generates modelDescription.xml and the documentation from the model's
//! variable table, adds the model's resources, and zips it all (`hpfc.fmu`, `twobus.fmu`);
//! then `scenario2.ssp`: both FMUs and a SystemStructure.ssd connecting them.
//!
//! The win64 libraries are not built here (they need a cross toolchain): `scripts/build-win64`
//! leaves them in `target/win64/<MODEL_IDENTIFIER>.dll`, and [`Win64`] adds each one that is
//! newer than the sources it is built from as `binaries/win64/`; without them the FMUs are
//! linux64 only, and one cargo warning says how to add win64.

use model_description::FmuModel;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// An FMU of the workspace: its cdylib package and the library file cargo writes.
struct Fmu {
    package: &'static str,
    library: &'static str,
}

const HPFC: Fmu = Fmu {
    package: "fmu-hpfc",
    library: "libhpfc.so",
};
const TWOBUS: Fmu = Fmu {
    package: "fmu-twobus",
    library: "libtwobus_fmu.so",
};

/// What the FMUs' libraries are built from (relative to the workspace root).
const LIBRARY_SOURCES: [&str; 7] = [
    "fmu-core",
    "fmi-abi",
    "modelDescription",
    "fmus",
    "twobus",
    "Cargo.toml",
    "Cargo.lock",
];

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    for watched in LIBRARY_SOURCES.iter().chain(&["build.rs"]) {
        println!("cargo:rerun-if-changed={}", root.join(watched).display());
    }
    let target = root.join("target");
    let libraries = build_libraries(&root, &target.join("fmu-build"), &[HPFC, TWOBUS]);
    let win64 = Win64::new(&root, &target.join("win64"));
    let hpfc_dll = win64.library::<fmu_core::Hpfc>();
    let twobus_dll = win64.library::<twobus::TwoBus>();
    win64.report(&[&hpfc_dll, &twobus_dll]);
    let out = target.join("fmu");
    let hpfc = out.join("hpfc.fmu");
    package::<fmu_core::Hpfc>(&libraries.join(HPFC.library), hpfc_dll.ok(), &hpfc)
        .unwrap_or_else(|e| panic!("packaging {} failed: {e}", hpfc.display()));
    let twobus = out.join("twobus.fmu");
    package::<twobus::TwoBus>(&libraries.join(TWOBUS.library), twobus_dll.ok(), &twobus)
        .unwrap_or_else(|e| panic!("packaging {} failed: {e}", twobus.display()));
    let ssp = out.join("scenario2.ssp");
    scenario2_ssp(&hpfc, &twobus, &ssp)
        .unwrap_or_else(|e| panic!("packaging {} failed: {e}", ssp.display()));
    println!("cargo:rustc-env=HPFC_FMU_PATH={}", hpfc.display());
    println!("cargo:rustc-env=TWOBUS_FMU_PATH={}", twobus.display());
    println!("cargo:rustc-env=SCENARIO2_SSP_PATH={}", ssp.display());
}

/// Builds the cdylibs with the same cargo, in a separate target directory (the outer build
/// holds the lock on the main one), and returns the directory of the shared libraries.
fn build_libraries(root: &Path, target_dir: &Path, fmus: &[Fmu]) -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(root)
        .args(["build", "--release", "--locked"]);
    for f in fmus {
        cmd.args(["-p", f.package]);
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

/// Where `scripts/build-win64` leaves the cross-built win64 libraries, and the newest
/// modification time of what they are built from.
struct Win64 {
    dir: PathBuf,
    sources: std::time::SystemTime,
}

/// Why an FMU goes without its win64 library: the file's name, and whether it is missing
/// (false) or older than the sources (true).
type Win64Library = Result<PathBuf, (String, bool)>;

impl Win64 {
    fn new(root: &Path, dir: &Path) -> Win64 {
        // Watched as a directory (cargo scans it), so it must exist: a missing path would
        // rerun this script on every build.
        fs::create_dir_all(dir).unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
        println!("cargo:rerun-if-changed={}", dir.display());
        let sources = LIBRARY_SOURCES
            .iter()
            .map(|p| newest(&root.join(p)))
            .max()
            .unwrap();
        Win64 {
            dir: dir.to_path_buf(),
            sources,
        }
    }

    /// `<dir>/<MODEL_IDENTIFIER>.dll` if it is there and newer than every source.
    fn library<M: FmuModel>(&self) -> Win64Library {
        let name = format!("{}.dll", M::MODEL_IDENTIFIER);
        let path = self.dir.join(&name);
        match fs::metadata(&path).and_then(|m| m.modified()) {
            Ok(t) if t > self.sources => Ok(path),
            Ok(_) => Err((name, true)),
            Err(_) => Err((name, false)),
        }
    }

    /// One cargo warning line if any FMU goes without its win64 library.
    fn report(&self, libraries: &[&Win64Library]) {
        let (mut missing, mut stale) = (Vec::new(), Vec::new());
        for l in libraries {
            match l {
                Err((name, true)) => stale.push(name.as_str()),
                Err((name, false)) => missing.push(name.as_str()),
                Ok(_) => {}
            }
        }
        if missing.is_empty() && stale.is_empty() {
            return;
        }
        let mut why = Vec::new();
        if !missing.is_empty() {
            why.push(format!("no {}", missing.join(", ")));
        }
        if !stale.is_empty() {
            why.push(format!("{} older than the sources", stale.join(", ")));
        }
        println!(
            "cargo:warning=binaries/win64 left out of the FMUs ({} in {}): scripts/build-win64 adds them",
            why.join("; "),
            self.dir.display()
        );
    }
}

/// The newest modification time of a file, or of any file under a directory.
fn newest(path: &Path) -> std::time::SystemTime {
    let Ok(meta) = fs::metadata(path) else {
        return std::time::SystemTime::UNIX_EPOCH;
    };
    let own = meta.modified().unwrap_or(std::time::SystemTime::UNIX_EPOCH);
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

type Zip = zip::ZipWriter<fs::File>;

/// Writes `path` through a `.partial` file renamed at the end, so that a failed build
/// leaves no half archive under the final name.
fn write_zip(
    path: &Path,
    fill: impl FnOnce(&mut Zip) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), Box<dyn std::error::Error>> {
    fs::create_dir_all(path.parent().unwrap())?;
    let partial = path.with_extension(format!(
        "{}.partial",
        path.extension().unwrap().to_string_lossy()
    ));
    let mut zip = zip::ZipWriter::new(fs::File::create(&partial)?);
    fill(&mut zip)?;
    zip.finish()?;
    fs::rename(&partial, path)?;
    Ok(())
}

fn add(zip: &mut Zip, name: &str, bytes: &[u8]) -> zip::result::ZipResult<()> {
    use zip::write::SimpleFileOptions;
    let opts = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    zip.start_file(name, opts)?;
    zip.write_all(bytes)?;
    Ok(())
}

/// One FMU: modelDescription.xml, the library as binaries/linux64/<MODEL_IDENTIFIER>.so
/// (and `win64`'s as binaries/win64/<MODEL_IDENTIFIER>.dll), documentation/index.html and
/// the model's resources.
fn package<M: FmuModel>(
    library: &Path,
    win64: Option<PathBuf>,
    fmu: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let binary = fs::read(library)?;
    let win64 = win64.map(fs::read).transpose()?;
    write_zip(fmu, |zip| {
        add(
            zip,
            "modelDescription.xml",
            model_description::xml::model_description_xml::<M>().as_bytes(),
        )?;
        add(
            zip,
            &format!("binaries/linux64/{}.so", M::MODEL_IDENTIFIER),
            &binary,
        )?;
        if let Some(dll) = &win64 {
            add(
                zip,
                &format!("binaries/win64/{}.dll", M::MODEL_IDENTIFIER),
                dll,
            )?;
        }
        add(
            zip,
            "documentation/index.html",
            model_description::docs::documentation_html::<M>().as_bytes(),
        )?;
        for (name, bytes) in M::resources() {
            add(zip, &format!("resources/{name}"), &bytes)?;
        }
        Ok(())
    })
}

/// A parameter value of the SSD: (name, SSV type element, value text).
type Value = (&'static str, &'static str, String);

/// The HPFC of scenario 2: FT-C, centralised, P* = 1, Q* = 0 (examples/scenario2/master.py)
/// with the fault ride-through protections of docs/model.md section 5
/// (fmu_core::scenario::with_ride_through).
fn hpfc_scenario2() -> Vec<Value> {
    let ride = fmu_core::scenario::with_ride_through(fmu_core::Parameters::default());
    let real = |name, x: f64| (name, "Real", format!("{x:?}"));
    vec![
        ("controller", "Integer", "1".into()),
        ("observer", "Boolean", "false".into()),
        real("P_ref", 1.0),
        real("Q_ref", 0.0),
        real("Qsh1_ref", 0.0),
        real("i_max", ride.i_max),
        real("u_max", ride.u_max),
        real("v_dc_min", ride.v_dc_min),
        real("v_chopper", ride.v_chopper),
        real("solver_tolerance", ride.solver_tolerance),
    ]
}

/// What twobus needs of a Jacobi master (libcosim, Ecos): its defaults are scenario 2's
/// network and paper fault; `input_lag = 1` says so explicitly.
fn twobus_scenario2() -> Vec<Value> {
    vec![
        ("injection", "Integer", "1".into()),
        ("input_lag", "Integer", "1".into()),
    ]
}

const VOLTAGES: [&str; 4] = ["Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle"];
const POWERS: [&str; 4] = ["P_s", "Q_s", "P_r", "Q_r"];

fn connectors(out: &mut String, inputs: &[&str], outputs: &[&str], params: &[Value]) {
    out.push_str("        <ssd:Connectors>\n");
    for (names, kind) in [(inputs, "input"), (outputs, "output")] {
        for n in names {
            out.push_str(&format!(
                "          <ssd:Connector name=\"{n}\" kind=\"{kind}\"><ssc:Real/></ssd:Connector>\n"
            ));
        }
    }
    for (n, ty, _) in params {
        out.push_str(&format!(
            "          <ssd:Connector name=\"{n}\" kind=\"parameter\"><ssc:{ty}/></ssd:Connector>\n"
        ));
    }
    out.push_str("        </ssd:Connectors>\n");
}

/// The name of both components' parameter sets: Ecos applies the sets of that name when
/// `init(parameter_set = "scenario2")` asks for it (and none otherwise); libcosim applies
/// every component's bindings.
const SSP_PARAMETER_SET: &str = "scenario2";

fn bindings(out: &mut String, params: &[Value]) {
    out.push_str(&format!(
        "        <ssd:ParameterBindings>\n          <ssd:ParameterBinding>\n            <ssd:ParameterValues>\n              <ssv:ParameterSet version=\"1.0\" name=\"{SSP_PARAMETER_SET}\">\n                <ssv:Parameters>\n"
    ));
    for (n, ty, v) in params {
        out.push_str(&format!(
            "                  <ssv:Parameter name=\"{n}\"><ssv:{ty} value=\"{v}\"/></ssv:Parameter>\n"
        ));
    }
    out.push_str("                </ssv:Parameters>\n              </ssv:ParameterSet>\n            </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n        </ssd:ParameterBindings>\n");
}

/// The SystemStructure.ssd of scenario 2 (SSP 1.0).
fn scenario2_ssd() -> String {
    let (hp, tb) = (hpfc_scenario2(), twobus_scenario2());
    let mut s = String::from(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="scenario2" generationTool="hpfc-fmu build.rs" description="Scenario 2 of the HPFC paper: hpfc.fmu on the first of two parallel lines of the two-bus network twobus.fmu, a fault at the middle of the second line 0.2-0.3 s">
  <ssd:System name="scenario2">
    <ssd:Elements>
      <ssd:Component name="hpfc" type="application/x-fmu-sharedlibrary" source="resources/hpfc.fmu">
"#,
    );
    connectors(&mut s, &VOLTAGES, &POWERS, &hp);
    bindings(&mut s, &hp);
    s.push_str("      </ssd:Component>\n      <ssd:Component name=\"twobus\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/twobus.fmu\">\n");
    connectors(&mut s, &POWERS, &VOLTAGES, &tb);
    bindings(&mut s, &tb);
    s.push_str("      </ssd:Component>\n    </ssd:Elements>\n    <ssd:Connections>\n");
    for (from, to, names) in [("twobus", "hpfc", VOLTAGES), ("hpfc", "twobus", POWERS)] {
        for n in names {
            s.push_str(&format!(
                "      <ssd:Connection startElement=\"{from}\" startConnector=\"{n}\" endElement=\"{to}\" endConnector=\"{n}\"/>\n"
            ));
        }
    }
    s.push_str("    </ssd:Connections>\n  </ssd:System>\n  <ssd:DefaultExperiment startTime=\"0.0\" stopTime=\"0.4\"/>\n</ssd:SystemStructureDescription>\n");
    s
}

fn scenario2_ssp(hpfc: &Path, twobus: &Path, ssp: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let (a, b) = (fs::read(hpfc)?, fs::read(twobus)?);
    write_zip(ssp, |zip| {
        add(zip, "SystemStructure.ssd", scenario2_ssd().as_bytes())?;
        add(zip, "resources/hpfc.fmu", &a)?;
        add(zip, "resources/twobus.fmu", &b)?;
        Ok(())
    })
}
