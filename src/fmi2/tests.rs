//! Unit tests of the FFI layer that need its internals: the table's consistency, the log
//! categories, the '%' escape, the panic guard and the snapshot bookkeeping. The exported
//! functions are called directly here (same crate); `tests/fmi_state_machine.rs` goes through
//! the real shared library.

use std::ffi::{c_char, c_int, c_void, CStr};
use std::ptr;
use std::sync::Mutex;

use super::component::{escape_format, with_component, Category, Component};
use super::exports::*;
use super::states::{Func, State, STATE_TABLE};
use super::types::*;
use crate::instance::{FmuError, Report};
use leadscrew_models::table::LOG_CATEGORIES;
use leadscrew_models::ModelKind;

/// Log lines seen by [`capture`]: (status, category, message).
type Log = Mutex<Vec<(c_int, String, String)>>;

/// A logger with the five fixed arguments only; called through the variadic pointer type (fine
/// for reading the fixed arguments on the supported ABIs, see tests/fmi_state_machine.rs).
extern "C" fn capture(
    env: *mut c_void,
    _name: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: `env` is the &Log of the test that instantiated; the strings are NUL-terminated.
    let (log, category, message) = unsafe {
        (
            &*(env as *const Log),
            CStr::from_ptr(category).to_string_lossy().into_owned(),
            CStr::from_ptr(message).to_string_lossy().into_owned(),
        )
    };
    if let Ok(mut v) = log.lock() {
        v.push((status, category, message));
    }
}

fn callbacks(log: &Log) -> fmi2CallbackFunctions {
    type Fixed = extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char);
    // SAFETY: same size (function pointers); see `capture`.
    let logger = unsafe { std::mem::transmute::<Fixed, fmi2CallbackLogger>(capture) };
    fmi2CallbackFunctions {
        logger: Some(logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: log as *const Log as *mut c_void,
    }
}

fn instantiate(log: &Log, kind: ModelKind) -> fmi2Component {
    let cb = callbacks(log);
    let guid = std::ffi::CString::new(kind.def().guid).expect("GUID");
    // SAFETY: valid strings and callbacks.
    let c = unsafe {
        fmi2Instantiate(
            c"unit".as_ptr(),
            fmi2Type::fmi2CoSimulation,
            guid.as_ptr(),
            ptr::null(),
            &cb,
            fmi2False,
            fmi2False,
        )
    };
    assert!(!c.is_null());
    c
}

#[test]
fn table_rows_are_named_after_their_function() {
    assert_eq!(STATE_TABLE.len(), 34);
    for (i, rule) in STATE_TABLE.iter().enumerate() {
        assert_eq!(rule.func as usize, i);
        assert_eq!(rule.name, format!("fmi2{:?}", rule.func));
    }
    // stepInProgress and fatal never happen; the states every instance can be in allow at least
    // FreeInstance (except the two that never happen).
    for s in State::ALL {
        let free = Func::FreeInstance.allowed_in(s);
        assert_eq!(
            free,
            !matches!(s, State::StepInProgress | State::Fatal),
            "{s:?}"
        );
    }
}

#[test]
fn categories_match_the_model_description() {
    assert_eq!(Category::ALL.len(), LOG_CATEGORIES.len());
    for (cat, (name, _)) in Category::ALL.iter().zip(LOG_CATEGORIES) {
        assert_eq!(cat.c_name().to_str().expect("utf8"), *name);
    }
}

#[test]
fn percent_signs_are_doubled() {
    assert_eq!(
        escape_format("100% of %s").to_str().expect("utf8"),
        "100%% of %%s"
    );
    assert_eq!(escape_format("a\0b").to_str().expect("utf8"), "a\\0b");
}

#[test]
fn a_panic_becomes_an_error_and_the_error_state() {
    let log = Log::default();
    let c = instantiate(&log, ModelKind::Basic);
    let body = |_: &mut Component| -> Result<Report, FmuError> { panic!("boom 100%") };
    // SAFETY: `c` is a live component.
    let status = unsafe { with_component(c, Func::SetReal, format_args!(""), body) };
    assert_eq!(status, fmi2Status::fmi2Error);
    // SAFETY: `c` is a live component, not used elsewhere meanwhile.
    let state = unsafe { Component::from_ptr(c) }.map(|comp| comp.state);
    assert_eq!(state, Some(State::Error));
    let lines = log.lock().expect("log").clone();
    assert!(
        lines.iter().any(|(s, cat, m)| *s == 3
            && cat == "logStatusError"
            && m == "fmi2SetReal: internal error: boom 100%%"),
        "{lines:?}"
    );
    // SAFETY: `c` is live and freed once.
    unsafe {
        assert_eq!(fmi2Reset(c), fmi2Status::fmi2OK);
        fmi2FreeInstance(c);
    }
}

#[test]
fn snapshots_are_tracked_and_freed() {
    let log = Log::default();
    let c = instantiate(&log, ModelKind::Antibacklash);
    let count = |c| {
        // SAFETY: `c` is a live component.
        unsafe { Component::from_ptr(c) }.map(|comp| comp.snapshot_count())
    };
    let mut a: fmi2FMUstate = ptr::null_mut();
    let mut b: fmi2FMUstate = ptr::null_mut();
    // SAFETY: `c` is live; the state pointers are valid.
    unsafe {
        assert_eq!(fmi2GetFMUstate(c, &mut a), fmi2Status::fmi2OK);
        assert_eq!(fmi2GetFMUstate(c, &mut b), fmi2Status::fmi2OK);
        assert_eq!(count(c), Some(2));
        let before = a;
        assert_eq!(fmi2GetFMUstate(c, &mut a), fmi2Status::fmi2OK);
        assert_eq!(a, before, "overwritten in place");
        assert_eq!(count(c), Some(2));
        assert_eq!(fmi2FreeFMUstate(c, &mut a), fmi2Status::fmi2OK);
        assert!(a.is_null());
        assert_eq!(count(c), Some(1));
        // `b` is freed by fmi2FreeInstance.
        fmi2FreeInstance(c);
    }
}

#[test]
fn lifecycle_through_the_rust_functions() {
    let log = Log::default();
    let c = instantiate(&log, ModelKind::Basic);
    // SAFETY: `c` is live; arrays match their counts.
    unsafe {
        assert_eq!(
            fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
            fmi2Status::fmi2OK
        );
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status::fmi2OK);
        let vr = [leadscrew_models::vr::THETA];
        let mut x = [f64::NAN];
        assert_eq!(
            fmi2GetReal(c, vr.as_ptr(), 1, x.as_mut_ptr()),
            fmi2Status::fmi2OK
        );
        assert!(x[0].is_finite());
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Status::fmi2OK);
        assert_eq!(
            fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
            fmi2Status::fmi2Error
        );
        assert_eq!(fmi2Terminate(c), fmi2Status::fmi2OK);
        fmi2FreeInstance(c);
        fmi2FreeInstance(ptr::null_mut());
        assert_eq!(fmi2Terminate(ptr::null_mut()), fmi2Status::fmi2Error);
    }
    let lines = log.lock().expect("log").clone();
    assert!(lines
        .iter()
        .any(|(_, _, m)| m == "fmi2SetupExperiment: Illegal call sequence (state stepComplete)"));
}
