//! Section 7 of the suite, Model Exchange through the C ABI: every one of the 44 functions in every state a Model
//! Exchange master can reach, against the standard's table of FMI 2.0.5 §3.2.3
//! (`leadscrew_testkit::me::TABLE`); the array arguments, non-finite states and times, the
//! functions of the other interface; a master's RK4 integration with state events against the
//! Co-Simulation trajectory, with the energy balance of docs/physics.md §8.4, also when the angle
//! drive's theta_in jumps (§8.1); and a serialized Model Exchange state that continues
//! bit-identically through an event.

use std::ptr;

use leadscrew_models::table::drive as drive_kind;
use leadscrew_models::table::MODELS;
use leadscrew_models::{vr, ModelKind};
use leadscrew_testkit::calls::MODEL;
use leadscrew_testkit::ffi::*;
use leadscrew_testkit::me::{self, Master, State};

/// Every function in every reachable Model Exchange state: the allowed ones succeed (or fail
/// saying why, never for the call sequence), the others are fmi2Error with "Illegal call
/// sequence (state …)", the Co-Simulation functions refused by name; then the FMU says it is in
/// the state the standard (with this FMU's documented departures) expects.
#[test]
fn model_exchange_every_function_in_every_state_follows_the_table() {
    let mut cells = 0;
    for state in State::REACHABLE {
        for (name, _) in me::TABLE {
            if ["fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate"].contains(&name) {
                continue;
            }
            let mut i = me::drive(state).expect("reachable");
            cells += 1;
            let snapshot = i.snapshot();
            i.clear_log();
            let status = me::call(&mut i, name, snapshot);
            let log = i.log();
            let ctx = format!(
                "{name} in {}: status {status:?}, log {log:#?}",
                state.name()
            );
            let initialized = matches!(
                state,
                State::EventMode | State::ContinuousTimeMode | State::Terminated
            );
            let after = if me::allowed(name, state) {
                assert!(
                    !log.iter()
                        .any(|e| e.message.contains("Illegal call sequence")),
                    "{ctx}"
                );
                let Some(status) = status else { continue }; // freed
                assert!(matches!(status, OK | ERROR), "{ctx}");
                if status == ERROR {
                    assert!(
                        log.iter().any(|e| e.status == ERROR
                            && e.category == "logStatusError"
                            && e.message.starts_with(name)),
                        "a failing call says why: {ctx}"
                    );
                    State::Error
                } else {
                    me::after_ok(name, state, initialized)
                }
            } else {
                assert_eq!(status, Some(ERROR), "{ctx}");
                let want = if me::co_simulation_only(name) {
                    format!("{name}: Illegal call sequence: a Co-Simulation function, and this instance was instantiated for Model Exchange")
                } else {
                    format!("{name}: Illegal call sequence (state {})", state.name())
                };
                assert!(
                    log.iter().any(|e| e.status == ERROR
                        && e.category == "logStatusError"
                        && e.message == want),
                    "{ctx}"
                );
                state
            };
            me::assert_state_named(&i, after, &format!("state after: {ctx}"));
        }
    }
    assert_eq!(cells, State::REACHABLE.len() * 41);
}

/// The Model Exchange functions on a Co-Simulation instance are refused by name in every state
/// a Co-Simulation master reaches, and change nothing.
#[test]
fn model_exchange_functions_on_a_co_simulation_instance_are_refused_by_name() {
    use leadscrew_testkit::fmi2::State as Cs;
    for state in leadscrew_testkit::calls::REACHABLE {
        for (name, _) in &me::TABLE[34..] {
            let mut i = leadscrew_testkit::calls::drive(state).expect("reachable");
            let probe = i.probe();
            let st = me::call(&mut i, name, ptr::null_mut());
            let want = format!("{name}: Illegal call sequence: a Model Exchange function, and this instance was instantiated for Co-Simulation");
            assert_eq!(st, Some(ERROR), "{name} in {state:?}");
            assert!(i.errors().contains(&want), "{name}: {:?}", i.errors());
            assert_eq!(i.probe(), probe, "{name} in {state:?} changed the state");
            if state == Cs::StepComplete {
                assert_eq!(i.do_step(0.0, 1e-3), OK, "{name}: {:?}", i.errors());
            }
        }
    }
}

/// An instance in continuous-time mode, and its (nx, nz).
fn continuous(kind: ModelKind) -> (Inst, usize, usize) {
    let i = Inst::model_exchange(kind);
    i.init(&[(vr::OMEGA_IN, 2.0)]);
    // SAFETY: live instance.
    assert_eq!(unsafe { (i.api.enter_continuous_time_mode)(i.c) }, OK);
    i.clear_log();
    let (nx, nz) = me::counts(kind);
    (i, nx, nz)
}

/// NULL arrays with nonzero counts, counts that are not the model's (nx, nz), NULL result
/// pointers: fmi2Error naming the argument (or the count and the model's number), for each of
/// the array functions of Model Exchange.
#[test]
fn model_exchange_array_arguments_are_checked() {
    type Get = unsafe extern "C" fn(Comp, *mut f64, usize) -> std::ffi::c_int;
    let a = api();
    let gets: [(&str, &str, Get, bool); 4] = [
        (
            "fmi2GetEventIndicators",
            "eventIndicators[]",
            a.get_event_indicators,
            false,
        ),
        (
            "fmi2GetContinuousStates",
            "x[]",
            a.get_continuous_states,
            true,
        ),
        (
            "fmi2GetDerivatives",
            "derivatives[]",
            a.get_derivatives,
            true,
        ),
        (
            "fmi2GetNominalsOfContinuousStates",
            "x_nominal[]",
            a.get_nominals_of_continuous_states,
            true,
        ),
    ];
    for (name, arg, f, states) in gets {
        let (i, nx, nz) = continuous(MODEL);
        let n = if states { nx } else { nz };
        let count = if states { "nx" } else { "ni" };
        // SAFETY: live instance; NULL is what is checked
        assert_eq!(unsafe { f(i.c, ptr::null_mut(), n) }, ERROR, "{name}");
        assert!(
            i.errors()
                .iter()
                .any(|m| m.starts_with(name) && m.contains(arg) && m.contains("NULL")),
            "{name}: {:?}",
            i.errors()
        );
        for wrong in [0, n - 1, n + 1, 1000] {
            let (i, _, _) = continuous(MODEL);
            let mut buf = vec![0.0; wrong.max(1)];
            // SAFETY: live instance; buf has `wrong` elements (at least)
            assert_eq!(
                unsafe { f(i.c, buf.as_mut_ptr(), wrong) },
                ERROR,
                "{name} {wrong}"
            );
            let want = format!("{name}: {count} = {wrong}, but the model has {n}");
            assert!(
                i.errors().iter().any(|m| m.starts_with(&want)),
                "{want}: {:?}",
                i.errors()
            );
        }
    }
    let (i, nx, _) = continuous(MODEL);
    // SAFETY: live instance; NULL checked
    assert_eq!(
        unsafe { (a.set_continuous_states)(i.c, ptr::null(), nx) },
        ERROR
    );
    assert!(i.has_error("x[]"), "{:?}", i.errors());
    for wrong in [0, nx - 1, nx + 1] {
        let (i, _, _) = continuous(MODEL);
        let x = vec![0.0; wrong.max(1)];
        // SAFETY: live instance; x has `wrong` elements (at least)
        assert_eq!(
            unsafe { (a.set_continuous_states)(i.c, x.as_ptr(), wrong) },
            ERROR
        );
        let want = format!("fmi2SetContinuousStates: nx = {wrong}, but the model has {nx}");
        assert!(
            i.errors().iter().any(|m| m.starts_with(&want)),
            "{:?}",
            i.errors()
        );
    }
    // NULL result pointers
    let i = me::drive(State::EventMode).expect("event mode");
    // SAFETY: live instance; NULL checked
    assert_eq!(
        unsafe { (a.new_discrete_states)(i.c, ptr::null_mut()) },
        ERROR
    );
    assert!(i.has_error("eventInfo"), "{:?}", i.errors());
    for which in 0..2 {
        let (i, _, _) = continuous(MODEL);
        let mut b = 0;
        let (p, q): (*mut std::ffi::c_int, *mut std::ffi::c_int) = if which == 0 {
            (ptr::null_mut(), &mut b)
        } else {
            (&mut b, ptr::null_mut())
        };
        // SAFETY: live instance; NULL checked
        assert_eq!(
            unsafe { (a.completed_integrator_step)(i.c, 1, p, q) },
            ERROR
        );
        let arg = ["enterEventMode", "terminateSimulation"][which];
        assert!(i.has_error(arg), "{arg}: {:?}", i.errors());
    }
}

/// Non-finite times and states are fmi2Error naming the value and the rule; a time before
/// startTime too; subnormal and huge finite ones are taken.
#[test]
fn model_exchange_non_finite_times_and_states_are_refused() {
    let a = api();
    for t in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let (i, _, _) = continuous(MODEL);
        // SAFETY: live instance
        assert_eq!(unsafe { (a.set_time)(i.c, t) }, ERROR);
        assert!(
            i.has_error(&format!("fmi2SetTime: time = {t}: must be finite")),
            "{:?}",
            i.errors()
        );
    }
    let (i, _, _) = continuous(MODEL);
    // SAFETY: live instance
    assert_eq!(unsafe { (a.set_time)(i.c, -1.0) }, ERROR);
    assert!(i.has_error("is before startTime"), "{:?}", i.errors());
    let (i, nx, _) = continuous(MODEL);
    // SAFETY: live instance
    assert_eq!(unsafe { (a.set_time)(i.c, 5e-324) }, OK, "{:?}", i.errors());
    let names: Vec<&str> = leadscrew_models::model_exchange::states(MODEL)
        .iter()
        .map(|s| MODEL.variable(s.state).expect("declared").name)
        .collect();
    for j in 0..nx {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (i, _, _) = continuous(MODEL);
            let mut x = vec![0.0; nx];
            // SAFETY: live instance; x has nx elements
            assert_eq!(
                unsafe { (a.get_continuous_states)(i.c, x.as_mut_ptr(), nx) },
                OK
            );
            x[j] = bad;
            // SAFETY: as above
            assert_eq!(
                unsafe { (a.set_continuous_states)(i.c, x.as_ptr(), nx) },
                ERROR
            );
            let want = format!(
                "fmi2SetContinuousStates: x[{j}] ({}) = {bad}: states must be finite",
                names[j]
            );
            assert!(i.has_error(&want), "{want}: {:?}", i.errors());
        }
    }
    // subnormal states are numbers like any other
    let mut x = vec![0.0; nx];
    // SAFETY: live instance; x has nx elements
    unsafe {
        assert_eq!((a.get_continuous_states)(i.c, x.as_mut_ptr(), nx), OK);
        x[1] = 1e-310;
        assert_eq!((a.set_continuous_states)(i.c, x.as_ptr(), nx), OK);
        let mut dx = vec![f64::NAN; nx];
        assert_eq!((a.get_derivatives)(i.c, dx.as_mut_ptr(), nx), OK);
        assert!(dx.iter().all(|v| v.is_finite()), "{dx:?}");
    }
}

/// Huge but finite states (a master's integrator gone astray) make the event functions and
/// derivatives overflow: fmi2GetEventIndicators and fmi2GetDerivatives answer fmi2Discard
/// (FMI 2.0.5 §2.1.3: a master may retry with a smaller step) saying which value cannot be
/// represented, never fmi2OK with an infinite indicator (which leaves a root finder no
/// bracket) or derivative, and never fmi2Error for a state that is finite. Every model, each state in turn and all of them at once at
/// ±1e300; some of these must overflow (else the test would show nothing).
#[test]
fn model_exchange_overflowing_states_give_errors_not_infinite_indicators() {
    let a = api();
    let mut refused = 0;
    for m in MODELS {
        let kind = m.kind;
        let (_, nx, nz) = continuous(kind);
        for j in 0..=nx {
            for big in [1e300, -1e300] {
                let (i, _, _) = continuous(kind);
                let mut x = vec![0.0; nx];
                let mut z = vec![0.0; nz];
                let mut dx = vec![0.0; nx];
                // SAFETY: live instance; arrays of nx and nz elements
                unsafe {
                    assert_eq!((a.get_continuous_states)(i.c, x.as_mut_ptr(), nx), OK);
                    if j < nx {
                        x[j] = big;
                    } else {
                        x.iter_mut().for_each(|v| *v = big);
                    }
                    assert_eq!((a.set_continuous_states)(i.c, x.as_ptr(), nx), OK);
                    match (a.get_event_indicators)(i.c, z.as_mut_ptr(), nz) {
                        OK => assert!(
                            z.iter().all(|v| v.is_finite()),
                            "{kind:?} x[{j}] = {big}: {z:?}"
                        ),
                        DISCARD => {
                            refused += 1;
                            assert!(
                                i.has_error("cannot be represented"),
                                "{kind:?}: {:?}",
                                i.errors()
                            );
                        }
                        st => panic!("{kind:?}: status {st}"),
                    }
                    let (i, _, _) = continuous(kind);
                    assert_eq!((a.set_continuous_states)(i.c, x.as_ptr(), nx), OK);
                    match (a.get_derivatives)(i.c, dx.as_mut_ptr(), nx) {
                        OK => assert!(
                            dx.iter().all(|v| v.is_finite()),
                            "{kind:?} x[{j}] = {big}: {dx:?}"
                        ),
                        DISCARD => {
                            refused += 1;
                            assert!(
                                i.has_error("cannot be represented"),
                                "{kind:?}: {:?}",
                                i.errors()
                            );
                        }
                        st => panic!("{kind:?}: status {st}"),
                    }
                }
            }
        }
    }
    assert!(refused > 0, "no state at ±1e300 overflowed anything");
    eprintln!("{refused} of the reads refused");
}

/// The screw angle θ of a Co-Simulation run of `kind` at the times `at` (steps of 1e-4 s,
/// relative tolerance 1e-12), with the inputs `reals`.
fn co_simulation_theta(kind: ModelKind, reals: &[(Vr, f64)], at: &[f64]) -> Vec<f64> {
    let i = Inst::new(kind);
    let a = i.api;
    // SAFETY: live instance
    unsafe {
        assert_eq!((a.setup_experiment)(i.c, 1, 1e-12, 0.0, 0, 0.0), OK);
        for &(v, x) in reals {
            assert_eq!(i.set_real(v, x), OK);
        }
        assert_eq!((a.enter_initialization_mode)(i.c), OK);
        assert_eq!((a.exit_initialization_mode)(i.c), OK);
    }
    let h = 1e-4;
    let mut k = 0usize;
    at.iter()
        .map(|&t| {
            while (k as f64) * h < t - 1e-12 {
                assert_eq!(i.do_step(k as f64 * h, h), OK, "{:?}", i.errors());
                k += 1;
            }
            i.get_real(vr::THETA)
        })
        .collect()
}

/// W_input − (E_stored − E_stored(0)) − E_dissipated, relative to |W_input|.
fn balance(i: &Inst, e0: f64) -> (f64, f64) {
    let (w, e, d) = (
        i.get_real(vr::W_INPUT),
        i.get_real(vr::E_STORED),
        i.get_real(vr::E_DISSIPATED),
    );
    ((w - (e - e0) - d).abs() / w.abs(), w)
}

/// A master's RK4 with events located to 1e-13 s, through the C ABI, against the FMU's own
/// Co-Simulation (DOP853 at rtol 1e-12) in the stick-slip scenario of check 1: θ agrees at every
/// millisecond, and the difference is RK4's global error, O(h⁴): at h = 1e-5 s it is
/// 1.9e-9 rad (measured), at h/4 the fourth power of 4 smaller (measured 7.6e-12 rad, a factor
/// 245 of the 256 of fourth order), so the two integrators agree to what the master's step
/// explains. The energy balance (docs/physics.md §8.4) holds to 1e-7 of W_input at each point.
#[test]
fn model_exchange_master_agrees_with_co_simulation_and_keeps_the_energy_balance() {
    let kind = ModelKind::Basic;
    let reals = [(vr::OMEGA_IN, 2.0), (vr::F_LOAD, -50.0)];
    let at: Vec<f64> = (1..=20).map(|k| k as f64 * 1e-3).collect();
    let cs = co_simulation_theta(kind, &reals, &at);
    let run = |h: f64| -> f64 {
        let i = Inst::model_exchange(kind);
        i.init(&reals);
        let e0 = i.get_real(vr::E_STORED);
        let mut m = Master::start(&i, kind);
        let mut worst: f64 = 0.0;
        for (k, &t) in at.iter().enumerate() {
            m.advance_to(t, h);
            let theta = i.get_real(vr::THETA);
            worst = worst.max((theta - cs[k]).abs());
            let (rel, w) = balance(&i, e0);
            assert!(
                rel < 1e-7,
                "h = {h}, t = {t}: balance off by {rel:e} of W_input = {w:e}"
            );
        }
        assert!(
            m.events >= 4,
            "the scenario sticks and slips: {} events",
            m.events
        );
        eprintln!(
            "RK4 at h = {h:e} s against Co-Simulation: |Δθ| ≤ {worst:e} rad, {} events",
            m.events
        );
        worst
    };
    let coarse = run(1e-5);
    let fine = run(2.5e-6);
    assert!(coarse < 4e-9, "|Δθ| = {coarse:e} rad at h = 1e-5 s");
    assert!(fine < 2e-11, "|Δθ| = {fine:e} rad at h = 2.5e-6 s");
    assert!(coarse / fine > 100.0, "fourth order: {coarse:e} / {fine:e}");
}

/// The angle drive with theta_in jumping, for every model, twice in event mode (the master
/// enters it, sets theta_in, and takes the states again as fmi2NewDiscreteStates says; a
/// discontinuous change of a continuous-time input is an event, FMI 2.0.5 §3.1), the second
/// jump onwards or back; a value set in continuous-time mode is not booked. The coupling's motor end moves at once each time, and
/// W_input counts the work ½ k ((θ_i' − θ)² − (θ_i − θ)²) (docs/physics.md §8.1):
/// W_input = ΔE_stored + E_dissipated holds to 1e-6 of W_input (the bound of docs/physics.md
/// §8.4), where the jumps' work is a fair part of W_input (without it the balance would be off
/// by that much). The master is RK4 under step-doubling control at 1e-8 (measured: at most
/// 5.1e-8 of W_input, Basic; with a fixed step of 1e-5 s instead, that master stepped
/// over a slip stop of NutCompliance into the far side of the slipping mode and lost 6e-2 of
/// W_input; the balance then converged with the step, 2.7e-7 at 2.5e-6 s and 2.1e-8 at 1e-6 s).
#[test]
fn model_exchange_angle_jumps_are_input_work_for_every_model() {
    for m in MODELS {
        for second in [0.008, 0.0] {
            angle_jumps(m.kind, second);
        }
    }
}

fn angle_jumps(kind: ModelKind, second: f64) {
    let a = api();
    let i = Inst::model_exchange(kind);
    assert_eq!(i.set_integer(vr::DRIVE, drive_kind::ANGLE), OK);
    i.init(&[(vr::OMEGA_IN, 0.0), (vr::F_LOAD, -50.0)]);
    let e0 = i.get_real(vr::E_STORED);
    let mut master = Master::start(&i, kind);
    let (h, tol) = (1e-5, 1e-8);
    master.advance_controlled(2e-3, h, tol);
    // in event mode
    // SAFETY: live instance
    assert_eq!(unsafe { (a.enter_event_mode)(i.c) }, OK);
    let w_before = i.get_real(vr::W_INPUT);
    assert_eq!(i.set_real(vr::THETA_IN, 0.004), OK, "{:?}", i.errors());
    let booked_1 = i.get_real(vr::W_INPUT) - w_before;
    let changes = master.state_changes;
    master.event_iteration();
    assert!(
        master.state_changes > changes,
        "{kind:?}: the states changed"
    );
    master.advance_controlled(6e-3, h, tol);
    // a jump set in continuous-time mode is a continuous input's new value: not booked
    let w_before = i.get_real(vr::W_INPUT);
    assert_eq!(i.set_real(vr::THETA_IN, 0.004), OK);
    assert_eq!(
        i.get_real(vr::W_INPUT),
        w_before,
        "{kind:?}: continuous-time mode books nothing"
    );
    // the second jump in event mode again, onwards or back
    // SAFETY: live instance
    assert_eq!(unsafe { (a.enter_event_mode)(i.c) }, OK);
    assert_eq!(i.set_real(vr::THETA_IN, second), OK, "{:?}", i.errors());
    let booked_2 = i.get_real(vr::W_INPUT) - w_before;
    master.event_iteration();
    master.advance_controlled(1e-2, h, tol);
    let (w, e, d) = (
        i.get_real(vr::W_INPUT),
        i.get_real(vr::E_STORED),
        i.get_real(vr::E_DISSIPATED),
    );
    // relative to the larger of W_input and the first jump's work (a jump back may return
    // all of it: the antibacklash nut's preload holds the screw through both jumps)
    let rel = (w - (e - e0) - d).abs() / w.abs().max(booked_1);
    eprintln!(
        "{kind:?}, second jump to {second}: jumps booked {booked_1:e} J and {booked_2:e} J, W_input = {w:e} J, balance {rel:e}, {} events",
        master.events
    );
    assert!(
        booked_1 > 0.0,
        "{kind:?}: the first jump winds the coupling up"
    );
    assert!(
        booked_1 + booked_2.abs() > 0.1 * w.abs(),
        "{kind:?}: the jumps are a fair part of W_input"
    );
    assert!(
        rel < 1e-6,
        "{kind:?}, second jump to {second}: balance off by {rel:e} of W_input = {w:e}"
    );
}

/// A master that sets the angle drive's inputs at every evaluation of its integrator (at trial
/// times and states, as an ODE solver does): θ_i(t) = A (1 − cos w t), ω_in = A w sin w t is a
/// continuous input, no jump is booked, and its work is the integral of τ ω_in in W_input:
/// W_input = ΔE_stored + E_dissipated to 1e-6 of W_input (docs/physics.md §8.4), for every
/// model, through the events the oscillation causes.
#[test]
fn model_exchange_continuous_inputs_set_at_every_evaluation_keep_the_balance() {
    fn input(t: f64) -> Vec<f64> {
        let (a, w) = (0.01, 800.0);
        vec![a * (1.0 - (w * t).cos()), a * w * (w * t).sin()]
    }
    for m in MODELS {
        let kind = m.kind;
        let i = Inst::model_exchange(kind);
        assert_eq!(i.set_integer(vr::DRIVE, drive_kind::ANGLE), OK);
        i.init(&[(vr::OMEGA_IN, 0.0), (vr::F_LOAD, -50.0)]);
        let e0 = i.get_real(vr::E_STORED);
        let mut master = Master::start(&i, kind);
        master.inputs = Some((vec![vr::THETA_IN, vr::OMEGA_IN], input));
        master.advance_controlled(2e-2, 1e-5, 1e-8);
        let (w, e, d) = (
            i.get_real(vr::W_INPUT),
            i.get_real(vr::E_STORED),
            i.get_real(vr::E_DISSIPATED),
        );
        let rel = (w - (e - e0) - d).abs() / w.abs();
        eprintln!(
            "{kind:?}: W_input = {w:e} J, balance {rel:e}, {} events",
            master.events
        );
        assert!(w > 0.0, "{kind:?}: the input does work");
        assert!(
            rel < 1e-6,
            "{kind:?}: balance off by {rel:e} of W_input = {w:e}"
        );
    }
}

/// The serialized state of a Model Exchange instance carries what Model Exchange keeps (the
/// reference event indicators, the decisions at the instant, the angle jumps' bookkeeping):
/// deserialized into another instance and serialized again, the bytes are the same; and a run
/// restored from it in continuous-time mode continues bit-identically to the uninterrupted one
/// through the events that follow.
#[test]
fn model_exchange_serialized_states_continue_bit_identically_through_events() {
    let kind = ModelKind::Basic;
    let reals = [(vr::OMEGA_IN, 2.0), (vr::F_LOAD, -50.0)];
    let i = Inst::model_exchange(kind);
    assert_eq!(i.set_integer(vr::DRIVE, drive_kind::ANGLE), OK);
    i.init(&reals);
    let mut m = Master::start(&i, kind);
    let h = 1e-5;
    m.advance_to(3e-3, h);
    assert_eq!(i.set_real(vr::THETA_IN, 0.001), OK); // a jump not yet taken by the master
    let (t0, x0) = (m.t, m.x.clone());
    let snap = i.snapshot();
    let bytes = i.serialize(snap);
    // the uninterrupted run
    let run = |m: &mut Master| -> Vec<u64> {
        let mut bits = Vec::new();
        for k in 1..=100 {
            m.advance_to(t0 + k as f64 * 1e-4, h);
            bits.extend(m.x.iter().map(|v| v.to_bits()));
            bits.push(m.t.to_bits());
        }
        bits
    };
    let events0 = m.events;
    let reference = run(&mut m);
    assert!(m.events > events0, "the run goes through an event");
    // another instance, in continuous-time mode, restored from the bytes
    let j = Inst::model_exchange(kind);
    assert_eq!(j.set_integer(vr::DRIVE, drive_kind::ANGLE), OK);
    j.init(&reals);
    // SAFETY: live instance
    assert_eq!(unsafe { (j.api.enter_continuous_time_mode)(j.c) }, OK);
    let (st, restored) = j.deserialize(&bytes);
    assert_eq!(st, OK, "{:?}", j.errors());
    assert_eq!(
        j.serialize(restored),
        bytes,
        "the round trip keeps every byte"
    );
    // SAFETY: live instance, its own snapshot
    assert_eq!(unsafe { (j.api.set_fmu_state)(j.c, restored) }, OK);
    let mut m2 = Master::resume(&j, kind, t0, x0);
    assert_eq!(
        run(&mut m2),
        reference,
        "the restored run continues bit-identically"
    );
}

/// The stick-slip scenario of every model for a Model Exchange master: the given drive (the
/// torque drive's motor gives 0.1 N m) and lead; an instance in event mode after
/// fmi2ExitInitializationMode.
fn scenario(kind: ModelKind, drive: i32, lead: f64) -> Inst {
    let i = Inst::model_exchange(kind);
    let mut reals = vec![
        (vr::OMEGA_IN, 2.0),
        (vr::F_LOAD, -50.0),
        (vr::LEAD, lead),
        (vr::TAU_MOTOR, 0.1),
    ];
    if kind == ModelKind::Antibacklash {
        reals.push((vr::DELTA_N, 1e-2));
    }
    assert_eq!(i.set_integer(vr::DRIVE, drive), OK);
    i.init(&reals);
    i
}

/// Every event of every model, drive and hand, located by the RK4 master: after the event
/// iteration every indicator of the new mode is above zero (none sits at zero for a master that
/// goes on without re-initialising, or compares signs only between steps, docs/physics.md
/// §6.5), and fmi2NewDiscreteStates called once more changes nothing (no new mode, no event
/// counted, the same states and indicators: a master that iterates several FMUs to a fixed
/// point calls it again). The kinetic energy a decision removes never comes back: E_stored does
/// not rise and E_dissipated does not fall over an event iteration.
#[test]
fn model_exchange_indicators_are_zero_free_and_the_event_iteration_idempotent() {
    for m in MODELS {
        for drive in [drive_kind::SPEED, drive_kind::TORQUE] {
            for lead in [0.002, -0.002] {
                let i = scenario(m.kind, drive, lead);
                let mut master = Master::start(&i, m.kind);
                master.strict = true;
                master.advance_controlled(0.02, 1e-5, 1e-8);
                let (rise, fall) = master.worst_event_energy;
                let scale = 1e-12 * (1.0 + i.get_real(vr::W_INPUT).abs());
                assert!(
                    rise <= scale && fall <= scale,
                    "{:?} drive {drive} lead {lead}: E_stored rose by {rise:e} or E_dissipated fell by {fall:e} J at an event",
                    m.kind
                );
                // (the antibacklash nut holds against the torque drive's 0.1 N m)
                let holds = m.kind == ModelKind::Antibacklash && drive == drive_kind::TORQUE;
                assert!(holds || master.events > 0, "{:?}: no event", m.kind);
            }
        }
    }
}

/// A master that handles every event late (fixed-step RK4 at 1e-5 s without locating the
/// crossings, signs compared between steps) hands the decision states past a slip stop: the
/// projection of the velocities is the inelastic impulse in the metric of the kinetic energy
/// (docs/physics.md §7.10), so an event never raises the kinetic energy and the energy it
/// removes is booked as dissipated. (With the Euclidean projection, ThreadCompliance's kinetic
/// energy rose from 1.1e-5 to 7.9e-3 J at one event, booked as negative dissipation.)
#[test]
fn model_exchange_late_events_never_raise_the_kinetic_energy() {
    for m in MODELS {
        for drive in [drive_kind::SPEED, drive_kind::TORQUE] {
            let i = scenario(m.kind, drive, 0.002);
            let mut master = Master::start(&i, m.kind);
            master.strict = true;
            master.advance_rk4_unlocated(0.05, 1e-5);
            let (rise, fall) = master.worst_event_energy;
            let scale = 1e-12 * (1.0 + i.get_real(vr::W_INPUT).abs());
            assert!(
                rise <= scale && fall <= scale,
                "{:?} drive {drive}: E_stored rose by {rise:e} or E_dissipated fell by {fall:e} J at an event",
                m.kind
            );
            let holds = m.kind == ModelKind::Antibacklash && drive == drive_kind::TORQUE;
            assert!(holds || master.events > 0, "{:?}: no event", m.kind);
        }
    }
}

/// The output of the screw supports' friction group: `mode_support` where the model has it
/// (the supports form a group of their own), else `mode` (one group with the threads).
fn supports_mode(kind: ModelKind) -> Vr {
    if kind.variable(vr::MODE_SUPPORT).is_some() {
        vr::MODE_SUPPORT
    } else {
        vr::MODE
    }
}

/// The index of the screw's velocity θ̇ among the continuous states.
fn omega_index(kind: ModelKind) -> usize {
    leadscrew_models::model_exchange::states(kind)
        .iter()
        .position(|s| s.state == vr::OMEGA)
        .expect("omega is a state")
}

/// A stuck mode whose states a master moves (here: θ̇ = 3 rad/s set at rest) keeps its declared
/// derivatives, dθ/dt = θ̇; fmi2CompletedIntegratorStep asks for event mode (the state left the
/// stuck set and no indicator needs to show it), and after the event iteration the state is
/// inside its new mode's domain: every indicator above zero, and fmi2CompletedIntegratorStep
/// asks for nothing. In the basic drive and the antibacklash nut, where θ̇ is the one group's
/// velocity, that group slips forward at the speed it has. Every model.
#[test]
fn model_exchange_a_moved_stuck_state_keeps_its_derivatives_and_is_decided_again() {
    let a = api();
    for m in MODELS {
        let i = Inst::model_exchange(m.kind);
        let mut reals = vec![(vr::OMEGA_IN, 2.0), (vr::F_LOAD, -50.0)];
        if m.kind == ModelKind::Antibacklash {
            reals.push((vr::DELTA_N, 1e-2));
        }
        i.init(&reals);
        let (nx, nz) = me::counts(m.kind);
        let k = omega_index(m.kind);
        let theta = leadscrew_models::model_exchange::states(m.kind)
            .iter()
            .position(|s| s.state == vr::THETA)
            .expect("theta");
        let mut x = vec![0.0; nx];
        let mut dx = vec![0.0; nx];
        let mut z = vec![0.0; nz];
        let (mut enter, mut stop) = (0, 0);
        let mut info = EventInfo::default();
        // SAFETY: live instance; arrays of nx and nz elements, valid pointers.
        unsafe {
            assert_eq!((a.enter_continuous_time_mode)(i.c), OK, "{:?}", i.errors());
            assert_eq!(
                i.get_integer(supports_mode(m.kind)),
                0,
                "{:?} starts stuck",
                m.kind
            );
            assert_eq!((a.get_continuous_states)(i.c, x.as_mut_ptr(), nx), OK);
            x[k] = 3.0;
            assert_eq!((a.set_continuous_states)(i.c, x.as_ptr(), nx), OK);
            assert_eq!((a.get_derivatives)(i.c, dx.as_mut_ptr(), nx), OK);
            assert_eq!(dx[theta], 3.0, "{:?}: dθ/dt is the state θ̇", m.kind);
            assert_eq!(
                (a.completed_integrator_step)(i.c, 1, &mut enter, &mut stop),
                OK
            );
            assert_eq!((enter, stop), (1, 0), "{:?}: event mode asked for", m.kind);
            assert_eq!((a.enter_event_mode)(i.c), OK);
            for _ in 0..10 {
                assert_eq!(
                    (a.new_discrete_states)(i.c, &mut info),
                    OK,
                    "{:?}",
                    i.errors()
                );
                if info.new_discrete_states_needed == 0 {
                    break;
                }
            }
            assert_eq!(info.new_discrete_states_needed, 0);
            assert_eq!((a.enter_continuous_time_mode)(i.c), OK);
            assert_eq!((a.get_event_indicators)(i.c, z.as_mut_ptr(), nz), OK);
            assert!(z.iter().all(|&v| v > 0.0), "{:?}: {z:?}", m.kind);
            assert_eq!(
                (a.completed_integrator_step)(i.c, 1, &mut enter, &mut stop),
                OK
            );
            assert_eq!(enter, 0, "{:?}: inside the new mode's domain", m.kind);
        }
        if matches!(m.kind, ModelKind::Basic | ModelKind::Antibacklash) {
            assert_eq!(i.get_integer(vr::MODE), 1, "{:?}: slipping forward", m.kind);
            assert_eq!(
                i.get_real(vr::OMEGA),
                3.0,
                "{:?}: at the speed it has",
                m.kind
            );
        }
    }
}

/// Far past a slip stop (θ̇ against the mode's slip direction by thousands of Stribeck
/// velocities, where e^x of the Tustin law would overflow at 709 v0) the mode's derivatives and
/// indicators are finite with fmi2OK (docs/physics.md §2.4): ω = -1e4 rad/s in the forward
/// slipping mode of every model, with v_stribeck = 1 mm/s (a state fmpy's CVODE reaches when
/// it steps past a slip stop at 200 rad/s).
#[test]
fn model_exchange_derivatives_are_finite_far_past_a_slip_stop() {
    let a = api();
    for m in MODELS {
        let i = Inst::model_exchange(m.kind);
        let mut reals = vec![
            (vr::OMEGA, 2.0),
            (vr::OMEGA_IN, 2.0),
            (vr::V_STRIBECK, 1e-3),
        ];
        if m.kind == ModelKind::Antibacklash {
            reals.push((vr::DELTA_N, 1e-2));
        }
        i.init(&reals);
        let (nx, nz) = me::counts(m.kind);
        let mut x = vec![0.0; nx];
        let mut dx = vec![0.0; nx];
        let mut z = vec![0.0; nz];
        // SAFETY: live instance; arrays of nx and nz elements.
        unsafe {
            assert_eq!((a.enter_continuous_time_mode)(i.c), OK, "{:?}", i.errors());
            assert_eq!(i.get_integer(vr::MODE), 1, "{:?} slips forward", m.kind);
            assert_eq!((a.get_continuous_states)(i.c, x.as_mut_ptr(), nx), OK);
            x[omega_index(m.kind)] = -1e4;
            assert_eq!((a.set_continuous_states)(i.c, x.as_ptr(), nx), OK);
            assert_eq!(
                (a.get_derivatives)(i.c, dx.as_mut_ptr(), nx),
                OK,
                "{:?}: {:?}",
                m.kind,
                i.errors()
            );
            assert_eq!((a.get_event_indicators)(i.c, z.as_mut_ptr(), nz), OK);
        }
        assert!(
            dx.iter().chain(&z).all(|v| v.is_finite()),
            "{:?}: {dx:?} {z:?}",
            m.kind
        );
        assert!(
            z.iter().any(|&v| v < 0.0),
            "{:?}: the slip stop has crossed",
            m.kind
        );
    }
}

/// A master whose integration has blown up (forward Euler beyond its stability limit: θ at
/// 1e14 rad, velocities at 1e30, energies at 1e60, as OMSimulator's Euler left
/// ThreadSupportCompliance) hands the FMU finite states that have lost their digits. The models
/// with compliant threads, which have a consistent mode at every state the drive can reach,
/// still decide one there (docs/physics.md §7.3, §7.11): fmi2NewDiscreteStates answers fmi2OK
/// with every indicator finite. The rigid models may find the kinematic constraint instability.
#[test]
fn model_exchange_compliant_models_decide_a_mode_at_blown_up_states() {
    let a = api();
    let mut rng = fastrand::Rng::with_seed(7);
    for m in MODELS {
        let kind = m.kind;
        let compliant = kind.variable(vr::K_C).is_some();
        if !compliant {
            continue;
        }
        let (nx, nz) = me::counts(kind);
        for trial in 0..200 {
            let (i, _, _) = continuous(kind);
            let mut x = vec![0.0; nx];
            let mut z = vec![0.0; nz];
            let mut info = EventInfo::default();
            for (j, v) in x.iter_mut().enumerate() {
                let scale = [1e14, 1e25, 1e30][j % 3];
                *v = (rng.f64() - 0.5) * scale * 10f64.powi(rng.i32(-6..=0));
            }
            // SAFETY: live instance; arrays of nx and nz elements, valid pointers.
            unsafe {
                assert_eq!((a.set_continuous_states)(i.c, x.as_ptr(), nx), OK);
                assert_eq!((a.enter_event_mode)(i.c), OK);
                for _ in 0..20 {
                    let st = (a.new_discrete_states)(i.c, &mut info);
                    assert_eq!(st, OK, "{kind:?} trial {trial}: {x:?}: {:?}", i.errors());
                    if info.new_discrete_states_needed == 0 {
                        break;
                    }
                }
                match (a.get_event_indicators)(i.c, z.as_mut_ptr(), nz) {
                    OK => assert!(z.iter().all(|v| v.is_finite()), "{kind:?}: {z:?}"),
                    DISCARD => assert!(i.has_error("cannot be represented")),
                    st => panic!("{kind:?}: status {st}"),
                }
            }
        }
    }
}
