//! Events do not depend on where the communication points fall (docs/physics.md §6.3): every
//! model in the stick-slip scenario, a constructed slip excursion shorter than one integrator
//! step, and random parameter sets on random grids give the same sequence of events (kind,
//! group and direction, time) whatever the grid, and the same state at the end to within what
//! the tolerance allows.

use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_kernel::simulation::EventRecord;
use leadscrew_kernel::EventKind;
use leadscrew_models::{vr, ModelKind};

/// The events of one run and θ, ω at its end.
struct Run {
    events: Vec<EventRecord>,
    theta: f64,
    omega: f64,
}

/// Runs `kind` from rest with the parameters `set` (speed drive) to `t_end` on the grid `grid`
/// (the communication points, increasing, from 0), at tolerance `tol`, with the event log on.
fn run(kind: ModelKind, set: &[(u32, f64)], tol: f64, grid: &[f64]) -> Result<Run, String> {
    let mut inst = Instance::new(kind);
    let e = |e: leadscrew_fmu::instance::FmuError| format!("{kind:?}: {e:?}");
    inst.setup_experiment(Some(tol), 0.0, None).map_err(e)?;
    for &(v, x) in set {
        inst.set_real(v, x, Phase::Instantiated).map_err(e)?;
    }
    inst.set_event_logging(true);
    inst.enter_initialization().map_err(e)?;
    inst.exit_initialization().map_err(e)?;
    let mut events = Vec::new();
    let mut t = 0.0;
    for &next in grid {
        inst.do_step(t, next - t).map_err(e)?;
        t = next;
        while let Some(ev) = inst.pop_event() {
            events.push(ev);
        }
    }
    let theta = inst.get_real(vr::THETA).map_err(e)?;
    let omega = inst.get_real(vr::OMEGA).map_err(e)?;
    Ok(Run {
        events,
        theta,
        omega,
    })
}

/// The uniform grid of step `h` to `t_end`.
fn uniform(h: f64, t_end: f64) -> Vec<f64> {
    let n = (t_end / h).round() as usize;
    (1..=n)
        .map(|i| if i == n { t_end } else { i as f64 * h })
        .collect()
}

/// The stick-slip scenario of the demonstration: speed drive, ω_in 2 rad/s, F_load −50 N (the
/// antibacklash nut with a preload that holds, P = 1000 N).
fn stick_slip(kind: ModelKind) -> Vec<(u32, f64)> {
    let mut set = vec![(vr::OMEGA_IN, 2.0), (vr::F_LOAD, -50.0)];
    if kind == ModelKind::Antibacklash {
        set.push((vr::DELTA_N, 1e-2));
    }
    set
}

/// Compares two runs: the same events (kind, from-mode, to-mode) in the same order, at times
/// within `dt`, and θ, ω at the end within `dtheta`, `domega`.
fn compare(what: &str, a: &Run, b: &Run, dt: f64, dtheta: f64, domega: f64) -> Result<(), String> {
    let kinds = |r: &Run| -> Vec<(EventKind, i8)> {
        r.events.iter().map(|e| (e.kind, e.to.flank)).collect()
    };
    if kinds(a) != kinds(b) {
        let first = a
            .events
            .iter()
            .zip(&b.events)
            .position(|(x, y)| x.kind != y.kind || x.to.flank != y.to.flank)
            .unwrap_or(a.events.len().min(b.events.len()));
        return Err(format!(
            "{what}: {} against {} events; first difference at #{first}: {:?} against {:?}",
            a.events.len(),
            b.events.len(),
            a.events.get(first),
            b.events.get(first)
        ));
    }
    for (x, y) in a.events.iter().zip(&b.events) {
        if x.to != y.to || (x.t - y.t).abs() > dt {
            return Err(format!("{what}: event {x:?} against {y:?}"));
        }
    }
    if (a.theta - b.theta).abs() > dtheta || (a.omega - b.omega).abs() > domega {
        return Err(format!(
            "{what}: theta {} against {} (difference {:.2e}), omega {} against {} ({:.2e})",
            a.theta,
            b.theta,
            a.theta - b.theta,
            a.omega,
            b.omega,
            a.omega - b.omega
        ));
    }
    Ok(())
}

/// Every model, the stick-slip scenario for 0.05 s at the default tolerance 1e-8, on grids of
/// 1 ms, 0.1 ms and 30 µs: the same events and the same end state. The difference allowed at the
/// end is the tolerance's own: 1e-8 relative on θ (≈ 0.1 rad) is 1e-9 rad, and events located to
/// the event tolerance of the integrator differ by round-off in time; ω carries the stiff
/// modes' phase, 1e-8 relative to the speeds of the drive (2 rad/s) times the ratio of the
/// fastest mode to the drive's, allowed as 1e-5 rad/s.
#[test]
fn every_model_has_the_same_events_on_every_grid() {
    let t_end = 0.05;
    let mut failures = Vec::new();
    for &kind in ModelKind::ALL {
        let set = stick_slip(kind);
        let runs: Vec<(f64, Run)> = [1e-3, 1e-4, 3e-5]
            .iter()
            .map(|&h| (h, run(kind, &set, 1e-8, &uniform(h, t_end)).expect("runs")))
            .collect();
        assert!(
            runs[0].1.events.len() >= 4,
            "{kind:?}: too few events to compare"
        );
        eprintln!(
            "{kind:?}: {} events",
            runs.iter()
                .map(|(_, r)| r.events.len().to_string())
                .collect::<Vec<_>>()
                .join(" / ")
        );
        for (h, r) in &runs[1..] {
            if let Err(e) = compare(
                &format!("{kind:?} 1 ms against {h} s"),
                &runs[0].1,
                r,
                1e-9,
                1e-8,
                1e-5,
            ) {
                failures.push(e);
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A slip excursion shorter than an integrator step: in the stick-slip of the threads-and-
/// supports model (5.7) the screw supports reverse near t = 34.30 ms and reverse back 7.06 µs
/// later, a pair of zero crossings of the support group's velocity that the sign test at the
/// ends of a step does not see (on the 1 ms grid at the default tolerance both were stepped
/// over). Found at three tolerances (both integrators) on three grids, at the same times: to
/// 1e-8 s at rtol 1e-6, to 1e-10 s at 1e-8 and 1e-10.
#[test]
fn a_short_slip_excursion_is_found_at_every_tolerance_and_grid() {
    let kind = ModelKind::ThreadSupportCompliance;
    let set = stick_slip(kind);
    let support = 1; // the screw supports' friction group (T0) of this model
    let mut reference: Option<(f64, f64)> = None;
    for tol in [1e-10, 1e-8, 1e-6] {
        for h in [1e-3, 1e-4, 3e-5] {
            let r = run(kind, &set, tol, &uniform(h, 0.036)).expect("runs");
            let pair: Vec<&EventRecord> = r
                .events
                .iter()
                .filter(|e| {
                    e.t > 0.03429 && e.t < 0.03431 && e.kind == EventKind::SlipStop(support)
                })
                .collect();
            assert_eq!(pair.len(), 2, "rtol {tol}, grid {h}: {pair:?}");
            // a reversal and its return: −1 → +1 → −1
            assert_eq!(
                (pair[0].from.slip[support], pair[0].to.slip[support]),
                (-1, 1),
                "rtol {tol}, grid {h}"
            );
            assert_eq!(
                (pair[1].from.slip[support], pair[1].to.slip[support]),
                (1, -1),
                "rtol {tol}, grid {h}"
            );
            let gap = pair[1].t - pair[0].t;
            assert!(
                gap > 5e-6 && gap < 1e-5,
                "rtol {tol}, grid {h}: {gap} s apart"
            );
            let (a, b) = *reference.get_or_insert((pair[0].t, pair[1].t));
            let dt = if tol < 1e-7 { 1e-10 } else { 1e-8 };
            assert!(
                (pair[0].t - a).abs() < dt && (pair[1].t - b).abs() < dt,
                "rtol {tol}, grid {h}: at {} and {} against {a} and {b}",
                pair[0].t,
                pair[1].t
            );
        }
    }
}

/// A small xorshift generator: the property test draws from it with a fixed seed, so that a
/// failure is reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Log-uniform in [a, b].
    fn log(&mut self, a: f64, b: f64) -> f64 {
        a * (b / a).powf(self.next())
    }
}

/// Random valid parameter sets of every model on random grids (steps drawn log-uniformly
/// between 10 µs and 2 ms): the sequence of events (kind, group, direction, mode after it) and
/// their times to 1e-9 s do not depend on the grid, at the default tolerance.
#[test]
fn random_parameters_and_grids_give_the_same_events() {
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let t_end = 0.02;
    let mut cases = 0;
    for round in 0..8 {
        for &kind in ModelKind::ALL {
            let mut set = stick_slip(kind);
            set.extend([
                (vr::OMEGA_IN, rng.log(0.5, 20.0)),
                (vr::F_LOAD, -rng.log(5.0, 200.0)),
                (vr::K, rng.log(20.0, 500.0)),
                (vr::T0, rng.log(1e-3, 2e-2)),
                (vr::F0, rng.log(0.5, 10.0)),
                (vr::MU_COULOMB, rng.log(0.1, 0.3)),
            ]);
            let mu = set.last().map_or(0.2, |p| p.1);
            set.push((vr::MU_STRIBECK, mu * rng.log(0.1, 0.6)));
            let grid = |rng: &mut Rng| {
                let mut g = Vec::new();
                let mut t = 0.0;
                while t < t_end {
                    t = (t + rng.log(1e-5, 2e-3)).min(t_end);
                    g.push(t);
                }
                g
            };
            let (ga, gb) = (grid(&mut rng), grid(&mut rng));
            let (a, b) = match (run(kind, &set, 1e-8, &ga), run(kind, &set, 1e-8, &gb)) {
                (Ok(a), Ok(b)) => (a, b),
                (Err(ea), Err(eb)) => {
                    // a parameter set the model rejects (Painlevé, lift-off) must be rejected
                    // on both grids alike
                    assert_eq!(ea.split(" at t").next(), eb.split(" at t").next());
                    continue;
                }
                (a, b) => panic!(
                    "round {round} {kind:?} {set:?}: one grid fails: {:?} / {:?}",
                    a.err(),
                    b.err()
                ),
            };
            compare(
                &format!("round {round} {kind:?} {set:?}"),
                &a,
                &b,
                1e-9,
                1e-7,
                1e-3,
            )
            .unwrap_or_else(|e| panic!("{e}"));
            cases += 1;
        }
    }
    assert!(cases >= 40, "only {cases} parameter sets ran");
}
