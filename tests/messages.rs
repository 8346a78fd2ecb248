//! What the FMU tells its user, in the user's terms: the event log in words (time, what happened
//! to which friction group, the new mode, N and the coupling torque), errors that say what to
//! change, and the standard's words for causality and variability.

mod common;

use common::{instance, run, P};
use leadscrew_fmu::instance::{FmuError, Instance, Phase};
use leadscrew_models::{vr, ModelKind};

/// The message of the first error of `set` over 0.1 s in steps of 1 ms.
fn first_error(kind: ModelKind, set: &[P]) -> String {
    match instance(kind, set, 1e-8) {
        Err(e) => e.message().to_string(),
        Ok(mut inst) => match run(&mut inst, 1e-3, 100, |_| {}) {
            Err(e) => e.message().to_string(),
            Ok(()) => panic!("{kind:?}: no error"),
        },
    }
}

#[test]
fn the_event_log_is_written_for_people() {
    for &kind in ModelKind::ALL {
        let mut inst = Instance::new(kind);
        inst.set_event_logging(true);
        for (v, x) in [(vr::OMEGA_IN, 2.0), (vr::F_LOAD, -50.0)] {
            inst.set_real(v, x, Phase::Instantiated).expect("set");
        }
        inst.enter_initialization().expect("enter");
        inst.exit_initialization().expect("exit");
        // 50 ms: a few stick-slip cycles in every model (the antibacklash nut's first
        // breakaway, at 2 N.m, comes after 10 ms)
        run(&mut inst, 1e-4, 500, |_| {}).expect("steps");
        let mut lines = Vec::new();
        while let Some(l) = inst.pop_log() {
            lines.push(l);
        }
        assert!(lines.len() >= 4, "{kind:?}: {lines:?}");
        for l in &lines {
            // no Rust debug structures
            assert!(
                !l.contains('{') && !l.contains("Mode") && !l.contains("slip:"),
                "{l}"
            );
            assert!(l.starts_with("t = "), "{l}");
            assert!(l.contains("; now threads "), "{l}");
            assert!(
                l.contains(" flank), coupling torque ") || l.contains("force), coupling"),
                "{l}"
            );
        }
        // the stick-slip cycle: the threads stop and break away
        let about_threads = |l: &&String| l.contains("): the threads");
        assert!(
            lines
                .iter()
                .filter(about_threads)
                .any(|l| l.contains(" stop (slip")),
            "{kind:?}: {lines:?}"
        );
        assert!(
            lines
                .iter()
                .filter(about_threads)
                .any(|l| l.contains(" break away (")),
            "{kind:?}: {lines:?}"
        );
        // the time in the message is a number a person reads, ascending
        let times: Vec<f64> = lines
            .iter()
            .filter_map(|l| l.strip_prefix("t = ")?.split(' ').next()?.parse().ok())
            .collect();
        assert_eq!(times.len(), lines.len());
        assert!(times.windows(2).all(|w| w[0] <= w[1]) && times[0] > 0.0);
    }
}

#[test]
fn the_breakaway_message_reports_the_breakaway_torque() {
    // basic model: the torque at the first breakaway is the static breakaway torque
    // r_m xi (R - F0) + T0 with xi at mu_s = -mu_coulomb (docs/physics.md §9, check 1)
    let mut inst = Instance::new(ModelKind::Basic);
    inst.set_event_logging(true);
    inst.enter_initialization().expect("enter");
    inst.exit_initialization().expect("exit");
    run(&mut inst, 1e-5, 100, |_| {}).expect("steps");
    let line = std::iter::from_fn(|| inst.pop_log())
        .find(|l| l.contains("break away"))
        .expect("a breakaway in the first ms");
    let tau: f64 = line
        .split("coupling torque ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .expect("the torque in the message");
    let tl = (2e-3 / (2.0 * std::f64::consts::PI * 5e-3)).atan().tan();
    let xi = (-0.2 - tl) / (1.0 - 0.2 * tl);
    let expected = 5e-3 * xi * (-50.0 - 2.0) + 5e-3;
    assert!((tau - expected).abs() < 1e-5, "{line}: {tau} vs {expected}");
}

#[test]
fn errors_say_what_to_change() {
    // the antibacklash nut with a preload of 100 N under the 50 N load lifts off
    let msg = first_error(ModelKind::Antibacklash, &[P::R(vr::DELTA_N, 1e-3)]);
    assert!(msg.contains("antibacklash contact lost"), "{msg}");
    assert!(msg.contains("delta_n") && msg.contains("k_n"), "{msg}");
    // the kinematic constraint instability names the parameters and the compliant models
    let msg = first_error(
        ModelKind::Basic,
        &[
            P::R(vr::M, 20.0),
            P::R(vr::F_LOAD, 100.0),
            P::R(vr::OMEGA_IN, 5.0),
        ],
    );
    assert!(msg.contains("kinematic constraint instability"), "{msg}");
    for what in [
        "inertia I",
        "mass m",
        "raise the lead",
        "LeadScrewThreadCompliance",
    ] {
        assert!(msg.contains(what), "{what}: {msg}");
    }
    assert!(!msg.contains("generalised"), "two coordinates: {msg}");
    // where a third coordinate's mass enters the effective inertia (docs/physics.md §5.4), the
    // message names its parameter too
    // (a light support mass m1 keeps the effective inertia of 5.8 positive: a heavy one here)
    for (kind, third, extra) in [
        (ModelKind::SupportCompliance, "m1", P::R(vr::M1, 50.0)),
        (ModelKind::NutCompliance, "I2", P::R(vr::I2, 1e-5)),
    ] {
        let msg = first_error(
            kind,
            &[
                P::R(vr::M, 20.0),
                P::R(vr::F_LOAD, 100.0),
                P::R(vr::OMEGA_IN, 5.0),
                extra,
            ],
        );
        assert!(
            msg.contains("kinematic constraint instability"),
            "{kind:?}: {msg}"
        );
        assert!(
            msg.contains(&format!("this model's inertias I, m and {third}")),
            "{kind:?}: {msg}"
        );
    }
    // the work limit: raise it or the tolerance
    let mut inst = instance(ModelKind::Basic, &[P::I(vr::MAX_STEPS, 3)], 1e-8).expect("init");
    let Err(FmuError::Discard(msg)) = inst.do_step(0.0, 1e-3) else {
        panic!("the work limit must discard the step");
    };
    assert!(msg.contains("Raise the parameter max_steps"), "{msg}");
    assert!(msg.contains("tolerance"), "{msg}");
}

#[test]
fn messages_use_the_standards_words() {
    let mut inst = instance(ModelKind::Basic, &[], 1e-8).expect("init");
    let e = inst
        .set_real(vr::R_M, 0.006, Phase::Stepping)
        .expect_err("a fixed parameter after initialization");
    assert!(
        e.message()
            .contains("(causality parameter, variability fixed)"),
        "{}",
        e.message()
    );
    let e = inst.get_integer(vr::R_M).expect_err("r_m is a Real");
    assert!(
        e.message().contains("an fmi2Real, not an fmi2Integer"),
        "{}",
        e.message()
    );
}
