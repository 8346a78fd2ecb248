//! What `modelDescription.xml` promises a master about values, kept by the FMU: the `min` and
//! `max` of every variable (FMI 2.0: a value outside them is invalid) are refused with an error
//! that names the variable, and the selectors' values (Integers with min/max) each select
//! something that runs. The DefaultExperiment's scenario (the start values) runs in every model
//! and shows its stick-slip, with the antibacklash nut's default preload holding.

mod common;

use common::{i, r, run};
use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_models::table::{Causality, Start, VarType};
use leadscrew_models::{vr, ModelKind};

/// A value just outside a bound: below `min` (`dir` = -1) or above `max` (`dir` = +1).
fn outside(bound: Start, dir: f64) -> Start {
    match bound {
        Start::Real(x) => Start::Real(x + dir * (1e-3 * x.abs()).max(1e-9)),
        Start::Integer(n) => Start::Integer(n + dir as i64),
        b => b,
    }
}

fn set(inst: &mut Instance, v: u32, value: Start) {
    match value {
        Start::Real(x) => inst.set_real(v, x, Phase::Instantiated),
        Start::Integer(n) => inst.set_integer(v, n as i32, Phase::Instantiated),
        Start::Boolean(b) => inst.set_boolean(v, b, Phase::Instantiated),
    }
    .expect("settable before initialization");
}

#[test]
fn every_value_outside_the_declared_bounds_is_refused_with_its_name() {
    let mut checked = 0;
    for &kind in ModelKind::ALL {
        for v in kind.variables() {
            for (bound, dir, word) in [(v.min, -1.0, "min"), (v.max, 1.0, "max")] {
                let Some(b) = bound else { continue };
                assert!(
                    v.causality == Causality::Parameter,
                    "{}: bounds are declared for parameters only here",
                    v.name
                );
                let mut inst = Instance::new(kind);
                // the end stops' parameters are checked where the stops are on
                if matches!(v.name, "k_stop" | "c_stop" | "x_min" | "x_max") {
                    inst.set_boolean(vr::END_STOPS, true, Phase::Instantiated)
                        .expect("end_stops");
                }
                set(&mut inst, v.vr, outside(b, dir));
                inst.enter_initialization().expect("enter");
                let err = inst.exit_initialization().expect_err(&format!(
                    "{kind:?}: {} = {:?} outside its {word} must be refused",
                    v.name,
                    outside(b, dir)
                ));
                let msg = err.message();
                assert!(
                    msg.contains(&format!("parameter {} =", v.name)),
                    "{kind:?}: {} beyond its {word}: the message does not name it: {msg}",
                    v.name
                );
                checked += 1;
            }
        }
    }
    // every Real parameter of every model has a min, lead_angle a max, the selectors both
    assert!(checked > 60, "{checked}");
}

#[test]
fn every_value_of_a_selector_runs() {
    for &kind in ModelKind::ALL {
        for v in kind.variables().filter(|v| v.selector.is_some()) {
            assert_eq!(v.ty, VarType::Integer, "{}", v.name);
            let (Some(Start::Integer(lo)), Some(Start::Integer(hi))) = (v.min, v.max) else {
                panic!("{}: a selector has min and max", v.name);
            };
            for value in lo..=hi {
                let mut inst = Instance::new(kind);
                set(&mut inst, v.vr, Start::Integer(value));
                inst.enter_initialization().expect("enter");
                inst.exit_initialization()
                    .unwrap_or_else(|e| panic!("{kind:?}: {} = {value}: {e:?}", v.name));
                run(&mut inst, 1e-4, 10, |_| {})
                    .unwrap_or_else(|e| panic!("{kind:?}: {} = {value}: {e:?}", v.name));
            }
        }
    }
}

/// The start values (no parameter set) over the DefaultExperiment: 50 ms in steps of 10 µs.
#[test]
fn the_default_experiment_shows_stick_slip_in_every_model() {
    for &kind in ModelKind::ALL {
        let mut inst = Instance::new(kind);
        inst.setup_experiment(Some(1e-8), 0.0, Some(0.05))
            .expect("setup");
        inst.enter_initialization().expect("enter");
        inst.exit_initialization()
            .unwrap_or_else(|e| panic!("{kind:?}: {e:?}"));
        // the scenario of the start values: 2 rad/s against a 50 N resisting load
        assert_eq!(r(&inst, vr::OMEGA_IN), 2.0, "{kind:?}");
        assert_eq!(r(&inst, vr::F_LOAD), -50.0, "{kind:?}");
        let (mut stuck, mut slipping) = (0usize, 0usize);
        let mut min_n1 = f64::INFINITY;
        run(&mut inst, 1e-5, 5000, |s| {
            match i(s, vr::MODE) {
                0 => stuck += 1,
                1 => slipping += 1,
                _ => {}
            }
            if kind == ModelKind::Antibacklash {
                min_n1 = min_n1.min(r(s, vr::N1));
            }
        })
        .unwrap_or_else(|e| panic!("{kind:?}: the default experiment fails: {e:?}"));
        assert!(
            stuck > 100 && slipping > 100,
            "{kind:?}: stuck at {stuck}, slipping at {slipping} of 5000 points: no stick-slip"
        );
        // every stick-slip cycle is a stop and a breakaway: several of each in 50 ms
        assert!(
            i(&inst, vr::EVENTS) >= 10,
            "{kind:?}: {}",
            i(&inst, vr::EVENTS)
        );
        // speed drive: the motor side turned by 2 rad/s × 0.05 s, θ_i = θ + τ/k, and the screw
        // followed it
        let theta = r(&inst, vr::THETA);
        let theta_i = theta + r(&inst, vr::TAU_COUPLING) / r(&inst, vr::K);
        assert!(
            (theta_i - 0.1).abs() < 1e-10,
            "{kind:?}: theta_i = {theta_i}"
        );
        assert!(theta > 0.05, "{kind:?}: theta = {theta}");
        if kind == ModelKind::Antibacklash {
            // the default preload P = k_n delta_n = 1000 N holds: the main half stays loaded
            assert!(min_n1 > 0.0, "N1 reached {min_n1}");
        }
    }
}
