//! The FMI 2.0 C ABI as a master sees it, for every test, benchmark and fuzz target that calls
//! the 44 exported `fmi2*` functions (34 of Co-Simulation, 10 of Model Exchange) rather than the
//! Rust API.
//!
//! - the C types and constants of `fmi2TypesPlatform.h` / `fmi2FunctionTypes.h` (components,
//!   value references, statuses, the callback struct and logger types);
//! - the 44 function signatures, written once (`fmi2_functions!`), from which come both [`Api`],
//!   the function pointers of a library loaded with libloading ([`Api::load`]; plus the
//!   benchmark's optional extension symbols), and [`linked`], the same functions declared as
//!   linked from the crate's rlib (what the fuzz target calls, so that libFuzzer sees the
//!   instrumented code; the target must link `leadscrew_fmu` for them), and `fmi2EventInfo`
//!   ([`EventInfo`]);
//! - a logger that captures every message of an instance ([`Capture`], [`callbacks`]);
//! - [`api`], the one library of a test process ([`crate::paths::library`]), and [`Inst`], one
//!   instance of a loaded library with its log.
//!
//! The logger: a Rust function cannot be C-variadic on stable Rust, so the logger is a plain
//! `extern "C"` function of the five fixed arguments, transmuted to the variadic
//! `fmi2CallbackLogger` type ([`as_logger`]). Calling a non-variadic function through a variadic
//! pointer is fine for reading the fixed arguments on the x86_64 System V ABI (the caller only
//! adds the vector register count in %al, which the callee ignores) and on AArch64 (fixed
//! arguments are passed in registers either way); the FMU passes no variadic argument anyway
//! (its format strings have every '%' doubled).

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::path::Path;
use std::ptr;
use std::sync::{Mutex, OnceLock};

use leadscrew_models::ModelKind;
use libloading::Library;

// ------------------------------------------------------------------------------------ C types

pub type Comp = *mut c_void;
pub type Vr = c_uint;
pub type FmuState = *mut c_void;

pub const OK: c_int = 0;
pub const WARNING: c_int = 1;
pub const DISCARD: c_int = 2;
pub const ERROR: c_int = 3;
pub const FATAL: c_int = 4;
pub const PENDING: c_int = 5;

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

/// `fmi2EventInfo` (fmi2FunctionTypes.h), which `fmi2NewDiscreteStates` fills.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    pub new_discrete_states_needed: c_int,
    pub terminate_simulation: c_int,
    pub nominals_of_continuous_states_changed: c_int,
    pub values_of_continuous_states_changed: c_int,
    pub next_event_time_defined: c_int,
    pub next_event_time: f64,
}

// -------------------------------------------------------------------------- the 44 functions

/// `field: symbol(argument types) -> result;` for each function: defines [`Api`], its loader
/// and the module [`linked`].
macro_rules! fmi2_functions {
    ($($field:ident: $symbol:ident($($arg:ty),* $(,)?) $(-> $ret:ty)?;)*) => {
        /// The functions of one loaded library, as function pointers.
        #[allow(clippy::type_complexity)]
        pub struct Api {
            /// The library the pointers point into (loaded as long as the `Api` lives).
            pub lib: Library,
            $(
                #[doc = concat!("`", stringify!($symbol), "`")]
                pub $field: unsafe extern "C" fn($($arg),*) $(-> $ret)?,
            )*
            /// `leadscrew_counters` (only in a build with the feature `bench-counters`)
            pub counters: Option<unsafe extern "C" fn(Comp, *mut u64, usize) -> usize>,
            /// `leadscrew_heap_allocations` (only in a build with the feature `bench-counters`)
            pub heap_allocations: Option<unsafe extern "C" fn() -> u64>,
        }

        impl Api {
            /// Loads the library at `path` and looks up the 44 functions (an error names the
            /// first one missing) and the optional extension symbols.
            pub fn load(path: &Path) -> Result<Api, String> {
                // SAFETY: loading the project's own library; its initialisers are Rust's and do
                // nothing unusual.
                let lib = unsafe { Library::new(path) }
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                // SAFETY (of every `symbol` below): each field's type is the symbol's C
                // signature (fmi2FunctionTypes.h; the extension symbols: src/fmi2/counters.rs);
                // the pointers are used only while `lib` (kept in the Api) is loaded.
                Ok(Api {
                    $($field: unsafe { symbol(&lib, stringify!($symbol)) }?,)*
                    counters: unsafe { symbol(&lib, "leadscrew_counters") }.ok(),
                    heap_allocations: unsafe { symbol(&lib, "leadscrew_heap_allocations") }.ok(),
                    lib,
                })
            }
        }

        /// The same functions linked from the crate's rlib instead of loaded: the fuzz target
        /// calls these, the very code it is built and instrumented with.
        pub mod linked {
            use super::*;

            #[allow(clippy::too_many_arguments)]
            extern "C" {
                $(pub fn $symbol($(_: $arg),*) $(-> $ret)?;)*
            }
        }
    };
}

fmi2_functions! {
    get_types_platform: fmi2GetTypesPlatform() -> *const c_char;
    get_version: fmi2GetVersion() -> *const c_char;
    set_debug_logging: fmi2SetDebugLogging(Comp, c_int, usize, *const *const c_char) -> c_int;
    instantiate: fmi2Instantiate(
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const Callbacks,
        c_int,
        c_int,
    ) -> Comp;
    free_instance: fmi2FreeInstance(Comp);
    setup_experiment: fmi2SetupExperiment(Comp, c_int, f64, f64, c_int, f64) -> c_int;
    enter_initialization_mode: fmi2EnterInitializationMode(Comp) -> c_int;
    exit_initialization_mode: fmi2ExitInitializationMode(Comp) -> c_int;
    terminate: fmi2Terminate(Comp) -> c_int;
    reset: fmi2Reset(Comp) -> c_int;
    get_real: fmi2GetReal(Comp, *const Vr, usize, *mut f64) -> c_int;
    get_integer: fmi2GetInteger(Comp, *const Vr, usize, *mut c_int) -> c_int;
    get_boolean: fmi2GetBoolean(Comp, *const Vr, usize, *mut c_int) -> c_int;
    get_string: fmi2GetString(Comp, *const Vr, usize, *mut *const c_char) -> c_int;
    set_real: fmi2SetReal(Comp, *const Vr, usize, *const f64) -> c_int;
    set_integer: fmi2SetInteger(Comp, *const Vr, usize, *const c_int) -> c_int;
    set_boolean: fmi2SetBoolean(Comp, *const Vr, usize, *const c_int) -> c_int;
    set_string: fmi2SetString(Comp, *const Vr, usize, *const *const c_char) -> c_int;
    get_fmu_state: fmi2GetFMUstate(Comp, *mut FmuState) -> c_int;
    set_fmu_state: fmi2SetFMUstate(Comp, FmuState) -> c_int;
    free_fmu_state: fmi2FreeFMUstate(Comp, *mut FmuState) -> c_int;
    serialized_fmu_state_size: fmi2SerializedFMUstateSize(Comp, FmuState, *mut usize) -> c_int;
    serialize_fmu_state: fmi2SerializeFMUstate(Comp, FmuState, *mut c_char, usize) -> c_int;
    deserialize_fmu_state:
        fmi2DeSerializeFMUstate(Comp, *const c_char, usize, *mut FmuState) -> c_int;
    get_directional_derivative: fmi2GetDirectionalDerivative(
        Comp,
        *const Vr,
        usize,
        *const Vr,
        usize,
        *const f64,
        *mut f64,
    ) -> c_int;
    set_real_input_derivatives:
        fmi2SetRealInputDerivatives(Comp, *const Vr, usize, *const c_int, *const f64) -> c_int;
    get_real_output_derivatives:
        fmi2GetRealOutputDerivatives(Comp, *const Vr, usize, *const c_int, *mut f64) -> c_int;
    do_step: fmi2DoStep(Comp, f64, f64, c_int) -> c_int;
    cancel_step: fmi2CancelStep(Comp) -> c_int;
    get_status: fmi2GetStatus(Comp, c_int, *mut c_int) -> c_int;
    get_real_status: fmi2GetRealStatus(Comp, c_int, *mut f64) -> c_int;
    get_integer_status: fmi2GetIntegerStatus(Comp, c_int, *mut c_int) -> c_int;
    get_boolean_status: fmi2GetBooleanStatus(Comp, c_int, *mut c_int) -> c_int;
    get_string_status: fmi2GetStringStatus(Comp, c_int, *mut *const c_char) -> c_int;
    enter_event_mode: fmi2EnterEventMode(Comp) -> c_int;
    new_discrete_states: fmi2NewDiscreteStates(Comp, *mut EventInfo) -> c_int;
    enter_continuous_time_mode: fmi2EnterContinuousTimeMode(Comp) -> c_int;
    completed_integrator_step:
        fmi2CompletedIntegratorStep(Comp, c_int, *mut c_int, *mut c_int) -> c_int;
    set_time: fmi2SetTime(Comp, f64) -> c_int;
    set_continuous_states: fmi2SetContinuousStates(Comp, *const f64, usize) -> c_int;
    get_event_indicators: fmi2GetEventIndicators(Comp, *mut f64, usize) -> c_int;
    get_continuous_states: fmi2GetContinuousStates(Comp, *mut f64, usize) -> c_int;
    get_derivatives: fmi2GetDerivatives(Comp, *mut f64, usize) -> c_int;
    get_nominals_of_continuous_states:
        fmi2GetNominalsOfContinuousStates(Comp, *mut f64, usize) -> c_int;
}

/// The symbol `name` of `lib` as a `T`.
///
/// # Safety
/// `T` must be the symbol's type, and the value used only while `lib` is loaded.
unsafe fn symbol<T: Copy>(lib: &Library, name: &str) -> Result<T, String> {
    let with_nul = format!("{name}\0");
    // SAFETY: the caller's.
    unsafe { lib.get::<T>(with_nul.as_bytes()) }
        .map(|s| *s)
        .map_err(|e| format!("{name}: {e}"))
}

impl Api {
    /// This thread's heap allocations in the library so far (0 without the feature).
    pub fn allocations(&self) -> u64 {
        // SAFETY: no arguments; reads a thread-local counter.
        self.heap_allocations.map_or(0, |f| unsafe { f() })
    }
}

// ---------------------------------------------------------------------------- which library

/// The library of this process, [`crate::paths::library`], loaded on the first call. Panics
/// with the reason if it cannot be loaded.
pub fn api() -> &'static Api {
    static API: OnceLock<Result<Api, String>> = OnceLock::new();
    match API.get_or_init(|| crate::paths::library().and_then(|p| Api::load(&p))) {
        Ok(api) => api,
        Err(e) => panic!("{e}"),
    }
}

// ------------------------------------------------------------------------------ the logger

/// One logged message.
#[derive(Clone, Debug)]
pub struct Entry {
    pub name: String,
    pub status: c_int,
    pub category: String,
    /// The format string as logged (every '%' doubled)
    pub message: String,
}

/// What the logger collects for one instance (the component environment points to it).
#[derive(Default)]
pub struct Capture {
    pub entries: Mutex<Vec<Entry>>,
}

impl Capture {
    pub fn log(&self) -> Vec<Entry> {
        self.entries.lock().map(|v| v.clone()).unwrap_or_default()
    }

    /// The messages logged, each format string's "%%" read as '%' (the FMU passes no variadic
    /// argument: its messages have every '%' doubled).
    pub fn messages(&self) -> Vec<String> {
        self.log()
            .into_iter()
            .map(|e| e.message.replace("%%", "%"))
            .collect()
    }

    /// The messages, joined by " | ".
    pub fn text(&self) -> String {
        self.messages().join(" | ")
    }
}

/// A C string of the FMU, `<NULL>` for NULL.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string.
pub unsafe fn text(p: *const c_char) -> String {
    if p.is_null() {
        return "<NULL>".into();
    }
    // SAFETY: the caller's.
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
        // SAFETY: the FMU passes NUL-terminated strings (or NULL).
        let entry = unsafe {
            Entry {
                name: text(name),
                status,
                category: text(category),
                message: text(message),
            }
        };
        if let Ok(mut v) = capture.entries.lock() {
            v.push(entry);
        }
    });
}

/// `f` as the variadic `fmi2CallbackLogger` (module doc).
pub fn as_logger(f: FixedLogger) -> Logger {
    // SAFETY: function pointers of the same size; calling it through the variadic type is fine
    // for the fixed arguments (module doc).
    unsafe { std::mem::transmute::<FixedLogger, Logger>(f) }
}

/// The logger that appends to the [`Capture`] its component environment points to.
pub fn logger() -> Logger {
    as_logger(capture_logger)
}

/// Callbacks logging into `capture`, with the C allocator.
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

/// One instance of a loaded library, with its own log.
pub struct Inst {
    pub api: &'static Api,
    pub c: Comp,
    pub capture: Box<Capture>,
}

// SAFETY: an instance is used by one thread at a time (moved, never shared), as FMI allows.
unsafe impl Send for Inst {}

/// The resource location the tests pass: an FMU of this crate needs no resources, so it must
/// not matter that the folder does not exist.
pub const RESOURCES: &CStr = c"file:///nonexistent/resources/";

impl Inst {
    /// An instance of `kind` of [`api`], named "inst", logging off.
    pub fn new(kind: ModelKind) -> Inst {
        Inst::named(kind, "inst", false)
    }

    /// An instance of `kind` of [`api`] named `name`, with [`RESOURCES`].
    pub fn named(kind: ModelKind, name: &str, logging_on: bool) -> Inst {
        Inst::instantiate(api(), kind, name, logging_on, Some(RESOURCES))
    }

    /// `fmi2Instantiate` of a Co-Simulation instance of `kind`, logging into its own capture;
    /// panics if it fails.
    pub fn instantiate(
        api: &'static Api,
        kind: ModelKind,
        name: &str,
        logging_on: bool,
        resources: Option<&CStr>,
    ) -> Inst {
        Inst::try_instantiate(api, kind, name, logging_on, resources)
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// [`Inst::instantiate`], the failure as an error naming what the FMU logged.
    pub fn try_instantiate(
        api: &'static Api,
        kind: ModelKind,
        name: &str,
        logging_on: bool,
        resources: Option<&CStr>,
    ) -> Result<Inst, String> {
        Inst::try_instantiate_as(api, kind, name, logging_on, resources, CO_SIMULATION)
    }

    /// A Model Exchange instance of `kind` of [`api`], named "me", logging off; panics if
    /// `fmi2Instantiate` fails.
    pub fn model_exchange(kind: ModelKind) -> Inst {
        Inst::try_instantiate_as(api(), kind, "me", false, Some(RESOURCES), MODEL_EXCHANGE)
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// [`Inst::try_instantiate`] for the interface `fmu_type` ([`CO_SIMULATION`] or
    /// [`MODEL_EXCHANGE`]).
    pub fn try_instantiate_as(
        api: &'static Api,
        kind: ModelKind,
        name: &str,
        logging_on: bool,
        resources: Option<&CStr>,
        fmu_type: c_int,
    ) -> Result<Inst, String> {
        let capture = Box::<Capture>::default();
        let cb = callbacks(&capture);
        let name = CString::new(name).map_err(|e| e.to_string())?;
        let guid = CString::new(kind.def().guid).map_err(|e| e.to_string())?;
        // SAFETY: valid arguments; the FMU copies the strings and the callback struct.
        let c = unsafe {
            (api.instantiate)(
                name.as_ptr(),
                fmu_type,
                guid.as_ptr(),
                resources.map_or(ptr::null(), CStr::as_ptr),
                &cb,
                0,
                c_int::from(logging_on),
            )
        };
        if c.is_null() {
            return Err(format!("fmi2Instantiate failed: {:?}", capture.log()));
        }
        Ok(Inst { api, c, capture })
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

    /// The results of four calls that change nothing when legal (all succeed then) and nothing
    /// when illegal: enough to tell the reachable states apart.
    pub fn probe(&self) -> [bool; 4] {
        let a = self.api;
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
        assert_eq!(unsafe { (self.api.get_fmu_state)(self.c, &mut s) }, OK);
        assert!(!s.is_null());
        s
    }

    /// The serialized bytes of snapshot `s`.
    // An FMU state is a handle the FMU checks against its own list before it reads it (the
    // tests hand it stale and foreign ones on purpose); this code never dereferences it.
    #[allow(clippy::not_unsafe_ptr_arg_deref)]
    pub fn serialize(&self, s: FmuState) -> Vec<u8> {
        let a = self.api;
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
            (self.api.deserialize_fmu_state)(self.c, bytes.as_ptr().cast(), bytes.len(), &mut s)
        };
        (st, s)
    }

    pub fn set_real(&self, vr: Vr, x: f64) -> c_int {
        // SAFETY: live instance; arrays of one element.
        unsafe { (self.api.set_real)(self.c, [vr].as_ptr(), 1, [x].as_ptr()) }
    }

    pub fn set_integer(&self, vr: Vr, x: c_int) -> c_int {
        // SAFETY: live instance; arrays of one element.
        unsafe { (self.api.set_integer)(self.c, [vr].as_ptr(), 1, [x].as_ptr()) }
    }

    pub fn get_real(&self, vr: Vr) -> f64 {
        let mut x = [f64::NAN];
        // SAFETY: live instance; arrays of one element.
        let st = unsafe { (self.api.get_real)(self.c, [vr].as_ptr(), 1, x.as_mut_ptr()) };
        assert_eq!(st, OK, "fmi2GetReal({vr}): {:?}", self.errors());
        x[0]
    }

    pub fn get_integer(&self, vr: Vr) -> c_int {
        let mut x = [0];
        // SAFETY: live instance; arrays of one element.
        let st = unsafe { (self.api.get_integer)(self.c, [vr].as_ptr(), 1, x.as_mut_ptr()) };
        assert_eq!(st, OK, "fmi2GetInteger({vr}): {:?}", self.errors());
        x[0]
    }

    /// setup (no tolerance, start 0, no stop), the given Reals, enter and exit initialization.
    pub fn init(&self, reals: &[(Vr, f64)]) {
        let a = self.api;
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
        unsafe { (self.api.do_step)(self.c, t, h, 0) }
    }

    pub fn reset(&self) -> c_int {
        // SAFETY: live instance.
        unsafe { (self.api.reset)(self.c) }
    }
}

impl Drop for Inst {
    fn drop(&mut self) {
        if !self.c.is_null() {
            // SAFETY: live instance, freed once.
            unsafe { (self.api.free_instance)(self.c) };
        }
    }
}
