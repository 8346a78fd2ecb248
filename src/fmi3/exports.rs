//! The exported functions FMI 3.0's Co-Simulation and Model Exchange share (`fmi3Functions.h`,
//! with the exact signatures of `fmi3FunctionTypes.h`): version, logging, instantiation,
//! initialization, event mode, termination and reset, getting and setting variables, the FMU
//! state, and the functions that do not apply to these models (clocks, configuration modes,
//! partial derivatives, dependencies, the types the models have no variables of), which answer
//! `fmi3Error` naming the function. Each function is a thin translation: C arguments → checked
//! Rust values → one [`Instance`] call, inside [`with_component`].
//!
//! # Safety (all functions)
//! The caller keeps the FMI 3.0 contract: `instance` is NULL or a live instance returned by
//! `fmi3Instantiate*` and not used by another thread during the call; every array argument is
//! NULL or has the number of elements given with it; strings are NUL-terminated; pointer
//! arguments point to writable values of their type. NULL arrays with a count > 0, NULL result
//! pointers and foreign FMU-state pointers are detected and rejected with `fmi3Error`.

use std::ffi::c_char;
use std::ptr;

use super::component::{deliver, with_component, CoSimulation, Component, Logger, Update};
use super::states::{Func, Interface, State};
use super::types::*;
use crate::fmi2::component::{c_text, guard, in_array, out_array, Category};
use crate::instance::{FmuError, Instance, Report};
use leadscrew_models::table::{Causality, VarType, MODELS};
use leadscrew_models::ModelKind;

/// An `FmuError::Error` "<fnName>: <message>".
pub(crate) fn error(func: Func, message: String) -> FmuError {
    FmuError::Error(format!("{}: {message}", func.name()))
}

/// `fmi3GetVersion`: "3.0".
#[no_mangle]
pub unsafe extern "C" fn fmi3GetVersion() -> *const c_char {
    guard(ptr::null(), || c"3.0".as_ptr())
}

/// `fmi3SetDebugLogging`: `nCategories == 0` → all categories on/off; otherwise the named ones
/// (FMI 2.0's rule). Unknown names are an error. Errors and warnings are logged regardless.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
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
            .set_categories(loggingOn != fmi3False, &names)
            .map_err(|m| error(func, m))?;
        comp.sync_event_logging();
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            func,
            format_args!("loggingOn={loggingOn}, nCategories={nCategories}"),
            body,
        )
    }
}

/// A string argument for the call log: quoted, or NULL.
fn quoted(s: Option<&str>) -> String {
    s.map_or_else(|| "NULL".into(), |s| format!("\"{s}\""))
}

/// The checks every `fmi3Instantiate*` makes: a name with a character that is not white space
/// (§2.3), and a known instantiation token. Returns the model.
fn check_instantiation(name: Option<&str>, token: Option<&str>) -> Result<ModelKind, String> {
    match name {
        None => return Err("argument instanceName is NULL".into()),
        Some(n) if n.trim().is_empty() => {
            return Err(format!(
                "argument instanceName = \"{n}\": must have a character that is not white space"
            ))
        }
        Some(_) => {}
    }
    let Some(token) = token else {
        return Err("argument instantiationToken is NULL".into());
    };
    ModelKind::from_token(token).ok_or_else(|| {
        let known: Vec<String> = MODELS
            .iter()
            .map(|m| format!("{} {}", m.identifier, m.token))
            .collect();
        format!(
            "unknown instantiationToken \"{token}\" (modelDescription.xml and binary do not match; this binary provides: {})",
            known.join(", ")
        )
    })
}

/// The common part of the `fmi3Instantiate*` functions: logs the call, checks the arguments
/// (`check` adds the interface's own), and returns the new component or NULL (the reason
/// logged).
///
/// # Safety
/// `instanceName`, `instantiationToken`, `resourcePath` are NULL or NUL-terminated strings.
#[allow(clippy::too_many_arguments)]
unsafe fn instantiate(
    func: Func,
    interface: Interface,
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: Option<fmi3LogMessageCallback>,
    extra: &str,
    check: impl FnOnce(ModelKind) -> Result<CoSimulation, String>,
) -> fmi3Instance {
    let mut logger = Logger::new(logMessage, instanceEnvironment, loggingOn != fmi3False);
    // SAFETY: NULL or NUL-terminated strings by the FMI contract.
    let (name, token, resources) = unsafe {
        (
            c_text(instanceName),
            c_text(instantiationToken),
            c_text(resourcePath),
        )
    };
    logger.log_fmt(
        fmi3Status::fmi3OK,
        Category::Calls,
        format_args!(
            "{}(instanceName={}, instantiationToken={}, resourcePath={}, visible={visible}, loggingOn={loggingOn}{extra})",
            func.name(),
            quoted(name.as_deref()),
            quoted(token.as_deref()),
            quoted(resources.as_deref()),
        ),
    );
    let made = check_instantiation(name.as_deref(), token.as_deref())
        .and_then(|kind| check(kind).map(|cs| (kind, cs)));
    let p = match made {
        Ok((kind, cs)) => {
            let logger = Logger::new(logMessage, instanceEnvironment, loggingOn != fmi3False);
            Box::into_raw(Box::new(Component::new(kind, logger, interface, cs))).cast()
        }
        Err(message) => {
            logger.error(&format!("{}: {message}", func.name()));
            ptr::null_mut()
        }
    };
    // (the component is not handed out yet, so the logger cannot reach it)
    logger.flush();
    p
}

/// `fmi3InstantiateModelExchange`: the instantiation token of one of the models and a
/// non-empty name; `resourcePath` is not needed (NULL or any path is accepted), `visible`
/// changes nothing; `loggingOn` enables every log category. NULL on any error, after logging it.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: Option<fmi3LogMessageCallback>,
) -> fmi3Instance {
    guard(ptr::null_mut(), || {
        // SAFETY: strings per the FMI contract (module doc).
        unsafe {
            instantiate(
                Func::InstantiateModelExchange,
                Interface::ModelExchange,
                instanceName,
                instantiationToken,
                resourcePath,
                visible,
                loggingOn,
                instanceEnvironment,
                logMessage,
                "",
                |_| Ok(CoSimulation::default()),
            )
        }
    })
}

/// `fmi3InstantiateCoSimulation`: as `fmi3InstantiateModelExchange`, and what the importer can
/// do: event mode (`eventModeUsed`: every event that changes the mode ends the step there,
/// with `eventHandlingNeeded`, where early return is allowed too), early return
/// (`earlyReturnAllowed`), and the intermediate update (`intermediateUpdate`, NULL for none;
/// `requiredIntermediateVariables`: the variables the importer gets and sets there, any of the
/// model's; the model description marks `intermediateUpdate="true"` those that change between
/// events).
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    earlyReturnAllowed: fmi3Boolean,
    requiredIntermediateVariables: *const fmi3ValueReference,
    nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: Option<fmi3LogMessageCallback>,
    intermediateUpdate: Option<fmi3IntermediateUpdateCallback>,
) -> fmi3Instance {
    guard(ptr::null_mut(), || {
        let func = Func::InstantiateCoSimulation;
        let check = |kind: ModelKind| -> Result<CoSimulation, String> {
            // SAFETY: FMI contract: the array has nRequiredIntermediateVariables elements.
            let required = unsafe {
                in_array(
                    requiredIntermediateVariables,
                    nRequiredIntermediateVariables,
                    func,
                    "requiredIntermediateVariables[]",
                )
            }
            .map_err(|e| {
                e.message()
                    .trim_start_matches("fmi3InstantiateCoSimulation: ")
                    .to_string()
            })?;
            for (i, &vr) in required.iter().enumerate() {
                // Any variable of the model may be listed: Reference-FMUs' fmusim lists every
                // output it records, discrete ones (events, mode) among them. Those marked
                // intermediateUpdate="true" are the ones whose values move between events;
                // the others read in the callback what they hold at that instant, and only
                // inputs may be set there (`intermediate_access`).
                match kind.variable_fmi3(vr) {
                    Some(_) => {}
                    None => {
                        return Err(format!(
                            "requiredIntermediateVariables[{i}] = {vr} is no value reference of model {}",
                            kind.def().identifier
                        ))
                    }
                }
            }
            if !required.is_empty() && intermediateUpdate.is_none() {
                return Err(format!(
                    "nRequiredIntermediateVariables = {} but intermediateUpdate is NULL: the variables can only be accessed from the intermediate-update callback",
                    required.len()
                ));
            }
            Ok(CoSimulation {
                event_mode_used: eventModeUsed != fmi3False,
                early_return_allowed: earlyReturnAllowed != fmi3False,
                required: required.to_vec(),
                intermediate_update: intermediateUpdate,
            })
        };
        let extra = format!(
            ", eventModeUsed={eventModeUsed}, earlyReturnAllowed={earlyReturnAllowed}, nRequiredIntermediateVariables={nRequiredIntermediateVariables}, intermediateUpdate={}",
            if intermediateUpdate.is_some() { "set" } else { "NULL" }
        );
        // SAFETY: strings per the FMI contract (module doc).
        unsafe {
            instantiate(
                func,
                Interface::CoSimulation,
                instanceName,
                instantiationToken,
                resourcePath,
                visible,
                loggingOn,
                instanceEnvironment,
                logMessage,
                &extra,
                check,
            )
        }
    })
}

/// `fmi3InstantiateScheduledExecution`: the FMUs provide no Scheduled Execution; NULL, with the
/// reason logged.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: Option<fmi3LogMessageCallback>,
    clockUpdate: Option<fmi3ClockUpdateCallback>,
    lockPreemption: Option<fmi3LockPreemptionCallback>,
    unlockPreemption: Option<fmi3UnlockPreemptionCallback>,
) -> fmi3Instance {
    let _ = (clockUpdate, lockPreemption, unlockPreemption);
    guard(ptr::null_mut(), || {
        // SAFETY: strings per the FMI contract (module doc).
        unsafe {
            instantiate(
                Func::InstantiateScheduledExecution,
                Interface::ScheduledExecution,
                instanceName,
                instantiationToken,
                resourcePath,
                visible,
                loggingOn,
                instanceEnvironment,
                logMessage,
                "",
                |_| {
                    Err("the FMUs provide no Scheduled Execution (modelDescription.xml has no <ScheduledExecution> element): instantiate for Co-Simulation or Model Exchange".into())
                },
            )
        }
    })
}

/// `fmi3FreeInstance`: frees the instance and every FMU state it still owns; NULL is a no-op.
/// Refused (nothing freed) from inside the instance's own intermediate update.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    guard((), || {
        // SAFETY: `instance` per the FMI contract (module doc).
        let Some(comp) = (unsafe { Component::from_ptr(instance) }) else {
            return;
        };
        if comp.free_requested {
            return; // already freed by its logger, effective when that delivery ends
        }
        comp.logger
            .log(fmi3Status::fmi3OK, Category::Calls, "fmi3FreeInstance()");
        let allowed = comp.check(Func::FreeInstance).is_ok();
        if comp.delivering {
            comp.free_requested = allowed;
            return;
        }
        let p: *mut Component = comp;
        // SAFETY: `p` is the live component and `comp` is not used after this line.
        let freed = unsafe { deliver(p) };
        if allowed && !freed {
            // SAFETY: `instance` came from Box::into_raw in fmi3Instantiate*; by the FMI
            // contract it is not used after this call.
            unsafe { Component::free(p) };
        }
    })
}

/// `fmi3EnterInitializationMode`: the experiment (FMI 2.0's `fmi2SetupExperiment`: the
/// tolerance clamped to [1e-13, 1e-3] with a warning) and → initialization mode.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    toleranceDefined: fmi3Boolean,
    tolerance: fmi3Float64,
    startTime: fmi3Float64,
    stopTimeDefined: fmi3Boolean,
    stopTime: fmi3Float64,
) -> fmi3Status {
    let body = |comp: &mut Component| {
        let tolerance = (toleranceDefined != fmi3False).then_some(tolerance);
        let stop = (stopTimeDefined != fmi3False).then_some(stopTime);
        let report = comp.instance.setup_experiment(tolerance, startTime, stop)?;
        comp.instance.enter_initialization()?;
        comp.state = State::InitializationMode;
        Ok(report)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(instance, Func::EnterInitializationMode, format_args!(
            "toleranceDefined={toleranceDefined}, tolerance={tolerance}, startTime={startTime}, stopTimeDefined={stopTimeDefined}, stopTime={stopTime}"
        ), body)
    }
}

/// `fmi3ExitInitializationMode`: → step mode (Co-Simulation without event mode), event mode
/// (Co-Simulation with event mode, Model Exchange).
#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    let body = |comp: &mut Component| {
        comp.instance.exit_initialization()?;
        comp.state = match comp.interface {
            Interface::CoSimulation if !comp.cs.event_mode_used => State::StepMode,
            _ => State::EventMode,
        };
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            Func::ExitInitializationMode,
            format_args!(""),
            body,
        )
    }
}

/// `fmi3EnterEventMode`: → event mode (Co-Simulation: only if the importer said it uses event
/// mode, `eventModeUsed`).
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    let func = Func::EnterEventMode;
    let body = |comp: &mut Component| {
        if comp.interface == Interface::CoSimulation && !comp.cs.event_mode_used {
            return Err(error(
                func,
                "fmi3InstantiateCoSimulation was called with eventModeUsed = false: event mode is not used".into(),
            ));
        }
        comp.instance.me_enter_event_mode();
        comp.state = State::EventMode;
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, func, format_args!(""), body) }
}

/// `fmi3Terminate`: → terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    let body = |comp: &mut Component| {
        comp.state = State::Terminated;
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, Func::Terminate, format_args!(""), body) }
}

/// `fmi3Reset`: start values, → instantiated (also out of terminated after an error).
#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    let body = |comp: &mut Component| {
        comp.instance.reset();
        comp.sync_event_logging();
        comp.state = State::Instantiated;
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, Func::Reset, format_args!(""), body) }
}

// --------------------------------------------------------------------- getting and setting

/// The check of `nValues` against the value references: every variable is a scalar, so there
/// is one value per value reference.
fn scalars(func: Func, nvr: usize, n_values: usize) -> Result<(), FmuError> {
    if n_values == nvr {
        Ok(())
    } else {
        Err(error(
            func,
            format!(
                "nValues = {n_values}, but the {nvr} value references are of scalar variables: nValues must be {nvr}"
            ),
        ))
    }
}

/// In intermediate update mode, the check that `vr` may be accessed: it is among the
/// importer's `requiredIntermediateVariables`, and the callback's flags allow the access (`set`:
/// a set, which must also be of an input; else a get).
pub(crate) fn intermediate_access(
    comp: &Component,
    func: Func,
    vr: u32,
    set: bool,
) -> Result<(), FmuError> {
    if comp.state != State::IntermediateUpdateMode {
        return Ok(());
    }
    let kind = comp.instance.kind();
    let name = kind.variable_fmi3(vr).map_or("?", |d| d.name);
    let Some(update) = comp.update else {
        return Err(error(func, "no intermediate update is in progress".into()));
    };
    if !comp.cs.required.contains(&vr) {
        return Err(error(
            func,
            format!(
                "variable {name} (value reference {vr}) is not among the requiredIntermediateVariables of fmi3InstantiateCoSimulation: in Intermediate Update Mode only those may be accessed"
            ),
        ));
    }
    let input = kind
        .variable_fmi3(vr)
        .is_some_and(|d| d.causality == Causality::Input);
    if set && !(update.set_requested && input) {
        return Err(error(
            func,
            format!(
                "variable {name}: in Intermediate Update Mode only inputs may be set, and only where the callback says intermediateVariableSetRequested = true"
            ),
        ));
    }
    if !set && !update.get_allowed {
        return Err(error(
            func,
            format!("variable {name}: this intermediate update says intermediateVariableGetAllowed = false"),
        ));
    }
    Ok(())
}

/// The body of the `fmi3Get{Float64,Int32,Boolean}` functions.
///
/// # Safety
/// As the module doc: `vr` has `nvr` elements and `value` `nValues`.
unsafe fn get_values<T>(
    instance: fmi3Instance,
    func: Func,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *mut T,
    n_values: usize,
    get: impl Fn(&mut Instance, u32) -> Result<T, FmuError>,
) -> fmi3Status {
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: `vr` has nvr elements (NULL checked there).
        let vrs = unsafe { in_array(vr, nvr, func, "valueReferences[]") }?;
        scalars(func, nvr, n_values)?;
        out_array(value, nvr, func, "values[]")?;
        // (Model Exchange: the outputs of the time, states and inputs set last)
        comp.instance.refresh_outputs()?;
        for (i, &r) in vrs.iter().enumerate() {
            intermediate_access(comp, func, r, false)?;
            let x = get(&mut comp.instance, r)?;
            // SAFETY: `value` is non-NULL and aligned (checked) and has nvr > i elements.
            unsafe { value.add(i).write(x) };
        }
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            func,
            format_args!("nValueReferences={nvr}, nValues={n_values}"),
            body,
        )
    }
}

/// The body of the `fmi3Set{Float64,Int32,Boolean}` functions; the phase follows the state.
///
/// # Safety
/// As the module doc: `vr` has `nvr` elements and `value` `nValues`.
unsafe fn set_values<T: Copy>(
    instance: fmi3Instance,
    func: Func,
    vr: *const fmi3ValueReference,
    nvr: usize,
    value: *const T,
    n_values: usize,
    set: impl Fn(&mut Instance, u32, T, crate::instance::Phase) -> Result<(), FmuError>,
) -> fmi3Status {
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: `vr` and `value` have nvr elements (NULL checked there).
        let (vrs, values) = unsafe {
            scalars(func, nvr, n_values)?;
            (
                in_array(vr, nvr, func, "valueReferences[]")?,
                in_array(value, nvr, func, "values[]")?,
            )
        };
        let Some(phase) = comp.phase() else {
            return Err(error(
                func,
                format!("no phase for state {}", comp.state.name()),
            ));
        };
        for (&r, &v) in vrs.iter().zip(values) {
            intermediate_access(comp, func, r, true)?;
            set(&mut comp.instance, r, v, phase)?;
            if let Some(update) = comp.update.as_mut() {
                update.inputs_set = true;
            }
        }
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            func,
            format_args!("nValueReferences={nvr}, nValues={n_values}"),
            body,
        )
    }
}

/// `fmi3GetFloat64`
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_values(
            instance,
            Func::GetFloat64,
            valueReferences,
            nValueReferences,
            values,
            nValues,
            Instance::fmi3_get_real,
        )
    }
}

/// `fmi3SetFloat64`: finite values only.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        set_values(
            instance,
            Func::SetFloat64,
            valueReferences,
            nValueReferences,
            values,
            nValues,
            Instance::fmi3_set_real,
        )
    }
}

/// `fmi3GetInt32` (the selectors `drive`, `configuration`, the work limit, the modes and the
/// event count).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    let get = |i: &mut Instance, r: u32| {
        i.fmi3_check_type(r, VarType::Integer, "fmi2GetInteger")?;
        i.get_integer(r)
    };
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_values(
            instance,
            Func::GetInt32,
            valueReferences,
            nValueReferences,
            values,
            nValues,
            get,
        )
    }
}

/// `fmi3SetInt32`
#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    let set = |i: &mut Instance, r: u32, v: i32, phase| {
        i.fmi3_check_type(r, VarType::Integer, "fmi2SetInteger")?;
        i.set_integer(r, v, phase)
    };
    // SAFETY: FMI contract (module doc).
    unsafe {
        set_values(
            instance,
            Func::SetInt32,
            valueReferences,
            nValueReferences,
            values,
            nValues,
            set,
        )
    }
}

/// `fmi3GetBoolean` (written as 0 or 1).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    let get = |i: &mut Instance, r: u32| {
        i.fmi3_check_type(r, VarType::Boolean, "fmi3GetBoolean")?;
        i.get_boolean(r).map(u8::from)
    };
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_values(
            instance,
            Func::GetBoolean,
            valueReferences,
            nValueReferences,
            values,
            nValues,
            get,
        )
    }
}

/// `fmi3SetBoolean` (any byte but 0 is true).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    let set = |i: &mut Instance, r: u32, v: u8, phase| {
        i.fmi3_check_type(r, VarType::Boolean, "fmi3SetBoolean")?;
        i.set_boolean(r, v != fmi3False, phase)
    };
    // SAFETY: FMI contract (module doc).
    unsafe {
        set_values(
            instance,
            Func::SetBoolean,
            valueReferences,
            nValueReferences,
            values,
            nValues,
            set,
        )
    }
}

/// The answer of a function for a type the models have no variables of: `fmi3Error` naming the
/// function, the type and, for a value reference given, its variable.
///
/// # Safety
/// `vr` is NULL or has `nvr` elements.
unsafe fn no_such_type(
    instance: fmi3Instance,
    func: Func,
    type_name: &'static str,
    vr: *const fmi3ValueReference,
    nvr: usize,
) -> fmi3Status {
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: `vr` has nvr elements (NULL checked there).
        let vrs = unsafe { in_array(vr, nvr, func, "valueReferences[]") }?;
        let kind = comp.instance.kind();
        let which = match vrs.first().map(|&r| (r, kind.variable_fmi3(r))) {
            Some((r, Some(d))) => format!(
                ": value reference {r} is variable {}, an fmi3{}",
                d.name,
                match d.ty {
                    VarType::Real => "Float64",
                    VarType::Integer => "Int32",
                    VarType::Boolean => "Boolean",
                }
            ),
            Some((r, None)) => format!(": value reference {r} is no variable of the model"),
            None => String::new(),
        };
        Err(error(
            func,
            format!(
                "model {} has no {type_name} variables (its variables are Float64, Int32 and Boolean){which}",
                kind.def().identifier
            ),
        ))
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, func, format_args!("nValueReferences={nvr}"), body) }
}

/// Defines the getters and setters of the types the models have no variables of.
macro_rules! absent_types {
    ($($get:ident $getf:ident $set:ident $setf:ident $t:ty, $name:literal;)*) => {$(
        #[doc = concat!("`", stringify!($get), "`: the models have no ", $name, " variables (fmi3Error).")]
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut $t,
            nValues: usize,
        ) -> fmi3Status {
            let _ = (values, nValues);
            // SAFETY: FMI contract (module doc).
            unsafe { no_such_type(instance, Func::$getf, $name, valueReferences, nValueReferences) }
        }

        #[doc = concat!("`", stringify!($set), "`: the models have no ", $name, " variables (fmi3Error).")]
        #[no_mangle]
        pub unsafe extern "C" fn $set(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const $t,
            nValues: usize,
        ) -> fmi3Status {
            let _ = (values, nValues);
            // SAFETY: FMI contract (module doc).
            unsafe { no_such_type(instance, Func::$setf, $name, valueReferences, nValueReferences) }
        }
    )*};
}

absent_types! {
    fmi3GetFloat32 GetFloat32 fmi3SetFloat32 SetFloat32 fmi3Float32, "Float32";
    fmi3GetInt8 GetInt8 fmi3SetInt8 SetInt8 fmi3Int8, "Int8";
    fmi3GetUInt8 GetUInt8 fmi3SetUInt8 SetUInt8 fmi3UInt8, "UInt8";
    fmi3GetInt16 GetInt16 fmi3SetInt16 SetInt16 fmi3Int16, "Int16";
    fmi3GetUInt16 GetUInt16 fmi3SetUInt16 SetUInt16 fmi3UInt16, "UInt16";
    fmi3GetUInt32 GetUInt32 fmi3SetUInt32 SetUInt32 fmi3UInt32, "UInt32";
    fmi3GetInt64 GetInt64 fmi3SetInt64 SetInt64 fmi3Int64, "Int64";
    fmi3GetUInt64 GetUInt64 fmi3SetUInt64 SetUInt64 fmi3UInt64, "UInt64";
    fmi3GetString GetString fmi3SetString SetString fmi3String, "String";
}

/// `fmi3GetBinary`: the models have no Binary variables (fmi3Error).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *mut usize,
    values: *mut fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    let _ = (valueSizes, values, nValues);
    // SAFETY: FMI contract (module doc).
    unsafe {
        no_such_type(
            instance,
            Func::GetBinary,
            "Binary",
            valueReferences,
            nValueReferences,
        )
    }
}

/// `fmi3SetBinary`: the models have no Binary variables (fmi3Error).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *const usize,
    values: *const fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    let _ = (valueSizes, values, nValues);
    // SAFETY: FMI contract (module doc).
    unsafe {
        no_such_type(
            instance,
            Func::SetBinary,
            "Binary",
            valueReferences,
            nValueReferences,
        )
    }
}

/// `fmi3GetClock`: the models have no clocks (fmi3Error).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Clock,
) -> fmi3Status {
    let _ = values;
    // SAFETY: FMI contract (module doc).
    unsafe {
        no_such_type(
            instance,
            Func::GetClock,
            "Clock",
            valueReferences,
            nValueReferences,
        )
    }
}

/// `fmi3SetClock`: the models have no clocks (fmi3Error).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Clock,
) -> fmi3Status {
    let _ = values;
    // SAFETY: FMI contract (module doc).
    unsafe {
        no_such_type(
            instance,
            Func::SetClock,
            "Clock",
            valueReferences,
            nValueReferences,
        )
    }
}

/// The answer of a function that does not apply to these models: `fmi3Error` naming the
/// function and why.
///
/// # Safety
/// As [`with_component`].
pub(crate) unsafe fn not_provided(
    instance: fmi3Instance,
    func: Func,
    why: &'static str,
) -> fmi3Status {
    let body = |_: &mut Component| Err(error(func, why.into()));
    // SAFETY: forwarded contract.
    unsafe { with_component(instance, func, format_args!(""), body) }
}

/// Defines functions that do not apply, by their full signatures.
macro_rules! not_provided {
    ($($name:ident $func:ident ($($arg:ident: $t:ty),*) $why:literal;)*) => {$(
        #[doc = concat!("`", stringify!($name), "`: ", $why, " (fmi3Error).")]
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance, $($arg: $t),*) -> fmi3Status {
            let _ = ($($arg,)*);
            // SAFETY: FMI contract (module doc).
            unsafe { not_provided(instance, Func::$func, $why) }
        }
    )*};
}

not_provided! {
    fmi3GetNumberOfVariableDependencies GetNumberOfVariableDependencies
        (valueReference: fmi3ValueReference, nDependencies: *mut usize)
        "not provided (providesPerElementDependencies = false): the dependencies are the <ModelStructure> of modelDescription.xml";
    fmi3GetVariableDependencies GetVariableDependencies
        (dependent: fmi3ValueReference, elementIndicesOfDependent: *mut usize,
         independents: *mut fmi3ValueReference, elementIndicesOfIndependents: *mut usize,
         dependencyKinds: *mut fmi3DependencyKind, nDependencies: usize)
        "not provided (providesPerElementDependencies = false): the dependencies are the <ModelStructure> of modelDescription.xml";
    fmi3GetDirectionalDerivative GetDirectionalDerivative
        (unknowns: *const fmi3ValueReference, nUnknowns: usize, knowns: *const fmi3ValueReference,
         nKnowns: usize, seed: *const fmi3Float64, nSeed: usize, sensitivity: *mut fmi3Float64,
         nSensitivity: usize)
        "not provided (providesDirectionalDerivatives = false)";
    fmi3GetAdjointDerivative GetAdjointDerivative
        (unknowns: *const fmi3ValueReference, nUnknowns: usize, knowns: *const fmi3ValueReference,
         nKnowns: usize, seed: *const fmi3Float64, nSeed: usize, sensitivity: *mut fmi3Float64,
         nSensitivity: usize)
        "not provided (providesAdjointDerivatives = false)";
    fmi3EnterConfigurationMode EnterConfigurationMode ()
        "the models have no structural parameters: there is nothing to configure";
    fmi3ExitConfigurationMode ExitConfigurationMode ()
        "the models have no structural parameters: there is nothing to configure";
    fmi3GetIntervalDecimal GetIntervalDecimal
        (valueReferences: *const fmi3ValueReference, nValueReferences: usize,
         intervals: *mut fmi3Float64, qualifiers: *mut fmi3IntervalQualifier)
        "the models have no clocks";
    fmi3GetIntervalFraction GetIntervalFraction
        (valueReferences: *const fmi3ValueReference, nValueReferences: usize,
         counters: *mut fmi3UInt64, resolutions: *mut fmi3UInt64,
         qualifiers: *mut fmi3IntervalQualifier)
        "the models have no clocks";
    fmi3GetShiftDecimal GetShiftDecimal
        (valueReferences: *const fmi3ValueReference, nValueReferences: usize,
         shifts: *mut fmi3Float64)
        "the models have no clocks";
    fmi3GetShiftFraction GetShiftFraction
        (valueReferences: *const fmi3ValueReference, nValueReferences: usize,
         counters: *mut fmi3UInt64, resolutions: *mut fmi3UInt64)
        "the models have no clocks";
    fmi3SetIntervalDecimal SetIntervalDecimal
        (valueReferences: *const fmi3ValueReference, nValueReferences: usize,
         intervals: *const fmi3Float64)
        "the models have no clocks";
    fmi3SetIntervalFraction SetIntervalFraction
        (valueReferences: *const fmi3ValueReference, nValueReferences: usize,
         counters: *const fmi3UInt64, resolutions: *const fmi3UInt64)
        "the models have no clocks";
    fmi3SetShiftDecimal SetShiftDecimal
        (valueReferences: *const fmi3ValueReference, nValueReferences: usize,
         shifts: *const fmi3Float64)
        "the models have no clocks";
    fmi3SetShiftFraction SetShiftFraction
        (valueReferences: *const fmi3ValueReference, nValueReferences: usize,
         counters: *const fmi3UInt64, resolutions: *const fmi3UInt64)
        "the models have no clocks";
    fmi3ActivateModelPartition ActivateModelPartition
        (clockReference: fmi3ValueReference, activationTime: fmi3Float64)
        "the FMUs provide no Scheduled Execution";
}

// ------------------------------------------------------------------------- the FMU state

/// `fmi3GetFMUState`: `*FMUState == NULL` → a new snapshot; otherwise `*FMUState` must be a
/// snapshot of this instance, which is overwritten. The snapshot remembers the state of the
/// state machine it was taken in.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    let func = Func::GetFMUState;
    let body = |comp: &mut Component| {
        out_array(FMUState, 1, func, "FMUState")?;
        // SAFETY: non-NULL and aligned (checked); FMI contract: points to an fmi3FMUState.
        let current = unsafe { FMUState.read() };
        let copy = comp.instance.clone();
        let taken_in = Some(comp.state);
        if current.is_null() {
            let p = comp.new_snapshot(copy, taken_in);
            // SAFETY: as for the read above.
            unsafe { FMUState.write(p) };
        } else {
            let s = comp.snapshot(current, func)?;
            s.instance = copy;
            s.taken_in = taken_in;
        }
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, func, format_args!("FMUState={FMUState:p}"), body) }
}

/// `fmi3SetFMUState`: restores a snapshot of this instance, in the state
/// `Component::restored_state` says.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
) -> fmi3Status {
    let func = Func::SetFMUState;
    let body = |comp: &mut Component| {
        let (copy, taken_in) = {
            let s = comp.snapshot(FMUState, func)?;
            (s.instance.clone(), s.taken_in)
        };
        comp.state = comp.restored_state(copy.is_initialized(), taken_in);
        comp.instance = copy;
        comp.sync_event_logging();
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, func, format_args!("FMUState={FMUState:p}"), body) }
}

/// `fmi3FreeFMUState`: frees a snapshot of this instance and sets `*FMUState = NULL`; a NULL
/// snapshot is ignored.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    let func = Func::FreeFMUState;
    let body = |comp: &mut Component| {
        if FMUState.is_null() {
            return Ok(Report::Ok);
        }
        out_array(FMUState, 1, func, "FMUState")?;
        // SAFETY: non-NULL and aligned (checked); FMI contract: points to an fmi3FMUState.
        let current = unsafe { FMUState.read() };
        if !current.is_null() {
            comp.free_snapshot(current, func)?;
            // SAFETY: as for the read above.
            unsafe { FMUState.write(ptr::null_mut()) };
        }
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, func, format_args!("FMUState={FMUState:p}"), body) }
}

/// `fmi3SerializedFMUStateSize`
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    let func = Func::SerializedFMUStateSize;
    let body = |comp: &mut Component| {
        out_array(size, 1, func, "size")?;
        let n = comp.snapshot(FMUState, func)?.instance.to_bytes().len();
        // SAFETY: non-NULL and aligned (checked); FMI contract: points to a size_t.
        unsafe { size.write(n) };
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, func, format_args!("FMUState={FMUState:p}"), body) }
}

/// `fmi3SerializeFMUState`: `size` must be at least `fmi3SerializedFMUStateSize` (the bytes are
/// FMI 2.0's serialized FMU state: either interface reads the other's).
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    serializedState: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    let func = Func::SerializeFMUState;
    let body = |comp: &mut Component| {
        let bytes = comp.snapshot(FMUState, func)?.instance.to_bytes();
        if size < bytes.len() {
            return Err(error(
                func,
                format!(
                    "size = {size} is smaller than the serialized state ({} bytes, see fmi3SerializedFMUStateSize)",
                    bytes.len()
                ),
            ));
        }
        out_array(serializedState, bytes.len(), func, "serializedState[]")?;
        if !bytes.is_empty() {
            // SAFETY: `serializedState` is non-NULL (checked) with size >= bytes.len() bytes
            // (FMI contract), and cannot overlap `bytes`, which was just allocated.
            unsafe { ptr::copy_nonoverlapping(bytes.as_ptr(), serializedState, bytes.len()) };
        }
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            func,
            format_args!("FMUState={FMUState:p}, size={size}"),
            body,
        )
    }
}

/// `fmi3DeserializeFMUState`: always a new snapshot of this instance (`*FMUState` is output only).
#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    serializedState: *const fmi3Byte,
    size: usize,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    let func = Func::DeserializeFMUState;
    let body = |comp: &mut Component| {
        out_array(FMUState, 1, func, "FMUState")?;
        // SAFETY: FMI contract: `serializedState` has `size` bytes (NULL checked there).
        let bytes = unsafe { in_array(serializedState, size, func, "serializedState[]") }?;
        let mut copy = Instance::from_bytes(comp.instance.kind(), bytes)?;
        copy.set_model_exchange(comp.interface == Interface::ModelExchange);
        let p = comp.new_snapshot(copy, None);
        // SAFETY: non-NULL and aligned (checked); FMI contract: points to an fmi3FMUState.
        unsafe { FMUState.write(p) };
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            func,
            format_args!("size={size}, FMUState={FMUState:p}"),
            body,
        )
    }
}

// ------------------------------------------------------------------------ event mode

/// `fmi3EvaluateDiscreteStates`: `providesEvaluateDiscreteStates = false`, so the function is
/// ignored (§2.3, event mode: "else function is ignored"): fmi3OK, nothing changes.
#[no_mangle]
pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(instance: fmi3Instance) -> fmi3Status {
    let body = |_: &mut Component| Ok(Report::Ok);
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            Func::EvaluateDiscreteStates,
            format_args!(""),
            body,
        )
    }
}

/// `fmi3UpdateDiscreteStates`. Model Exchange: the mode decision at this instant (FMI 2.0's
/// `fmi2NewDiscreteStates`, `Instance::me_new_discrete_states`). Co-Simulation: the step that
/// returned at the event has already decided the mode there, and an input set in event mode
/// acts from this instant in the next step (a mode it makes inconsistent is that step's first
/// event, at this instant): nothing is left to update. No time events; the simulation never
/// asks to stop.
#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    instance: fmi3Instance,
    discreteStatesNeedUpdate: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    nominalsOfContinuousStatesChanged: *mut fmi3Boolean,
    valuesOfContinuousStatesChanged: *mut fmi3Boolean,
    nextEventTimeDefined: *mut fmi3Boolean,
    nextEventTime: *mut fmi3Float64,
) -> fmi3Status {
    let func = Func::UpdateDiscreteStates;
    let body = |comp: &mut Component| {
        out_array(
            discreteStatesNeedUpdate,
            1,
            func,
            "discreteStatesNeedUpdate",
        )?;
        out_array(terminateSimulation, 1, func, "terminateSimulation")?;
        out_array(
            nominalsOfContinuousStatesChanged,
            1,
            func,
            "nominalsOfContinuousStatesChanged",
        )?;
        out_array(
            valuesOfContinuousStatesChanged,
            1,
            func,
            "valuesOfContinuousStatesChanged",
        )?;
        out_array(nextEventTimeDefined, 1, func, "nextEventTimeDefined")?;
        out_array(nextEventTime, 1, func, "nextEventTime")?;
        let (again, changed) = match comp.interface {
            Interface::ModelExchange => {
                let info = comp.instance.me_new_discrete_states()?;
                (
                    info.new_discrete_states_needed,
                    info.values_of_continuous_states_changed,
                )
            }
            _ => (false, false),
        };
        // SAFETY: every pointer is non-NULL and aligned (checked); FMI contract: they point
        // to values of their types.
        unsafe {
            discreteStatesNeedUpdate.write(again.into());
            terminateSimulation.write(fmi3False);
            nominalsOfContinuousStatesChanged.write(fmi3False);
            valuesOfContinuousStatesChanged.write(changed.into());
            nextEventTimeDefined.write(fmi3False);
            nextEventTime.write(0.0);
        }
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, func, format_args!(""), body) }
}

/// The state of an intermediate update the callback is told (for `super::cosimulation`).
pub(crate) fn new_update(get_allowed: bool, set_requested: bool) -> Update {
    Update {
        get_allowed,
        set_requested,
        inputs_set: false,
    }
}
