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
    assert_eq!(STATE_TABLE.len(), 44);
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

/// What a re-entrant logger does when it receives a `logEvents` message.
#[derive(Clone, Copy, PartialEq)]
enum Reenter {
    /// read θ, `events` and the last successful time of the instance that is logging
    Read,
    /// free the instance, then try to read from it
    Free,
}

/// What [`reentrant`] saw at one message: the message, θ, `events` and the last successful
/// time it read, and the statuses of the three reads.
type Seen = (String, f64, i32, f64, [c_int; 3]);

/// The environment of [`reentrant`]: the instance it calls back into, what it does, and what
/// it saw.
struct Reentrant {
    comp: std::sync::atomic::AtomicPtr<c_void>,
    what: Reenter,
    seen: Mutex<Vec<Seen>>,
    freed: std::sync::atomic::AtomicBool,
}

extern "C" fn reentrant(
    env: *mut c_void,
    _name: *const c_char,
    _status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: `env` is the &Reentrant of the test; the strings are NUL-terminated.
    let (r, category, message) = unsafe {
        (
            &*(env as *const Reentrant),
            CStr::from_ptr(category).to_string_lossy().into_owned(),
            CStr::from_ptr(message).to_string_lossy().into_owned(),
        )
    };
    if category != "logEvents" {
        return;
    }
    let c = r.comp.load(std::sync::atomic::Ordering::SeqCst);
    if r.what == Reenter::Free && !r.freed.swap(true, std::sync::atomic::Ordering::SeqCst) {
        // SAFETY: the instance of the test, freed once.
        unsafe { fmi2FreeInstance(c) };
    }
    let (mut theta, mut events, mut last) = (f64::NAN, -1, f64::NAN);
    // SAFETY: `c` is the test's instance (live, or freed by this logger just now, which the
    // FMU answers with fmi2Error while its delivery lasts); arrays match their counts.
    let statuses = unsafe {
        [
            fmi2GetReal(c, [leadscrew_models::vr::THETA].as_ptr(), 1, &mut theta) as c_int,
            fmi2GetInteger(c, [leadscrew_models::vr::EVENTS].as_ptr(), 1, &mut events) as c_int,
            fmi2GetRealStatus(c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut last) as c_int,
        ]
    };
    if let Ok(mut v) = r.seen.lock() {
        v.push((message, theta, events, last, statuses));
    }
}

/// Runs the basic stick-slip (ω_in 2 rad/s, F_load −50 N) for 5 ms in 1 ms steps with every log
/// category on and [`reentrant`] as the logger; returns what it saw and the doStep statuses.
fn run_reentrant(what: Reenter) -> (Vec<Seen>, Vec<fmi2Status>) {
    type Fixed = extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char);
    let r = Reentrant {
        comp: std::sync::atomic::AtomicPtr::new(ptr::null_mut()),
        what,
        seen: Mutex::new(Vec::new()),
        freed: std::sync::atomic::AtomicBool::new(false),
    };
    // SAFETY: same size (function pointers); see `capture`.
    let logger = unsafe { std::mem::transmute::<Fixed, fmi2CallbackLogger>(reentrant) };
    let cb = fmi2CallbackFunctions {
        logger: Some(logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: &r as *const Reentrant as *mut c_void,
    };
    let guid = std::ffi::CString::new(ModelKind::Basic.def().guid).expect("GUID");
    let mut statuses = Vec::new();
    // SAFETY: valid strings, callbacks and arrays; `c` is used only while live.
    unsafe {
        let c = fmi2Instantiate(
            c"reentrant".as_ptr(),
            fmi2Type::fmi2CoSimulation,
            guid.as_ptr(),
            ptr::null(),
            &cb,
            fmi2False,
            fmi2True,
        );
        assert!(!c.is_null());
        r.comp.store(c, std::sync::atomic::Ordering::SeqCst);
        let vr = [leadscrew_models::vr::OMEGA_IN, leadscrew_models::vr::F_LOAD];
        assert_eq!(
            fmi2SetReal(c, vr.as_ptr(), 2, [2.0, -50.0].as_ptr()),
            fmi2Status::fmi2OK
        );
        assert_eq!(
            fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
            fmi2Status::fmi2OK
        );
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status::fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Status::fmi2OK);
        for i in 0..5 {
            statuses.push(fmi2DoStep(c, i as f64 * 1e-3, 1e-3, fmi2True));
            if r.freed.load(std::sync::atomic::Ordering::SeqCst) {
                break;
            }
        }
        if !r.freed.load(std::sync::atomic::Ordering::SeqCst) {
            fmi2FreeInstance(c);
        }
    }
    let seen = r.seen.lock().expect("log").clone();
    (seen, statuses)
}

/// A logger that reads the instance while it logs the events of a doStep gets the values of
/// the state after the step (the messages come when the step's work is done), the event log
/// intact, and every read answered with fmi2OK.
#[test]
fn a_logger_may_read_the_instance_that_is_logging() {
    let (seen, statuses) = run_reentrant(Reenter::Read);
    assert!(
        statuses.iter().all(|s| *s == fmi2Status::fmi2OK),
        "{statuses:?}"
    );
    assert!(seen.len() >= 4, "only {} event messages", seen.len());
    let mut previous_events = 0;
    for (message, theta, events, last, st) in &seen {
        assert!(message.starts_with("t = "), "{message}");
        assert_eq!(*st, [0, 0, 0], "reads from the logger: {st:?} at {message}");
        assert!(theta.is_finite() && *theta >= 0.0, "{theta}");
        // the message numbers its event; the instance has at least that many after the step
        let n: i32 = message
            .split("(event ")
            .nth(1)
            .and_then(|w| w.split(')').next())
            .and_then(|w| w.parse().ok())
            .expect("event number");
        assert!(*events >= n && *events >= previous_events, "{events} < {n}");
        previous_events = *events;
        // the time read is a communication point (the end of the step being logged)
        let k = (last / 1e-3).round();
        assert!((last - k * 1e-3).abs() < 1e-15 && k >= 1.0, "{last}");
    }
}

/// A logger that frees the instance while it logs: the free takes effect when the delivery of
/// the step's messages ends, every read the logger makes after it is refused with fmi2Error, and
/// nothing reads or writes freed memory (the snapshots and the instance are gone exactly once;
/// valgrind and AddressSanitizer see this in the robustness suite and the fuzzer).
#[test]
fn a_logger_may_free_the_instance_that_is_logging() {
    let (seen, statuses) = run_reentrant(Reenter::Free);
    assert!(!seen.is_empty());
    for (_, _, _, _, st) in &seen {
        assert_eq!(*st, [3, 3, 3], "reads after the free: {st:?}");
    }
    assert_eq!(statuses.last(), Some(&fmi2Status::fmi2OK));
}
