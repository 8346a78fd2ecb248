//! The shared library of the packaged FMUs, loaded through libloading, and a master's view of
//! one instance (the approach of `tests/fmi_state_machine.rs`, whose logger trick is explained
//! there: a plain `extern "C"` function of the five fixed arguments, called through the variadic
//! `fmi2CallbackLogger` type, which is fine on x86_64 System V and AArch64).
//!
//! Which library: `LEADSCREW_FMU_LIB` if set; else the `.so` inside the packaged
//! `target/fmu/LeadScrewBasic.fmu` (every FMU holds the same library), extracted once to
//! `target/robustness/`; run `cargo run --release -p packaging` first.
#![allow(dead_code)]

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::ptr;
use std::sync::{Mutex, OnceLock};

use leadscrew_fmu::model::ModelKind;
use libloading::Library;

// ------------------------------------------------------------------------------------ C types

pub type Comp = *mut c_void;
pub type Vr = c_uint;
pub type FmuState = *mut c_void;

pub const OK: c_int = 0;
pub const WARNING: c_int = 1;
pub const DISCARD: c_int = 2;
pub const ERROR: c_int = 3;

pub const MODEL_EXCHANGE: c_int = 0;
pub const CO_SIMULATION: c_int = 1;

pub const DO_STEP_STATUS: c_int = 0;
pub const PENDING_STATUS: c_int = 1;
pub const LAST_SUCCESSFUL_TIME: c_int = 2;
pub const TERMINATED: c_int = 3;

pub type Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);
pub type FixedLogger =
    extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char);

#[repr(C)]
#[derive(Clone, Copy)]
pub struct Callbacks {
    pub logger: Option<Logger>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    pub component_environment: *mut c_void,
}

extern "C" {
    pub fn calloc(n: usize, size: usize) -> *mut c_void;
    pub fn free(p: *mut c_void);
}

// ------------------------------------------------------------------------- the loaded library

#[allow(clippy::type_complexity)]
pub struct Api {
    pub lib: Library,
    pub get_types_platform: unsafe extern "C" fn() -> *const c_char,
    pub get_version: unsafe extern "C" fn() -> *const c_char,
    pub set_debug_logging: unsafe extern "C" fn(Comp, c_int, usize, *const *const c_char) -> c_int,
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
    pub setup_experiment: unsafe extern "C" fn(Comp, c_int, f64, f64, c_int, f64) -> c_int,
    pub enter_initialization_mode: unsafe extern "C" fn(Comp) -> c_int,
    pub exit_initialization_mode: unsafe extern "C" fn(Comp) -> c_int,
    pub terminate: unsafe extern "C" fn(Comp) -> c_int,
    pub reset: unsafe extern "C" fn(Comp) -> c_int,
    pub get_real: unsafe extern "C" fn(Comp, *const Vr, usize, *mut f64) -> c_int,
    pub get_integer: unsafe extern "C" fn(Comp, *const Vr, usize, *mut c_int) -> c_int,
    pub get_boolean: unsafe extern "C" fn(Comp, *const Vr, usize, *mut c_int) -> c_int,
    pub get_string: unsafe extern "C" fn(Comp, *const Vr, usize, *mut *const c_char) -> c_int,
    pub set_real: unsafe extern "C" fn(Comp, *const Vr, usize, *const f64) -> c_int,
    pub set_integer: unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int) -> c_int,
    pub set_boolean: unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int) -> c_int,
    pub set_string: unsafe extern "C" fn(Comp, *const Vr, usize, *const *const c_char) -> c_int,
    pub get_fmu_state: unsafe extern "C" fn(Comp, *mut FmuState) -> c_int,
    pub set_fmu_state: unsafe extern "C" fn(Comp, FmuState) -> c_int,
    pub free_fmu_state: unsafe extern "C" fn(Comp, *mut FmuState) -> c_int,
    pub serialized_fmu_state_size: unsafe extern "C" fn(Comp, FmuState, *mut usize) -> c_int,
    pub serialize_fmu_state: unsafe extern "C" fn(Comp, FmuState, *mut c_char, usize) -> c_int,
    pub deserialize_fmu_state:
        unsafe extern "C" fn(Comp, *const c_char, usize, *mut FmuState) -> c_int,
    pub get_directional_derivative: unsafe extern "C" fn(
        Comp,
        *const Vr,
        usize,
        *const Vr,
        usize,
        *const f64,
        *mut f64,
    ) -> c_int,
    pub set_real_input_derivatives:
        unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int, *const f64) -> c_int,
    pub get_real_output_derivatives:
        unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int, *mut f64) -> c_int,
    pub do_step: unsafe extern "C" fn(Comp, f64, f64, c_int) -> c_int,
    pub cancel_step: unsafe extern "C" fn(Comp) -> c_int,
    pub get_status: unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int,
    pub get_real_status: unsafe extern "C" fn(Comp, c_int, *mut f64) -> c_int,
    pub get_integer_status: unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int,
    pub get_boolean_status: unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int,
    pub get_string_status: unsafe extern "C" fn(Comp, c_int, *mut *const c_char) -> c_int,
}

/// The packaged library (see the module doc).
pub fn library_path() -> PathBuf {
    if let Some(p) = std::env::var_os("LEADSCREW_FMU_LIB") {
        return PathBuf::from(p);
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(|t| root.join(t))
        .unwrap_or_else(|| root.join("target"));
    let fmu = target.join("fmu").join("LeadScrewBasic.fmu");
    let out = target.join("robustness");
    match extract(&fmu, &out) {
        Ok(p) => p,
        Err(e) => {
            panic!("{e}: run `cargo run --release -p packaging` first, or set LEADSCREW_FMU_LIB")
        }
    }
}

/// Extracts `binaries/linux64/<id>.so` of `fmu` into `out` (unless it is there and as new).
fn extract(fmu: &Path, out: &Path) -> Result<PathBuf, String> {
    let file = std::fs::File::open(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let name = "binaries/linux64/LeadScrewBasic.so";
    let mut entry = zip
        .by_name(name)
        .map_err(|e| format!("{}: no {name}: {e}", fmu.display()))?;
    let mut bytes = Vec::new();
    entry
        .read_to_end(&mut bytes)
        .map_err(|e| format!("{}: {e}", fmu.display()))?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let path = out.join("LeadScrewBasic.so");
    if std::fs::read(&path).ok().as_deref() != Some(&bytes[..]) {
        // a unique name, then rename: other test processes may load it meanwhile
        let tmp = out.join(format!("LeadScrewBasic.so.{}", std::process::id()));
        std::fs::write(&tmp, &bytes).map_err(|e| format!("{}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, &path).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(path)
}

fn load() -> Result<Api, String> {
    let path = library_path();
    // SAFETY: loading our own library; its initialisers are Rust's and do nothing unusual.
    let lib = unsafe { Library::new(&path) }.map_err(|e| format!("{}: {e}", path.display()))?;
    macro_rules! sym {
        ($name:literal) => {
            // SAFETY: the field's type is the symbol's C signature (fmi2FunctionTypes.h); the
            // pointer is used only while `lib` (kept in Api) is loaded.
            *unsafe { lib.get(concat!($name, "\0").as_bytes()) }
                .map_err(|e| format!("{}: {e}", $name))?
        };
    }
    Ok(Api {
        get_types_platform: sym!("fmi2GetTypesPlatform"),
        get_version: sym!("fmi2GetVersion"),
        set_debug_logging: sym!("fmi2SetDebugLogging"),
        instantiate: sym!("fmi2Instantiate"),
        free_instance: sym!("fmi2FreeInstance"),
        setup_experiment: sym!("fmi2SetupExperiment"),
        enter_initialization_mode: sym!("fmi2EnterInitializationMode"),
        exit_initialization_mode: sym!("fmi2ExitInitializationMode"),
        terminate: sym!("fmi2Terminate"),
        reset: sym!("fmi2Reset"),
        get_real: sym!("fmi2GetReal"),
        get_integer: sym!("fmi2GetInteger"),
        get_boolean: sym!("fmi2GetBoolean"),
        get_string: sym!("fmi2GetString"),
        set_real: sym!("fmi2SetReal"),
        set_integer: sym!("fmi2SetInteger"),
        set_boolean: sym!("fmi2SetBoolean"),
        set_string: sym!("fmi2SetString"),
        get_fmu_state: sym!("fmi2GetFMUstate"),
        set_fmu_state: sym!("fmi2SetFMUstate"),
        free_fmu_state: sym!("fmi2FreeFMUstate"),
        serialized_fmu_state_size: sym!("fmi2SerializedFMUstateSize"),
        serialize_fmu_state: sym!("fmi2SerializeFMUstate"),
        deserialize_fmu_state: sym!("fmi2DeSerializeFMUstate"),
        get_directional_derivative: sym!("fmi2GetDirectionalDerivative"),
        set_real_input_derivatives: sym!("fmi2SetRealInputDerivatives"),
        get_real_output_derivatives: sym!("fmi2GetRealOutputDerivatives"),
        do_step: sym!("fmi2DoStep"),
        cancel_step: sym!("fmi2CancelStep"),
        get_status: sym!("fmi2GetStatus"),
        get_real_status: sym!("fmi2GetRealStatus"),
        get_integer_status: sym!("fmi2GetIntegerStatus"),
        get_boolean_status: sym!("fmi2GetBooleanStatus"),
        get_string_status: sym!("fmi2GetStringStatus"),
        lib,
    })
}

/// The loaded library (once per process).
pub fn api() -> &'static Api {
    static API: OnceLock<Result<Api, String>> = OnceLock::new();
    match API.get_or_init(load) {
        Ok(api) => api,
        Err(e) => panic!("{e}"),
    }
}

// ------------------------------------------------------------------------------ the logger

#[derive(Clone, Debug)]
pub struct Entry {
    pub name: String,
    pub status: c_int,
    pub category: String,
    pub message: String,
}

#[derive(Default)]
pub struct Capture {
    pub entries: Mutex<Vec<Entry>>,
}

pub fn text(p: *const c_char) -> String {
    if p.is_null() {
        return "<NULL>".into();
    }
    // SAFETY: the FMU passes NUL-terminated strings.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

extern "C" fn capture_logger(
    env: *mut c_void,
    name: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    let _ = std::panic::catch_unwind(|| {
        if env.is_null() {
            return;
        }
        // SAFETY: `env` is the Capture of the instance (it outlives the instance).
        let capture = unsafe { &*(env as *const Capture) };
        let entry = Entry {
            name: text(name),
            status,
            category: text(category),
            message: text(message),
        };
        if let Ok(mut v) = capture.entries.lock() {
            v.push(entry);
        }
    });
}

pub fn logger() -> Logger {
    // SAFETY: function pointers of the same size; calling it through the variadic type is fine
    // for the fixed arguments (module doc).
    unsafe { std::mem::transmute::<FixedLogger, Logger>(capture_logger) }
}

pub fn callbacks(capture: &Capture) -> Callbacks {
    Callbacks {
        logger: Some(logger()),
        allocate_memory: Some(calloc),
        free_memory: Some(free),
        step_finished: None,
        component_environment: capture as *const Capture as *mut c_void,
    }
}

/// Every '%' of a logged format string is doubled (the FMU's escape).
pub fn is_escaped(format: &str) -> bool {
    !format.replace("%%", "").contains('%')
}

// ---------------------------------------------------------------------------- an instance

/// One instance of the library, with its own log.
pub struct Inst {
    pub c: Comp,
    pub capture: Box<Capture>,
}

// SAFETY: an instance is used by one thread at a time (moved, never shared), as FMI allows.
unsafe impl Send for Inst {}

impl Inst {
    pub fn new(kind: ModelKind) -> Inst {
        Inst::named(kind, "inst", false)
    }

    pub fn named(kind: ModelKind, name: &str, logging_on: bool) -> Inst {
        Inst::with_resources(
            kind,
            name,
            logging_on,
            Some(c"file:///nonexistent/resources/"),
        )
    }

    pub fn with_resources(
        kind: ModelKind,
        name: &str,
        logging_on: bool,
        resources: Option<&CStr>,
    ) -> Inst {
        let capture = Box::<Capture>::default();
        let cb = callbacks(&capture);
        let name = CString::new(name).expect("name");
        let guid = CString::new(kind.def().guid).expect("guid");
        // SAFETY: valid arguments.
        let c = unsafe {
            (api().instantiate)(
                name.as_ptr(),
                CO_SIMULATION,
                guid.as_ptr(),
                resources.map_or(ptr::null(), CStr::as_ptr),
                &cb,
                0,
                c_int::from(logging_on),
            )
        };
        assert!(!c.is_null(), "fmi2Instantiate failed: {:?}", capture.log());
        Inst { c, capture }
    }

    pub fn log(&self) -> Vec<Entry> {
        self.capture.log()
    }

    pub fn clear_log(&self) {
        if let Ok(mut v) = self.capture.entries.lock() {
            v.clear();
        }
    }

    pub fn errors(&self) -> Vec<String> {
        self.log()
            .into_iter()
            .filter(|e| e.category == "logStatusError")
            .map(|e| e.message)
            .collect()
    }

    pub fn has_error(&self, needle: &str) -> bool {
        self.errors().iter().any(|m| m.contains(needle))
    }

    /// Four calls that change nothing: which succeed tells the reachable states apart.
    pub fn probe(&self) -> [bool; 4] {
        let a = api();
        let mut t = 0.0;
        // SAFETY: live instance; zero-length arrays.
        let r = unsafe {
            [
                (a.get_real)(self.c, ptr::null(), 0, ptr::null_mut()),
                (a.set_real)(self.c, ptr::null(), 0, ptr::null()),
                (a.get_real_status)(self.c, LAST_SUCCESSFUL_TIME, &mut t),
                (a.get_real_output_derivatives)(
                    self.c,
                    ptr::null(),
                    0,
                    ptr::null(),
                    ptr::null_mut(),
                ),
            ]
        };
        self.clear_log();
        r.map(|s| s != ERROR)
    }

    pub fn snapshot(&self) -> FmuState {
        let mut s: FmuState = ptr::null_mut();
        // SAFETY: live instance, valid pointer.
        assert_eq!(unsafe { (api().get_fmu_state)(self.c, &mut s) }, OK);
        assert!(!s.is_null());
        s
    }

    /// The serialized bytes of snapshot `s`.
    pub fn serialize(&self, s: FmuState) -> Vec<u8> {
        let a = api();
        let mut n = 0usize;
        // SAFETY: live instance; the buffer has n bytes.
        unsafe {
            assert_eq!((a.serialized_fmu_state_size)(self.c, s, &mut n), OK);
            let mut buf = vec![0u8; n];
            assert_eq!(
                (a.serialize_fmu_state)(self.c, s, buf.as_mut_ptr().cast(), n),
                OK
            );
            buf
        }
    }

    /// `fmi2DeSerializeFMUstate` of `bytes`: the status and the new snapshot.
    pub fn deserialize(&self, bytes: &[u8]) -> (c_int, FmuState) {
        let mut s: FmuState = ptr::null_mut();
        // SAFETY: live instance; `bytes` has the length given.
        let st = unsafe {
            (api().deserialize_fmu_state)(self.c, bytes.as_ptr().cast(), bytes.len(), &mut s)
        };
        (st, s)
    }

    pub fn set_real(&self, vr: Vr, x: f64) -> c_int {
        // SAFETY: live instance; arrays of one element.
        unsafe { (api().set_real)(self.c, [vr].as_ptr(), 1, [x].as_ptr()) }
    }

    pub fn set_integer(&self, vr: Vr, x: c_int) -> c_int {
        // SAFETY: live instance; arrays of one element.
        unsafe { (api().set_integer)(self.c, [vr].as_ptr(), 1, [x].as_ptr()) }
    }

    pub fn get_real(&self, vr: Vr) -> f64 {
        let mut x = [f64::NAN];
        // SAFETY: live instance; arrays of one element.
        let st = unsafe { (api().get_real)(self.c, [vr].as_ptr(), 1, x.as_mut_ptr()) };
        assert_eq!(st, OK, "fmi2GetReal({vr}): {:?}", self.errors());
        x[0]
    }

    pub fn get_integer(&self, vr: Vr) -> c_int {
        let mut x = [0];
        // SAFETY: live instance; arrays of one element.
        let st = unsafe { (api().get_integer)(self.c, [vr].as_ptr(), 1, x.as_mut_ptr()) };
        assert_eq!(st, OK, "fmi2GetInteger({vr}): {:?}", self.errors());
        x[0]
    }

    /// setup (no tolerance, start 0, no stop), the given Reals, enter and exit initialization.
    pub fn init(&self, reals: &[(Vr, f64)]) {
        let a = api();
        // SAFETY: live instance.
        unsafe {
            assert_eq!((a.setup_experiment)(self.c, 0, 0.0, 0.0, 0, 0.0), OK);
            for &(vr, x) in reals {
                assert_eq!(self.set_real(vr, x), OK, "{vr} = {x}: {:?}", self.errors());
            }
            assert_eq!((a.enter_initialization_mode)(self.c), OK);
            assert_eq!(
                (a.exit_initialization_mode)(self.c),
                OK,
                "{:?}",
                self.errors()
            );
        }
    }

    pub fn do_step(&self, t: f64, h: f64) -> c_int {
        // SAFETY: live instance.
        unsafe { (api().do_step)(self.c, t, h, 0) }
    }

    pub fn reset(&self) -> c_int {
        // SAFETY: live instance.
        unsafe { (api().reset)(self.c) }
    }
}

impl Capture {
    pub fn log(&self) -> Vec<Entry> {
        self.entries.lock().map(|v| v.clone()).unwrap_or_default()
    }
}

impl Drop for Inst {
    fn drop(&mut self) {
        if !self.c.is_null() {
            // SAFETY: live instance, freed once.
            unsafe { (api().free_instance)(self.c) };
        }
    }
}
