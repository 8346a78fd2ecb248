//! Unit tests of the FMI 3.0 layer, calling the exported functions directly (same crate): the
//! state machine refuses wrong call orders, NULL pointers, unknown value references and
//! non-finite values with `fmi3Error` and a message naming them; a Co-Simulation step without
//! early return is FMI 2.0's to the bit; event mode returns at every event that changes the mode;
//! the intermediate update sees the outputs, refuses illegal calls and honours an early return;
//! Model Exchange follows its states; FMU states continue bit for bit.

use std::ffi::{c_void, CStr, CString};
use std::ptr;
use std::sync::Mutex;

use super::component::Component;
use super::cosimulation::*;
use super::exports::*;
use super::model_exchange::*;
use super::states::{Func, State, STATE_TABLE};
use super::types::*;
use leadscrew_models::{vr, ModelKind};

/// What the logger and the intermediate-update callback of a test see.
#[derive(Default)]
struct Seen {
    log: Vec<(fmi3Status, String, String)>,
    /// (time, theta read inside the callback, status of that read)
    updates: Vec<(f64, f64, fmi3Status)>,
    /// The instance, for the callback's calls
    instance: usize,
    /// Ask for an early return this long after the first update, from it
    early_after: Option<f64>,
    /// Try the calls that are illegal inside the update
    try_illegal: bool,
    illegal: Vec<fmi3Status>,
}

type Env = Mutex<Seen>;

unsafe extern "C" fn logger(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: fmi3String,
    message: fmi3String,
) {
    // SAFETY: `env` is the &Env of the test; the strings are NUL-terminated.
    let (env, category, message) = unsafe {
        (
            &*(env as *const Env),
            CStr::from_ptr(category).to_string_lossy().into_owned(),
            CStr::from_ptr(message).to_string_lossy().into_owned(),
        )
    };
    if let Ok(mut s) = env.try_lock() {
        s.log.push((status, category, message));
    }
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn update(
    env: fmi3InstanceEnvironment,
    t: fmi3Float64,
    _set_requested: fmi3Boolean,
    _get_allowed: fmi3Boolean,
    _finished: fmi3Boolean,
    can_return_early: fmi3Boolean,
    early_requested: *mut fmi3Boolean,
    early_time: *mut fmi3Float64,
) {
    // SAFETY: `env` is the &Env of the test.
    let env = unsafe { &*(env as *const Env) };
    let (instance, early_after, try_illegal, first) = {
        let s = env.lock().expect("lock");
        (
            s.instance as fmi3Instance,
            s.early_after,
            s.try_illegal,
            s.updates.is_empty(),
        )
    };
    let mut theta = f64::NAN;
    // SAFETY: the live instance, inside its own intermediate update.
    let status = unsafe { fmi3GetFloat64(instance, &vr::THETA, 1, &mut theta, 1) };
    let mut illegal = Vec::new();
    if try_illegal {
        let (mut a, mut b, mut c, mut d) = (0u8, 0u8, 0u8, 0.0);
        // SAFETY: as above; each call must be refused.
        unsafe {
            illegal.push(fmi3DoStep(
                instance, t, 1e-4, fmi3False, &mut a, &mut b, &mut c, &mut d,
            ));
            illegal.push(fmi3Reset(instance));
            let mut state: fmi3FMUState = ptr::null_mut();
            illegal.push(fmi3GetFMUState(instance, &mut state));
        }
        fmi3FreeInstance_checked(instance);
    }
    let mut s = env.lock().expect("lock");
    s.updates.push((t, theta, status));
    s.illegal.extend(illegal);
    if let (Some(after), true) = (early_after, first && can_return_early != 0) {
        // SAFETY: the FMU's writable locals.
        unsafe {
            early_requested.write(fmi3True);
            early_time.write(t + after);
        }
    }
}

/// fmi3FreeInstance from inside the update: refused, the instance lives on.
fn fmi3FreeInstance_checked(instance: fmi3Instance) {
    // SAFETY: the live instance; the call is refused in intermediate update mode.
    unsafe { fmi3FreeInstance(instance) };
}

struct Options {
    event_mode: bool,
    early_return: bool,
    intermediate: bool,
}

const PLAIN: Options = Options {
    event_mode: false,
    early_return: false,
    intermediate: false,
};

fn token(kind: ModelKind) -> CString {
    CString::new(kind.def().token).expect("token")
}

fn instantiate_cs(env: &Env, kind: ModelKind, o: &Options) -> fmi3Instance {
    let t = token(kind);
    let required = [vr::THETA, vr::F_LOAD];
    // SAFETY: valid strings, arrays and callbacks.
    let c = unsafe {
        fmi3InstantiateCoSimulation(
            c"unit".as_ptr(),
            t.as_ptr(),
            ptr::null(),
            fmi3False,
            fmi3False,
            o.event_mode.into(),
            o.early_return.into(),
            if o.intermediate {
                required.as_ptr()
            } else {
                ptr::null()
            },
            if o.intermediate { required.len() } else { 0 },
            env as *const Env as *mut c_void,
            Some(logger),
            if o.intermediate { Some(update) } else { None },
        )
    };
    assert!(!c.is_null());
    if let Ok(mut s) = env.lock() {
        s.instance = c as usize;
    }
    c
}

fn state_of(c: fmi3Instance) -> State {
    // SAFETY: a live instance not in use elsewhere.
    unsafe { Component::from_ptr(c) }
        .map(|comp| comp.state)
        .expect("instance")
}

fn initialize(c: fmi3Instance) {
    // SAFETY: a live instance.
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(c, fmi3True, 1e-8, 0.0, fmi3False, 0.0),
            fmi3Status::fmi3OK
        );
        assert_eq!(fmi3ExitInitializationMode(c), fmi3Status::fmi3OK);
    }
}

fn last_error(env: &Env) -> String {
    env.lock()
        .expect("lock")
        .log
        .iter()
        .rev()
        .find(|(s, _, _)| *s == fmi3Status::fmi3Error)
        .map(|(_, _, m)| m.clone())
        .unwrap_or_default()
}

struct StepOut {
    status: fmi3Status,
    event: bool,
    early: bool,
    t: f64,
}

fn do_step(c: fmi3Instance, t: f64, h: f64) -> StepOut {
    let (mut event, mut terminate, mut early, mut last) = (0u8, 0u8, 0u8, f64::NAN);
    // SAFETY: a live instance and writable results.
    let status = unsafe {
        fmi3DoStep(
            c,
            t,
            h,
            fmi3False,
            &mut event,
            &mut terminate,
            &mut early,
            &mut last,
        )
    };
    StepOut {
        status,
        event: event != 0,
        early: early != 0,
        t: last,
    }
}

fn get(c: fmi3Instance, r: u32) -> f64 {
    let mut x = f64::NAN;
    // SAFETY: a live instance.
    assert_eq!(
        unsafe { fmi3GetFloat64(c, &r, 1, &mut x, 1) },
        fmi3Status::fmi3OK
    );
    x
}

fn events(c: fmi3Instance) -> i32 {
    let mut n = -1;
    // SAFETY: a live instance.
    assert_eq!(
        unsafe { fmi3GetInt32(c, &vr::EVENTS, 1, &mut n, 1) },
        fmi3Status::fmi3OK
    );
    n
}

fn free(c: fmi3Instance) {
    // SAFETY: a live instance, not used after.
    unsafe { fmi3FreeInstance(c) };
}

#[test]
fn table_rows_are_named_after_their_function() {
    assert_eq!(STATE_TABLE.len(), 75);
    for (i, rule) in STATE_TABLE.iter().enumerate() {
        assert_eq!(rule.func as usize, i);
        assert_eq!(rule.name, format!("fmi3{:?}", rule.func));
    }
}

#[test]
fn wrong_call_order_is_refused_and_changes_nothing() {
    let env = Env::default();
    let c = instantiate_cs(&env, ModelKind::Basic, &PLAIN);
    let r = do_step(c, 0.0, 1e-4);
    assert_eq!(r.status, fmi3Status::fmi3Error);
    assert_eq!(state_of(c), State::Instantiated);
    assert!(
        last_error(&env).contains("fmi3DoStep: Illegal call sequence (state Instantiated)"),
        "{}",
        last_error(&env)
    );
    // SAFETY: a live instance.
    unsafe {
        assert_eq!(fmi3ExitInitializationMode(c), fmi3Status::fmi3Error);
        assert_eq!(fmi3EnterStepMode(c), fmi3Status::fmi3Error);
    }
    initialize(c);
    assert_eq!(state_of(c), State::StepMode);
    // event mode is not used by this importer
    // SAFETY: a live instance.
    unsafe {
        assert_eq!(fmi3EnterEventMode(c), fmi3Status::fmi3Error);
        assert!(last_error(&env).contains("eventModeUsed = false"));
        // a Model Exchange function on a Co-Simulation instance
        let mut n = 0usize;
        assert_eq!(
            fmi3GetNumberOfContinuousStates(c, &mut n),
            fmi3Status::fmi3Error
        );
        assert!(last_error(&env).contains("instantiated for Co-Simulation"));
    }
    // a step that does not start at the FMU's time
    let r = do_step(c, 0.5, 1e-4);
    assert_eq!(r.status, fmi3Status::fmi3Error);
    assert_eq!(state_of(c), State::Terminated);
    assert!(
        last_error(&env).contains("fmi3DoStep"),
        "{}",
        last_error(&env)
    );
    // SAFETY: a live instance.
    unsafe {
        assert_eq!(fmi3Reset(c), fmi3Status::fmi3OK);
    }
    assert_eq!(state_of(c), State::Instantiated);
    free(c);
}

#[test]
fn null_pointers_are_refused() {
    let env = Env::default();
    // SAFETY: NULL instances and arrays, each to be refused.
    unsafe {
        assert_eq!(fmi3EnterStepMode(ptr::null_mut()), fmi3Status::fmi3Error);
        let t = token(ModelKind::Basic);
        let none = fmi3InstantiateCoSimulation(
            ptr::null(),
            t.as_ptr(),
            ptr::null(),
            0,
            0,
            0,
            0,
            ptr::null(),
            0,
            &env as *const Env as *mut c_void,
            Some(logger),
            None,
        );
        assert!(none.is_null());
        assert!(last_error(&env).contains("instanceName is NULL"));
        let wrong = fmi3InstantiateModelExchange(
            c"x".as_ptr(),
            c"{not a token}".as_ptr(),
            ptr::null(),
            0,
            0,
            &env as *const Env as *mut c_void,
            Some(logger),
        );
        assert!(wrong.is_null());
        assert!(last_error(&env).contains("unknown instantiationToken"));
    }
    let c = instantiate_cs(&env, ModelKind::Basic, &PLAIN);
    initialize(c);
    // SAFETY: NULL arrays with counts > 0, each refused.
    unsafe {
        assert_eq!(
            fmi3GetFloat64(c, &vr::THETA, 1, ptr::null_mut(), 1),
            fmi3Status::fmi3Error
        );
        assert!(last_error(&env).contains("fmi3GetFloat64: argument values[] is NULL"));
    }
    // SAFETY: a live instance (terminated by the error; reset and initialize again).
    unsafe { assert_eq!(fmi3Reset(c), fmi3Status::fmi3OK) };
    initialize(c);
    let (mut a, mut b, mut e) = (0u8, 0u8, 0u8);
    // SAFETY: NULL lastSuccessfulTime, refused.
    let s = unsafe {
        fmi3DoStep(
            c,
            0.0,
            1e-4,
            fmi3False,
            &mut a,
            &mut b,
            &mut e,
            ptr::null_mut(),
        )
    };
    assert_eq!(s, fmi3Status::fmi3Error);
    assert!(last_error(&env).contains("lastSuccessfulTime"));
    free(c);
}

#[test]
fn unknown_value_references_and_non_finite_values_are_refused() {
    let env = Env::default();
    let c = instantiate_cs(&env, ModelKind::Basic, &PLAIN);
    let mut x = 0.0;
    // SAFETY: a live instance.
    unsafe {
        assert_eq!(
            fmi3GetFloat64(c, &12345, 1, &mut x, 1),
            fmi3Status::fmi3Error
        );
        assert!(last_error(&env).contains("12345"), "{}", last_error(&env));
        assert_eq!(fmi3Reset(c), fmi3Status::fmi3OK);
        let nan = f64::NAN;
        assert_eq!(
            fmi3SetFloat64(c, &vr::F_LOAD, 1, &nan, 1),
            fmi3Status::fmi3Error
        );
        let m = last_error(&env);
        assert!(
            m.contains("F_load") && m.contains("NaN") && m.contains("finite"),
            "{m}"
        );
        assert_eq!(fmi3Reset(c), fmi3Status::fmi3OK);
        // the time is the FMU's own
        assert_eq!(
            fmi3SetFloat64(c, &vr::TIME, 1, &1.0, 1),
            fmi3Status::fmi3Error
        );
        assert!(last_error(&env).contains("variable time"));
        assert_eq!(fmi3Reset(c), fmi3Status::fmi3OK);
        // no Float32 variables
        let mut f = 0f32;
        assert_eq!(
            fmi3GetFloat32(c, &vr::THETA, 1, &mut f, 1),
            fmi3Status::fmi3Error
        );
        assert!(last_error(&env).contains("fmi3GetFloat32"));
        assert_eq!(fmi3Reset(c), fmi3Status::fmi3OK);
    }
    initialize(c);
    let r = do_step(c, 0.0, f64::INFINITY);
    assert_eq!(r.status, fmi3Status::fmi3Error);
    assert!(last_error(&env).contains("inf"), "{}", last_error(&env));
    free(c);
}

/// The FMI 2.0 run of the same model over `n` steps of `h`: theta, x, events after each.
fn fmi2_run(kind: ModelKind, n: usize, h: f64) -> Vec<(f64, f64, i32)> {
    let mut inst = crate::instance::Instance::new(kind);
    inst.setup_experiment(Some(1e-8), 0.0, None).expect("setup");
    inst.enter_initialization().expect("init");
    inst.exit_initialization().expect("exit");
    let mut out = Vec::new();
    for i in 0..n {
        inst.do_step(i as f64 * h, h).expect("step");
        out.push((
            inst.get_real(vr::THETA).expect("theta"),
            inst.get_real(vr::X).expect("x"),
            inst.get_integer(vr::EVENTS).expect("events"),
        ));
    }
    out
}

#[test]
fn a_step_without_early_return_is_fmi2s_to_the_bit() {
    for &kind in ModelKind::ALL {
        let (n, h) = (100, 1e-4);
        let reference = fmi2_run(kind, n, h);
        let env = Env::default();
        let c = instantiate_cs(&env, kind, &PLAIN);
        initialize(c);
        for (i, want) in reference.iter().enumerate() {
            let r = do_step(c, i as f64 * h, h);
            assert_eq!(
                r.status,
                fmi3Status::fmi3OK,
                "{kind:?}: {}",
                last_error(&env)
            );
            assert!(!r.event && !r.early);
            let got = (get(c, vr::THETA), get(c, vr::X), events(c));
            assert_eq!(got.0.to_bits(), want.0.to_bits(), "{kind:?} step {i}");
            assert_eq!(got.1.to_bits(), want.1.to_bits(), "{kind:?} step {i}");
            assert_eq!(got.2, want.2, "{kind:?} step {i}");
        }
        free(c);
    }
}

/// Runs with event mode to `t_end` in steps of `h`; returns the event times and the instance.
fn event_mode_run(env: &Env, o: &Options, t_end: f64, h: f64) -> (Vec<f64>, fmi3Instance) {
    let c = instantiate_cs(env, ModelKind::Basic, o);
    initialize(c);
    assert_eq!(state_of(c), State::EventMode);
    let (mut a, mut b, mut d, mut e, mut f, mut g) = (0u8, 0u8, 0u8, 0u8, 0u8, 0.0);
    // SAFETY: a live instance and writable results.
    unsafe {
        assert_eq!(
            fmi3UpdateDiscreteStates(c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut g),
            fmi3Status::fmi3OK
        );
        assert_eq!(fmi3EnterStepMode(c), fmi3Status::fmi3OK);
    }
    let mut times = Vec::new();
    let mut t = 0.0;
    let mut grid = 1usize;
    while t < t_end - 1e-12 {
        let target = grid as f64 * h;
        let r = do_step(c, t, target - t);
        assert_eq!(r.status, fmi3Status::fmi3OK, "{}", last_error(env));
        if r.event {
            assert!(r.early && r.t < target, "{} {}", r.t, target);
            times.push(r.t);
            // SAFETY: as above.
            unsafe {
                assert_eq!(fmi3EnterEventMode(c), fmi3Status::fmi3OK);
                assert_eq!(
                    fmi3UpdateDiscreteStates(c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut g),
                    fmi3Status::fmi3OK
                );
                assert_eq!(fmi3EnterStepMode(c), fmi3Status::fmi3OK);
            }
        } else {
            assert!(!r.early);
            assert_eq!(r.t, target);
            grid += 1;
        }
        t = r.t;
    }
    (times, c)
}

#[test]
fn event_mode_returns_at_every_event_and_ends_where_fmi2_ends() {
    let (t_end, h) = (0.01, 1e-3);
    let n = (t_end / h) as usize;
    let reference = fmi2_run(ModelKind::Basic, n, h);
    let env = Env::default();
    let o = Options {
        event_mode: true,
        early_return: true,
        intermediate: false,
    };
    let (times, c) = event_mode_run(&env, &o, t_end, h);
    let last = reference[n - 1];
    assert!(last.2 > 2, "the scenario has events: {}", last.2);
    assert_eq!(times.len(), last.2 as usize);
    assert_eq!(events(c), last.2);
    assert!(times.windows(2).all(|w| w[0] < w[1]));
    assert!(
        (get(c, vr::THETA) - last.0).abs() < 1e-6,
        "{} {}",
        get(c, vr::THETA),
        last.0
    );
    free(c);
}

#[test]
fn the_intermediate_update_reads_outputs_refuses_illegal_calls_and_returns_early() {
    let env = Env::default();
    if let Ok(mut s) = env.lock() {
        s.try_illegal = true;
        s.early_after = Some(1e-5);
    }
    let o = Options {
        event_mode: false,
        early_return: true,
        intermediate: true,
    };
    let c = instantiate_cs(&env, ModelKind::Basic, &o);
    initialize(c);
    let r = do_step(c, 0.0, 1e-3);
    assert_eq!(r.status, fmi3Status::fmi3OK, "{}", last_error(&env));
    assert!(r.early && !r.event);
    let first = env.lock().expect("lock").updates[0].0;
    assert_eq!(r.t, first + 1e-5);
    assert_eq!(state_of(c), State::StepMode);
    {
        let s = env.lock().expect("lock");
        assert!(!s.updates.is_empty());
        for (t, theta, status) in &s.updates {
            assert_eq!(*status, fmi3Status::fmi3OK);
            assert!(t.is_finite() && theta.is_finite());
        }
        assert!(!s.illegal.is_empty());
        assert!(s.illegal.iter().all(|&st| st == fmi3Status::fmi3Error));
    }
    // the instance was not freed from inside the update and goes on from the early return
    let r = do_step(c, first + 1e-5, 1e-3 - (first + 1e-5));
    assert_eq!(r.status, fmi3Status::fmi3OK, "{}", last_error(&env));
    free(c);
}

#[test]
fn fmu_states_continue_bit_for_bit() {
    let env = Env::default();
    let c = instantiate_cs(&env, ModelKind::Basic, &PLAIN);
    initialize(c);
    let h = 1e-4;
    for i in 0..20 {
        assert_eq!(do_step(c, i as f64 * h, h).status, fmi3Status::fmi3OK);
    }
    let mut state: fmi3FMUState = ptr::null_mut();
    let mut size = 0usize;
    // SAFETY: a live instance and its own states.
    unsafe {
        assert_eq!(fmi3GetFMUState(c, &mut state), fmi3Status::fmi3OK);
        assert_eq!(
            fmi3SerializedFMUStateSize(c, state, &mut size),
            fmi3Status::fmi3OK
        );
    }
    let mut bytes = vec![0u8; size];
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            fmi3SerializeFMUState(c, state, bytes.as_mut_ptr(), size),
            fmi3Status::fmi3OK
        );
    }
    let run = |c| {
        (20..60)
            .map(|i| {
                assert_eq!(do_step(c, i as f64 * h, h).status, fmi3Status::fmi3OK);
                get(c, vr::THETA).to_bits()
            })
            .collect::<Vec<_>>()
    };
    let first = run(c);
    // SAFETY: as above.
    unsafe { assert_eq!(fmi3SetFMUState(c, state), fmi3Status::fmi3OK) };
    assert_eq!(run(c), first);
    let mut restored: fmi3FMUState = ptr::null_mut();
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            fmi3DeserializeFMUState(c, bytes.as_ptr(), size, &mut restored),
            fmi3Status::fmi3OK
        );
        assert_eq!(fmi3SetFMUState(c, restored), fmi3Status::fmi3OK);
    }
    assert_eq!(run(c), first);
    // SAFETY: as above.
    unsafe {
        assert_eq!(fmi3FreeFMUState(c, &mut state), fmi3Status::fmi3OK);
        assert!(state.is_null());
    }
    // SAFETY: a live instance.
    let count = unsafe { Component::from_ptr(c) }.map(|comp| comp.snapshot_count());
    assert_eq!(count, Some(1));
    free(c);
}

#[test]
fn model_exchange_follows_its_state_machine() {
    let env = Env::default();
    let t = token(ModelKind::Basic);
    // SAFETY: valid strings and callbacks.
    let c = unsafe {
        fmi3InstantiateModelExchange(
            c"me".as_ptr(),
            t.as_ptr(),
            ptr::null(),
            0,
            0,
            &env as *const Env as *mut c_void,
            Some(logger),
        )
    };
    assert!(!c.is_null());
    let (mut nx, mut nz) = (0usize, 0usize);
    // SAFETY: a live instance.
    unsafe {
        assert_eq!(
            fmi3GetNumberOfContinuousStates(c, &mut nx),
            fmi3Status::fmi3OK
        );
        assert_eq!(
            fmi3GetNumberOfEventIndicators(c, &mut nz),
            fmi3Status::fmi3OK
        );
    }
    assert!(nx >= 2, "{nx}");
    assert!(nz > 0);
    initialize(c);
    assert_eq!(state_of(c), State::EventMode);
    let (mut a, mut b, mut d, mut e, mut f, mut g) = (0u8, 0u8, 0u8, 0u8, 0u8, 0.0);
    let mut x = vec![0.0; nx];
    let mut dx = vec![0.0; nx];
    let mut z = vec![0.0; nz];
    // SAFETY: as above, with arrays of the sizes given.
    unsafe {
        // a Co-Simulation function on a Model Exchange instance
        assert_eq!(fmi3EnterStepMode(c), fmi3Status::fmi3Error);
        assert_eq!(fmi3Reset(c), fmi3Status::fmi3OK);
    }
    initialize(c);
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            fmi3UpdateDiscreteStates(c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut g),
            fmi3Status::fmi3OK
        );
        // not yet in continuous-time mode
        assert_eq!(
            fmi3SetContinuousStates(c, x.as_ptr(), nx),
            fmi3Status::fmi3Error
        );
        assert_eq!(fmi3Reset(c), fmi3Status::fmi3OK);
    }
    initialize(c);
    // SAFETY: as above: explicit Euler over 1 ms.
    unsafe {
        assert_eq!(
            fmi3UpdateDiscreteStates(c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut g),
            fmi3Status::fmi3OK
        );
        assert_eq!(fmi3EnterContinuousTimeMode(c), fmi3Status::fmi3OK);
        let h = 1e-6;
        for i in 1..=1000 {
            assert_eq!(
                fmi3GetContinuousStates(c, x.as_mut_ptr(), nx),
                fmi3Status::fmi3OK
            );
            assert_eq!(
                fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), nx),
                fmi3Status::fmi3OK
            );
            for (xi, di) in x.iter_mut().zip(&dx) {
                *xi += h * di;
            }
            assert_eq!(fmi3SetTime(c, i as f64 * h), fmi3Status::fmi3OK);
            assert_eq!(
                fmi3SetContinuousStates(c, x.as_ptr(), nx),
                fmi3Status::fmi3OK
            );
            assert_eq!(
                fmi3GetEventIndicators(c, z.as_mut_ptr(), nz),
                fmi3Status::fmi3OK
            );
            let mut enter = 0u8;
            let mut stop = 0u8;
            assert_eq!(
                fmi3CompletedIntegratorStep(c, fmi3True, &mut enter, &mut stop),
                fmi3Status::fmi3OK
            );
            if enter != 0 || z.iter().any(|&zi| zi <= 0.0) {
                assert_eq!(fmi3EnterEventMode(c), fmi3Status::fmi3OK);
                loop {
                    assert_eq!(
                        fmi3UpdateDiscreteStates(c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut g),
                        fmi3Status::fmi3OK,
                        "{}",
                        last_error(&env)
                    );
                    if a == 0 {
                        break;
                    }
                }
                assert_eq!(fmi3EnterContinuousTimeMode(c), fmi3Status::fmi3OK);
            }
        }
        let nan = [f64::NAN, 0.0];
        assert_eq!(
            fmi3SetContinuousStates(c, nan.as_ptr(), nx),
            fmi3Status::fmi3Error
        );
        assert!(
            last_error(&env).contains("fmi3SetContinuousStates"),
            "{}",
            last_error(&env)
        );
    }
    assert!(x.iter().all(|v| v.is_finite()));
    free(c);
}

#[test]
fn the_error_messages_name_fmi3_functions() {
    assert_eq!(Func::DoStep.name(), "fmi3DoStep");
    assert_eq!(
        super::component::fmi3_text("fmi2SetReal: x; fmi2DoStep"),
        "fmi3SetFloat64: x; fmi3DoStep"
    );
}

#[test]
fn every_event_indicator_is_a_variable_and_the_value_storage_keeps_its_size() {
    for &kind in ModelKind::ALL {
        let indicators: Vec<u32> = kind
            .variables_fmi3()
            .filter(|v| v.fmi3_only && v.causality == leadscrew_models::table::Causality::Local)
            .map(|v| v.vr)
            .collect();
        let n = crate::instance::Instance::new_model_exchange(kind).indicator_count();
        assert_eq!(indicators.len(), n, "{kind:?}");
        assert_eq!(indicators[0], vr::EVENT_INDICATOR_1);
    }
    // FMI 2.0's serialized states hold the whole value storage: the FMI 3.0 variables sit in
    // gaps of the value references, so that its size is the one before them
    assert_eq!(leadscrew_models::table::MAX_VR, 131);
}

// ------------------------------------------------------------------ the call matrix

/// The states of an instance a master can bring it to, written out from the standard
/// (FMI 3.0.2 §2.3, §3.2, §4.2), not from `STATE_TABLE`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Reach {
    Instantiated,
    Initialization,
    Event,
    Step,
    ContinuousTime,
    Terminated,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind3 {
    /// Co-Simulation with event mode and early return
    CsEvents,
    /// Co-Simulation without event mode
    Cs,
    Me,
}

fn new_instance(env: &Env, kind: Kind3) -> fmi3Instance {
    match kind {
        Kind3::Me => {
            let t = token(ModelKind::Basic);
            // SAFETY: valid strings and callbacks.
            let c = unsafe {
                fmi3InstantiateModelExchange(
                    c"matrix".as_ptr(),
                    t.as_ptr(),
                    ptr::null(),
                    0,
                    0,
                    env as *const Env as *mut c_void,
                    Some(logger),
                )
            };
            assert!(!c.is_null());
            c
        }
        Kind3::CsEvents => instantiate_cs(
            env,
            ModelKind::Basic,
            &Options {
                event_mode: true,
                early_return: true,
                intermediate: false,
            },
        ),
        Kind3::Cs => instantiate_cs(env, ModelKind::Basic, &PLAIN),
    }
}

/// A new instance of `kind` brought to `to` by a legal call sequence (`None`: not reachable
/// for this interface).
fn reach(env: &Env, kind: Kind3, to: Reach) -> Option<fmi3Instance> {
    let c = new_instance(env, kind);
    let ok = |s: fmi3Status| assert_eq!(s, fmi3Status::fmi3OK, "{}", last_error(env));
    let (mut a, mut b, mut d, mut e, mut f, mut g) = (0u8, 0u8, 0u8, 0u8, 0u8, 0.0);
    // SAFETY: a live instance and writable results.
    unsafe {
        if to == Reach::Instantiated {
            return Some(c);
        }
        ok(fmi3EnterInitializationMode(
            c, fmi3True, 1e-8, 0.0, fmi3False, 0.0,
        ));
        if to == Reach::Initialization {
            return Some(c);
        }
        ok(fmi3ExitInitializationMode(c));
        let reachable = match (kind, to) {
            (Kind3::Cs, Reach::Event) | (Kind3::Cs | Kind3::CsEvents, Reach::ContinuousTime) => {
                false
            }
            (Kind3::Me, Reach::Step) => false,
            (Kind3::Cs, Reach::Step) => true,
            (_, Reach::Event) => true,
            (Kind3::CsEvents, Reach::Step) => {
                ok(fmi3UpdateDiscreteStates(
                    c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut g,
                ));
                ok(fmi3EnterStepMode(c));
                true
            }
            (Kind3::Me, Reach::ContinuousTime) => {
                ok(fmi3UpdateDiscreteStates(
                    c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut g,
                ));
                ok(fmi3EnterContinuousTimeMode(c));
                true
            }
            (_, Reach::Terminated) => {
                ok(fmi3Terminate(c));
                true
            }
            _ => false,
        };
        if reachable {
            Some(c)
        } else {
            free(c);
            None
        }
    }
}

/// The functions of the matrix, each called with valid arguments.
const MATRIX_FUNCS: [Func; 16] = [
    Func::EnterInitializationMode,
    Func::ExitInitializationMode,
    Func::EnterEventMode,
    Func::EnterStepMode,
    Func::EnterContinuousTimeMode,
    Func::DoStep,
    Func::UpdateDiscreteStates,
    Func::SetTime,
    Func::SetContinuousStates,
    Func::GetContinuousStates,
    Func::GetEventIndicators,
    Func::CompletedIntegratorStep,
    Func::Terminate,
    Func::Reset,
    Func::GetFloat64,
    Func::SetFloat64,
];

/// Whether the standard allows `func` in `state` for an instance of `kind`.
fn standard_allows(kind: Kind3, state: Reach, func: Func) -> bool {
    use Reach::*;
    let me = kind == Kind3::Me;
    match func {
        Func::EnterInitializationMode => state == Instantiated,
        Func::ExitInitializationMode => state == Initialization,
        // CS: from step mode, and only for an importer that uses event mode; ME: from
        // continuous-time mode
        Func::EnterEventMode => match kind {
            Kind3::Me => state == ContinuousTime,
            Kind3::CsEvents => state == Step,
            Kind3::Cs => false,
        },
        Func::EnterStepMode => !me && state == Event,
        Func::EnterContinuousTimeMode => me && state == Event,
        Func::DoStep => !me && state == Step,
        Func::UpdateDiscreteStates => state == Event,
        Func::SetTime => me && matches!(state, Event | ContinuousTime),
        Func::SetContinuousStates => me && state == ContinuousTime,
        Func::GetContinuousStates | Func::GetEventIndicators => {
            me && matches!(state, Initialization | Event | ContinuousTime | Terminated)
        }
        Func::CompletedIntegratorStep => me && state == ContinuousTime,
        Func::Terminate => matches!(state, Event | Step | ContinuousTime),
        Func::Reset | Func::GetFloat64 => true,
        // an input: not after termination
        Func::SetFloat64 => state != Terminated,
        _ => unreachable!(),
    }
}

/// Calls `func` on `c` with valid arguments.
fn call(c: fmi3Instance, func: Func) -> fmi3Status {
    let (mut a, mut b, mut d, mut e, mut f, mut g) = (0u8, 0u8, 0u8, 0u8, 0u8, 0.0);
    let mut x = [0.0; 6];
    let mut z = [0.0; 10];
    // SAFETY: a live instance (not used elsewhere during the call) and writable results.
    let time = unsafe { Component::from_ptr(c) }.map_or(0.0, |comp| {
        if comp.instance.is_initialized()
            && comp.interface == super::states::Interface::ModelExchange
        {
            let _ = comp.instance.me_get_states(&mut x);
        }
        comp.instance.time()
    });
    // SAFETY: as above.
    unsafe {
        match func {
            Func::EnterInitializationMode => {
                fmi3EnterInitializationMode(c, fmi3True, 1e-8, 0.0, fmi3False, 0.0)
            }
            Func::ExitInitializationMode => fmi3ExitInitializationMode(c),
            Func::EnterEventMode => fmi3EnterEventMode(c),
            Func::EnterStepMode => fmi3EnterStepMode(c),
            Func::EnterContinuousTimeMode => fmi3EnterContinuousTimeMode(c),
            Func::DoStep => fmi3DoStep(c, time, 1e-4, fmi3False, &mut a, &mut b, &mut d, &mut g),
            Func::UpdateDiscreteStates => {
                fmi3UpdateDiscreteStates(c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut g)
            }
            Func::SetTime => fmi3SetTime(c, time),
            Func::SetContinuousStates => fmi3SetContinuousStates(c, x.as_ptr(), x.len()),
            Func::GetContinuousStates => fmi3GetContinuousStates(c, x.as_mut_ptr(), x.len()),
            Func::GetEventIndicators => fmi3GetEventIndicators(c, z.as_mut_ptr(), z.len()),
            Func::CompletedIntegratorStep => {
                fmi3CompletedIntegratorStep(c, fmi3True, &mut a, &mut b)
            }
            Func::Terminate => fmi3Terminate(c),
            Func::Reset => fmi3Reset(c),
            Func::GetFloat64 => {
                let mut v = 0.0;
                fmi3GetFloat64(c, &vr::THETA, 1, &mut v, 1)
            }
            Func::SetFloat64 => fmi3SetFloat64(c, &vr::F_LOAD, 1, &-50.0, 1),
            _ => unreachable!(),
        }
    }
}

#[test]
fn every_function_in_every_state_follows_the_standard() {
    let states = [
        Reach::Instantiated,
        Reach::Initialization,
        Reach::Event,
        Reach::Step,
        Reach::ContinuousTime,
        Reach::Terminated,
    ];
    let mut checked = 0;
    for kind in [Kind3::CsEvents, Kind3::Cs, Kind3::Me] {
        for state in states {
            for func in MATRIX_FUNCS {
                let env = Env::default();
                let Some(c) = reach(&env, kind, state) else {
                    continue;
                };
                let before = state_of(c);
                let status = call(c, func);
                let allowed = standard_allows(kind, state, func);
                let message = last_error(&env);
                if allowed {
                    assert!(
                        status <= fmi3Status::fmi3Warning,
                        "{kind:?} {state:?} {func:?}: {status:?} {message}"
                    );
                } else {
                    assert_eq!(
                        status,
                        fmi3Status::fmi3Error,
                        "{kind:?} {state:?} {func:?} must be refused"
                    );
                    assert!(
                        message.contains(func.name()),
                        "{kind:?} {state:?} {func:?}: {message}"
                    );
                    if message.contains("Illegal call sequence") {
                        assert_eq!(state_of(c), before, "{kind:?} {state:?} {func:?}");
                    }
                }
                free(c);
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 3 * 16 * 5 - 16);
}
