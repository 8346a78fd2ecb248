//! Robustness of the FMUs through the C ABI of the shared library (the cdylib cargo built with
//! this test, `leadscrew_testkit::paths::library`), and of the FMU-state deserializer in
//! process:
//!
//! 1. failed steps; 2. bad pointers and values; 3. bad numbers; 4. FMU-state bytes; 5. many
//!    instances, threads, memory (RSS, valgrind); 6. a long stick-slip run (energy balance,
//!    event rate), and the work limit that makes stepFailed reachable; 7. Model Exchange
//!    (`robustness/model_exchange.rs`): its call matrix, arguments and numbers, a master's
//!    integration against Co-Simulation, angle jumps, serialized states.
//!
//! The call-sequence matrix (every function in every reachable state, stepFailed included) is
//! `tests/fmi_state_machine.rs`'s. stepFailed is reached only through the work limit `max_steps`
//! (`work_limit_discards_into_step_failed`): every other failure of a step, bad arguments or
//! numerics, is fmi2Error (`failed_steps_are_errors`).
//!
//! Tests that measure memory or run valgrind re-run this test binary as a child process with
//! one `#[ignore]`d child test, so that the other tests' threads do not disturb the numbers.

use std::ffi::{c_char, c_int, CStr, CString};
use std::ptr;

use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_models::table::{Causality, Start, VarType, MODELS};
use leadscrew_models::vr::{IN_CONTACT, MODE, THETA, THETA_IN};
use leadscrew_models::{vr, ModelKind};
use leadscrew_testkit::calls::{assert_recovers, drive, expected_probe, MODEL};
use leadscrew_testkit::ffi::*;
use leadscrew_testkit::fmi2::State;
use leadscrew_testkit::fnv::{fnv1a, with_checksum as fix_checksum};

#[path = "robustness/seeds.rs"]
mod seeds;

#[path = "robustness/model_exchange.rs"]
mod model_exchange;

// ---------------------------------------------------------------------------- 1. failed steps

/// Every way a step can fail other than the work limit — bad step sizes, a communication point that
/// is not the FMU's time, a step past stopTime, and numerics that give up (a coupling spring so
/// stiff that the step size falls below round-off; lift-off of the antibacklash nut) — is
/// fmi2Error, and fmi2Reset brings the instance back from each.
#[test]
fn failed_steps_are_errors() {
    let a = api();
    /// (what, model, Reals to set, communication point, step size, stopTime, reason logged)
    type Case = (
        &'static str,
        ModelKind,
        &'static [(Vr, f64)],
        f64,
        f64,
        f64,
        &'static str,
    );
    let cases: [Case; 8] = [
        ("h = 0", MODEL, &[], 0.0, 0.0, 1.0, "step size"),
        ("h < 0", MODEL, &[], 0.0, -1e-3, 1.0, "step size"),
        ("h = NaN", MODEL, &[], 0.0, f64::NAN, 1.0, "step size"),
        ("h = inf", MODEL, &[], 0.0, f64::INFINITY, 1.0, "step size"),
        ("t != time", MODEL, &[], 0.5, 1e-3, 1.0, "does not match"),
        ("past stopTime", MODEL, &[], 0.0, 2.0, 1.0, "past stopTime"),
        (
            "step size below round-off",
            ModelKind::Basic,
            &[(vr::K, 1e30), (vr::OMEGA_IN, 2.0)],
            0.0,
            1e-3,
            1.0,
            "fmi2DoStep",
        ),
        (
            "lift-off",
            ModelKind::Antibacklash,
            // a preload of 100 N against the 50 N load
            &[
                (vr::OMEGA_IN, 2.0),
                (vr::F_LOAD, -50.0),
                (vr::DELTA_N, 1e-3),
            ],
            0.0,
            1e-3,
            1.0,
            "fmi2DoStep",
        ),
    ];
    for (what, kind, reals, t, h, stop, why) in cases {
        let i = Inst::new(kind);
        // SAFETY: live instance.
        let st = unsafe {
            assert_eq!((a.setup_experiment)(i.c, 0, 0.0, 0.0, 1, stop), OK);
            for &(v, x) in reals {
                assert_eq!(i.set_real(v, x), OK, "{what}");
            }
            assert_eq!((a.enter_initialization_mode)(i.c), OK);
            let st = (a.exit_initialization_mode)(i.c);
            if st != OK {
                assert!(i.has_error("fmi2ExitInitializationMode"), "{what}");
                st
            } else {
                (a.do_step)(i.c, t, h, 0)
            }
        };
        assert_eq!(st, ERROR, "{what}: {:?}", i.log());
        assert!(i.has_error(why), "{what}: {:?}", i.errors());
        assert_eq!(i.probe(), expected_probe(State::Error), "{what}");
        assert_recovers(&i, what);
    }
}

// ------------------------------------------------------------------- 2. pointers and values

/// Calls every function that takes a component with `c` and harmless arguments: the statuses
/// (fmi2FreeInstance is void and left out).
fn call_all_with(c: Comp) -> Vec<(&'static str, c_int)> {
    let a = api();
    let mut r = [0.0f64; 2];
    let mut n = [0 as c_int; 2];
    let mut s = [ptr::null::<c_char>(); 2];
    let mut st: FmuState = ptr::null_mut();
    let mut size = 0usize;
    let buf = [0 as c_char; 16];
    let v = [THETA];
    // SAFETY: `c` is NULL or not a component on purpose; every array has the length given.
    unsafe {
        vec![
            (
                "fmi2SetDebugLogging",
                (a.set_debug_logging)(c, 1, 0, ptr::null()),
            ),
            (
                "fmi2SetupExperiment",
                (a.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0),
            ),
            (
                "fmi2EnterInitializationMode",
                (a.enter_initialization_mode)(c),
            ),
            (
                "fmi2ExitInitializationMode",
                (a.exit_initialization_mode)(c),
            ),
            ("fmi2Terminate", (a.terminate)(c)),
            ("fmi2Reset", (a.reset)(c)),
            (
                "fmi2GetReal",
                (a.get_real)(c, v.as_ptr(), 1, r.as_mut_ptr()),
            ),
            (
                "fmi2GetInteger",
                (a.get_integer)(c, v.as_ptr(), 1, n.as_mut_ptr()),
            ),
            (
                "fmi2GetBoolean",
                (a.get_boolean)(c, v.as_ptr(), 1, n.as_mut_ptr()),
            ),
            (
                "fmi2GetString",
                (a.get_string)(c, v.as_ptr(), 1, s.as_mut_ptr()),
            ),
            ("fmi2SetReal", (a.set_real)(c, v.as_ptr(), 1, r.as_ptr())),
            (
                "fmi2SetInteger",
                (a.set_integer)(c, v.as_ptr(), 1, n.as_ptr()),
            ),
            (
                "fmi2SetBoolean",
                (a.set_boolean)(c, v.as_ptr(), 1, n.as_ptr()),
            ),
            (
                "fmi2SetString",
                (a.set_string)(c, v.as_ptr(), 1, s.as_ptr()),
            ),
            ("fmi2GetFMUstate", (a.get_fmu_state)(c, &mut st)),
            ("fmi2SetFMUstate", (a.set_fmu_state)(c, ptr::null_mut())),
            ("fmi2FreeFMUstate", (a.free_fmu_state)(c, &mut st)),
            (
                "fmi2SerializedFMUstateSize",
                (a.serialized_fmu_state_size)(c, ptr::null_mut(), &mut size),
            ),
            (
                "fmi2SerializeFMUstate",
                (a.serialize_fmu_state)(c, ptr::null_mut(), s.as_mut_ptr().cast(), 0),
            ),
            (
                "fmi2DeSerializeFMUstate",
                (a.deserialize_fmu_state)(c, buf.as_ptr(), buf.len(), &mut st),
            ),
            (
                "fmi2GetDirectionalDerivative",
                (a.get_directional_derivative)(
                    c,
                    v.as_ptr(),
                    1,
                    v.as_ptr(),
                    1,
                    r.as_ptr(),
                    r.as_mut_ptr(),
                ),
            ),
            (
                "fmi2SetRealInputDerivatives",
                (a.set_real_input_derivatives)(c, v.as_ptr(), 1, [1].as_ptr(), r.as_ptr()),
            ),
            (
                "fmi2GetRealOutputDerivatives",
                (a.get_real_output_derivatives)(c, v.as_ptr(), 1, [1].as_ptr(), r.as_mut_ptr()),
            ),
            ("fmi2DoStep", (a.do_step)(c, 0.0, 1e-3, 0)),
            ("fmi2CancelStep", (a.cancel_step)(c)),
            (
                "fmi2GetStatus",
                (a.get_status)(c, DO_STEP_STATUS, n.as_mut_ptr()),
            ),
            (
                "fmi2GetRealStatus",
                (a.get_real_status)(c, LAST_SUCCESSFUL_TIME, r.as_mut_ptr()),
            ),
            (
                "fmi2GetIntegerStatus",
                (a.get_integer_status)(c, DO_STEP_STATUS, n.as_mut_ptr()),
            ),
            (
                "fmi2GetBooleanStatus",
                (a.get_boolean_status)(c, TERMINATED, n.as_mut_ptr()),
            ),
            (
                "fmi2GetStringStatus",
                (a.get_string_status)(c, PENDING_STATUS, s.as_mut_ptr()),
            ),
        ]
    }
}

/// A NULL component, and a pointer to memory that is not a component, is fmi2Error for each of the
/// 30 functions that return a status; fmi2FreeInstance ignores both.
///
/// The foreign memory must be at least as large as a component: the FMU reads the magic where
/// the component's layout puts it, which is not at its start (4240 bytes in, in one build), so a
/// shorter block is read past its end, and that faulted now and then when the block lay at the
/// end of the mapped heap.
#[test]
fn null_and_foreign_components_are_errors_everywhere() {
    let a = api();
    let mut junk = vec![0u64; 1 << 13]; // 64 KiB, 8-byte aligned
    let foreign: Comp = junk.as_mut_ptr().cast();
    for c in [ptr::null_mut(), foreign] {
        let statuses = call_all_with(c);
        assert_eq!(statuses.len(), 30);
        for (name, st) in statuses {
            assert_eq!(st, ERROR, "{name}({c:p})");
        }
        // SAFETY: NULL / not a component: recognized as such and ignored.
        unsafe { (a.free_instance)(c) };
    }
    assert!(
        junk.iter().all(|&b| b == 0),
        "the foreign memory is not written"
    );
}

/// Every array argument of every function, NULL with n > 0: fmi2Error naming the function and the
/// argument; fmi2Reset brings the instance back.
#[test]
fn null_arrays_with_counts_are_errors_naming_the_argument() {
    type Case = (&'static str, &'static str, fn(Comp) -> c_int);
    // SAFETY (every case): a live component; one array NULL on purpose, the others valid.
    let cases: Vec<Case> = vec![
        ("fmi2GetReal", "vr[]", |c| unsafe {
            (api().get_real)(c, ptr::null(), 1, [0.0].as_mut_ptr())
        }),
        ("fmi2GetReal", "value[]", |c| unsafe {
            (api().get_real)(c, [THETA].as_ptr(), 1, ptr::null_mut())
        }),
        ("fmi2GetInteger", "vr[]", |c| unsafe {
            (api().get_integer)(c, ptr::null(), 1, [0].as_mut_ptr())
        }),
        ("fmi2GetInteger", "value[]", |c| unsafe {
            (api().get_integer)(c, [MODE].as_ptr(), 1, ptr::null_mut())
        }),
        ("fmi2GetBoolean", "vr[]", |c| unsafe {
            (api().get_boolean)(c, ptr::null(), 1, [0].as_mut_ptr())
        }),
        ("fmi2GetBoolean", "value[]", |c| unsafe {
            (api().get_boolean)(c, [IN_CONTACT].as_ptr(), 1, ptr::null_mut())
        }),
        ("fmi2GetString", "vr[]", |c| unsafe {
            (api().get_string)(c, ptr::null(), 1, [ptr::null()].as_mut_ptr())
        }),
        ("fmi2GetString", "value[]", |c| unsafe {
            (api().get_string)(c, [THETA].as_ptr(), 1, ptr::null_mut())
        }),
        ("fmi2SetReal", "vr[]", |c| unsafe {
            (api().set_real)(c, ptr::null(), 1, [0.0].as_ptr())
        }),
        ("fmi2SetReal", "value[]", |c| unsafe {
            (api().set_real)(c, [THETA_IN].as_ptr(), 1, ptr::null())
        }),
        ("fmi2SetInteger", "vr[]", |c| unsafe {
            (api().set_integer)(c, ptr::null(), 1, [0].as_ptr())
        }),
        ("fmi2SetInteger", "value[]", |c| unsafe {
            (api().set_integer)(c, [vr::DRIVE].as_ptr(), 1, ptr::null())
        }),
        ("fmi2SetBoolean", "vr[]", |c| unsafe {
            (api().set_boolean)(c, ptr::null(), 1, [0].as_ptr())
        }),
        ("fmi2SetBoolean", "value[]", |c| unsafe {
            (api().set_boolean)(c, [vr::CLAMP_PULL].as_ptr(), 1, ptr::null())
        }),
        ("fmi2SetString", "vr[]", |c| unsafe {
            (api().set_string)(c, ptr::null(), 1, [c"x".as_ptr()].as_ptr())
        }),
        ("fmi2SetString", "value[]", |c| unsafe {
            (api().set_string)(c, [THETA].as_ptr(), 1, ptr::null())
        }),
        ("fmi2SetRealInputDerivatives", "vr[]", |c| unsafe {
            (api().set_real_input_derivatives)(c, ptr::null(), 1, [1].as_ptr(), [0.0].as_ptr())
        }),
        ("fmi2SetRealInputDerivatives", "order[]", |c| unsafe {
            (api().set_real_input_derivatives)(
                c,
                [THETA_IN].as_ptr(),
                1,
                ptr::null(),
                [0.0].as_ptr(),
            )
        }),
        ("fmi2SetRealInputDerivatives", "value[]", |c| unsafe {
            (api().set_real_input_derivatives)(c, [THETA_IN].as_ptr(), 1, [1].as_ptr(), ptr::null())
        }),
        ("fmi2GetRealOutputDerivatives", "vr[]", |c| unsafe {
            (api().get_real_output_derivatives)(c, ptr::null(), 1, [1].as_ptr(), [0.0].as_mut_ptr())
        }),
        ("fmi2GetRealOutputDerivatives", "order[]", |c| unsafe {
            (api().get_real_output_derivatives)(
                c,
                [THETA].as_ptr(),
                1,
                ptr::null(),
                [0.0].as_mut_ptr(),
            )
        }),
        ("fmi2GetRealOutputDerivatives", "value[]", |c| unsafe {
            (api().get_real_output_derivatives)(
                c,
                [THETA].as_ptr(),
                1,
                [1].as_ptr(),
                ptr::null_mut(),
            )
        }),
        ("fmi2SetDebugLogging", "categories[]", |c| unsafe {
            (api().set_debug_logging)(c, 1, 1, ptr::null())
        }),
        ("fmi2GetFMUstate", "FMUstate", |c| unsafe {
            (api().get_fmu_state)(c, ptr::null_mut())
        }),
        ("fmi2DeSerializeFMUstate", "serializedState[]", |c| unsafe {
            (api().deserialize_fmu_state)(c, ptr::null(), 8, &mut ptr::null_mut())
        }),
        ("fmi2GetRealStatus", "value", |c| unsafe {
            (api().get_real_status)(c, LAST_SUCCESSFUL_TIME, ptr::null_mut())
        }),
        ("fmi2GetBooleanStatus", "value", |c| unsafe {
            (api().get_boolean_status)(c, TERMINATED, ptr::null_mut())
        }),
    ];
    for (func, arg, f) in cases {
        // a state where the function is allowed (the Integer/Boolean variables set here are
        // parameters: before initialization)
        let state = match func {
            "fmi2SetInteger" | "fmi2SetBoolean" => State::Instantiated,
            _ => State::StepComplete,
        };
        let i = drive(state).expect("reachable");
        let st = f(i.c);
        assert_eq!(st, ERROR, "{func} {arg}");
        assert!(
            i.has_error(func) && i.has_error(arg),
            "{func} {arg}: {:?}",
            i.errors()
        );
        assert_recovers(&i, func);
    }
}

/// The child of `calls_with_a_freed_component_are_refused`: use after free on purpose.
#[test]
#[ignore = "child process of calls_with_a_freed_component_are_refused"]
fn child_freed_component() {
    let a = api();
    for m in MODELS {
        let i = Inst::new(m.kind);
        i.init(&[]);
        let _snapshot = i.snapshot();
        let c = i.c;
        // SAFETY: live instance, freed here; the calls after it are the master bug under test:
        // the FMU must recognize the stale pointer (its magic is wiped) and touch nothing.
        unsafe {
            (a.free_instance)(c);
            assert_eq!(
                (a.reset)(c),
                ERROR,
                "{}: fmi2Reset after free",
                m.identifier
            );
            assert_eq!((a.do_step)(c, 0.0, 1e-3, 0), ERROR);
            (a.free_instance)(c);
        }
        std::mem::forget(i);
    }
    println!("FREED-OK");
}

/// A bug found and fixed (`Component::free` in `src/fmi2/component.rs`): the magic survived the
/// free, so `fmi2Reset` on a freed component returned fmi2OK (writing freed memory) and a second
/// `fmi2FreeInstance` was a double free (glibc aborted the master: "free(): double free detected in
/// tcache 2"). Now both are refused (best effort: until the allocator reuses the memory). Runs in a
/// child process, since the old behaviour kills it.
#[test]
fn calls_with_a_freed_component_are_refused() {
    let (ok, out, err) = run_child(&[], "child_freed_component");
    assert!(ok && out.contains("FREED-OK"), "{out}\n{err}");
}

/// A value reference that no model has.
const UNKNOWN_VRS: [Vr; 3] = [9999, u32::MAX, 1000];

/// Unknown value references (for every model, every getter and setter) and value references of the
/// wrong type (every variable of every model, through the getters of the other types) are fmi2Error
/// naming the value reference.
#[test]
fn unknown_and_wrong_type_value_references_are_errors() {
    let a = api();
    for m in MODELS {
        // a value reference of another model that this one lacks
        let foreign = MODELS
            .iter()
            .flat_map(|o| o.kind.variables())
            .find(|v| m.kind.variable(v.vr).is_none())
            .map(|v| v.vr);
        for &r in UNKNOWN_VRS.iter().chain(foreign.iter()) {
            for f in 0..6 {
                let i = Inst::new(m.kind);
                // SAFETY: live instance (getters and setters are allowed in initialization)
                unsafe { assert_eq!((a.enter_initialization_mode)(i.c), OK) };
                let mut x = [0.0];
                let mut n = [0];
                // SAFETY: live instance; arrays of one element.
                let st = unsafe {
                    match f {
                        0 => (a.get_real)(i.c, [r].as_ptr(), 1, x.as_mut_ptr()),
                        1 => (a.get_integer)(i.c, [r].as_ptr(), 1, n.as_mut_ptr()),
                        2 => (a.get_boolean)(i.c, [r].as_ptr(), 1, n.as_mut_ptr()),
                        3 => (a.set_real)(i.c, [r].as_ptr(), 1, [1.0].as_ptr()),
                        4 => (a.set_integer)(i.c, [r].as_ptr(), 1, [1].as_ptr()),
                        _ => (a.set_boolean)(i.c, [r].as_ptr(), 1, [1].as_ptr()),
                    }
                };
                assert_eq!(st, ERROR, "{} vr {r} f{f}", m.identifier);
                assert!(
                    i.has_error(&format!("unknown value reference {r}")),
                    "{} vr {r}: {:?}",
                    m.identifier,
                    i.errors()
                );
            }
        }
        let i = Inst::new(m.kind);
        // SAFETY: live instance.
        unsafe { assert_eq!((a.enter_initialization_mode)(i.c), OK) };
        for v in m.kind.variables() {
            let mut x = [0.0];
            let mut n = [0];
            let r = [v.vr];
            // SAFETY: live instance; arrays of one element.
            let (real, int, boolean) = unsafe {
                (
                    (a.get_real)(i.c, r.as_ptr(), 1, x.as_mut_ptr()),
                    (a.get_integer)(i.c, r.as_ptr(), 1, n.as_mut_ptr()),
                    (a.get_boolean)(i.c, r.as_ptr(), 1, n.as_mut_ptr()),
                )
            };
            let want = match v.ty {
                VarType::Real => [OK, ERROR, ERROR],
                VarType::Integer => [ERROR, OK, ERROR],
                VarType::Boolean => [ERROR, ERROR, OK],
            };
            assert_eq!([real, int, boolean], want, "{} {}", m.identifier, v.name);
            assert!(
                i.errors()
                    .iter()
                    .all(|e| e.contains(v.name) && e.contains("not ")),
                "{} {}: {:?}",
                m.identifier,
                v.name,
                i.errors()
            );
            assert_eq!(i.reset(), OK);
            // SAFETY: live instance.
            unsafe { assert_eq!((a.enter_initialization_mode)(i.c), OK) };
            i.clear_log();
        }
    }
}

/// Nvr larger than the variable table: 1000 value references (every variable of the model,
/// repeated) are read in one call; 1000 input values set in one call; a count so large that the
/// array cannot exist is an error, not a read.
#[test]
fn nvr_larger_than_the_table() {
    let a = api();
    for m in MODELS {
        let i = Inst::new(m.kind);
        i.init(&[]);
        let table: Vec<Vr> = m
            .kind
            .variables()
            .filter(|v| v.ty == VarType::Real)
            .map(|v| v.vr)
            .collect();
        let reals: Vec<Vr> = table.iter().copied().cycle().take(1000).collect();
        let mut out = vec![f64::NAN; reals.len()];
        let inputs: Vec<Vr> = [THETA_IN, vr::OMEGA_IN, vr::F_LOAD]
            .into_iter()
            .cycle()
            .take(1000)
            .collect();
        let values: Vec<f64> = (0..inputs.len()).map(|k| k as f64 * 1e-3).collect();
        // SAFETY: live instance; arrays of the lengths given.
        unsafe {
            assert_eq!(
                (a.get_real)(i.c, reals.as_ptr(), reals.len(), out.as_mut_ptr()),
                OK
            );
            assert!(out.iter().all(|x| x.is_finite()), "{}", m.identifier);
            assert_eq!(
                (a.set_real)(i.c, inputs.as_ptr(), inputs.len(), values.as_ptr()),
                OK
            );
        }
        // the last value of each input wins
        assert_eq!(i.get_real(vr::F_LOAD), 0.998);
        assert_eq!(i.get_real(THETA_IN), 0.999);
        // SAFETY: live instance; the count cannot be an array (rejected before any read).
        unsafe {
            let st = (a.get_real)(i.c, reals.as_ptr(), usize::MAX, out.as_mut_ptr());
            assert_eq!(st, ERROR);
        }
        assert!(i.has_error("too many"), "{:?}", i.errors());
        assert_recovers(&i, m.identifier);
    }
}

/// Instance names (NULL and empty are refused and logged; '%' and non-ASCII are passed through
/// verbatim) and resource URIs (NULL, `file:/`, `file:///`, percent-encoded, no trailing slash, not
/// a file URI, empty: the FMU needs no resources, so all are accepted).
#[test]
fn instance_names_and_resource_locations() {
    let a = api();
    let guid = CString::new(MODEL.def().guid).expect("guid");
    for (name, ok) in [
        (None, false),
        (Some(c""), false),
        (Some(c"%s%n%d%%"), true),
        (Some(c"\xc3\xa4 name with spaces"), true),
        (Some(c"x"), true),
    ] {
        let capture = Capture::default();
        let cb = callbacks(&capture);
        // SAFETY: NULL or valid strings.
        let c = unsafe {
            (a.instantiate)(
                name.map_or(ptr::null(), CStr::as_ptr),
                CO_SIMULATION,
                guid.as_ptr(),
                ptr::null(),
                &cb,
                0,
                1,
            )
        };
        assert_eq!(!c.is_null(), ok, "{name:?}");
        let log = capture.log();
        if ok {
            // SAFETY: live instance, freed once.
            unsafe { (a.free_instance)(c) };
            let want = name.map(|n| n.to_string_lossy().into_owned());
            assert!(
                log.iter().all(|e| Some(&e.name) == want.as_ref()),
                "{log:?}"
            );
        } else {
            assert!(
                log.iter()
                    .any(|e| e.status == ERROR && e.message.contains("instanceName")),
                "{name:?}: {log:?}"
            );
        }
        assert!(log.iter().all(|e| is_escaped(&e.message)), "{log:?}");
    }
    for uri in [
        None,
        Some(c"file:/"),
        Some(c"file:///"),
        Some(c"file:///tmp/some%20dir/res%25ources/"),
        Some(c"file:///tmp/resources"),
        Some(c"file://localhost/tmp/resources/"),
        Some(c"http://example.invalid/resources/"),
        Some(c""),
        Some(c"%s%n"),
    ] {
        let i = Inst::instantiate(api(), MODEL, "uri", true, uri);
        i.init(&[(vr::OMEGA_IN, 2.0)]);
        assert_eq!(i.do_step(0.0, 1e-3), OK, "{uri:?}");
        assert!(i.log().iter().all(|e| is_escaped(&e.message)));
    }
}

/// Without a logger (NULL function pointer, NULL environment) the whole life of an instance works,
/// errors included; a NULL callback struct is refused.
#[test]
fn a_null_logger_is_fine() {
    let a = api();
    let cb = Callbacks {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: ptr::null_mut(),
    };
    for m in MODELS {
        let guid = CString::new(m.guid).expect("guid");
        // SAFETY: valid arguments; a NULL logger is allowed.
        unsafe {
            let c = (a.instantiate)(
                c"q".as_ptr(),
                CO_SIMULATION,
                guid.as_ptr(),
                ptr::null(),
                &cb,
                0,
                1,
            );
            assert!(!c.is_null());
            assert_eq!((a.set_debug_logging)(c, 1, 0, ptr::null()), OK);
            assert_eq!((a.do_step)(c, 0.0, 1e-3, 0), ERROR); // illegal
            assert_eq!((a.reset)(c), OK);
            assert_eq!((a.setup_experiment)(c, 1, 1.0, 0.0, 0, 0.0), WARNING);
            assert_eq!((a.enter_initialization_mode)(c), OK);
            assert_eq!(
                (a.set_real)(c, [vr::OMEGA_IN].as_ptr(), 1, [2.0].as_ptr()),
                OK
            );
            assert_eq!((a.exit_initialization_mode)(c), OK);
            assert_eq!((a.do_step)(c, 0.0, 1e-3, 0), OK);
            assert_eq!(
                (a.set_real)(c, [vr::F_LOAD].as_ptr(), 1, [f64::NAN].as_ptr()),
                ERROR
            );
            (a.free_instance)(c);
            let c = (a.instantiate)(
                c"q".as_ptr(),
                CO_SIMULATION,
                guid.as_ptr(),
                ptr::null(),
                ptr::null(),
                0,
                1,
            );
            assert!(c.is_null());
        }
    }
}

/// '%' in the instance name, in arguments that end up in messages (categories, GUIDs), in every
/// call logged with logCalls: every message reaches the logger with each '%' doubled, and the name
/// verbatim.
#[test]
fn percent_signs_are_escaped_in_every_message() {
    let a = api();
    let name = "%s%s%s%n%%%";
    let i = Inst::named(MODEL, name, true);
    // SAFETY: live instance; valid arguments.
    unsafe {
        let cats = [c"%n%s".as_ptr()];
        assert_eq!((a.set_debug_logging)(i.c, 1, 1, cats.as_ptr()), ERROR);
        assert_eq!(i.reset(), OK);
        assert_eq!((a.set_debug_logging)(i.c, 1, 0, ptr::null()), OK);
    }
    i.init(&[(vr::OMEGA_IN, 2.0)]);
    for k in 0..20 {
        assert_eq!(i.do_step(k as f64 * 1e-2, 1e-2), OK);
    }
    let log = i.log();
    assert!(log.len() > 20, "{log:?}");
    assert!(log.iter().any(|e| e.category == "logCalls"));
    assert!(log.iter().any(|e| e.message.contains("%%n%%s")));
    for e in &log {
        assert_eq!(e.name, name);
        assert!(is_escaped(&e.message), "{e:?}");
    }
}

// ----------------------------------------------------------------------------- 3. numbers

const NON_FINITE: [f64; 3] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

/// NaN, +Inf and -Inf for every Real parameter and input of every model, in every phase where the
/// variable may be set (parameters: instantiated and initializationMode; inputs: also
/// stepComplete): fmi2Error with a log naming the variable and the value, and the value is not
/// taken (fmi2Reset, then the start value is still there).
#[test]
fn non_finite_values_are_refused_for_every_real_parameter_and_input() {
    let mut checked = 0;
    for m in MODELS {
        for v in m.kind.variables() {
            if v.ty != VarType::Real
                || !matches!(v.causality, Causality::Parameter | Causality::Input)
            {
                continue;
            }
            let mut states = vec![State::Instantiated, State::InitializationMode];
            if v.causality == Causality::Input {
                states.push(State::StepComplete);
            }
            for state in states {
                for x in NON_FINITE {
                    let i = Inst::new(m.kind);
                    let a = api();
                    // SAFETY: live instance.
                    unsafe {
                        if state != State::Instantiated {
                            assert_eq!((a.enter_initialization_mode)(i.c), OK);
                        }
                        if state == State::StepComplete {
                            assert_eq!((a.exit_initialization_mode)(i.c), OK);
                        }
                    }
                    let before = match v.start {
                        Some(Start::Real(x)) => x,
                        _ => 0.0,
                    };
                    i.clear_log();
                    assert_eq!(
                        i.set_real(v.vr, x),
                        ERROR,
                        "{} {} = {x}",
                        m.identifier,
                        v.name
                    );
                    let errors = i.errors();
                    assert!(
                        errors.iter().any(|e| e.starts_with("fmi2SetReal")
                            && e.contains(&format!("variable {} = {x}", v.name))
                            && e.contains("finite")),
                        "{} {} = {x} in {state:?}: {errors:?}",
                        m.identifier,
                        v.name
                    );
                    // the value was not taken (readable in error)
                    assert_eq!(i.get_real(v.vr).to_bits(), before.to_bits());
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 7 * 20 * 6, "{checked}");
}

/// NaN/Inf input derivatives are refused naming the variable.
#[test]
fn non_finite_input_derivatives_are_refused() {
    let a = api();
    for x in NON_FINITE {
        let i = drive(State::StepComplete).expect("reachable");
        // SAFETY: live instance; arrays of one element.
        let st = unsafe {
            (a.set_real_input_derivatives)(
                i.c,
                [vr::F_LOAD].as_ptr(),
                1,
                [1].as_ptr(),
                [x].as_ptr(),
            )
        };
        assert_eq!(st, ERROR);
        assert!(i.has_error("F_load derivative"), "{:?}", i.errors());
    }
}

/// Step sizes zero, negative, NaN, infinite; a communication point that is not the FMU's time
/// (before, after, NaN); a step past stopTime: each fmi2Error with its reason, and the FMU's time
/// unchanged. A step that ends exactly on stopTime is fine.
#[test]
fn bad_steps_are_refused_with_their_reason() {
    let a = api();
    let cases: [(f64, f64, &str); 10] = [
        (0.0, 0.0, "step size must be finite and > 0"),
        (0.0, -1e-3, "step size must be finite and > 0"),
        (0.0, f64::NAN, "step size must be finite and > 0"),
        (0.0, f64::INFINITY, "step size must be finite and > 0"),
        (0.0, f64::NEG_INFINITY, "step size must be finite and > 0"),
        (-1e-3, 1e-3, "does not match the FMU's time"),
        (1e-3, 1e-3, "does not match the FMU's time"),
        (f64::NAN, 1e-3, "step size must be finite"),
        (0.0, 1.0 + 1e-6, "past stopTime"),
        (0.0, 5.0, "past stopTime"),
    ];
    for (t, h, why) in cases {
        let i = Inst::new(MODEL);
        // SAFETY: live instance.
        unsafe {
            assert_eq!((a.setup_experiment)(i.c, 0, 0.0, 0.0, 1, 1.0), OK);
            assert_eq!((a.enter_initialization_mode)(i.c), OK);
            assert_eq!((a.exit_initialization_mode)(i.c), OK);
        }
        assert_eq!(i.do_step(t, h), ERROR, "t={t} h={h}");
        assert!(i.has_error(why), "t={t} h={h}: {:?}", i.errors());
        assert_eq!(i.get_real(THETA), 0.0, "nothing moved");
        assert_recovers(&i, why);
    }
    // exactly to stopTime, in steps that add up with round-off
    let i = Inst::new(MODEL);
    // SAFETY: live instance.
    unsafe {
        assert_eq!((a.setup_experiment)(i.c, 0, 0.0, 0.0, 1, 0.3), OK);
        assert_eq!((a.enter_initialization_mode)(i.c), OK);
        assert_eq!((a.exit_initialization_mode)(i.c), OK);
    }
    let mut t = 0.0;
    for _ in 0..3 {
        assert_eq!(i.do_step(t, 0.1), OK, "{:?}", i.errors());
        t += 0.1;
    }
    assert_eq!(i.do_step(t, 0.1), ERROR);
    assert!(i.has_error("past stopTime"));
}

/// Tolerances. What `Instance::setup_experiment` does: non-finite or <= 0 is fmi2Error; outside
/// [1e-13, 1e-3] it is clamped, with fmi2Warning and a log saying the value used; not defined: the
/// default, whatever the number. Also startTime NaN and stopTime before startTime are errors.
#[test]
fn tolerances_are_refused_or_clamped_with_a_warning() {
    let a = api();
    let cases: [(c_int, f64, c_int, &str); 9] = [
        (1, 0.0, ERROR, "tolerance = 0: must be finite and > 0"),
        (
            1,
            -1e-6,
            ERROR,
            "tolerance = -0.000001: must be finite and > 0",
        ),
        (
            1,
            f64::NAN,
            ERROR,
            "tolerance = NaN: must be finite and > 0",
        ),
        (
            1,
            f64::INFINITY,
            ERROR,
            "tolerance = inf: must be finite and > 0",
        ),
        (1, 1e-20, WARNING, "is outside [1e-13, 1e-3]: using 1e-13"),
        (1, 1.0, WARNING, "is outside [1e-13, 1e-3]: using 1e-3"),
        (1, 1e-6, OK, ""),
        (0, f64::NAN, OK, ""),
        (0, -1.0, OK, ""),
    ];
    for (defined, tol, want, why) in cases {
        let i = Inst::named(MODEL, "tol", true);
        i.clear_log();
        // SAFETY: live instance.
        let st = unsafe { (a.setup_experiment)(i.c, defined, tol, 0.0, 0, 0.0) };
        assert_eq!(st, want, "tolerance {tol}");
        let log = i.log();
        match want {
            OK => assert!(
                log.iter().all(|e| e.category == "logCalls"),
                "{tol}: {log:?}"
            ),
            WARNING => assert!(
                log.iter().any(|e| e.status == WARNING
                    && e.category == "logStatusWarning"
                    && e.message.contains(why)),
                "{tol}: {log:?}"
            ),
            _ => {
                assert!(i.has_error(why), "{tol}: {log:?}");
                assert_recovers(&i, why);
                continue;
            }
        }
        // a clamped tolerance is usable: the instance initializes and steps
        // SAFETY: live instance.
        unsafe {
            assert_eq!((a.enter_initialization_mode)(i.c), OK);
            assert_eq!((a.exit_initialization_mode)(i.c), OK);
        }
        assert_eq!(i.do_step(0.0, 1e-2), OK, "{tol}");
    }
    for (start, stop, why) in [
        (f64::NAN, 1.0, "startTime = NaN"),
        (f64::INFINITY, 1.0, "startTime = inf"),
        (1.0, 0.5, "stopTime = 0.5"),
        (0.0, f64::NAN, "stopTime = NaN"),
    ] {
        let i = Inst::new(MODEL);
        // SAFETY: live instance.
        let st = unsafe { (a.setup_experiment)(i.c, 0, 0.0, start, 1, stop) };
        assert_eq!(st, ERROR, "{why}");
        assert!(i.has_error(why), "{why}: {:?}", i.errors());
    }
}

// ------------------------------------------------------------------------------ 4. FMU state

/// The README's load, -50 N, except for the antibacklash model, whose main nut half lifts off
/// under it within the first millisecond when driven at 2 rad/s from rest (fmi2Error, see
/// `failed_steps_are_errors`): no load there.
fn load_of(kind: ModelKind) -> f64 {
    if kind == ModelKind::Antibacklash {
        0.0
    } else {
        -50.0
    }
}

/// Serialized states of `kind` through the C ABI: fresh, initialized, after 20 steps.
fn states_of(kind: ModelKind) -> Vec<(&'static str, Vec<u8>)> {
    let i = Inst::new(kind);
    let mut out = vec![("fresh", i.serialize(i.snapshot()))];
    i.init(&[(vr::OMEGA_IN, 2.0), (vr::F_LOAD, load_of(kind))]);
    out.push(("initialized", i.serialize(i.snapshot())));
    for k in 0..20 {
        assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), OK);
    }
    out.push(("stepped", i.serialize(i.snapshot())));
    out
}

/// The bytes start with the magic `LSFMUST\0`, the format version (7), the model identifier, and
/// end with the FNV-1a checksum of everything before; an intact state deserializes and restores.
#[test]
fn serialized_states_carry_magic_version_model_and_checksum() {
    for m in MODELS {
        for (what, bytes) in states_of(m.kind) {
            assert_eq!(&bytes[..8], b"LSFMUST\0", "{} {what}", m.identifier);
            assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().expect("4")), 7);
            let n = u16::from_le_bytes(bytes[12..14].try_into().expect("2")) as usize;
            assert_eq!(&bytes[14..14 + n], m.identifier.as_bytes());
            let body = bytes.len() - 8;
            assert_eq!(
                u64::from_le_bytes(bytes[body..].try_into().expect("8")),
                fnv1a(&bytes[..body])
            );
            let i = Inst::new(m.kind);
            let (st, s) = i.deserialize(&bytes);
            assert_eq!(st, OK, "{} {what}: {:?}", m.identifier, i.errors());
            // SAFETY: live instance and its snapshot.
            assert_eq!(unsafe { (api().set_fmu_state)(i.c, s) }, OK);
            assert_eq!(i.serialize(i.snapshot()), bytes, "round trip");
        }
    }
}

/// `fmi2DeSerializeFMUstate` of `bytes` must fail with a logged reason containing `why`.
/// (It is allowed in state error, so no reset is needed between attempts.)
fn assert_rejected(i: &Inst, bytes: &[u8], why: &str, ctx: &str) {
    i.clear_log();
    let (st, s) = i.deserialize(bytes);
    assert_eq!(st, ERROR, "{ctx}");
    assert!(s.is_null(), "{ctx}: no state handed out");
    assert!(
        i.errors()
            .iter()
            .any(|e| e.starts_with("fmi2DeSerializeFMUstate: ") && e.contains(why)),
        "{ctx}: {:?}",
        i.errors()
    );
}

/// Every truncation (each length from 0 to n - 1) of every state of every model is rejected. The
/// data is copied to a buffer of exactly that length, so a read past it would be a heap overflow
/// (valgrind/ASan would see it; the fuzz target checks the same under ASan).
#[test]
fn truncated_states_are_rejected_at_every_length() {
    for m in MODELS {
        let i = Inst::new(m.kind);
        for (what, bytes) in states_of(m.kind) {
            for len in 0..bytes.len() {
                let cut = bytes[..len].to_vec();
                let why = if len < 22 { "too few" } else { "" };
                assert_rejected(&i, &cut, why, &format!("{} {what} [..{len}]", m.identifier));
            }
        }
    }
}

/// A flipped bit anywhere (each byte position, a different bit each time, and all 8 bits at every
/// 7th position) is rejected: the magic, the version, the model id or the checksum catches it.
#[test]
fn bit_flips_are_rejected_everywhere() {
    for m in MODELS {
        let i = Inst::new(m.kind);
        for (what, bytes) in states_of(m.kind) {
            for pos in 0..bytes.len() {
                let bits: Vec<u8> = if pos % 7 == 0 {
                    (0..8).collect()
                } else {
                    vec![(pos % 8) as u8]
                };
                for bit in bits {
                    let mut b = bytes.clone();
                    b[pos] ^= 1 << bit;
                    assert_rejected(
                        &i,
                        &b,
                        "",
                        &format!("{} {what} byte {pos} bit {bit}", m.identifier),
                    );
                }
            }
        }
    }
}

/// A state of another model (every pair), another version (checksum made right), a wrong magic, and
/// extra bytes are rejected, each with its reason.
#[test]
fn foreign_versioned_and_padded_states_are_rejected() {
    let all: Vec<(ModelKind, Vec<u8>)> = MODELS
        .iter()
        .map(|m| (m.kind, states_of(m.kind).pop().expect("stepped").1))
        .collect();
    for (kind, _) in &all {
        let i = Inst::new(*kind);
        for (other, bytes) in &all {
            if other == kind {
                continue;
            }
            assert_rejected(
                &i,
                bytes,
                "the state is of model",
                &format!("{kind:?} <- {other:?}"),
            );
        }
    }
    let (kind, bytes) = &all[0];
    let i = Inst::new(*kind);
    for version in [0u32, 1, 2, 3, 4, 5, 6, 8, u32::MAX] {
        let mut b = bytes.clone();
        b[8..12].copy_from_slice(&version.to_le_bytes());
        let b = fix_checksum(b);
        assert_rejected(&i, &b, &format!("format version {version}"), "version");
    }
    let mut b = bytes.clone();
    b[0] = b'X';
    assert_rejected(&i, &fix_checksum(b), "wrong magic", "magic");
    for extra in [1usize, 8, 100] {
        let mut b = bytes.clone();
        let sum = b.split_off(b.len() - 8);
        b.extend(std::iter::repeat_n(0u8, extra));
        b.extend(sum);
        assert_rejected(&i, &fix_checksum(b), "left over", "padding");
    }
    // the model id's length pointing past the end
    let mut b = bytes.clone();
    b[12..14].copy_from_slice(&u16::MAX.to_le_bytes());
    assert_rejected(&i, &fix_checksum(b), "truncated", "id length");
}

/// Offsets of the fields after the variable values in a serialized state of `kind` (the layout
/// of `src/instance/serial.rs`): (tolerance, stopTime flag, error norm of the integrator).
fn offsets(kind: ModelKind, fresh_len: usize) -> (usize, usize, usize) {
    let head = 8 + 4 + 2 + kind.def().identifier.len();
    // fresh: head + 13 NV + (tol, start, has_stop, stop, time, init, 4 der, 4 set, theta_i,
    // has_sim, has_me) + checksum
    let tail = 8 + 8 + 1 + 8 + 8 + 1 + 32 + 4 + 8 + 1 + 1;
    let nv = (fresh_len - head - tail - 8) / 13;
    let tol = head + 13 * nv;
    let has_stop = tol + 16;
    let has_sim = has_stop + 1 + 8 + 8 + 1 + 32 + 4 + 8;
    let ny = leadscrew_kernel::NY;
    let ng = leadscrew_kernel::data::NG;
    // the mode: the slip signs, flank, side, implied mask and the end stops' state
    let err_old = has_sim + 1 + 8 * ny + ng + 4 + 8;
    (tol, has_stop, err_old)
}

/// Bytes of the integrator's restart hints, which follow its error norm.
const HINT_BYTES: usize = 8 * leadscrew_numerics::integrator::HINTS;

/// The deserializer's own checks behind a valid checksum (bugs found by the fuzz target
/// `deserialize`, fixed in `src/instance/serial.rs`): a negative error norm of the step controller
/// made the next fmi2DoStep loop forever (NaN step size); a stopTime that is NaN or before
/// startTime was taken as it was. Both are rejected now; so are an out-of-range tolerance and a
/// non-finite time.
#[test]
fn crafted_states_with_valid_checksums_are_validated() {
    for m in MODELS {
        let states = states_of(m.kind);
        let (tol, has_stop, err_old) = offsets(m.kind, states[0].1.len());
        let stepped = states[2].1.clone();
        let i = Inst::new(m.kind);
        let patch = |at: usize, x: f64| {
            let mut b = stepped.clone();
            b[at..at + 8].copy_from_slice(&x.to_le_bytes());
            fix_checksum(b)
        };
        // the offsets are right: the unpatched value deserializes
        let ctx = m.identifier;
        assert_eq!(
            i.deserialize(&patch(err_old, 1e-3)).0,
            OK,
            "{ctx}: {:?}",
            i.errors()
        );
        for x in [-1.0, -7.7e208, f64::NAN] {
            let why = if x.is_nan() {
                "not finite"
            } else {
                "error norm"
            };
            assert_rejected(&i, &patch(err_old, x), why, &format!("{ctx} err_old {x}"));
        }
        // the restart hints (a negative one would be a negative first step; 0 is none)
        let hint = err_old + 8;
        assert_eq!(i.deserialize(&patch(hint + 8, 0.0)).0, OK, "{ctx}");
        assert_eq!(i.deserialize(&patch(hint + 8, 2e-5)).0, OK, "{ctx}");
        for x in [-1e-5, f64::NAN, f64::INFINITY] {
            let why = if x.is_finite() {
                "restart hint"
            } else {
                "not finite"
            };
            for k in [0, leadscrew_numerics::integrator::HINTS - 1] {
                let at = hint + 8 * k;
                assert_rejected(&i, &patch(at, x), why, &format!("{ctx} hint {k} {x}"));
            }
        }
        for x in [0.0, 1.0, -1e-6, f64::NAN] {
            assert_rejected(&i, &patch(tol, x), "tolerance", &format!("{ctx} tol {x}"));
        }
        for x in [f64::NAN, f64::INFINITY, -1.0] {
            let mut b = stepped.clone();
            b[has_stop] = 1;
            b[has_stop + 1..has_stop + 9].copy_from_slice(&x.to_le_bytes());
            assert_rejected(&i, &fix_checksum(b), "stopTime", &format!("{ctx} stop {x}"));
        }
    }
}

/// The angle offset of the integrator's positions (`Simulation::rebase`) is a whole number of
/// radians, its anchors are pairs of finite numbers or both NaN, and the time origin plus the
/// time since it is the simulation time, which is the instance's time: a crafted state that
/// breaks one is refused, naming the field.
#[test]
fn crafted_angle_offsets_are_validated() {
    let kind = ModelKind::Basic;
    let mut inst = Instance::new(kind);
    inst.set_real(vr::OMEGA_IN, 50.0, Phase::Instantiated)
        .expect("omega_in");
    inst.enter_initialization().expect("enter");
    inst.exit_initialization().expect("exit");
    for k in 0..40 {
        inst.do_step(k as f64 * 1e-3, 1e-3).expect("step");
    }
    let offset_at = {
        let fresh_len = Instance::new(kind).to_bytes().len();
        // after the error norm: 4 counters, t, events, fresh
        offsets(kind, fresh_len).2 + 8 + HINT_BYTES + 32 + 8 + 8 + 1
    };
    let good = inst.to_bytes();
    let offset = f64::from_le_bytes(good[offset_at..offset_at + 8].try_into().expect("8"));
    assert!(
        offset >= 1.0 && offset.fract() == 0.0,
        "offset {offset} after 2 rad of travel"
    );
    let t_at = offset_at - 17;
    let t = f64::from_le_bytes(good[t_at..t_at + 8].try_into().expect("8"));
    assert_eq!(t, inst.time());
    for (at, value, field) in [
        // a simulation time that is not the instance's (a forged state)
        (t_at, t + 1e-3, "instance's time"),
        (offset_at, offset + 0.5, "angle offset"),
        (offset_at + 8, f64::NAN, "angle anchor"),
        (offset_at + 16, f64::INFINITY, "angle anchor"),
        // after the offset and the two anchors: the time origin and the time since it
        (offset_at + 40, 0.25, "time origin"),
        (offset_at + 48, 1e-3, "time since the origin"),
    ] {
        let mut b = good.clone();
        b[at..at + 8].copy_from_slice(&value.to_le_bytes());
        let e = Instance::from_bytes(kind, &fix_checksum(b)).expect_err(field);
        assert!(e.message().contains(field), "{field}: {e:?}");
    }
    assert!(Instance::from_bytes(kind, &good).is_ok());
}

/// The fuzz target's regression input of this format: a state whose step counter is near the
/// top of u64 overflowed the work limit of the next fmi2DoStep (a panic with overflow checks, a
/// wrapped limit without). Counters beyond 2^62 are refused, naming the counter.
#[test]
fn fuzz_regression_counter_overflow() {
    let kind = ModelKind::Basic;
    let mut inst = Instance::new(kind);
    inst.set_real(vr::OMEGA_IN, 2.0, Phase::Instantiated)
        .expect("omega_in");
    inst.enter_initialization().expect("enter");
    inst.exit_initialization().expect("exit");
    inst.do_step(0.0, 1e-3).expect("step");
    let fresh_len = Instance::new(kind).to_bytes().len();
    // after the error norm and the restart hints: the counters of RHS evaluations, steps,
    // rejected steps, event evaluations
    let steps_at = offsets(kind, fresh_len).2 + 8 + HINT_BYTES + 8;
    let mut b = inst.to_bytes();
    b[steps_at..steps_at + 8].copy_from_slice(&(u64::MAX - 3).to_le_bytes());
    let e = Instance::from_bytes(kind, &fix_checksum(b)).expect_err("huge step counter");
    assert!(e.message().contains("integrator steps"), "{e:?}");
}

/// The fuzz target's regression input: the state that hung fmi2DoStep (negative error norm)
/// is refused by `Instance::from_bytes` directly.
#[test]
fn fuzz_regression_negative_error_norm() {
    let kind = ModelKind::ThreadSupportCompliance;
    let mut inst = Instance::new(kind);
    inst.setup_experiment(Some(1e-6), 0.0, None).expect("setup");
    inst.set_real(vr::OMEGA_IN, 2.0, Phase::Instantiated)
        .expect("omega_in");
    inst.enter_initialization().expect("enter");
    inst.exit_initialization().expect("exit");
    for k in 0..20 {
        inst.do_step(k as f64 * 1e-3, 1e-3).expect("step");
    }
    let fresh_len = Instance::new(kind).to_bytes().len();
    let (_, _, err_old) = offsets(kind, fresh_len);
    let mut b = inst.to_bytes();
    b[err_old..err_old + 8].copy_from_slice(&(-7.675426192568602e208f64).to_le_bytes());
    let b = fix_checksum(b);
    let e = Instance::from_bytes(kind, &b).expect_err("negative error norm");
    assert!(e.message().contains("error norm"), "{e:?}");
}

/// The committed fuzz seeds are current: every state seed is what the code serializes now (so
/// the fuzzer starts from states it accepts). `LEADSCREW_WRITE_SEEDS=1` rewrites them.
#[test]
fn fuzz_seeds_are_valid() {
    let dir = seeds::dir("deserialize");
    let write = std::env::var_os("LEADSCREW_WRITE_SEEDS").is_some();
    for (name, bytes) in seeds::states() {
        let path = dir.join(&name);
        if write {
            std::fs::create_dir_all(&dir).expect("seed dir");
            std::fs::write(&path, &bytes).expect("write seed");
        }
        let id = name.split('-').next().unwrap_or("");
        let kind = ModelKind::from_identifier(id).expect("model of the seed");
        let committed = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            Instance::from_bytes(kind, &committed).is_ok(),
            "{name} is rejected"
        );
    }
    let calls = std::fs::read_dir(seeds::dir("call_sequence")).expect("call_sequence seeds");
    assert!(calls.count() >= 3);
}

// ---------------------------------------------------------------------- 5. many and parallel

/// Resident set size of this process in bytes (`/proc/self/statm`, field 2, times the page
/// size of 4 KiB on Linux x86_64/AArch64 defaults).
fn rss_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("/proc/self/statm");
    let pages: u64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .expect("resident pages");
    pages * 4096
}

/// One full life of an instance of `kind` (instantiate with logging on, set up, initialize,
/// 5 steps, a snapshot serialized and deserialized, an error and a reset, free).
fn one_life(kind: ModelKind, n: usize) {
    let a = api();
    let i = Inst::named(kind, &format!("life{n}"), n % 2 == 0);
    i.init(&[(vr::OMEGA_IN, 2.0), (vr::F_LOAD, load_of(kind))]);
    for k in 0..5 {
        assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), OK);
    }
    let s = i.snapshot();
    let bytes = i.serialize(s);
    let (st, _) = i.deserialize(&bytes);
    assert_eq!(st, OK);
    assert_eq!(i.set_real(vr::F_LOAD, f64::NAN), ERROR);
    assert_eq!(i.reset(), OK);
    // SAFETY: live instance, its snapshot (freed here, the deserialized one by fmi2FreeInstance).
    unsafe {
        let mut s = s;
        assert_eq!((a.free_fmu_state)(i.c, &mut s), OK);
    }
}

/// The child of `instantiate_free_cycles_keep_resident_memory_flat`: 1,000 cycles to warm up,
/// then 10,000 measured; prints "rss_before rss_after" in bytes.
#[test]
#[ignore = "child process of instantiate_free_cycles_keep_resident_memory_flat"]
fn child_instantiate_free_cycles() {
    for n in 0..1_000 {
        one_life(MODELS[n % 7].kind, n);
    }
    let before = rss_bytes();
    for n in 0..10_000 {
        one_life(MODELS[n % 7].kind, n);
    }
    let after = rss_bytes();
    println!("RSS {before} {after}");
}

/// Runs the `#[ignore]`d test `name` of this binary alone in a child process (optionally under
/// `wrapper`, e.g. valgrind): (success, stdout, stderr).
fn run_child(wrapper: &[&str], name: &str) -> (bool, String, String) {
    let exe = std::env::current_exe().expect("test binary");
    let mut cmd = match wrapper.split_first() {
        Some((w, rest)) => {
            let mut c = std::process::Command::new(w);
            c.args(rest).arg(&exe);
            c
        }
        None => std::process::Command::new(&exe),
    };
    cmd.args([
        name,
        "--exact",
        "--ignored",
        "--nocapture",
        "--test-threads=1",
    ]);
    let out = cmd.output().expect("child test");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// 10,000 instantiate/free cycles (each a full life: initialize, steps, FMU states, an error, a
/// reset) leave the resident memory where it was after a warm-up of 1,000: less than 1 MiB of
/// growth (a leak of one instance per cycle would be tens of MiB).
#[test]
fn instantiate_free_cycles_keep_resident_memory_flat() {
    let (ok, out, err) = run_child(&[], "child_instantiate_free_cycles");
    assert!(ok, "{out}\n{err}");
    let line = out
        .lines()
        .find_map(|l| l.split_once("RSS ").map(|(_, r)| r))
        .unwrap_or_else(|| panic!("no RSS line: {out}"));
    let v: Vec<u64> = line.split(' ').filter_map(|s| s.parse().ok()).collect();
    let (before, after) = (v[0], v[1]);
    eprintln!("RSS before {before} B, after 10,000 cycles {after} B");
    assert!(
        after <= before + (1 << 20),
        "resident memory grew from {before} to {after} bytes"
    );
}

/// The child of `valgrind_finds_no_errors_and_no_leaks`: a short sequence over every model.
#[test]
#[ignore = "child process of valgrind_finds_no_errors_and_no_leaks"]
fn child_short_sequence() {
    for (n, m) in MODELS.iter().enumerate() {
        one_life(m.kind, n);
    }
    // the error paths too: refused instantiation, illegal calls, damaged states
    let i = Inst::new(MODEL);
    let bytes = i.serialize(i.snapshot());
    assert_eq!(i.deserialize(&bytes[..bytes.len() / 2]).0, ERROR);
    assert_eq!(i.do_step(0.0, 1e-3), ERROR);
    let statuses = call_all_with(ptr::null_mut());
    assert!(statuses.iter().all(|&(_, s)| s == ERROR));
}

/// `valgrind --leak-check=full --error-exitcode=1` over a short sequence (every model's life, the
/// error paths) is clean: no invalid read or write, no use of uninitialized memory, nothing
/// definitely or possibly lost (`robustness/valgrind.supp` names the one allocation of the test
/// harness's std that valgrind counts as possibly lost). Skipped (with a note) where valgrind is
/// not installed.
#[test]
fn valgrind_finds_no_errors_and_no_leaks() {
    if std::process::Command::new("valgrind")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("valgrind not installed: skipped");
        return;
    }
    let supp = format!(
        "--suppressions={}/tests/robustness/valgrind.supp",
        env!("CARGO_MANIFEST_DIR")
    );
    let (ok, out, err) = run_child(
        &[
            "valgrind",
            "--leak-check=full",
            "--errors-for-leak-kinds=definite,possible",
            &supp,
            "--error-exitcode=1",
            "--quiet",
        ],
        "child_short_sequence",
    );
    assert!(ok, "valgrind found errors:\n{out}\n{err}");
    assert!(
        out.contains("test child_short_sequence ... ok"),
        "{out}\n{err}"
    );
}

/// The Real outputs of `kind` after each of `n` steps of 1 ms, as bits.
fn trajectory(i: &Inst, kind: ModelKind, n: usize) -> Vec<u64> {
    let outs: Vec<Vr> = kind
        .variables()
        .filter(|v| v.ty == VarType::Real && v.causality == Causality::Output)
        .map(|v| v.vr)
        .collect();
    let mut bits = Vec::with_capacity(n * outs.len());
    for k in 0..n {
        assert_eq!(
            i.do_step(k as f64 * 1e-3, 1e-3),
            OK,
            "{kind:?}: {:?}",
            i.errors()
        );
        bits.extend(outs.iter().map(|&v| i.get_real(v).to_bits()));
    }
    bits
}

/// 8 instances of different models (all 7, and the basic model again with another load) stepped
/// concurrently from 8 threads give bit-identical outputs to the same instances stepped one after
/// the other.
#[test]
fn eight_threads_give_bit_identical_results_to_serial() {
    let setups: Vec<(ModelKind, f64)> = MODELS
        .iter()
        .map(|m| (m.kind, load_of(m.kind)))
        .chain([(ModelKind::Basic, -20.0)])
        .collect();
    const N: usize = 300;
    let make = |&(kind, load): &(ModelKind, f64)| {
        let i = Inst::new(kind);
        i.init(&[(vr::OMEGA_IN, 2.0), (vr::F_LOAD, load)]);
        i
    };
    let serial: Vec<Vec<u64>> = setups
        .iter()
        .map(|s| trajectory(&make(s), s.0, N))
        .collect();
    let instances: Vec<Inst> = setups.iter().map(make).collect();
    let barrier = std::sync::Arc::new(std::sync::Barrier::new(setups.len()));
    let handles: Vec<_> = instances
        .into_iter()
        .zip(setups.clone())
        .map(|(i, (kind, _))| {
            let barrier = barrier.clone();
            std::thread::spawn(move || {
                barrier.wait();
                trajectory(&i, kind, N)
            })
        })
        .collect();
    for ((h, s), (kind, load)) in handles.into_iter().zip(&serial).zip(&setups) {
        let parallel = h.join().expect("thread");
        assert!(!parallel.is_empty());
        assert!(parallel == *s, "{kind:?} F_load {load}: parallel != serial");
    }
}

// ------------------------------------------------------------------------------- 6. long run

/// Simulates the basic model at the README defaults (omega_in = 2 rad/s, F_load = -50 N) in
/// 1 ms steps for `windows` windows of `window` seconds; checks the energy balance
/// W_input = (E_stored - E_stored(0)) + E_dissipated to 1e-6 relative at every window end and
/// that the event rate (events per simulated second) of every window is within 3 % of the
/// first's. Returns the rates.
fn stick_slip_run(windows: usize, window: f64) -> Vec<f64> {
    let i = Inst::new(ModelKind::Basic);
    i.init(&[(vr::OMEGA_IN, 2.0), (vr::F_LOAD, -50.0)]);
    let e0 = i.get_real(vr::E_STORED);
    let h = 1e-3;
    let per = (window / h).round() as usize;
    let mut rates = Vec::new();
    let mut events = i.get_integer(vr::EVENTS) as i64;
    let mut k = 0usize;
    for w in 0..windows {
        for _ in 0..per {
            let st = i.do_step(k as f64 * h, h);
            assert_eq!(st, OK, "t = {}: {:?}", k as f64 * h, i.errors());
            k += 1;
        }
        let (wi, e, d) = (
            i.get_real(vr::W_INPUT),
            i.get_real(vr::E_STORED),
            i.get_real(vr::E_DISSIPATED),
        );
        let rel = (wi - (e - e0) - d).abs() / wi.abs();
        let now = i.get_integer(vr::EVENTS) as i64;
        let rate = (now - events) as f64 / window;
        events = now;
        eprintln!(
            "window {w}: t = {:.0} s, W_input = {wi:.9e} J, E_stored - E0 = {:.3e} J, E_dissipated = {d:.9e} J, balance {rel:.2e}, events {now} ({rate:.3}/s)",
            k as f64 * h,
            e - e0
        );
        assert!(rel <= 1e-6, "window {w}: energy balance off by {rel:e}");
        rates.push(rate);
    }
    assert!(rates[0] > 0.0, "stick-slip: events happen");
    for (w, r) in rates.iter().enumerate() {
        assert!(
            (r - rates[0]).abs() <= 0.03 * rates[0],
            "window {w}: {r} events/s against {} in the first",
            rates[0]
        );
    }
    rates
}

/// Short: 2 simulated minutes in 4 windows of 30 s.
#[test]
fn stick_slip_two_minutes_keeps_energy_and_event_rate() {
    stick_slip_run(4, 30.0);
}

/// One simulated hour (3.6 million steps of 1 ms) in 6 windows of 10 minutes: energy balance to
/// 1e-6 relative, events per second equal within 3 % in every window. The long tier (see the
/// ignore message; `LEADSCREW_LONG=1 bash tests/run` runs it).
#[test]
#[ignore = "long: about 40 s (2 minutes on a busy machine): cargo test --release --test robustness -- --ignored long_stick_slip_one_hour --nocapture"]
fn long_stick_slip_one_hour_keeps_energy_and_event_rate() {
    stick_slip_run(6, 600.0);
}

/// The work limit: a damper so stiff (c_x = 1e13 N s/m) that the explicit integrator would need
/// hours for 0.1 ms returns fmi2Discard after `max_steps` steps instead: the instance is in
/// stepFailed, fmi2LastSuccessfulTime lies inside the step, fmi2Terminate is allowed, and
/// fmi2Reset brings it back. With a tiny `max_steps` even the default drive stops early.
#[test]
fn work_limit_discards_into_step_failed() {
    let a = api();
    for (what, ints, reals, h) in [
        (
            "stiff damper",
            vec![],
            // no load: the drive breaks away at once and slips against the damper
            vec![(vr::C_X, 1e13), (vr::OMEGA_IN, 2.0), (vr::F_LOAD, 0.0)],
            1e-4,
        ),
        (
            "max_steps = 3",
            vec![(vr::MAX_STEPS, 3)],
            vec![(vr::OMEGA_IN, 2.0)],
            1e-3,
        ),
    ] {
        let i = Inst::new(ModelKind::Basic);
        for (v, x) in ints {
            assert_eq!(i.set_integer(v, x), OK, "{what}");
        }
        i.init(&reals);
        let started = std::time::Instant::now();
        assert_eq!(i.do_step(0.0, h), DISCARD, "{what}: {:?}", i.log());
        assert!(
            i.has_error("work limit max_steps"),
            "{what}: {:?}",
            i.errors()
        );
        assert_eq!(i.probe(), expected_probe(State::StepFailed), "{what}");
        let mut t = f64::NAN;
        // SAFETY: live instance, one output.
        assert_eq!(
            unsafe { (a.get_real_status)(i.c, LAST_SUCCESSFUL_TIME, &mut t) },
            OK
        );
        assert!(t > 0.0 && t < h, "{what}: last successful time {t}");
        assert!(i.get_real(THETA).is_finite());
        // SAFETY: live instance.
        assert_eq!(unsafe { (a.terminate)(i.c) }, OK, "{what}");
        assert_recovers(&i, what);
        // a bound, not a timing assertion: the step returned (the default limit is ~1 s of work)
        let _ = started.elapsed();
    }
}
