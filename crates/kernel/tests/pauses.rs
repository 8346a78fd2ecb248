//! The pauses of a communication step (`Simulation::begin_step`, `Simulation::run`), against
//! the uninterrupted step of `Simulation::advance`, for every model in its stick-slip scenario
//! (the table's start values: speed drive at 2 rad/s against −50 N):
//!
//! - a run that pauses after every accepted integrator step and every event, and goes on, takes
//!   the very steps of the uninterrupted run: the states, the mode and the integrator's counters
//!   agree bit for bit at every communication point;
//! - a run that ends at every event (an FMI 3.0 early return) and starts the next step there
//!   meets the events of the uninterrupted run at their times, and ends where it ends.

use leadscrew_kernel::simulation::{Pause, Pauses, Simulation};
use leadscrew_kernel::Excitation;
use leadscrew_models::values::Values;
use leadscrew_models::{defs, vr, ModelKind};

/// The relative tolerance of the runs.
const RTOL: f64 = 1e-10;
/// The communication step, s.
const H: f64 = 1e-3;
/// Communication steps per run (20 ms: several stick-slip cycles in every model).
const STEPS: usize = 20;

/// The start values of `kind`'s stick-slip scenario (the antibacklash nut needs its default
/// preload, which the table has).
fn values(kind: ModelKind) -> Values {
    Values::start(kind)
}

/// The speed drive's excitation from t0 with θ_i = `theta_i`.
fn excitation(v: &Values, t0: f64, theta_i: f64) -> Excitation {
    Excitation {
        t0,
        theta: [theta_i, v.real[vr::OMEGA_IN as usize], 0.0],
        load: [v.real[vr::F_LOAD as usize], 0.0],
        torque: [0.0, 0.0],
    }
}

/// A simulation of `kind` started at rest at t = 0, with its event log on.
fn start(kind: ModelKind) -> (Simulation, Values) {
    let v = values(kind);
    let md = defs::build(kind, &v).expect("the start values are valid");
    let p = [0.0; 8];
    let exc = excitation(&v, 0.0, 0.0);
    let mut sim = Simulation::start(md, 0.0, &p, &p, [0.0, 0.0], &exc).expect("starts");
    sim.set_event_log(true);
    (sim, v)
}

/// The event times of the log so far.
fn event_times(sim: &mut Simulation) -> Vec<f64> {
    sim.drain_log()
        .map(|log| log.map(|e| e.t).collect())
        .unwrap_or_default()
}

#[test]
fn pausing_after_every_step_and_event_changes_nothing() {
    let both = Pauses {
        events: true,
        steps: true,
    };
    for &kind in ModelKind::ALL {
        let (mut plain, v) = start(kind);
        let (mut paused, _) = start(kind);
        let mut pauses = [0usize; 2];
        for k in 0..STEPS {
            let (t, t_end) = (k as f64 * H, (k + 1) as f64 * H);
            let exc = excitation(&v, t, v.real[vr::OMEGA_IN as usize] * t);
            plain.advance(t_end, RTOL, &exc, 2_000_000).expect("steps");
            let mut run = paused.begin_step(t_end, RTOL, &exc, 2_000_000, both);
            loop {
                match paused.run(&mut run).expect("steps") {
                    Pause::Reached => break,
                    Pause::Event => pauses[0] += 1,
                    Pause::Step => pauses[1] += 1,
                }
                assert!(paused.time() <= t_end, "{kind:?}: paused past the end");
            }
            assert_eq!(paused.state(), plain.state(), "{kind:?} at t = {t_end}");
            assert_eq!(paused.stats(), plain.stats(), "{kind:?} at t = {t_end}");
        }
        assert!(
            pauses[0] as u64 == plain.events() && pauses[0] > 0,
            "{kind:?}: {} event pauses, {} events",
            pauses[0],
            plain.events()
        );
        assert!(pauses[1] > STEPS, "{kind:?}: {} step pauses", pauses[1]);
    }
}

#[test]
fn ending_at_every_event_meets_the_events_at_their_times() {
    let events = Pauses {
        events: true,
        steps: false,
    };
    for &kind in ModelKind::ALL {
        let (mut plain, v) = start(kind);
        let (mut early, _) = start(kind);
        let omega = v.real[vr::OMEGA_IN as usize];
        let mut returns = 0u64;
        for k in 0..STEPS {
            let t_end = (k + 1) as f64 * H;
            let t = k as f64 * H;
            plain
                .advance(t_end, RTOL, &excitation(&v, t, omega * t), 2_000_000)
                .expect("steps");
            // the early-returning master: from where the last step ended, to the same grid point
            loop {
                let t0 = early.time();
                let exc = excitation(&v, t0, omega * t0);
                let mut run = early.begin_step(t_end, RTOL, &exc, 2_000_000, events);
                match early.run(&mut run).expect("steps") {
                    Pause::Reached => break,
                    Pause::Event => {
                        early.end_early(&run);
                        returns += 1;
                    }
                    Pause::Step => panic!("{kind:?}: a step pause that was not asked for"),
                }
            }
        }
        let (a, b) = (event_times(&mut plain), event_times(&mut early));
        assert_eq!(returns, plain.events(), "{kind:?}");
        assert_eq!(a.len(), b.len(), "{kind:?}: events {a:?} against {b:?}");
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x - y).abs() <= 1e-12,
                "{kind:?}: event at {x} s against {y} s"
            );
        }
        // the state at the end, within the tolerance of the runs (the restart after each return
        // anchors the motor angle anew, which rounds differently: measured 4e-13 of the value)
        let at_end = excitation(&v, 0.0, 0.0);
        let (ya, yb) = (plain.outputs(&at_end), early.outputs(&at_end));
        for i in 0..ya.q.len() {
            let scale = 1e-6 + ya.q[i].abs();
            assert!(
                (ya.q[i] - yb.q[i]).abs() <= RTOL * scale,
                "{kind:?}: q[{i}] {} against {}",
                ya.q[i],
                yb.q[i]
            );
        }
    }
}
