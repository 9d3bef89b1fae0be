//! The part of the FMI 2.0 C ABI the benchmarks drive, loaded with libloading from the
//! `hpfc.so` inside target/fmu/hpfc.fmu (value references and GUID from its XML), the way
//! a co-simulation master loads it. The C declarations are shared with tests/common/mod.rs
//! (`hpfc_fmu::master`).

use libloading::Library;
use std::collections::HashMap;
use std::ffi::{CString, c_char, c_int, c_void};
use std::io::Read;
use std::path::Path;

pub use hpfc_fmu::master::{Callbacks, Comp, OK, Status, Vr};

/// The logger (a [`hpfc_fmu::master::FixedLogger`]): warnings and errors to stderr.
unsafe extern "C" fn log_to_stderr(
    _env: *mut c_void,
    _name: *const c_char,
    status: Status,
    _cat: *const c_char,
    _fmt: *const c_char,
    arg: *const c_char,
) {
    if status > OK && !arg.is_null() {
        let msg = unsafe { std::ffi::CStr::from_ptr(arg) }.to_string_lossy();
        eprintln!("hpfc.so (status {status}): {msg}");
    }
}

pub struct Api {
    _lib: Library,
    pub instantiate: unsafe extern "C" fn(
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const Callbacks,
        c_int,
        c_int,
    ) -> Comp,
    pub free_instance: unsafe extern "C" fn(Comp),
    pub setup_experiment: unsafe extern "C" fn(Comp, c_int, f64, f64, c_int, f64) -> Status,
    pub enter_initialization_mode: unsafe extern "C" fn(Comp) -> Status,
    pub exit_initialization_mode: unsafe extern "C" fn(Comp) -> Status,
    pub get_real: unsafe extern "C" fn(Comp, *const Vr, usize, *mut f64) -> Status,
    pub set_real: unsafe extern "C" fn(Comp, *const Vr, usize, *const f64) -> Status,
    pub set_integer: unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int) -> Status,
    pub set_boolean: unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int) -> Status,
    pub do_step: unsafe extern "C" fn(Comp, f64, f64, c_int) -> Status,
    guid: CString,
    vrs: HashMap<String, Vr>,
    callbacks: Box<Callbacks>,
}

// The function pointers and the callbacks (no environment) are shared read-only.
unsafe impl Sync for Api {}
unsafe impl Send for Api {}

fn attr(xml: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let start = xml.find(&key)? + key.len();
    Some(xml[start..start + xml[start..].find('"')?].to_string())
}

impl Api {
    /// Unpacks hpfc.so and modelDescription.xml from `fmu` into `dir` and loads the library.
    pub fn load(fmu: &Path, dir: &Path) -> Api {
        let mut zip = zip::ZipArchive::new(
            std::fs::File::open(fmu).unwrap_or_else(|e| panic!("{}: {e}", fmu.display())),
        )
        .expect("hpfc.fmu is a zip archive");
        let mut read = |name: &str| {
            let mut bytes = Vec::new();
            zip.by_name(name)
                .unwrap_or_else(|e| panic!("{name} in {}: {e}", fmu.display()))
                .read_to_end(&mut bytes)
                .unwrap();
            bytes
        };
        let xml = String::from_utf8(read("modelDescription.xml")).unwrap();
        let so = read("binaries/linux64/hpfc.so");
        std::fs::create_dir_all(dir).unwrap();
        let path = dir.join("hpfc.so");
        std::fs::write(&path, so).unwrap();
        let lib = unsafe { Library::new(&path) }.expect("load hpfc.so");
        macro_rules! sym {
            ($name:literal) => {
                *unsafe { lib.get($name) }.unwrap_or_else(|e| panic!("{:?}: {e}", $name))
            };
        }
        let vrs = xml
            .split("<ScalarVariable ")
            .skip(1)
            .map(|sv| {
                let sv = format!(" {sv}");
                (
                    attr(&sv, "name").unwrap(),
                    attr(&sv, "valueReference").unwrap().parse().unwrap(),
                )
            })
            .collect();
        Api {
            instantiate: sym!(b"fmi2Instantiate"),
            free_instance: sym!(b"fmi2FreeInstance"),
            setup_experiment: sym!(b"fmi2SetupExperiment"),
            enter_initialization_mode: sym!(b"fmi2EnterInitializationMode"),
            exit_initialization_mode: sym!(b"fmi2ExitInitializationMode"),
            get_real: sym!(b"fmi2GetReal"),
            set_real: sym!(b"fmi2SetReal"),
            set_integer: sym!(b"fmi2SetInteger"),
            set_boolean: sym!(b"fmi2SetBoolean"),
            do_step: sym!(b"fmi2DoStep"),
            guid: CString::new(attr(&xml, "guid").expect("guid")).unwrap(),
            vrs,
            callbacks: Box::new(Callbacks::new(log_to_stderr, std::ptr::null_mut())),
            _lib: lib,
        }
    }

    pub fn vr(&self, name: &str) -> Vr {
        *self
            .vrs
            .get(name)
            .unwrap_or_else(|| panic!("no variable {name} in modelDescription.xml"))
    }

    pub fn vrs(&self, names: &[&str]) -> Vec<Vr> {
        names.iter().map(|n| self.vr(n)).collect()
    }
}

/// One co-simulation instance, freed on drop.
pub struct Fmu<'a> {
    pub api: &'a Api,
    pub c: Comp,
}

// Instances are independent (fmi-abi has no global mutable state); each is used by one
// thread at a time.
unsafe impl Send for Fmu<'_> {}

impl<'a> Fmu<'a> {
    pub fn instantiate(api: &'a Api) -> Fmu<'a> {
        let c = unsafe {
            (api.instantiate)(
                c"bench".as_ptr(),
                1,
                api.guid.as_ptr(),
                c"file:///tmp/hpfc/resources".as_ptr(),
                &*api.callbacks,
                0,
                0,
            )
        };
        assert!(!c.is_null(), "fmi2Instantiate failed");
        Fmu { api, c }
    }

    /// controller (1..4) and observer, then setup, initialization mode with the inputs
    /// `inputs` (names, values) and exit.
    pub fn initialize(&self, controller: c_int, observer: bool, inputs: &[(&str, f64)]) {
        let a = self.api;
        unsafe {
            assert_eq!(
                (a.set_integer)(self.c, &a.vr("controller"), 1, &controller),
                OK
            );
            let obs = observer as c_int;
            assert_eq!((a.set_boolean)(self.c, &a.vr("observer"), 1, &obs), OK);
            assert_eq!((a.setup_experiment)(self.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!((a.enter_initialization_mode)(self.c), OK);
        }
        self.set(
            &a.vrs(&inputs.iter().map(|p| p.0).collect::<Vec<_>>()),
            &inputs.iter().map(|p| p.1).collect::<Vec<_>>(),
        );
        unsafe { assert_eq!((a.exit_initialization_mode)(self.c), OK) };
    }

    #[inline]
    pub fn set(&self, vrs: &[Vr], values: &[f64]) {
        let s = unsafe { (self.api.set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        debug_assert_eq!(s, OK);
        assert!(s == OK, "fmi2SetReal failed");
    }

    #[inline]
    pub fn get(&self, vrs: &[Vr], out: &mut [f64]) {
        let s = unsafe { (self.api.get_real)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        assert!(s == OK, "fmi2GetReal failed");
    }

    #[inline]
    pub fn step(&self, t: f64, h: f64) {
        let s = unsafe { (self.api.do_step)(self.c, t, h, 1) };
        assert!(s == OK, "fmi2DoStep({t}, {h}) failed");
    }
}

impl Drop for Fmu<'_> {
    fn drop(&mut self) {
        unsafe { (self.api.free_instance)(self.c) };
    }
}
