//! What a hostile master tries, at the level of one instance: communication points that do not
//! follow the last step, steps the time cannot resolve or that overflow it, a step of 1e300 s
//! under a work limit, and parameters whose numbers overflow. Each must end in a clear error (or
//! fmi2Discard for the work limit), never fmi2OK with a wrong or non-finite number, and never a
//! hang. (The re-entrant logger is tested in the FFI layer's unit tests, `src/fmi2/tests.rs`.)

use leadscrew_fmu::instance::{FmuError, Instance, Phase, Report};
use leadscrew_models::{vr, ModelKind};

/// The basic model in the stick-slip scenario, initialized at `t0` with the settings `set`.
fn basic_at(t0: f64, set: &[(u32, f64)]) -> Result<Instance, FmuError> {
    let mut inst = Instance::new(ModelKind::Basic);
    inst.setup_experiment(None, t0, None)?;
    for &(v, x) in [(vr::OMEGA_IN, 2.0), (vr::F_LOAD, -50.0)].iter().chain(set) {
        inst.set_real(v, x, Phase::Instantiated)?;
    }
    inst.enter_initialization()?;
    inst.exit_initialization()?;
    Ok(inst)
}

fn message(r: Result<Report, FmuError>) -> String {
    match r {
        Err(FmuError::Error(m)) => m,
        other => panic!("expected fmi2Error, got {other:?}"),
    }
}

/// A currentCommunicationPoint 0.9 s ahead of the FMU at t = 1e9 s is an error naming both
/// times (it was taken within 1e-9 |t| = 1 s, and the FMU integrated a 0.901 s step for
/// h = 1 ms); one that misses by the rounding of a master's sums (a few ulps) is the FMU's time.
#[test]
fn a_communication_point_off_the_fmus_time_is_an_error() {
    let t0 = 1e9;
    let mut inst = basic_at(t0, &[]).expect("init");
    assert_eq!(inst.do_step(t0, 1e-3), Ok(Report::Ok));
    let now = inst.time();
    let m = message(inst.do_step(now + 0.9, 1e-3));
    assert!(
        m.contains("does not match the FMU's time")
            && m.contains(&format!("{:e}", now + 0.9))
            && m.contains(&format!("{now:e}")),
        "{m}"
    );
    // the same instance after the error is not asked again; a fresh one takes a few ulps' miss
    let mut inst = basic_at(t0, &[]).expect("init");
    assert_eq!(inst.do_step(t0, 1e-3), Ok(Report::Ok));
    let now = inst.time();
    let off = f64::from_bits(now.to_bits() + 2);
    assert_eq!(inst.do_step(off, 1e-3), Ok(Report::Ok));
    assert!((inst.time() - (off + 1e-3)).abs() <= 2.0 * f64::EPSILON * off);
}

/// At t0 = 1e15 s a 1 ms step is below the spacing of the doubles (0.125 s): it was a silent
/// no-op, and then a false "Zeno" error. At 1e12 s, 10 ms steps are 82 spacings: refused too (the
/// compliant models failed there). At 1e9 s, 1 ms steps are 8,400 spacings: they run.
#[test]
fn steps_below_the_time_resolution_are_errors() {
    for (t0, h) in [(1e15, 1e-3), (1e12, 1e-2)] {
        let mut inst = basic_at(t0, &[]).expect("init");
        let m = message(inst.do_step(t0, h));
        assert!(m.contains("below the time resolution"), "t0 {t0}: {m}");
    }
    let mut inst = basic_at(1e9, &[]).expect("init");
    for i in 0..10 {
        let t = inst.time();
        assert_eq!(inst.do_step(t, 1e-3), Ok(Report::Ok), "step {i}");
    }
    assert!((inst.time() - (1e9 + 1e-2)).abs() < 1e-6);
    // a step whose end overflows
    let mut inst = basic_at(1e308, &[]).expect("init");
    let m = message(inst.do_step(1e308, 1e308));
    assert!(m.contains("overflows"), "{m}");
}

/// The basic model at ω_in = 2 rad/s with the work limit `max_steps`, initialized.
fn basic_with_work_limit(max_steps: i32) -> Instance {
    let mut inst = Instance::new(ModelKind::Basic);
    inst.setup_experiment(None, 0.0, None).expect("setup");
    inst.set_real(vr::OMEGA_IN, 2.0, Phase::Instantiated)
        .expect("set");
    inst.set_integer(vr::MAX_STEPS, max_steps, Phase::Instantiated)
        .expect("set");
    inst.enter_initialization().expect("enter");
    inst.exit_initialization().expect("exit");
    inst
}

/// `fmi2DoStep(0, 1e300)` ends in fmi2Discard naming the work limit.
fn huge_step_discards(inst: &mut Instance) {
    match inst.do_step(0.0, 1e300) {
        Err(FmuError::Discard(m)) => assert!(m.contains("max_steps"), "{m}"),
        other => panic!("expected fmi2Discard, got {other:?}"),
    }
}

/// `fmi2DoStep(0, 1e300)` with max_steps = 1 returns (fmi2Discard at fmi2LastSuccessfulTime,
/// after one integrator step) instead of running for ever.
#[test]
fn the_work_limit_bounds_a_huge_step() {
    let mut inst = basic_with_work_limit(1);
    huge_step_discards(&mut inst);
    let t = inst.time();
    assert!(t > 0.0 && t < 1e300, "last successful time {t}");
}

/// The work of one call does not grow with the step's length: with max_steps = 1000 and a
/// damper so stiff (c_x = 1e13 N s/m) that the limit stops any step, a step of 1 s and one of
/// 100 s both end after exactly 1000 integrator steps, accepted and rejected, at about the same
/// fmi2LastSuccessfulTime (only the first step size depends on where the step would end).
#[test]
fn a_huge_step_does_no_more_work_than_a_short_one() {
    let work = |inst: &Instance| {
        let s = inst.simulation().expect("a simulation").stats();
        s.steps + s.rejected
    };
    let mut ends = vec![];
    for h in [1.0, 100.0] {
        let mut inst = Instance::new(ModelKind::Basic);
        inst.setup_experiment(None, 0.0, None).expect("setup");
        for (v, x) in [(vr::C_X, 1e13), (vr::OMEGA_IN, 2.0), (vr::F_LOAD, 0.0)] {
            inst.set_real(v, x, Phase::Instantiated).expect("set");
        }
        inst.set_integer(vr::MAX_STEPS, 1000, Phase::Instantiated)
            .expect("set");
        inst.enter_initialization().expect("enter");
        inst.exit_initialization().expect("exit");
        let before = work(&inst);
        match inst.do_step(0.0, h) {
            Err(FmuError::Discard(m)) => assert!(m.contains("max_steps"), "{m}"),
            other => panic!("h = {h}: expected fmi2Discard, got {other:?}"),
        }
        assert_eq!(work(&inst) - before, 1000, "h = {h}");
        ends.push(inst.time());
    }
    assert!(ends[0] > 0.0 && ends[0] < 1.0, "{ends:?}");
    assert!((ends[0] - ends[1]).abs() < 1e-3 * ends[0], "{ends:?}");
}

/// Parameters whose numbers overflow: no output is ever returned non-finite with fmi2OK. The
/// coupling stiffness near the largest double overflows the coupling torque; a preload
/// k_n δ_n beyond it overflows the normal forces.
#[test]
fn overflowing_numbers_are_errors_not_outputs() {
    let cases: [(ModelKind, &[(u32, f64)]); 3] = [
        (ModelKind::Basic, &[(vr::K, 1.7e308), (vr::THETA_IN, 10.0)]),
        (
            ModelKind::Antibacklash,
            &[(vr::K_N, 1e308), (vr::DELTA_N, 10.0)],
        ),
        (ModelKind::Basic, &[(vr::K, 1e300), (vr::THETA_IN, 1e10)]),
    ];
    for (kind, set) in cases {
        let mut inst = Instance::new(kind);
        inst.setup_experiment(None, 0.0, None).expect("setup");
        for &(v, x) in set {
            inst.set_real(v, x, Phase::Instantiated).expect("set");
        }
        inst.enter_initialization().expect("enter");
        let mut outcome = inst.exit_initialization().map(|_| Report::Ok);
        if outcome.is_ok() {
            outcome = inst.do_step(0.0, 1e-3);
        }
        match outcome {
            Ok(_) => {
                for d in kind.variables() {
                    if d.ty == leadscrew_models::table::VarType::Real {
                        let x = inst.get_real(d.vr).expect("read");
                        assert!(
                            x.is_finite(),
                            "{kind:?} {set:?}: {} = {x} with fmi2OK",
                            d.name
                        );
                    }
                }
            }
            Err(FmuError::Error(m)) => assert!(
                m.contains("not finite") || m.contains("must be"),
                "{kind:?} {set:?}: {m}"
            ),
            Err(e) => panic!("{kind:?} {set:?}: {e:?}"),
        }
    }
}

/// Subnormal inertia or mass passed the "> 0" rule and gave wrong physics with fmi2OK (N = 0
/// under a 50 N load, the screw stuck under 50 times its breakaway torque): refused at
/// initialization, naming the parameter and the rule; the smallest normal double is accepted.
#[test]
fn subnormal_parameters_are_refused() {
    for (v, name) in [(vr::I, "I"), (vr::M, "m"), (vr::C_X, "c_x")] {
        let mut inst = Instance::new(ModelKind::Basic);
        inst.setup_experiment(None, 0.0, None).expect("setup");
        inst.set_real(v, 1e-310, Phase::Instantiated).expect("set");
        inst.enter_initialization().expect("enter");
        match inst.exit_initialization() {
            Err(FmuError::Error(m)) => assert!(
                m.contains(&format!("parameter {name} = 1e-310")) && m.contains("smallest normal"),
                "{m}"
            ),
            other => panic!("{name} = 1e-310: {other:?}"),
        }
    }
    basic_at(0.0, &[(vr::C_X, f64::MIN_POSITIVE)]).expect("the smallest normal double is valid");
}

/// The backlash model with `clamp_pull` (docs/physics.md §8.5): while a pull is clamped, the
/// spring energy the shrinking overlap releases is dissipated by the damper. W_input =
/// ΔE_stored + E_dissipated failed by 2.9e-3 of W at c_c = 1e4 and by 1e-5 at the defaults,
/// at every tolerance; it holds now to the integration's accuracy at every communication point.
#[test]
fn clamped_backlash_books_the_energy_it_releases() {
    for c_c in [1e4, 100.0 /* the default */, 3e3] {
        for tol in [1e-8, 1e-11] {
            let mut inst = Instance::new(ModelKind::Backlash);
            inst.setup_experiment(Some(tol), 0.0, None).expect("setup");
            for (v, x) in [(vr::OMEGA_IN, 2.0), (vr::F_LOAD, -50.0), (vr::C_C, c_c)] {
                inst.set_real(v, x, Phase::Instantiated).expect("set");
            }
            inst.set_boolean(vr::CLAMP_PULL, true, Phase::Instantiated)
                .expect("set");
            inst.set_event_logging(true);
            inst.enter_initialization().expect("enter");
            inst.exit_initialization().expect("exit");
            let e0 = inst.get_real(vr::E_STORED).expect("read");
            let mut clamps = 0;
            for i in 0..100 {
                inst.do_step(i as f64 * 5e-4, 5e-4).expect("step");
                let w = inst.get_real(vr::W_INPUT).expect("read");
                let e = inst.get_real(vr::E_STORED).expect("read");
                let d = inst.get_real(vr::E_DISSIPATED).expect("read");
                assert!(
                    (w - (e - e0) - d).abs() <= 1e-7 * w.abs().max(1e-9),
                    "c_c {c_c}, tol {tol}, t {}: W {w} against dE + D {}",
                    inst.time(),
                    e - e0 + d
                );
                while let Some(ev) = inst.pop_event() {
                    // a clamp begins: in contact (side ≠ 0) with N held at zero (flank 0)
                    if ev.to.side != 0 && ev.to.flank == 0 {
                        clamps += 1;
                    }
                }
            }
            assert!(clamps > 0, "c_c {c_c}, tol {tol}: no clamped pull to check");
        }
    }
}

/// An input's value and its derivative both describe the input at the start of the next step
/// (FMI 2.0 §4.2.1: "inputs and their derivatives are set with respect to the beginning of a
/// communication time step"), so the order of fmi2SetReal and fmi2SetRealInputDerivatives
/// before a step does not matter: setting the value after the derivative dropped the derivative
/// (N = -37 N instead of -1066 N after 10 ms). A derivative lasts one step.
#[test]
fn an_input_derivative_survives_a_later_value_of_the_same_input() {
    let run = |order: &str| -> (f64, Option<String>, f64) {
        let mut inst = basic_at(0.0, &[]).expect("init");
        match order {
            "derivative first" => {
                inst.set_input_derivative(vr::F_LOAD, 1, -1e5).expect("der");
                inst.set_real(vr::F_LOAD, -50.0, Phase::Stepping)
                    .expect("set");
            }
            "value first" => {
                inst.set_real(vr::F_LOAD, -50.0, Phase::Stepping)
                    .expect("set");
                inst.set_input_derivative(vr::F_LOAD, 1, -1e5).expect("der");
            }
            _ => inst
                .set_real(vr::F_LOAD, -50.0, Phase::Stepping)
                .expect("set"),
        }
        let plan = inst.input_plan();
        inst.do_step(0.0, 1e-2).expect("step");
        let n = inst.get_real(vr::N).expect("N");
        // the next step has no derivative: the load is held at the value set for it
        assert_eq!(inst.input_plan(), None);
        inst.set_real(vr::F_LOAD, -50.0, Phase::Stepping)
            .expect("set");
        inst.do_step(1e-2, 1e-3).expect("step");
        (n, plan, inst.get_real(vr::N).expect("N"))
    };
    let (n_df, plan_df, next_df) = run("derivative first");
    let (n_vf, plan_vf, next_vf) = run("value first");
    let (n_const, plan_const, _) = run("none");
    assert_eq!(n_df.to_bits(), n_vf.to_bits(), "{n_df} against {n_vf}");
    assert_eq!(next_df.to_bits(), next_vf.to_bits());
    // the ramp to -1050 N is in force: the normal force follows it, not the constant -50 N
    assert!(
        n_df.abs() > 900.0 && n_const.abs() < 100.0,
        "N {n_df}, constant load {n_const}"
    );
    let plan = plan_df.expect("the derivative is logged");
    assert_eq!(Some(plan.clone()), plan_vf);
    assert!(
        plan.contains("F_load(t) = -50 + -100000·(t - t0)"),
        "{plan}"
    );
    assert_eq!(plan_const, None);
}

/// A mass or an inertia beyond 1e6 (kg, kg m²) is refused naming the parameter and the bound
/// (at m = 1e30 kg the stored energy was off by 1e8 J against 0.1 J of work, with fmi2OK). At
/// the bound itself every model keeps W_input = ΔE_stored + E_dissipated.
#[test]
fn masses_beyond_the_bound_are_refused_and_at_it_the_energy_balances() {
    use leadscrew_models::MAX_INERTIA;
    let heavy = |kind: ModelKind| -> Vec<(u32, &'static str)> {
        let mut v = vec![(vr::I, "I"), (vr::M, "m")];
        match kind {
            ModelKind::SupportCompliance | ModelKind::ThreadSupportCompliance => {
                v.push((vr::M1, "m1"))
            }
            ModelKind::NutCompliance => v.push((vr::I2, "I2")),
            _ => {}
        }
        v
    };
    for &kind in ModelKind::ALL {
        for (v, name) in heavy(kind) {
            let mut inst = Instance::new(kind);
            inst.setup_experiment(None, 0.0, None).expect("setup");
            inst.set_real(v, 1.5 * MAX_INERTIA, Phase::Instantiated)
                .expect("set");
            inst.enter_initialization().expect("enter");
            match inst.exit_initialization() {
                Err(FmuError::Error(m)) => assert!(
                    m.contains(&format!("parameter {name} = 1.5e6")) && m.contains("at most 1e6"),
                    "{kind:?}: {m}"
                ),
                other => panic!("{kind:?} {name} = 1.5e6: {other:?}"),
            }
        }
        // every mass and inertia at the bound: the drive pushes against the load
        let mut inst = Instance::new(kind);
        inst.setup_experiment(None, 0.0, None).expect("setup");
        for (v, _) in heavy(kind) {
            inst.set_real(v, MAX_INERTIA, Phase::Instantiated)
                .expect("set");
        }
        for (v, x) in [(vr::OMEGA_IN, 2.0), (vr::F_LOAD, -50.0)] {
            inst.set_real(v, x, Phase::Instantiated).expect("set");
        }
        inst.enter_initialization().expect("enter");
        inst.exit_initialization().expect("exit");
        let e0 = inst.get_real(vr::E_STORED).expect("read");
        for i in 0..50 {
            inst.do_step(i as f64 * 1e-3, 1e-3).expect("step");
        }
        let w = inst.get_real(vr::W_INPUT).expect("read");
        let de = inst.get_real(vr::E_STORED).expect("read") - e0;
        let d = inst.get_real(vr::E_DISSIPATED).expect("read");
        assert!(w > 0.01, "{kind:?}: W {w}");
        assert!(
            (w - de - d).abs() <= 1e-6 * w,
            "{kind:?}: W {w} against dE {de} + D {d}"
        );
    }
}

/// A large compliant-thread design (r_m = 0.127 m, no Stribeck drop at speed μ̃2 = μ̃1, k_c =
/// 1.43e8 N/m, c_c = 44 N s/m, ω_in = 20 rad/s, F_load = -200 N) stops the screw's support and
/// reverses the threads within nanoseconds of each other, again and again. The velocity
/// projection at those decisions (docs/physics.md §7.10) changed the kinetic energy without
/// booking it: the balance failed by 6.7e-8 of the work at every tolerance. It now holds to the
/// tolerance.
#[test]
fn near_simultaneous_stops_keep_the_energy_balance() {
    for tol in [1e-8, 1e-10, 1e-12] {
        let mut inst = Instance::new(ModelKind::ThreadCompliance);
        inst.setup_experiment(Some(tol), 0.0, None).expect("setup");
        for (v, x) in [
            (vr::OMEGA_IN, 20.0),
            (vr::F_LOAD, -200.0),
            (vr::R_M, 0.127),
            // the default lead angle at this radius: l = 2 pi r_m tan(lambda) = 0.002 m x 0.127 / 0.005
            (vr::LEAD, 0.0508),
            (vr::MU_STRIBECK, 0.2), // = mu_coulomb
            (vr::K_C, 1.43e8),
            (vr::C_C, 44.0),
        ] {
            inst.set_real(v, x, Phase::Instantiated).expect("set");
        }
        inst.set_event_logging(true);
        inst.enter_initialization().expect("enter");
        inst.exit_initialization().expect("exit");
        let e0 = inst.get_real(vr::E_STORED).expect("read");
        let (mut pairs, mut last_t) = (0, f64::NEG_INFINITY);
        let mut worst: f64 = 0.0;
        for i in 0..500 {
            inst.do_step(i as f64 * 1e-4, 1e-4).expect("step");
            let w = inst.get_real(vr::W_INPUT).expect("read");
            let de = inst.get_real(vr::E_STORED).expect("read") - e0;
            let d = inst.get_real(vr::E_DISSIPATED).expect("read");
            worst = worst.max((w - de - d).abs() / w.abs().max(1e-3));
            while let Some(ev) = inst.pop_event() {
                if ev.t - last_t < 2e-8 {
                    pairs += 1;
                }
                last_t = ev.t;
            }
        }
        assert!(
            pairs > 20,
            "tol {tol}: only {pairs} pairs of events within 10 ns"
        );
        assert!(
            worst <= tol,
            "tol {tol}: the balance fails by {worst:e} of the work"
        );
    }
}

/// An angle drive whose master keeps `theta_in` while `omega_in` turns the motor side on during
/// each step: θ_i starts every step at `theta_in` again, the coupling's motor end jumps back, and
/// the work of that jump was booked nowhere (the balance failed by 4e-3 J against 5e-3 J of
/// work in a random design of the hostile-master harness). Every model, and a new `theta_in` set
/// between steps too.
#[test]
fn a_jumping_motor_angle_is_work_done_by_the_input() {
    for &kind in ModelKind::ALL {
        let mut inst = Instance::new(kind);
        inst.setup_experiment(Some(1e-10), 0.0, None)
            .expect("setup");
        inst.set_integer(
            vr::DRIVE,
            leadscrew_models::table::drive::ANGLE,
            Phase::Instantiated,
        )
        .expect("set");
        for (v, x) in [
            (vr::THETA_IN, -0.01),
            (vr::OMEGA_IN, 2.0),
            (vr::F_LOAD, -50.0),
        ] {
            inst.set_real(v, x, Phase::Instantiated).expect("set");
        }
        if kind == ModelKind::Antibacklash {
            inst.set_real(vr::DELTA_N, 1e-2, Phase::Instantiated)
                .expect("set");
        }
        inst.enter_initialization().expect("enter");
        inst.exit_initialization().expect("exit");
        let e0 = inst.get_real(vr::E_STORED).expect("read");
        for i in 0..40 {
            if i == 20 {
                inst.set_real(vr::THETA_IN, 0.005, Phase::Stepping)
                    .expect("set");
            }
            inst.do_step(i as f64 * 5e-4, 5e-4)
                .unwrap_or_else(|e| panic!("{kind:?} step {i}: {e:?}"));
            let w = inst.get_real(vr::W_INPUT).expect("read");
            let de = inst.get_real(vr::E_STORED).expect("read") - e0;
            let d = inst.get_real(vr::E_DISSIPATED).expect("read");
            let scale = w.abs().max(de.abs()).max(d);
            assert!(
                (w - de - d).abs() <= 1e-7 * scale,
                "{kind:?} step {i}: W {w} against dE {de} + D {d}"
            );
        }
    }
}
