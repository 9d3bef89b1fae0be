//! # fmu-packager: the FMUs and the system of scenario 2 as files
//!
//! Writes `hpfc.fmu`, `twobus.fmu` and `scenario2.ssp` into an output directory from the
//! FMUs' shared libraries: modelDescription.xml and the documentation generated from each
//! model's variable table, the model's resources, the library as
//! `binaries/linux64/<modelIdentifier>.so`; then scenario 2's SystemStructure.ssd with both
//! FMUs. The same libraries export FMI 3.0 too: `hpfc-fmi3.fmu` and `twobus-fmi3.fmu` carry
//! the FMI 3.0 modelDescription.xml of the same tables and the library under FMI 3.0's
//! platform tuples (`binaries/x86_64-linux/`, and `x86_64-windows/` for a `--win64` one,
//! `aarch64-linux/` for an `--aarch64` one). The root package's build script builds it together with the libraries (one
//! compilation of the physics serves both) and runs it:
//!
//!     fmu-packager <directory of libhpfc.so and libtwobus_fmu.so> <output directory> \
//!         [--win64 <MODEL_IDENTIFIER>.dll]...
//!
//! Each `--win64` library goes into the FMU of that identifier as `binaries/win64/`.

use fmi_model::FmuModel;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The library file cargo writes for each FMU.
const HPFC_LIBRARY: &str = "libhpfc.so";
const TWOBUS_LIBRARY: &str = "libtwobus_fmu.so";

fn main() -> ExitCode {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let usage = "usage: fmu-packager <directory of the FMU libraries> <output directory> [--win64 <MODEL_IDENTIFIER>.dll]... [--aarch64 <MODEL_IDENTIFIER>.so]...";
    let (Some(libraries), Some(out)) = (args.first(), args.get(1)) else {
        eprintln!("{usage}");
        return ExitCode::from(2);
    };
    let mut win64 = Vec::new();
    let mut aarch64 = Vec::new();
    let mut rest = args[2..].iter();
    while let Some(flag) = rest.next() {
        match (flag.to_str(), rest.next()) {
            (Some("--win64"), Some(dll)) => win64.push(dll.clone()),
            (Some("--aarch64"), Some(so)) => aarch64.push(so.clone()),
            _ => {
                eprintln!("{usage}");
                return ExitCode::from(2);
            }
        }
    }
    match run(libraries, out, &win64, &aarch64) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fmu-packager: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The `--win64` library of model `M`, if one was given.
fn win64_of<M: FmuModel>(win64: &[PathBuf]) -> Option<PathBuf> {
    library_of::<M>(win64, "dll")
}

/// The library `<MODEL_IDENTIFIER>.<suffix>` of model `M` among `given`, if there.
fn library_of<M: FmuModel>(given: &[PathBuf], suffix: &str) -> Option<PathBuf> {
    let name = format!("{}.{suffix}", M::MODEL_IDENTIFIER);
    given
        .iter()
        .find(|p| p.file_name().is_some_and(|f| f == name.as_str()))
        .cloned()
}

/// Refuses a cross-built library whose name is no model's identifier.
fn check_names(given: &[PathBuf], suffix: &str, what: &str) -> Result<(), String> {
    let known = [
        format!("{}.{suffix}", fmu_core::Hpfc::MODEL_IDENTIFIER),
        format!("{}.{suffix}", twobus::TwoBus::MODEL_IDENTIFIER),
    ];
    if let Some(other) = given.iter().find(|p| {
        !known
            .iter()
            .any(|k| p.file_name().is_some_and(|f| f == k.as_str()))
    }) {
        return Err(format!(
            "{} is no FMU's library: the {what} libraries are {}",
            other.display(),
            known.join(", ")
        ));
    }
    Ok(())
}

fn run(libraries: &Path, out: &Path, win64: &[PathBuf], aarch64: &[PathBuf]) -> Result<(), String> {
    check_names(win64, "dll", "win64")?;
    check_names(aarch64, "so", "aarch64")?;
    let hpfc = out.join("hpfc.fmu");
    package::<fmu_core::Hpfc>(
        &libraries.join(HPFC_LIBRARY),
        win64_of::<fmu_core::Hpfc>(win64),
        &hpfc,
    )
    .map_err(|e| format!("packaging {} failed: {e}", hpfc.display()))?;
    let twobus = out.join("twobus.fmu");
    package::<twobus::TwoBus>(
        &libraries.join(TWOBUS_LIBRARY),
        win64_of::<twobus::TwoBus>(win64),
        &twobus,
    )
    .map_err(|e| format!("packaging {} failed: {e}", twobus.display()))?;
    for (fmu, result) in [
        (
            "hpfc-fmi3.fmu",
            package3::<fmu_core::Hpfc>(
                &libraries.join(HPFC_LIBRARY),
                win64_of::<fmu_core::Hpfc>(win64),
                library_of::<fmu_core::Hpfc>(aarch64, "so"),
                &out.join("hpfc-fmi3.fmu"),
            ),
        ),
        (
            "twobus-fmi3.fmu",
            package3::<twobus::TwoBus>(
                &libraries.join(TWOBUS_LIBRARY),
                win64_of::<twobus::TwoBus>(win64),
                library_of::<twobus::TwoBus>(aarch64, "so"),
                &out.join("twobus-fmi3.fmu"),
            ),
        ),
    ] {
        result.map_err(|e| format!("packaging {} failed: {e}", out.join(fmu).display()))?;
    }
    let ssp = out.join("scenario2.ssp");
    scenario2_ssp(&hpfc, &twobus, &ssp)
        .map_err(|e| format!("packaging {} failed: {e}", ssp.display()))?;
    Ok(())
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

/// One FMU: modelDescription.xml, the library as binaries/linux64/<MODEL_IDENTIFIER>.so (and
/// the win64 one, if given, as binaries/win64/<MODEL_IDENTIFIER>.dll),
/// documentation/index.html and the model's resources.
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
            fmi_model::xml::model_description_xml::<M>().as_bytes(),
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
            fmi_model::docs::documentation_html::<M>().as_bytes(),
        )?;
        for (name, bytes) in M::resources() {
            add(zip, &format!("resources/{name}"), &bytes)?;
        }
        Ok(())
    })
}

/// One FMI 3.0 FMU: its modelDescription.xml, the same library as the FMI 2.0 FMU's under
/// `binaries/x86_64-linux/` (and `x86_64-windows/`, `aarch64-linux/` for the cross-built
/// ones given), the documentation and the resources.
fn package3<M: FmuModel>(
    library: &Path,
    win64: Option<PathBuf>,
    aarch64: Option<PathBuf>,
    fmu: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let binary = fs::read(library)?;
    let win64 = win64.map(fs::read).transpose()?;
    let aarch64 = aarch64.map(fs::read).transpose()?;
    write_zip(fmu, |zip| {
        add(
            zip,
            "modelDescription.xml",
            fmi_model::xml3::model_description_xml::<M>().as_bytes(),
        )?;
        let id = M::MODEL_IDENTIFIER;
        add(zip, &format!("binaries/x86_64-linux/{id}.so"), &binary)?;
        if let Some(dll) = &win64 {
            add(zip, &format!("binaries/x86_64-windows/{id}.dll"), dll)?;
        }
        if let Some(so) = &aarch64 {
            add(zip, &format!("binaries/aarch64-linux/{id}.so"), so)?;
        }
        add(
            zip,
            "documentation/index.html",
            documentation3::<M>().as_bytes(),
        )?;
        for (name, bytes) in M::resources() {
            add(zip, &format!("resources/{name}"), &bytes)?;
        }
        Ok(())
    })
}

/// The FMI 2.0 FMU's documentation page - the variables are the same - with a first
/// paragraph that says which parts describe the FMI 2.0 interface.
fn documentation3<M: FmuModel>() -> String {
    let page = fmi_model::docs::documentation_html::<M>();
    let note = "<body>\n<p id=\"fmi3\"><strong>This FMU is the FMI 3.0 version of the model.</strong> Its variables, units, domains and start values are those listed here (in FMI 3.0 types: Real is Float64, an Integer with named values an Enumeration read and written as Int64, the others Int32; the independent variable time is added). The capability table and the function names below are those of the FMI 2.0 FMU; this FMU's capabilities are the attributes of the CoSimulation and ModelExchange elements of its modelDescription.xml.</p>";
    assert!(page.contains("<body>"), "the documentation page has a body");
    page.replacen("<body>", note, 1)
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

/// twobus in scenario 2: its defaults are scenario 2's network and paper fault; it takes the
/// HPFC's branch currents (`injection = 3`), which do not depend on the HPFC's inputs, so the
/// coupling is the same in every master that steps both FMUs from the same communication
/// point (libcosim, Ecos, OMSimulator), whatever order it passes values in.
fn twobus_scenario2() -> Vec<Value> {
    vec![("injection", "Integer", "3".into())]
}

const VOLTAGES: [&str; 4] = ["Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle"];
/// The HPFC's outputs twobus takes with `injection = 3` (same names on both sides).
const CURRENTS: [&str; 6] = ["i_d", "i_q", "i_sh1d", "i_sh1q", "i_sh2d", "i_sh2q"];
/// The HPFC's powers: outputs the masters record, not connected.
const POWERS: [&str; 4] = ["P_s", "Q_s", "P_r", "Q_r"];
/// Inputs of the HPFC that the SSD does not connect but binds to constants (its
/// references; the FMU declares them inputs, so the SSD does too).
const REFERENCES: [&str; 3] = ["P_ref", "Q_ref", "Qsh1_ref"];

/// The Real inputs and outputs, then the parameters of `params` that are not inputs.
fn connectors(out: &mut String, inputs: &[&str], outputs: &[&str], params: &[Value]) {
    out.push_str("        <ssd:Connectors>\n");
    for (names, kind) in [(inputs, "input"), (outputs, "output")] {
        for n in names {
            out.push_str(&format!(
                "          <ssd:Connector name=\"{n}\" kind=\"{kind}\"><ssc:Real/></ssd:Connector>\n"
            ));
        }
    }
    for (n, ty, _) in params.iter().filter(|(n, ..)| !inputs.contains(n)) {
        out.push_str(&format!(
            "          <ssd:Connector name=\"{n}\" kind=\"parameter\"><ssc:{ty}/></ssd:Connector>\n"
        ));
    }
    out.push_str("        </ssd:Connectors>\n");
}

/// The communication step OMSimulator takes from the SSD (the HPFC's default macro step).
const MACRO_STEP: f64 = 1e-4;

/// OpenModelica's vendor annotation: OMSimulator makes a system a weakly coupled one
/// (co-simulation FMUs) only when the SSD says so in its own annotation, with its fixed-step
/// master `oms-ma` (OMSimulator's src/OMSimulatorLib/Model.cpp, getSystemType, and
/// SystemWC.cpp, importFromSSD_SimulationInformation); without it the import fails. SSP 1.0
/// allows vendor annotations and other tools skip them. `relativeTolerance` is OMSimulator's
/// default; it passes it on to fmi2SetupExperiment (neither FMU uses a tolerance from there).
fn omsimulator_annotation() -> String {
    format!(
        r#"    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations>
          <oms:SimulationInformation>
            <oms:FixedStepMaster description="oms-ma" stepSize="{MACRO_STEP:e}" relativeTolerance="1e-4"/>
          </oms:SimulationInformation>
        </oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>
"#
    )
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

/// The experiment: 0 to 0.4 s. OMSimulator's import warns of "wrong/deprecated content" when
/// a DefaultExperiment lacks its annotation (Model.cpp, importFromSnapshot), so it carries one
/// with OMSimulator's own defaults: the result file `<model>_res.mat`, every step logged,
/// a buffer of 10 steps.
fn default_experiment() -> String {
    r#"  <ssd:DefaultExperiment startTime="0.0" stopTime="0.4">
    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations>
          <oms:SimulationInformation resultFile="scenario2_res.mat" loggingInterval="0" bufferSize="10"/>
        </oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
"#
    .into()
}

/// The SystemStructure.ssd of scenario 2 (SSP 1.0).
fn scenario2_ssd() -> String {
    let (hp, tb) = (hpfc_scenario2(), twobus_scenario2());
    let mut s = String::from(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd" version="1.0" name="scenario2" generationTool="hpfc-fmu fmu-packager" description="Scenario 2 of the HPFC paper: hpfc.fmu on the first of two parallel lines of the two-bus network twobus.fmu, a fault at the middle of the second line 0.2-0.3 s">
  <ssd:System name="scenario2">
    <ssd:Elements>
      <ssd:Component name="hpfc" type="application/x-fmu-sharedlibrary" source="resources/hpfc.fmu">
"#,
    );
    let hpfc_inputs: Vec<&str> = VOLTAGES.iter().chain(&REFERENCES).copied().collect();
    let hpfc_outputs: Vec<&str> = CURRENTS.iter().chain(&POWERS).copied().collect();
    connectors(&mut s, &hpfc_inputs, &hpfc_outputs, &hp);
    bindings(&mut s, &hp);
    s.push_str("      </ssd:Component>\n      <ssd:Component name=\"twobus\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/twobus.fmu\">\n");
    connectors(&mut s, &CURRENTS, &VOLTAGES, &tb);
    bindings(&mut s, &tb);
    s.push_str("      </ssd:Component>\n    </ssd:Elements>\n    <ssd:Connections>\n");
    for (from, to, names) in [
        ("twobus", "hpfc", &VOLTAGES[..]),
        ("hpfc", "twobus", &CURRENTS[..]),
    ] {
        for n in names {
            s.push_str(&format!(
                "      <ssd:Connection startElement=\"{from}\" startConnector=\"{n}\" endElement=\"{to}\" endConnector=\"{n}\"/>\n"
            ));
        }
    }
    s.push_str("    </ssd:Connections>\n");
    s.push_str(&omsimulator_annotation());
    s.push_str("  </ssd:System>\n");
    s.push_str(&default_experiment());
    s.push_str("</ssd:SystemStructureDescription>\n");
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
