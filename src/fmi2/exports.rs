//! The exported functions of FMI 2.0 that Co-Simulation and Model Exchange share, and those of
//! Co-Simulation (34; the 10 of Model Exchange are in `model_exchange`), with the exact signatures
//! of `fmi2FunctionTypes.h`. Each one is a thin translation: C arguments → checked Rust values →
//! one [`Instance`] call, inside [`with_component`] (or [`guard`] for the functions without a
//! component), which owns the panic guard, the state-machine check, logging and the status.
//!
//! # Safety (all functions)
//! The caller keeps the FMI 2.0 contract: `c` is NULL or a live component returned by
//! `fmi2Instantiate` and not used by another thread during the call; every array argument is NULL
//! or has the number of elements given with it; strings are NUL-terminated; `fmi2FMUstate*`
//! arguments point to writable `fmi2FMUstate`s. NULL arrays with a count > 0, foreign FMU-state
//! pointers and invalid enumeration values are detected and rejected with `fmi2Error`.

use std::ffi::{c_char, CStr, CString};
use std::ptr;

use super::component::{
    c_text, deliver, guard, in_array, out_array, with_component, Category, Component, Logger,
};
use super::states::{Func, Interface, State};
use super::types::*;
use crate::instance::{FmuError, Instance, Phase, Report};
use leadscrew_models::table::MODELS;
use leadscrew_models::ModelKind;

/// `fmi2GetTypesPlatform`: "default".
#[no_mangle]
pub unsafe extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    guard(ptr::null(), || c"default".as_ptr())
}

/// `fmi2GetVersion`: "2.0".
#[no_mangle]
pub unsafe extern "C" fn fmi2GetVersion() -> *const c_char {
    guard(ptr::null(), || c"2.0".as_ptr())
}

/// `fmi2SetDebugLogging`: `nCategories == 0` → all categories on/off; otherwise the named ones
/// (see `Logger::set_categories`). Unknown names are an error. Errors are logged regardless.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    let func = Func::SetDebugLogging;
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: `categories` has nCategories elements (NULL checked there).
        let pointers = unsafe { in_array(categories, nCategories, func, "categories[]") }?;
        let mut names = Vec::with_capacity(pointers.len());
        for (i, &p) in pointers.iter().enumerate() {
            // SAFETY: FMI contract: each category is NULL or a NUL-terminated string.
            match unsafe { c_text(p) } {
                Some(name) => names.push(name),
                None => return Err(error(func, format!("categories[{i}] is NULL"))),
            }
        }
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        comp.logger
            .set_categories(loggingOn != fmi2False, &names)
            .map_err(|m| error(func, m))?;
        comp.sync_event_logging();
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe {
        with_component(
            c,
            func,
            format_args!("loggingOn={loggingOn}, nCategories={nCategories}"),
            body,
        )
    }
}

/// `fmi2Instantiate`: `fmi2CoSimulation` or `fmi2ModelExchange`, a GUID of one of the models, a non-empty name and
/// a callback struct (copied; any of its pointers may be NULL). `fmuResourceLocation` is not
/// needed (NULL or any URI is accepted); `visible` changes nothing (no GUI); `loggingOn` enables
/// every log category. Returns NULL on any error, after logging it if there is a logger.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    guard(ptr::null_mut(), || {
        if functions.is_null() {
            return ptr::null_mut(); // no logger to tell
        }
        // SAFETY: non-NULL, and by the FMI contract it points to an fmi2CallbackFunctions; it is
        // copied here and the caller's pointer is never kept.
        let callbacks = unsafe { ptr::read(functions) };
        let name = if instanceName.is_null() {
            None
        } else {
            // SAFETY: non-NULL and NUL-terminated by the FMI contract.
            Some(unsafe { CStr::from_ptr(instanceName) }.to_owned())
        };
        let mut logger = Logger::new(
            callbacks,
            name.clone().unwrap_or_default(),
            loggingOn != fmi2False,
        );
        // SAFETY: NULL or NUL-terminated strings by the FMI contract.
        let (guid, resources) = unsafe { (c_text(fmuGUID), c_text(fmuResourceLocation)) };
        logger.log_fmt(
            fmi2Status::fmi2OK,
            Category::Calls,
            format_args!(
                "fmi2Instantiate(instanceName={}, fmuType={}, fmuGUID={}, fmuResourceLocation={}, visible={visible}, loggingOn={loggingOn})",
                quoted(name.as_ref().map(|n| n.to_string_lossy()).as_deref()),
                fmuType.0,
                quoted(guid.as_deref()),
                quoted(resources.as_deref()),
            ),
        );
        let made = match instantiate(name, fmuType, guid.as_deref()) {
            Ok((kind, name, interface)) => {
                let logger = Logger::new(callbacks, name, loggingOn != fmi2False);
                Box::into_raw(Box::new(Component::new(kind, logger, interface))).cast()
            }
            Err(message) => {
                logger.error(&format!("fmi2Instantiate: {message}"));
                ptr::null_mut()
            }
        };
        // (the component is not handed out yet, so the logger cannot reach it)
        logger.flush();
        made
    })
}

/// A string argument for the call log: quoted, or NULL.
fn quoted(s: Option<&str>) -> String {
    s.map_or_else(|| "NULL".into(), |s| format!("\"{s}\""))
}

/// The checks of `fmi2Instantiate`: the model and the instance name, or why not.
fn instantiate(
    name: Option<CString>,
    fmu_type: fmi2Type,
    guid: Option<&str>,
) -> Result<(ModelKind, CString, Interface), String> {
    let name = match name {
        None => return Err("argument instanceName is NULL".into()),
        Some(n) if n.as_bytes().is_empty() => return Err("argument instanceName is empty".into()),
        Some(n) => n,
    };
    let interface = match fmu_type {
        fmi2Type::fmi2CoSimulation => Interface::CoSimulation,
        fmi2Type::fmi2ModelExchange => Interface::ModelExchange,
        _ => {
            return Err(format!(
                "fmuType = {}: not an fmi2Type (fmi2ModelExchange = 0, fmi2CoSimulation = 1)",
                fmu_type.0
            ))
        }
    };
    let Some(guid) = guid else {
        return Err("argument fmuGUID is NULL".into());
    };
    match ModelKind::from_guid(guid) {
        Some(kind) => Ok((kind, name, interface)),
        None => {
            let known: Vec<String> = MODELS
                .iter()
                .map(|m| format!("{} {}", m.identifier, m.guid))
                .collect();
            Err(format!(
                "unknown fmuGUID \"{guid}\" (modelDescription.xml and binary do not match; this binary provides: {})",
                known.join(", ")
            ))
        }
    }
}

/// `fmi2FreeInstance`: frees the instance and every FMU state it still owns; NULL is a no-op.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    guard((), || {
        // SAFETY: `c` per the FMI contract (module doc).
        let Some(comp) = (unsafe { Component::from_ptr(c) }) else {
            return;
        };
        if comp.free_requested {
            return; // already freed by its logger, effective when that delivery ends
        }
        comp.logger
            .log(fmi2Status::fmi2OK, Category::Calls, "fmi2FreeInstance()");
        let allowed = comp.check(Func::FreeInstance).is_ok();
        if comp.delivering {
            // called from the logger, while the delivery still reads the component
            comp.free_requested = allowed;
            return;
        }
        let p: *mut Component = comp;
        // SAFETY: `p` is the live component and `comp` is not used after this line; the
        // delivery may free it (the logger called fmi2FreeInstance again).
        let freed = unsafe { deliver(p) };
        if allowed && !freed {
            // SAFETY: `c` came from Box::into_raw in fmi2Instantiate; by the FMI contract it is
            // not used after this call.
            unsafe { Component::free(p) };
        }
    })
}

/// `fmi2SetupExperiment`
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        let tolerance = (toleranceDefined != fmi2False).then_some(tolerance);
        let stop = (stopTimeDefined != fmi2False).then_some(stopTime);
        comp.instance.setup_experiment(tolerance, startTime, stop)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe {
        with_component(c, Func::SetupExperiment, format_args!(
        "toleranceDefined={toleranceDefined}, tolerance={tolerance}, startTime={startTime}, stopTimeDefined={stopTimeDefined}, stopTime={stopTime}"
    ), body)
    }
}

/// `fmi2EnterInitializationMode`: → initializationMode.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.instance.enter_initialization()?;
        comp.state = State::InitializationMode;
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, Func::EnterInitializationMode, format_args!(""), body) }
}

/// `fmi2ExitInitializationMode`: → stepComplete (Co-Simulation), eventMode (Model Exchange).
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.instance.exit_initialization()?;
        comp.state = match comp.interface() {
            Interface::CoSimulation => State::StepComplete,
            Interface::ModelExchange => State::EventMode,
        };
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, Func::ExitInitializationMode, format_args!(""), body) }
}

/// `fmi2Terminate`: → terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.state = State::Terminated;
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, Func::Terminate, format_args!(""), body) }
}

/// `fmi2Reset`: start values, → instantiated (also out of `error`).
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.instance.reset();
        comp.sync_event_logging();
        comp.state = State::Instantiated;
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, Func::Reset, format_args!(""), body) }
}

/// The body of the `fmi2Get{Real,Integer,Boolean}` functions.
///
/// # Safety
/// As the module doc: `vr` and `value` have `nvr` elements.
unsafe fn get_values<T>(
    c: fmi2Component,
    func: Func,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    get: impl Fn(&Instance, u32) -> Result<T, FmuError>,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: `vr` has nvr elements (NULL checked there).
        let vrs = unsafe { in_array(vr, nvr, func, "vr[]") }?;
        out_array(value, nvr, func, "value[]")?;
        // (Model Exchange: the outputs of the time, states and inputs set last)
        comp.instance.refresh_outputs()?;
        for (i, &r) in vrs.iter().enumerate() {
            let x = get(&comp.instance, r)?;
            // SAFETY: `value` is non-NULL and aligned (checked) and has nvr > i elements.
            unsafe { value.add(i).write(x) };
        }
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("nvr={nvr}"), body) }
}

/// The body of the `fmi2Set{Real,Integer,Boolean}` functions; the `Phase` follows the state.
///
/// # Safety
/// As the module doc: `vr` and `value` have `nvr` elements.
unsafe fn set_values<T: Copy>(
    c: fmi2Component,
    func: Func,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
    set: impl Fn(&mut Instance, u32, T, Phase) -> Result<(), FmuError>,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: `vr` and `value` have nvr elements (NULL checked there).
        let (vrs, values) = unsafe {
            (
                in_array(vr, nvr, func, "vr[]")?,
                in_array(value, nvr, func, "value[]")?,
            )
        };
        let Some(phase) = comp.phase() else {
            return Err(error(
                func,
                format!("no phase for state {}", comp.state.name()),
            ));
        };
        for (&r, &v) in vrs.iter().zip(values) {
            set(&mut comp.instance, r, v, phase)?;
        }
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("nvr={nvr}"), body) }
}

/// The models have no String variables: the error for value reference `r`.
fn no_string(comp: &Component, func: Func, r: u32) -> FmuError {
    let kind = comp.instance.kind();
    match kind.variable(r) {
        Some(d) => error(
            func,
            format!(
                "value reference {r} is variable {}, not an fmi2String (the models have no String variables)",
                d.name
            ),
        ),
        None => error(
            func,
            format!(
                "unknown value reference {r}: model {} has no String variables",
                kind.def().identifier
            ),
        ),
    }
}

/// `fmi2GetReal`
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe { get_values(c, Func::GetReal, vr, nvr, value, Instance::get_real) }
}

/// `fmi2GetInteger` (Integers and Enumerations)
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe { get_values(c, Func::GetInteger, vr, nvr, value, Instance::get_integer) }
}

/// `fmi2GetBoolean`
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    let get = |i: &Instance, r| i.get_boolean(r).map(fmi2Boolean::from);
    // SAFETY: FMI contract (module doc).
    unsafe { get_values(c, Func::GetBoolean, vr, nvr, value, get) }
}

/// `fmi2GetString`: there are no String variables, so any value reference is an error.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    let func = Func::GetString;
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: `vr` has nvr elements (NULL checked there).
        let vrs = unsafe { in_array(vr, nvr, func, "vr[]") }?;
        out_array(value, nvr, func, "value[]")?;
        match vrs.first() {
            Some(&r) => Err(no_string(comp, func, r)),
            None => Ok(Report::Ok),
        }
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("nvr={nvr}"), body) }
}

/// `fmi2SetReal`
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe { set_values(c, Func::SetReal, vr, nvr, value, Instance::set_real) }
}

/// `fmi2SetInteger` (Integers and Enumerations)
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe { set_values(c, Func::SetInteger, vr, nvr, value, Instance::set_integer) }
}

/// `fmi2SetBoolean` (any non-zero value is true)
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    let set = |i: &mut Instance, r, v: fmi2Boolean, phase| i.set_boolean(r, v != fmi2False, phase);
    // SAFETY: FMI contract (module doc).
    unsafe { set_values(c, Func::SetBoolean, vr, nvr, value, set) }
}

/// `fmi2SetString`: there are no String variables, so any value reference is an error.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    let func = Func::SetString;
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: `vr` and `value` have nvr elements (NULL checked there).
        let vrs = unsafe {
            in_array(value, nvr, func, "value[]")?;
            in_array(vr, nvr, func, "vr[]")?
        };
        match vrs.first() {
            Some(&r) => Err(no_string(comp, func, r)),
            None => Ok(Report::Ok),
        }
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("nvr={nvr}"), body) }
}

/// `fmi2GetFMUstate`: `*FMUstate == NULL` → a new snapshot; otherwise `*FMUstate` must be a
/// snapshot of this instance, which is overwritten.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    let func = Func::GetFMUstate;
    let body = |comp: &mut Component| {
        out_array(FMUstate, 1, func, "FMUstate")?;
        // SAFETY: non-NULL and aligned (checked); FMI contract: points to an fmi2FMUstate.
        let current = unsafe { FMUstate.read() };
        let copy = comp.instance.clone();
        if current.is_null() {
            let p = comp.new_snapshot(copy);
            // SAFETY: as for the read above.
            unsafe { FMUstate.write(p) };
        } else {
            comp.snapshot(current, func)?.instance = copy;
        }
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("FMUstate={FMUstate:p}"), body) }
}

/// `fmi2SetFMUstate`: restores a snapshot of this instance; the state becomes instantiated if the
/// snapshot was not initialized, else stepComplete (Co-Simulation) or, for Model Exchange, the
/// event or continuous-time mode the instance is in (event mode from any other state).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    let func = Func::SetFMUstate;
    let body = |comp: &mut Component| {
        let instance = comp.snapshot(FMUstate, func)?.instance.clone();
        comp.state = if instance.is_initialized() {
            comp.restored_state()
        } else {
            State::Instantiated
        };
        comp.instance = instance;
        comp.sync_event_logging();
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("FMUstate={FMUstate:p}"), body) }
}

/// `fmi2FreeFMUstate`: frees a snapshot of this instance and sets `*FMUstate = NULL`; a NULL
/// snapshot is ignored (the standard).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    let func = Func::FreeFMUstate;
    let body = |comp: &mut Component| {
        if FMUstate.is_null() {
            return Ok(Report::Ok);
        }
        out_array(FMUstate, 1, func, "FMUstate")?;
        // SAFETY: non-NULL and aligned (checked); FMI contract: points to an fmi2FMUstate.
        let current = unsafe { FMUstate.read() };
        if !current.is_null() {
            comp.free_snapshot(current, func)?;
            // SAFETY: as for the read above.
            unsafe { FMUstate.write(ptr::null_mut()) };
        }
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("FMUstate={FMUstate:p}"), body) }
}

/// `fmi2SerializedFMUstateSize`
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    let func = Func::SerializedFMUstateSize;
    let body = |comp: &mut Component| {
        out_array(size, 1, func, "size")?;
        let n = comp.snapshot(FMUstate, func)?.instance.to_bytes().len();
        // SAFETY: non-NULL and aligned (checked); FMI contract: points to a size_t.
        unsafe { size.write(n) };
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("FMUstate={FMUstate:p}"), body) }
}

/// `fmi2SerializeFMUstate`: `size` must be at least `fmi2SerializedFMUstateSize`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    let func = Func::SerializeFMUstate;
    let body = |comp: &mut Component| {
        let bytes = comp.snapshot(FMUstate, func)?.instance.to_bytes();
        if size < bytes.len() {
            return Err(error(
                func,
                format!(
                    "size = {size} is smaller than the serialized state ({} bytes, see fmi2SerializedFMUstateSize)",
                    bytes.len()
                ),
            ));
        }
        out_array(serializedState, bytes.len(), func, "serializedState[]")?;
        if !bytes.is_empty() {
            // SAFETY: `serializedState` is non-NULL (checked) with size >= bytes.len() bytes
            // (FMI contract), and cannot overlap `bytes`, which was just allocated.
            unsafe {
                ptr::copy_nonoverlapping(bytes.as_ptr(), serializedState.cast::<u8>(), bytes.len())
            };
        }
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe {
        with_component(
            c,
            func,
            format_args!("FMUstate={FMUstate:p}, size={size}"),
            body,
        )
    }
}

/// `fmi2DeSerializeFMUstate`: always a new snapshot of this instance (`*FMUstate` is output only).
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    let func = Func::DeSerializeFMUstate;
    let body = |comp: &mut Component| {
        out_array(FMUstate, 1, func, "FMUstate")?;
        // SAFETY: FMI contract: `serializedState` has `size` bytes (NULL checked there).
        let bytes = unsafe {
            in_array(
                serializedState.cast::<u8>(),
                size,
                func,
                "serializedState[]",
            )
        }?;
        let mut instance = Instance::from_bytes(comp.instance.kind(), bytes)?;
        instance.set_model_exchange(comp.interface() == Interface::ModelExchange);
        let p = comp.new_snapshot(instance);
        // SAFETY: non-NULL and aligned (checked); FMI contract: points to an fmi2FMUstate.
        unsafe { FMUstate.write(p) };
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe {
        with_component(
            c,
            func,
            format_args!("size={size}, FMUstate={FMUstate:p}"),
            body,
        )
    }
}

/// `fmi2GetDirectionalDerivative`: not provided (capability flag false).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    let _ = (vUnknown_ref, vKnown_ref, dvKnown, dvUnknown);
    let func = Func::GetDirectionalDerivative;
    let body = |_: &mut Component| {
        Err(error(
            func,
            "not provided (providesDirectionalDerivative=false)".into(),
        ))
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe {
        with_component(
            c,
            func,
            format_args!("nUnknown={nUnknown}, nKnown={nKnown}"),
            body,
        )
    }
}

/// `fmi2SetRealInputDerivatives`
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    let func = Func::SetRealInputDerivatives;
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: the three arrays have nvr elements (NULL checked there).
        let (vrs, orders, values) = unsafe {
            (
                in_array(vr, nvr, func, "vr[]")?,
                in_array(order, nvr, func, "order[]")?,
                in_array(value, nvr, func, "value[]")?,
            )
        };
        for ((&r, &k), &v) in vrs.iter().zip(orders).zip(values) {
            comp.instance.set_input_derivative(r, k, v)?;
        }
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("nvr={nvr}"), body) }
}

/// `fmi2GetRealOutputDerivatives`
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    let func = Func::GetRealOutputDerivatives;
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: `vr` and `order` have nvr elements (NULL checked there).
        let (vrs, orders) = unsafe {
            (
                in_array(vr, nvr, func, "vr[]")?,
                in_array(order, nvr, func, "order[]")?,
            )
        };
        out_array(value, nvr, func, "value[]")?;
        for (i, (&r, &k)) in vrs.iter().zip(orders).enumerate() {
            let x = comp.instance.output_derivative(r, k)?;
            // SAFETY: `value` is non-NULL and aligned (checked) and has nvr > i elements.
            unsafe { value.add(i).write(x) };
        }
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("nvr={nvr}"), body) }
}

/// `fmi2DoStep` (synchronous): `fmi2Discard` → stepFailed, `fmi2Error` → error.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        if comp.logger.enabled(Category::Calls) {
            if let Some(plan) = comp.instance.input_plan() {
                comp.logger.log_fmt(
                    fmi2Status::fmi2OK,
                    Category::Calls,
                    format_args!("fmi2DoStep: {plan}"),
                );
            }
        }
        let result = comp
            .instance
            .do_step(currentCommunicationPoint, communicationStepSize);
        if let Err(FmuError::Discard(_)) = result {
            comp.state = State::StepFailed;
        }
        result
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe {
        with_component(c, Func::DoStep, format_args!(
        "currentCommunicationPoint={currentCommunicationPoint}, communicationStepSize={communicationStepSize}, noSetFMUStatePriorToCurrentPoint={noSetFMUStatePriorToCurrentPoint}"
    ), body)
    }
}

/// `fmi2CancelStep`: only allowed in stepInProgress, which never happens (steps are synchronous),
/// so every call is an illegal call sequence.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    let body = |_: &mut Component| {
        Err(error(
            Func::CancelStep,
            "no asynchronous step in progress".into(),
        ))
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, Func::CancelStep, format_args!(""), body) }
}

/// The body of the `fmi2Get*Status` functions: `answer` gives the value for the kinds this
/// function can report (`None`: not available → `fmi2Discard`, as the standard says for a status
/// the slave cannot provide). A value that is not an `fmi2StatusKind` is an error.
///
/// # Safety
/// As the module doc: `value` points to a writable `T`.
unsafe fn get_status<T>(
    c: fmi2Component,
    func: Func,
    s: fmi2StatusKind,
    value: *mut T,
    answer: impl Fn(&Component, fmi2StatusKind) -> Option<T>,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        out_array(value, 1, func, "value")?;
        let Some(kind) = s.name() else {
            return Err(error(func, format!("s = {}: not an fmi2StatusKind", s.0)));
        };
        match answer(comp, s) {
            Some(x) => {
                // SAFETY: non-NULL and aligned (checked); FMI contract: points to a T.
                unsafe { value.write(x) };
                Ok(Report::Ok)
            }
            None => Err(FmuError::Discard(format!(
                "{}: status {kind} is not available (fmi2DoStep is synchronous: no pending step; this function reports {})",
                func.name(),
                match func {
                    Func::GetRealStatus => "fmi2LastSuccessfulTime",
                    Func::GetBooleanStatus => "fmi2Terminated",
                    _ => "nothing",
                }
            ))),
        }
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("s={}", s.0), body) }
}

/// `fmi2GetStatus`: `fmi2DoStepStatus` is not available (no asynchronous step) → `fmi2Discard`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe { get_status(c, Func::GetStatus, s, value, |_, _| None) }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` → the instance's time.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    let answer = |comp: &Component, s| {
        (s == fmi2StatusKind::fmi2LastSuccessfulTime).then(|| comp.instance.time())
    };
    // SAFETY: FMI contract (module doc).
    unsafe { get_status(c, Func::GetRealStatus, s, value, answer) }
}

/// `fmi2GetIntegerStatus`: FMI 2.0 defines no Integer status → `fmi2Discard`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe { get_status(c, Func::GetIntegerStatus, s, value, |_, _| None) }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` → false (the slave never asks to stop).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    let answer = |_: &Component, s| (s == fmi2StatusKind::fmi2Terminated).then_some(fmi2False);
    // SAFETY: FMI contract (module doc).
    unsafe { get_status(c, Func::GetBooleanStatus, s, value, answer) }
}

/// `fmi2GetStringStatus`: `fmi2PendingStatus` is not available (no asynchronous step) →
/// `fmi2Discard`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe { get_status(c, Func::GetStringStatus, s, value, |_, _| None) }
}

/// An `FmuError::Error` "<fnName>: <message>".
fn error(func: Func, message: String) -> FmuError {
    FmuError::Error(format!("{}: {message}", func.name()))
}
