//! The FMI 2.0 Co-Simulation C ABI through the real shared library, as a master sees it: the
//! state machine checked against the standard's (`leadscrew_testkit::fmi2`, written from the
//! FMI 2.0.5 text, not from the FMU's own table), instantiation checks, argument checks, logging
//! ('%' included), FMU states, threads.
//!
//! The library is the cdylib cargo built with this test (`leadscrew_testkit::paths::library`:
//! `deps/libleadscrew_fmu.so` next to the test executable, or the file named by
//! `LEADSCREW_FMU_LIB`), so nothing has to be built before `cargo test`. The C ABI, the capturing
//! logger (a plain `extern "C"` function called through the variadic `fmi2CallbackLogger` type:
//! see `leadscrew_testkit::ffi`) and `Inst` are the testkit's.

use std::collections::HashSet;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::ptr;

use leadscrew_models::vr::{IN_CONTACT, R_M, THETA, THETA_IN};
use leadscrew_testkit::calls::{
    self, assert_recovers, assert_state_named, call, expected_probe, MODEL, MOTOR_SIDES, REACHABLE,
};
use leadscrew_testkit::ffi::*;
use leadscrew_testkit::fmi2::{
    expected_after, expected_after_forbidden, Func, Recorded, State, TABLE,
};

/// A new instance driven into `state`, which a master can reach.
fn drive(state: State) -> Inst {
    calls::drive(state).unwrap_or_else(|| panic!("{state:?} is not reachable"))
}

// ---------------------------------------------------------------------------------- tests

#[test]
fn all_34_functions_are_exported() {
    let a = api();
    assert_eq!(TABLE.len(), 34);
    for row in TABLE {
        let name = CString::new(row.name).expect("name");
        // SAFETY: only looks the symbol up.
        let found = unsafe { a.lib.get::<*const c_void>(name.as_bytes_with_nul()) };
        assert!(found.is_ok(), "{} not exported", row.name);
    }
    // SAFETY: static strings of the library.
    unsafe {
        assert_eq!(text((a.get_types_platform)()), "default");
        assert_eq!(text((a.get_version)()), "2.0");
    }
}

/// The probe tells the reachable states apart, but for stepFailed and terminated (they differ
/// only in fmi2Terminate, which is not harmless): `assert_state_named` tells those apart.
#[test]
fn probe_tells_states_apart() {
    let told: Vec<State> = REACHABLE
        .into_iter()
        .filter(|&s| s != State::StepFailed)
        .collect();
    let prints: HashSet<[bool; 4]> = told.iter().map(|&s| expected_probe(s)).collect();
    assert_eq!(prints.len(), told.len());
    assert_eq!(
        expected_probe(State::StepFailed),
        expected_probe(State::Terminated)
    );
}

/// The heart of it: every function in every state a master can reach, in the default drive and
/// in the torque drive (whose rotor the FMU state carries). Allowed by the
/// standard's table: no "Illegal call sequence", a status, a reason logged with a failing one,
/// and the state afterwards that the standard gives for that status (`fmi2::expected_after`,
/// with the FMU's declared deviations). Forbidden: fmi2Error, the log
/// "<fn>: Illegal call sequence (state <state>)", and the state `fmi2::expected_after_forbidden`
/// gives. The state afterwards is checked by the probe and by the name the FMU gives it; every
/// call that ended in error is followed by fmi2Reset, which must bring the instance back (it
/// initializes and steps again).
#[test]
fn every_function_in_every_reachable_state_follows_the_table() {
    let mut unreachable = Vec::new();
    let mut cells = 0;
    for (side, state) in MOTOR_SIDES
        .iter()
        .flat_map(|&side| REACHABLE.map(|state| (side, state)))
    {
        for row in TABLE {
            let func = row.func;
            if func.without_instance() {
                continue;
            }
            let Some(mut i) = calls::drive_in(state, side) else {
                unreachable.push(state);
                break;
            };
            cells += 1;
            let snapshot = i.snapshot();
            i.clear_log();
            let status = call(&mut i, func, snapshot);
            let log = i.log();
            let illegal = format!(
                "{}: Illegal call sequence (state {})",
                row.name,
                state.name()
            );
            let ctx = format!(
                "{} in {} ({side:?} drive): status {status:?}, log {log:#?}",
                row.name,
                state.name()
            );
            let after = if func.allowed_in(state) {
                assert!(
                    !log.iter()
                        .any(|e| e.message.contains("Illegal call sequence")),
                    "{ctx}"
                );
                let Some(status) = status else { continue }; // freed
                assert!(matches!(status, OK | WARNING | DISCARD | ERROR), "{ctx}");
                if status == ERROR || status == DISCARD {
                    assert!(
                        log.iter().any(|e| e.status == status
                            && e.category == "logStatusError"
                            && e.message.starts_with(row.name)),
                        "a failing call says why: {ctx}"
                    );
                }
                // the snapshot handed to fmi2SetFMUstate was taken in `state` itself
                expected_after(func, state, status, Some(Recorded::in_state(state)))
            } else {
                assert_eq!(status, Some(ERROR), "{ctx}");
                assert!(
                    log.iter().any(|e| e.status == ERROR
                        && e.category == "logStatusError"
                        && e.message == illegal),
                    "{ctx}"
                );
                expected_after_forbidden(state)
            };
            assert_eq!(i.probe(), expected_probe(after), "state after: {ctx}");
            assert_state_named(&i, after, &format!("state after: {ctx}"));
            if after == State::Error {
                assert_recovers(&i, &ctx);
            }
        }
    }
    assert!(unreachable.is_empty(), "{unreachable:?}");
    assert_eq!(cells, MOTOR_SIDES.len() * REACHABLE.len() * 31);
}

#[test]
fn reset_leaves_every_reachable_state_for_instantiated() {
    for state in REACHABLE {
        let i = drive(state);
        // SAFETY: live instance.
        assert_eq!(unsafe { (api().reset)(i.c) }, OK);
        assert_eq!(i.probe(), expected_probe(State::Instantiated), "{state:?}");
    }
}

fn instantiate_raw(
    name: Option<&CStr>,
    fmu_type: c_int,
    guid: Option<&CStr>,
    cb: Option<&Callbacks>,
) -> Comp {
    // SAFETY: NULL or valid pointers.
    unsafe {
        (api().instantiate)(
            name.map_or(ptr::null(), CStr::as_ptr),
            fmu_type,
            guid.map_or(ptr::null(), CStr::as_ptr),
            ptr::null(),
            cb.map_or(ptr::null(), |c| c as *const Callbacks),
            0,
            0,
        )
    }
}

#[test]
fn instantiate_refuses_what_it_cannot_serve() {
    let guid = CString::new(MODEL.def().guid).expect("guid");
    let cases: [(Option<&CStr>, c_int, Option<&CStr>, &str); 6] = [
        (
            Some(c"x"),
            CO_SIMULATION,
            Some(c"{00000000-0000-0000-0000-000000000000}"),
            "unknown fmuGUID",
        ),
        (
            Some(c"x"),
            MODEL_EXCHANGE,
            Some(c"{00000000-0000-0000-0000-000000000000}"),
            "unknown fmuGUID",
        ),
        (Some(c"x"), 7, Some(&guid), "not an fmi2Type"),
        (None, CO_SIMULATION, Some(&guid), "instanceName is NULL"),
        (
            Some(c""),
            CO_SIMULATION,
            Some(&guid),
            "instanceName is empty",
        ),
        (Some(c"x"), CO_SIMULATION, None, "fmuGUID is NULL"),
    ];
    for (name, ty, g, why) in cases {
        let capture = Capture::default();
        let cb = callbacks(&capture);
        assert!(instantiate_raw(name, ty, g, Some(&cb)).is_null(), "{why}");
        let log = capture.entries.lock().expect("log").clone();
        assert!(
            log.iter().any(|e| e.status == ERROR
                && e.category == "logStatusError"
                && e.message.starts_with("fmi2Instantiate: ")
                && e.message.contains(why)),
            "{why}: {log:?}"
        );
    }
    // NULL callbacks: NULL, and nothing to log with.
    assert!(instantiate_raw(Some(c"x"), CO_SIMULATION, Some(&guid), None).is_null());
    // Model Exchange is served (FMI 2.0 §3): an instance, freed again.
    let capture = Capture::default();
    let cb = callbacks(&capture);
    let c = instantiate_raw(Some(c"x"), MODEL_EXCHANGE, Some(&guid), Some(&cb));
    assert!(!c.is_null(), "{:?}", capture.entries.lock().expect("log"));
    // SAFETY: a live instance of this library, freed once.
    unsafe { (api().free_instance)(c) };
}

#[test]
fn every_model_instantiates_and_resources_are_not_needed() {
    for m in leadscrew_models::table::MODELS {
        let capture = Capture::default();
        let cb = callbacks(&capture);
        let guid = CString::new(m.guid).expect("guid");
        // NULL fmuResourceLocation, visible = true
        // SAFETY: valid arguments.
        let c = unsafe {
            (api().instantiate)(
                c"m".as_ptr(),
                CO_SIMULATION,
                guid.as_ptr(),
                ptr::null(),
                &cb,
                1,
                0,
            )
        };
        assert!(!c.is_null(), "{}", m.identifier);
        // SAFETY: live instance, freed once.
        unsafe { (api().free_instance)(c) };
    }
}

#[test]
fn callbacks_are_copied_and_a_null_logger_is_fine() {
    let a = api();
    let capture = Box::<Capture>::default();
    let guid = CString::new(MODEL.def().guid).expect("guid");
    let c = {
        let mut cb = Box::new(callbacks(&capture));
        let c = instantiate_raw(Some(c"copy"), CO_SIMULATION, Some(&guid), Some(&cb));
        // The master's struct changes and goes away: the FMU must not care.
        cb.logger = None;
        cb.component_environment = ptr::null_mut();
        drop(cb);
        c
    };
    assert!(!c.is_null());
    // SAFETY: live instance.
    unsafe {
        assert_eq!((a.do_step)(c, 0.0, 1.0, 0), ERROR); // illegal: instantiated
        (a.free_instance)(c);
    }
    let log = capture.entries.lock().expect("log").clone();
    assert!(
        log.iter()
            .any(|e| e.message.contains("Illegal call sequence")),
        "{log:?}"
    );

    let cb = Callbacks {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: ptr::null_mut(),
    };
    let c = instantiate_raw(Some(c"quiet"), CO_SIMULATION, Some(&guid), Some(&cb));
    assert!(!c.is_null());
    // SAFETY: live instance; arrays as given.
    unsafe {
        assert_eq!((a.set_debug_logging)(c, 1, 0, ptr::null()), OK);
        assert_eq!((a.exit_initialization_mode)(c), ERROR);
        assert_eq!(
            (a.set_real)(c, [R_M].as_ptr(), 1, [f64::NAN].as_ptr()),
            ERROR
        );
        assert_eq!((a.reset)(c), OK);
        (a.free_instance)(c);
    }
    // bad GUID without logger: NULL, no crash
    assert!(instantiate_raw(Some(c"quiet"), CO_SIMULATION, Some(c"nope"), Some(&cb)).is_null());
}

#[test]
fn null_component_is_an_error_and_free_of_null_a_no_op() {
    let a = api();
    let c = ptr::null_mut();
    let mut s: FmuState = ptr::null_mut();
    let mut t = 0.0;
    // SAFETY: NULL component on purpose.
    unsafe {
        (a.free_instance)(c);
        assert_eq!((a.set_debug_logging)(c, 1, 0, ptr::null()), ERROR);
        assert_eq!((a.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0), ERROR);
        assert_eq!((a.enter_initialization_mode)(c), ERROR);
        assert_eq!((a.reset)(c), ERROR);
        assert_eq!((a.get_real)(c, ptr::null(), 0, ptr::null_mut()), ERROR);
        assert_eq!((a.get_fmu_state)(c, &mut s), ERROR);
        assert_eq!((a.do_step)(c, 0.0, 1.0, 0), ERROR);
        assert_eq!((a.get_real_status)(c, LAST_SUCCESSFUL_TIME, &mut t), ERROR);
    }
}

#[test]
fn percent_signs_in_names_and_messages_break_nothing() {
    let a = api();
    let name = "in%s%n%d%%st";
    let i = Inst::named(MODEL, name, true);
    let bad = c"log%sCat%n";
    // SAFETY: live instance; one category.
    unsafe {
        assert_eq!(
            (a.set_debug_logging)(i.c, 1, 1, [bad.as_ptr()].as_ptr()),
            ERROR
        );
    }
    let log = i.log();
    assert!(!log.is_empty());
    for e in &log {
        assert_eq!(e.name, name, "the instance name is passed as it was given");
        assert!(is_escaped(&e.message), "unescaped '%' in {:?}", e.message);
    }
    assert!(
        log.iter()
            .any(|e| e.status == ERROR && e.message.contains("\"log%%sCat%%n\"")),
        "{log:?}"
    );
    // A GUID with '%' in the log of a refused fmi2Instantiate.
    let capture = Capture::default();
    let cb = callbacks(&capture);
    assert!(instantiate_raw(Some(c"%s"), CO_SIMULATION, Some(c"{%s%s%n}"), Some(&cb)).is_null());
    let log = capture.entries.lock().expect("log").clone();
    assert!(
        log.iter()
            .any(|e| e.message.contains("{%%s%%s%%n}") && e.name == "%s"),
        "{log:?}"
    );
    assert!(log.iter().all(|e| is_escaped(&e.message)));
}

#[test]
fn array_arguments_are_checked() {
    let a = api();
    let cases: [(&str, &str); 4] = [
        ("fmi2GetReal", "vr[]"),
        ("fmi2GetReal", "value[]"),
        ("fmi2SetReal", "vr[]"),
        ("fmi2SetReal", "value[]"),
    ];
    for (k, (func, arg)) in cases.iter().enumerate() {
        let i = drive(State::InitializationMode);
        let vr = [THETA];
        let mut x = [0.0];
        let (vp, xp) = if *arg == "vr[]" {
            (ptr::null(), x.as_mut_ptr())
        } else {
            (vr.as_ptr(), ptr::null_mut())
        };
        // SAFETY: live instance; the NULL array is the point.
        let status = unsafe {
            if k < 2 {
                (a.get_real)(i.c, vp, 1, xp)
            } else {
                (a.set_real)(i.c, vp, 1, xp)
            }
        };
        assert_eq!(status, ERROR);
        assert!(
            i.has_error(func) && i.has_error(arg),
            "{func} {arg}: {:?}",
            i.errors()
        );
        assert_eq!(i.probe(), expected_probe(State::Error));
    }
    // nvr == 0 with NULL arrays is fine everywhere
    let i = drive(State::StepComplete);
    // SAFETY: live instance; empty arrays.
    unsafe {
        assert_eq!((a.get_integer)(i.c, ptr::null(), 0, ptr::null_mut()), OK);
        assert_eq!((a.get_boolean)(i.c, ptr::null(), 0, ptr::null_mut()), OK);
        assert_eq!((a.get_string)(i.c, ptr::null(), 0, ptr::null_mut()), OK);
        assert_eq!(
            (a.set_real_input_derivatives)(i.c, ptr::null(), 0, ptr::null(), ptr::null()),
            OK
        );
        assert_eq!((a.set_debug_logging)(i.c, 0, 0, ptr::null()), OK);
    }
    // NULL order[] with nvr > 0
    let i = drive(State::StepComplete);
    // SAFETY: live instance; the NULL array is the point.
    unsafe {
        let st = (a.set_real_input_derivatives)(
            i.c,
            [THETA_IN].as_ptr(),
            1,
            ptr::null(),
            [0.0].as_ptr(),
        );
        assert_eq!(st, ERROR);
    }
    assert!(
        i.has_error("fmi2SetRealInputDerivatives") && i.has_error("order[]"),
        "{:?}",
        i.errors()
    );
}

#[test]
fn values_are_checked_by_the_instance() {
    let a = api();
    type Check = fn(&Inst) -> c_int;
    let cases: [(&str, Check); 6] = [
        ("unknown value reference 9999", |i| {
            let mut x = [0.0];
            // SAFETY: live instance; arrays of one element.
            unsafe { (api().get_real)(i.c, [9999].as_ptr(), 1, x.as_mut_ptr()) }
        }),
        ("not an fmi2Integer", |i| {
            let mut x = [0];
            // SAFETY: as above.
            unsafe { (api().get_integer)(i.c, [R_M].as_ptr(), 1, x.as_mut_ptr()) }
        }),
        ("finite", |i| {
            // SAFETY: as above.
            unsafe { (api().set_real)(i.c, [R_M].as_ptr(), 1, [f64::NAN].as_ptr()) }
        }),
        ("value reference 1", |i| {
            let mut s = [ptr::null()];
            // SAFETY: as above.
            unsafe { (api().get_string)(i.c, [R_M].as_ptr(), 1, s.as_mut_ptr()) }
        }),
        ("value reference 12345", |i| {
            // SAFETY: as above.
            unsafe { (api().set_string)(i.c, [12345].as_ptr(), 1, [c"x".as_ptr()].as_ptr()) }
        }),
        ("unknown value reference 9999", |i| {
            // SAFETY: as above.
            unsafe { (api().set_boolean)(i.c, [9999].as_ptr(), 1, [1].as_ptr()) }
        }),
    ];
    for (why, f) in cases {
        let i = drive(State::InitializationMode);
        assert_eq!(f(&i), ERROR, "{why}");
        assert!(i.has_error(why), "{why}: {:?}", i.errors());
        assert_eq!(i.probe(), expected_probe(State::Error), "{why}");
    }
    // good values: set in initialization, read back
    let i = drive(State::InitializationMode);
    let mut x = [0.0];
    let mut b = [7];
    // SAFETY: live instance; arrays of one element.
    unsafe {
        assert_eq!((a.set_real)(i.c, [R_M].as_ptr(), 1, [0.007].as_ptr()), OK);
        assert_eq!((a.get_real)(i.c, [R_M].as_ptr(), 1, x.as_mut_ptr()), OK);
        assert_eq!(
            (a.get_boolean)(i.c, [IN_CONTACT].as_ptr(), 1, b.as_mut_ptr()),
            OK
        );
    }
    assert_eq!(x[0], 0.007);
    assert!(b[0] == 0 || b[0] == 1);
}

#[test]
fn logging_follows_the_categories_and_errors_and_warnings_always_pass() {
    let a = api();
    let warnings = |i: &Inst| {
        i.log()
            .iter()
            .filter(|e| e.category == "logStatusWarning" && e.status == WARNING)
            .count()
    };
    let clamped = |i: &Inst| {
        // SAFETY: live instance. Tolerance 1.0 is clamped: fmi2Warning.
        unsafe { (api().setup_experiment)(i.c, 1, 1.0, 0.0, 0, 0.0) }
    };
    // off: the warning is returned and logged all the same (a status other than fmi2OK always
    // comes with its reason), and nothing else is
    let i = Inst::new(MODEL);
    i.clear_log();
    assert_eq!(clamped(&i), WARNING);
    assert_eq!(warnings(&i), 1);
    assert_eq!(i.log().len(), 1, "{:?}", i.log());
    assert!(
        i.log()[0].message.contains("tolerance = 1"),
        "{:?}",
        i.log()
    );
    // errors are logged anyway
    // SAFETY: live instance.
    assert_eq!(unsafe { (a.exit_initialization_mode)(i.c) }, ERROR);
    assert!(i.has_error("Illegal call sequence"));

    // all on
    let i = Inst::new(MODEL);
    // SAFETY: live instance.
    assert_eq!(unsafe { (a.set_debug_logging)(i.c, 1, 0, ptr::null()) }, OK);
    assert_eq!(clamped(&i), WARNING);
    assert_eq!(warnings(&i), 1);
    assert!(i
        .log()
        .iter()
        .any(|e| e.category == "logCalls" && e.message.starts_with("fmi2SetupExperiment(")));

    // only logStatusWarning
    let i = Inst::new(MODEL);
    // SAFETY: live instance; one category.
    assert_eq!(
        unsafe { (a.set_debug_logging)(i.c, 1, 1, [c"logStatusWarning".as_ptr()].as_ptr()) },
        OK
    );
    i.clear_log();
    assert_eq!(clamped(&i), WARNING);
    assert_eq!(warnings(&i), 1);
    assert!(!i.log().iter().any(|e| e.category == "logCalls"));

    // loggingOn at instantiation: everything, then switched off
    let i = Inst::named(MODEL, "loud", true);
    assert!(i
        .log()
        .iter()
        .any(|e| e.category == "logCalls" && e.message.starts_with("fmi2Instantiate(")));
    // SAFETY: live instance.
    assert_eq!(unsafe { (a.set_debug_logging)(i.c, 0, 0, ptr::null()) }, OK);
    i.clear_log();
    assert_eq!(clamped(&i), WARNING);
    assert_eq!(warnings(&i), 1);
    assert!(!i.log().iter().any(|e| e.category == "logCalls"));

    // unknown category: error, named
    let i = Inst::new(MODEL);
    // SAFETY: live instance; one category.
    assert_eq!(
        unsafe { (a.set_debug_logging)(i.c, 1, 1, [c"logNothing".as_ptr()].as_ptr()) },
        ERROR
    );
    assert!(i.has_error("logNothing"));
    // NULL categories with nCategories > 0
    let i = Inst::new(MODEL);
    // SAFETY: live instance; NULL on purpose.
    assert_eq!(
        unsafe { (a.set_debug_logging)(i.c, 1, 2, ptr::null()) },
        ERROR
    );
    assert!(i.has_error("categories[]"));
}

#[test]
fn fmu_states_are_owned_and_checked() {
    let a = api();
    let i = drive(State::StepComplete);
    let other = drive(State::StepComplete);
    let mut s = i.snapshot();
    let kept = s;
    // SAFETY: live instances; state pointers are valid or deliberately foreign (never
    // dereferenced by the FMU: it checks its list first).
    unsafe {
        // overwrite in place
        assert_eq!((a.get_fmu_state)(i.c, &mut s), OK);
        assert_eq!(s, kept);
        // restore after reset: initialized snapshot → stepComplete
        assert_eq!((a.reset)(i.c), OK);
        assert_eq!((a.set_fmu_state)(i.c, s), OK);
        assert_eq!(i.probe(), expected_probe(State::StepComplete));
        // an uninitialized snapshot → instantiated
        assert_eq!((a.reset)(i.c), OK);
        let fresh = i.snapshot();
        assert_eq!((a.exit_initialization_mode)(i.c), ERROR); // → error
        assert_eq!((a.set_fmu_state)(i.c, fresh), OK); // allowed in error
        assert_eq!(i.probe(), expected_probe(State::Instantiated));
        i.clear_log();

        // another instance's snapshot is refused
        assert_eq!((a.set_fmu_state)(other.c, s), ERROR);
        assert!(other.has_error("fmi2SetFMUstate") && other.has_error("was not returned"));
        // a foreign pointer is refused (not dereferenced)
        let mut junk = 0u64;
        let mut foreign: FmuState = (&mut junk as *mut u64).cast();
        assert_eq!((a.get_fmu_state)(i.c, &mut foreign), ERROR);
        assert!(i.has_error("was not returned"));
        assert_eq!((a.reset)(i.c), OK);
        // free: NULLs the pointer; the stale value is refused afterwards
        assert_eq!((a.free_fmu_state)(i.c, &mut s), OK);
        assert!(s.is_null());
        let mut stale = kept;
        assert_eq!((a.free_fmu_state)(i.c, &mut stale), ERROR);
        assert_eq!((a.reset)(i.c), OK);
        // freeing NULL is ignored
        assert_eq!((a.free_fmu_state)(i.c, &mut s), OK);
        assert_eq!((a.free_fmu_state)(i.c, ptr::null_mut()), OK);
        // NULL arguments
        assert_eq!((a.get_fmu_state)(i.c, ptr::null_mut()), ERROR);
        assert_eq!((a.reset)(i.c), OK);
        assert_eq!((a.set_fmu_state)(i.c, ptr::null_mut()), ERROR);
        assert_eq!((a.reset)(i.c), OK);
    }
}

#[test]
fn serialization_checks_sizes_and_pointers() {
    let a = api();
    let i = drive(State::StepComplete);
    let s = i.snapshot();
    let mut n = usize::MAX;
    let mut out: FmuState = ptr::null_mut();
    // SAFETY: live instance; buffers as sized.
    unsafe {
        assert_eq!((a.serialized_fmu_state_size)(i.c, s, &mut n), OK);
        assert_ne!(n, usize::MAX);
        let mut buf = vec![0 as c_char; n];
        assert_eq!((a.serialize_fmu_state)(i.c, s, buf.as_mut_ptr(), n), OK);
        if n > 0 {
            assert_eq!(
                (a.serialize_fmu_state)(i.c, s, buf.as_mut_ptr(), n - 1),
                ERROR
            );
            assert!(i.has_error("fmi2SerializeFMUstate") && i.has_error("size"));
            assert_eq!((a.reset)(i.c), OK);
            assert_eq!((a.serialize_fmu_state)(i.c, s, ptr::null_mut(), n), ERROR);
            assert_eq!((a.reset)(i.c), OK);
        }
        // the round trip, once the numerics provide it; either way a reason is logged on error
        let st = (a.deserialize_fmu_state)(i.c, buf.as_ptr(), n, &mut out);
        if st == OK {
            assert!(!out.is_null());
            assert_eq!((a.set_fmu_state)(i.c, out), OK);
            assert_eq!(i.probe(), expected_probe(State::StepComplete));
        } else {
            assert_eq!(st, ERROR);
            assert!(i.has_error("fmi2DeSerializeFMUstate"));
            assert_eq!((a.reset)(i.c), OK);
        }
        // NULL data with size > 0, NULL FMUstate*, NULL size*
        assert_eq!(
            (a.deserialize_fmu_state)(i.c, ptr::null(), 16, &mut out),
            ERROR
        );
        assert!(i.has_error("serializedState[]"));
        assert_eq!((a.reset)(i.c), OK);
        assert_eq!(
            (a.deserialize_fmu_state)(i.c, buf.as_ptr(), n, ptr::null_mut()),
            ERROR
        );
        assert_eq!((a.reset)(i.c), OK);
        assert_eq!(
            (a.serialized_fmu_state_size)(i.c, s, ptr::null_mut()),
            ERROR
        );
    }
}

#[test]
fn status_functions_and_the_unprovided_ones() {
    let a = api();
    let i = drive(State::InitializationMode);
    // SAFETY: live instance.
    unsafe {
        assert_eq!((a.reset)(i.c), OK);
        assert_eq!((a.setup_experiment)(i.c, 0, 0.0, 2.5, 0, 0.0), OK);
        assert_eq!((a.enter_initialization_mode)(i.c), OK);
        assert_eq!((a.exit_initialization_mode)(i.c), OK);
        let mut t = 0.0;
        assert_eq!((a.get_real_status)(i.c, LAST_SUCCESSFUL_TIME, &mut t), OK);
        assert_eq!(t, 2.5);
        let mut b = 7;
        assert_eq!((a.get_boolean_status)(i.c, TERMINATED, &mut b), OK);
        assert_eq!(b, 0);
        let mut st = 7;
        assert_eq!((a.get_status)(i.c, DO_STEP_STATUS, &mut st), DISCARD);
        assert_eq!(
            (a.get_integer_status)(i.c, DO_STEP_STATUS, &mut st),
            DISCARD
        );
        let mut s = ptr::null();
        assert_eq!((a.get_string_status)(i.c, PENDING_STATUS, &mut s), DISCARD);
        assert_eq!((a.get_real_status)(i.c, TERMINATED, &mut t), DISCARD);
        assert_eq!(
            i.probe(),
            expected_probe(State::StepComplete),
            "a discard changes no state"
        );
        assert_eq!((a.cancel_step)(i.c), ERROR);
        assert!(i.has_error("fmi2CancelStep: Illegal call sequence (state stepComplete)"));
        assert_eq!((a.get_status)(i.c, 42, &mut st), ERROR);
        assert!(i.has_error("not an fmi2StatusKind"));
        assert_eq!((a.reset)(i.c), OK);
        assert_eq!((a.enter_initialization_mode)(i.c), OK);
        let mut d = [0.0];
        let st = (a.get_directional_derivative)(
            i.c,
            [THETA].as_ptr(),
            1,
            [THETA_IN].as_ptr(),
            1,
            [1.0].as_ptr(),
            d.as_mut_ptr(),
        );
        assert_eq!(st, ERROR);
        assert!(i.has_error(
            "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative=false)"
        ));
    }
}

#[test]
fn do_step_ends_in_the_state_its_status_says() {
    let a = api();
    let i = drive(State::StepComplete);
    // SAFETY: live instance.
    let st = unsafe { (a.do_step)(i.c, 0.0, 1e-3, 0) };
    assert!(
        matches!(st, OK | WARNING | DISCARD | ERROR),
        "fmi2DoStep returned {st}"
    );
    if st == ERROR {
        assert!(i.has_error("fmi2DoStep"), "{:?}", i.errors());
    }
    let after = expected_after(Func::DoStep, State::StepComplete, st, None);
    assert_eq!(i.probe(), expected_probe(after));
    assert_state_named(&i, after, "after fmi2DoStep");
}

#[test]
fn instances_live_independently_on_threads() {
    let threads: Vec<_> = (0..4)
        .map(|k| {
            std::thread::spawn(move || {
                for n in 0..50 {
                    let name = format!("thread{k}-{n}");
                    let kind = leadscrew_models::table::MODELS[(k + n) % 7].kind;
                    let i = Inst::named(kind, &name, n % 2 == 0);
                    let a = api();
                    let mut x = [0.0];
                    // SAFETY: live instance; arrays of one element.
                    unsafe {
                        assert_eq!((a.setup_experiment)(i.c, 0, 0.0, k as f64, 0, 0.0), OK);
                        assert_eq!((a.enter_initialization_mode)(i.c), OK);
                        assert_eq!(
                            (a.set_real)(i.c, [THETA_IN].as_ptr(), 1, [n as f64].as_ptr()),
                            OK
                        );
                        assert_eq!(
                            (a.get_real)(i.c, [THETA_IN].as_ptr(), 1, x.as_mut_ptr()),
                            OK
                        );
                        // whether the model's defaults initialize is the numerics' business:
                        // here only that a failure is an error with a reason, in this instance
                        let st = (a.exit_initialization_mode)(i.c);
                        assert!(
                            st == OK || (st == ERROR && i.has_error("fmi2ExitInitializationMode"))
                        );
                        if st == OK {
                            let st = (a.do_step)(i.c, 0.0, 1e-3, 0);
                            assert_eq!(st == ERROR, i.has_error("fmi2DoStep"));
                        }
                        assert_eq!((a.reset)(i.c), OK);
                    }
                    assert_eq!(x[0], n as f64);
                    assert!(i.log().iter().all(|e| e.name == name));
                }
            })
        })
        .collect();
    for t in threads {
        assert!(t.join().is_ok());
    }
}
