//! Physics of the six models beyond the basic one: energy conservation and balance
//! (docs/physics.md §8), the limits of check 5 (§9), the antibacklash preload torque and lift-off
//! (§4.2), the backlash dead band (§4.4), and the kinematic constraint instability of the
//! 3-coordinate rigid models (§5.4).

mod common;
use common::*;
use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_models::{vr, ModelKind};

const ALL_BUT_BASIC: [ModelKind; 6] = [
    ModelKind::Antibacklash,
    ModelKind::ThreadCompliance,
    ModelKind::Backlash,
    ModelKind::SupportCompliance,
    ModelKind::ThreadSupportCompliance,
    ModelKind::NutCompliance,
];

/// Parameter values as the test sets them (defaults of models.toml unless overridden).
#[derive(Clone, Copy)]
struct Par {
    i: f64,
    m: f64,
    k: f64,
    k_c: f64,
    gap: f64,
    n: f64,
    m1: f64,
    k1: f64,
    i2: f64,
    k2: f64,
}

const DEF: Par = Par {
    i: 2e-6,
    m: 5.0,
    k: 100.0,
    k_c: 1e8,
    gap: 1e-5,
    n: 0.0,
    m1: 0.5,
    k1: 1e8,
    i2: 1e-5,
    k2: 1e4,
};

/// Stored energy of `kind` computed here from the FMU's outputs and the parameters:
/// kinetic energy of every body, the coupling spring, the thread contact, the supports, the nut
/// mounting (the preload spring of 5.4 keeps its length, so it stores nothing that changes).
fn stored(kind: ModelKind, inst: &Instance, p: &Par, theta_i: f64) -> f64 {
    let l = lead_angle();
    let (th, w, x, v) = (
        r(inst, vr::THETA),
        r(inst, vr::OMEGA),
        r(inst, vr::X),
        r(inst, vr::V),
    );
    let mut e = 0.5 * p.i * w * w + 0.5 * p.m * v * v + 0.5 * p.k * (theta_i - th).powi(2);
    let x1 = if matches!(
        kind,
        ModelKind::SupportCompliance | ModelKind::ThreadSupportCompliance
    ) {
        let (x1, v1) = (r(inst, vr::X1), r(inst, vr::V1));
        e += 0.5 * p.m1 * v1 * v1 + 0.5 * p.k1 * x1 * x1;
        x1
    } else {
        0.0
    };
    if kind == ModelKind::NutCompliance {
        let (t2, w2) = (r(inst, vr::THETA2), r(inst, vr::OMEGA2));
        e += 0.5 * p.i2 * w2 * w2 + 0.5 * p.k2 * t2 * t2;
    }
    // thread deflection δ = −v_n · q, from the outputs
    let delta = (x - x1) * l.cos() - 0.005 * th * l.sin();
    match kind {
        ModelKind::ThreadCompliance | ModelKind::ThreadSupportCompliance => {
            e += 0.5 * p.k_c * delta * delta
        }
        ModelKind::Backlash => {
            let g = delta.abs() - p.gap / 2.0;
            if g > 0.0 {
                e += p.k_c * g.powf(p.n + 2.0) / (p.n + 2.0);
            }
        }
        _ => {}
    }
    e
}

/// Period of the fastest mode, from the largest stiffness/inertia ratio among the model's springs
/// (coupling, contact seen by the nut and by the screw, support, nut mounting); a lower bound on
/// the true fastest period up to a factor of order one, so 1000 of them is at least ~1000 periods.
fn fastest_period(kind: ModelKind, p: &Par) -> f64 {
    let l = lead_angle();
    let mut w2 = p.k / p.i;
    let kc_ratio = p.k_c * ((0.005 * l.sin()).powi(2) / p.i + l.cos().powi(2) / p.m);
    match kind {
        ModelKind::ThreadCompliance | ModelKind::Backlash => w2 = w2.max(kc_ratio),
        ModelKind::SupportCompliance => w2 = w2.max(p.k1 / p.m1),
        ModelKind::ThreadSupportCompliance => w2 = w2.max(kc_ratio + p.k_c / p.m1).max(p.k1 / p.m1),
        ModelKind::NutCompliance => w2 = w2.max(p.k2 / p.i2),
        _ => {}
    }
    2.0 * std::f64::consts::PI / w2.sqrt()
}

fn frictionless() -> Vec<P> {
    // and θ_i held: omega_in = 0 (the speed drive integrates it)
    [
        vr::MU_COULOMB,
        vr::MU_STRIBECK,
        vr::MU_VISCOUS,
        vr::T0,
        vr::F0,
        vr::C,
        vr::C_X,
        vr::OMEGA_IN,
    ]
    .iter()
    .map(|&v| P::R(v, 0.0))
    .collect()
}

/// With friction and damping off, θ_i fixed and R constant, E − R x is conserved to 1e-7 over
/// 1000 periods of the fastest mode.
#[test]
fn energy_conserved_without_friction_and_damping() {
    let load = -30.0;
    for kind in ALL_BUT_BASIC {
        let mut set = frictionless();
        set.push(P::R(vr::F_LOAD, load));
        set.push(P::R(vr::OMEGA, 3.0));
        for v in [vr::C_C, vr::C1, vr::C2] {
            if kind.variable(v).is_some() {
                set.push(P::R(v, 0.0));
            }
        }
        if kind == ModelKind::Antibacklash {
            set.push(P::R(vr::DELTA_N, 1e-2));
        }
        if kind.variable(vr::V).is_some_and(|d| d.start.is_some()) {
            // compliant threads: start the nut with the screw's kinematic speed
            set.push(P::R(vr::V, 3.0 * 0.005 * lead_angle().tan()));
        }
        let mut inst = instance(kind, &set, 1e-12).expect("init");
        let e = |inst: &Instance| stored(kind, inst, &DEF, 0.0) - load * r(inst, vr::X);
        let e0 = e(&inst);
        let period = fastest_period(kind, &DEF);
        let h = 1e-3;
        let n = ((1000.0 * period) / h).ceil() as usize;
        let mut worst = 0.0f64;
        run(&mut inst, h, n, |inst| {
            worst = worst.max(((e(inst) - e0) / e0).abs())
        })
        .unwrap_or_else(|e| panic!("{kind:?}: {e:?}"));
        assert!(
            worst < 1e-7,
            "{kind:?}: relative energy drift {worst} over {} s",
            n as f64 * h
        );
        assert!(
            r(&inst, vr::E_DISSIPATED).abs() <= 1e-9 * e0.abs(),
            "{kind:?}: dissipation without dampers"
        );
    }
}

/// The stick-slip drive of these tests: ω_in 2 rad/s against F_load −50 N, the antibacklash
/// nut preloaded to P = 1000 N (δ_n = 1e-2 m; with its default 100 N the main half lifts off
/// at the first breakaway).
fn stick_slip_drive(kind: ModelKind) -> Vec<P> {
    let mut set = vec![P::R(vr::OMEGA_IN, 2.0), P::R(vr::F_LOAD, -50.0)];
    if kind == ModelKind::Antibacklash {
        set.push(P::R(vr::DELTA_N, 1e-2));
    }
    set
}

/// With friction and damping on, in the stick-slip demonstration: input work = ΔE + E_dissipated
/// to 1e-6 relative, with E computed here from the outputs.
#[test]
fn energy_balance_with_friction_and_damping() {
    for kind in ALL_BUT_BASIC {
        let mut inst = instance(kind, &stick_slip_drive(kind), 1e-10).expect("init");
        let e0 = stored(kind, &inst, &DEF, 0.0);
        run(&mut inst, 1e-3, 50, |inst| {
            let e = stored(kind, inst, &DEF, 2.0 * inst.time());
            let w = r(inst, vr::W_INPUT);
            let d = r(inst, vr::E_DISSIPATED);
            assert!(
                (w - (e - e0) - d).abs() <= 1e-6 * w.abs(),
                "{kind:?} at {}: W {w} vs dE + D {}",
                inst.time(),
                e - e0 + d
            );
        })
        .unwrap_or_else(|e| panic!("{kind:?}: {e:?}"));
        assert!(
            i(&inst, vr::EVENTS) > 0,
            "{kind:?}: the run must include events"
        );
    }
}

/// Coupling torque over a run, sampled every step.
fn torque_trace(kind: ModelKind, set: &[P], tol: f64, h: f64, n: usize) -> Vec<f64> {
    let mut inst = instance(kind, set, tol).expect("init");
    let mut out = Vec::with_capacity(n);
    run(&mut inst, h, n, |inst| out.push(r(inst, vr::TAU_COUPLING))).expect("steps");
    out
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Check 5 (a) (docs/physics.md §9): backlash with δ_b = 0 and n = 0 is the thread compliance
/// model in the stick-slip demonstration: the two torque traces at rtol 1e-12 agree to within
/// the integration errors of the two runs (each measured against its own run at rtol 1e-13; the
/// models watch different event functions, so their step sequences differ), and that is below
/// 3e-9 of the torque scale.
#[test]
fn backlash_without_gap_equals_thread_compliance() {
    let scenario = [P::R(vr::OMEGA_IN, 2.0), P::R(vr::F_LOAD, -50.0)];
    let tc = |tol| torque_trace(ModelKind::ThreadCompliance, &scenario, tol, 1e-4, 100);
    let mut set: Vec<P> = vec![P::R(vr::BACKLASH, 0.0), P::R(vr::CONTACT_EXPONENT, 0.0)];
    set.extend([P::R(vr::OMEGA_IN, 2.0), P::R(vr::F_LOAD, -50.0)]);
    let bl = |tol| torque_trace(ModelKind::Backlash, &set, tol, 1e-4, 100);
    let (a, b) = (tc(1e-12), bl(1e-12));
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let errors = max_diff(&a, &tc(1e-13)) + max_diff(&b, &bl(1e-13));
    let d = max_diff(&a, &b);
    assert!(
        d <= 1.5 * errors && d <= 3e-9 * scale,
        "max difference {d} against integration errors {errors}, torque scale {scale}"
    );
}

/// Convergence of a compliant model to its rigid limit: the torque difference over the breakaway
/// transient at 50 rad/s falls like 1/stiffness (ratio 10 per decade, accepted within 5..20).
fn assert_converges(stiff: &dyn Fn(f64) -> Vec<f64>, rigid: &[f64], values: [f64; 3], what: &str) {
    let errs: Vec<f64> = values.iter().map(|&k| max_diff(&stiff(k), rigid)).collect();
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (5.0..20.0).contains(&ratio),
            "{what}: errors {errs:?} do not fall like 1/stiffness"
        );
    }
}

/// Sliding at 50 rad/s from the start (no breakaway, no events), the compliant coordinates
/// starting at the static deflection under the rigid model's initial N: the coupling winds up,
/// and the compliance changes the response by O(1/stiffness).
const SLIDE: [(u32, f64); 4] = [
    (vr::OMEGA_IN, 50.0),
    (vr::F_LOAD, -50.0),
    (vr::C, 1e-3),
    (vr::OMEGA, 50.0),
];

fn slide(kind: ModelKind, extra: &[(u32, f64)]) -> Vec<P> {
    let mut v: Vec<P> = SLIDE
        .iter()
        .chain(extra)
        .map(|&(v, x)| P::R(v, x))
        .collect();
    // N of the rigid model at t = 0 (from the basic FMU itself: it only sets the initial state)
    let basic = instance(ModelKind::Basic, &slide_basic(), 1e-10).expect("init");
    let n0 = r(&basic, vr::N);
    let l = lead_angle();
    let stiffness = |vref: u32, default: f64| {
        extra
            .iter()
            .find(|(v, _)| *v == vref)
            .map_or(default, |&(_, x)| x)
    };
    let mut x1 = 0.0;
    if kind.variable(vr::X1).is_some() {
        // support spring carries the thread's axial force v_n[x1] N = cos λ N
        x1 = l.cos() * n0 / stiffness(vr::K1, 1e8);
        v.push(P::R(vr::X1, x1));
    }
    if kind.variable(vr::V).is_some_and(|d| d.start.is_some()) {
        v.push(P::R(vr::V, 50.0 * 0.005 * l.tan()));
        // δ = (x − x1) cos λ − r_m θ sin λ = N / k_c
        v.push(P::R(vr::X, x1 + n0 / stiffness(vr::K_C, 1e8) / l.cos()));
    }
    v
}

fn slide_basic() -> Vec<P> {
    SLIDE.iter().map(|&(v, x)| P::R(v, x)).collect()
}

#[test]
fn thread_compliance_approaches_basic() {
    let rigid = torque_trace(
        ModelKind::Basic,
        &slide(ModelKind::Basic, &[]),
        1e-11,
        1e-4,
        100,
    );
    let k = ModelKind::ThreadCompliance;
    let stiff = |kc: f64| torque_trace(k, &slide(k, &[(vr::K_C, kc)]), 1e-11, 1e-4, 100);
    assert_converges(&stiff, &rigid, [1e9, 1e10, 1e11], "5.5 -> 5.3 as k_c grows");
}

#[test]
fn threads_and_supports_approach_support_compliance() {
    let rigid = torque_trace(
        ModelKind::SupportCompliance,
        &slide(ModelKind::SupportCompliance, &[]),
        1e-11,
        1e-4,
        100,
    );
    let k = ModelKind::ThreadSupportCompliance;
    let stiff = |kc: f64| torque_trace(k, &slide(k, &[(vr::K_C, kc)]), 1e-11, 1e-4, 100);
    assert_converges(&stiff, &rigid, [1e9, 1e10, 1e11], "5.7 -> 5.6 as k_c grows");
}

#[test]
fn support_compliance_approaches_basic() {
    let rigid = torque_trace(
        ModelKind::Basic,
        &slide(ModelKind::Basic, &[]),
        1e-11,
        1e-4,
        100,
    );
    let k = ModelKind::SupportCompliance;
    let stiff = |k1: f64| torque_trace(k, &slide(k, &[(vr::K1, k1)]), 1e-11, 1e-4, 100);
    assert_converges(&stiff, &rigid, [1e9, 1e10, 1e11], "5.6 -> 5.3 as k1 grows");
}

#[test]
fn nut_compliance_approaches_basic() {
    let rigid = torque_trace(
        ModelKind::Basic,
        &slide(ModelKind::Basic, &[]),
        1e-11,
        1e-4,
        100,
    );
    let k = ModelKind::NutCompliance;
    let stiff = |k2: f64| torque_trace(k, &slide(k, &[(vr::K2, k2)]), 1e-11, 1e-4, 100);
    assert_converges(&stiff, &rigid, [1e4, 1e5, 1e6], "5.8 -> 5.3 as k2 grows");
}

/// 5.4: at steady sliding the preload adds the resisting torque r_m (ξ1 + ξ2) P to the steady
/// torque of the reduced equation (docs/physics.md §4.2).
#[test]
fn antibacklash_preload_torque() {
    // A fast, well damped drive: with P = 1000 N the preload friction torque is large, and a
    // slower or less damped drive settles into a stick-slip limit cycle instead of steady sliding.
    let (omega, load, c) = (200.0, -20.0, 1e-2);
    let p = 1e5 * 1e-2;
    let b = Basic {
        c,
        ..Basic::defaults()
    };
    let mu_s = b.tustin.mu(b.slip_speed(omega)); // N1 > 0, forward
    let (without, expected) = b.antibacklash_steady_torque(omega, load, p);
    // Start sliding at the predicted steady state: a start from rest makes the nut's inertia
    // lift the main half off at the breakaway (correctly reported), not a steady state. If the
    // FMU's steady torque were another, the drive would leave this state and settle there.
    let theta0 = -(without + expected) / 100.0;
    let set = [
        P::R(vr::OMEGA_IN, omega),
        P::R(vr::F_LOAD, load),
        P::R(vr::C, c),
        P::R(vr::DELTA_N, 1e-2),
        P::R(vr::OMEGA, omega),
        P::R(vr::THETA, theta0 * 0.98),
    ];
    let mut inst = instance(ModelKind::Antibacklash, &set, 1e-10).expect("init");
    run(&mut inst, 1e-3, 200, |_| {}).expect("steps");
    let extra = r(&inst, vr::TAU_COUPLING) - without;
    assert!(
        ((extra - expected) / expected).abs() < 1e-6,
        "preload torque {extra} vs r_m(xi1 + xi2)P = {expected}"
    );
    assert!(r(&inst, vr::N1) > 0.0);
    let n2 = r(&inst, vr::N2);
    let n2_expected = p / (lead_angle().cos() - mu_s * lead_angle().sin());
    assert!(
        ((n2 - n2_expected) / n2_expected).abs() < 1e-9,
        "N2 {n2} vs {n2_expected}"
    );
}

/// 5.4: a load beyond the preload pulls the main half off its flank: reported, not simulated.
#[test]
fn antibacklash_lift_off_reported() {
    let p = 1e5 * 1e-2;
    // the first phase keeps the load well below P: the nut's inertia at the breakaway from rest
    // also pulls on the main half (it lifts off at -0.5 P already, correctly)
    let set = [
        P::R(vr::OMEGA_IN, 20.0),
        P::R(vr::F_LOAD, -0.2 * p),
        P::R(vr::DELTA_N, 1e-2),
    ];
    let mut inst = instance(ModelKind::Antibacklash, &set, 1e-8).expect("init");
    run(&mut inst, 1e-3, 50, |_| {}).expect("holds while the load is below the preload");
    inst.set_real(vr::F_LOAD, -1.2 * p, Phase::Stepping)
        .expect("input");
    let t = inst.time();
    let err = inst
        .do_step(t, 1e-3)
        .expect_err("lift-off must fail the step");
    let msg = err.message();
    assert!(msg.contains("antibacklash contact lost"), "{msg}");
    assert!(
        msg.contains(&format!("{}", -1.2 * p)),
        "the load must be named: {msg}"
    );
}

/// 5.5.1: with the drive reversing, the nut lags by the backlash (δ_b / cos λ in x), and contact
/// begins and ends where |δ| crosses δ_b / 2.
#[test]
fn backlash_dead_band_on_reversal() {
    let gap = 1e-5;
    // The nut bearing's Coulomb force F0 keeps the nut on the driving flank once the transient
    // has settled; stiff, well damped contact makes the flank deflection (F0 / k_c ~ 2e-10 m)
    // negligible against the gap.
    let set = [
        P::R(vr::OMEGA_IN, 20.0),
        P::R(vr::F_LOAD, 0.0),
        P::R(vr::C, 1e-3),
        P::R(vr::K_C, 1e10),
        P::R(vr::C_C, 1e4),
        P::R(vr::BACKLASH, gap),
    ];
    let mut inst = instance(ModelKind::Backlash, &set, 1e-10).expect("init");
    let l = 0.005 * lead_angle().tan();
    let lag = |inst: &Instance| l * r(inst, vr::THETA) - r(inst, vr::X);
    let mut changes = 0;
    let mut last = inst.get_boolean(vr::IN_CONTACT).expect("bool");
    let mut check = |inst: &Instance| {
        let d = r(inst, vr::DELTA).abs() - gap / 2.0;
        let c = inst.get_boolean(vr::IN_CONTACT).expect("bool");
        if d.abs() > 1e-6 * gap {
            assert_eq!(c, d > 0.0, "in_contact {c} with |delta| - gap/2 = {d}");
        }
        if c != last {
            changes += 1;
            last = c;
        }
    };
    run(&mut inst, 1e-4, 1000, &mut check).expect("forward");
    let forward = lag(&inst);
    inst.set_real(vr::OMEGA_IN, -20.0, Phase::Stepping)
        .expect("input");
    run(&mut inst, 1e-4, 1500, &mut check).expect("backward");
    let backward = lag(&inst);
    let expected = gap / lead_angle().cos();
    assert!(
        ((forward - backward) - expected).abs() < 1e-3 * expected,
        "dead band {} vs {expected}",
        forward - backward
    );
    assert!(
        changes >= 2,
        "contact must end and begin again on reversal ({changes} changes)"
    );
    let ev = i(&inst, vr::EVENTS);
    assert!(ev >= changes, "every contact change is an event");
}

/// The effective inertia of the rigid 3-coordinate models, from A = w·M⁻¹(v_n − μ_s v_t)
/// (docs/physics.md §5.4):
/// 5.6: I(1 + m/m1) − r_m² tan λ ξ m;  5.8: I m (1/m − r_m² tan λ ξ (1/I + 1/I2)).
fn eff_56(i_: f64, m: f64, m1: f64, x: f64) -> f64 {
    let tl = lead_angle().tan();
    i_ * (1.0 + m / m1) - 0.005f64.powi(2) * tl * x * m
}
fn eff_58(i_: f64, m: f64, i2: f64, x: f64) -> f64 {
    let tl = lead_angle().tan();
    i_ * m * (1.0 / m - 0.005f64.powi(2) * tl * x * (1.0 / i_ + 1.0 / i2))
}

fn fails_with_instability(kind: ModelKind, set: &[P]) -> Option<String> {
    let mut inst = match instance(kind, set, 1e-8) {
        Err(e) => return Some(e.message().to_string()),
        Ok(i) => i,
    };
    run(&mut inst, 1e-3, 30, |_| {})
        .err()
        .map(|e| e.message().to_string())
}

#[test]
fn painleve_in_support_compliance() {
    // Forward drive with an assisting load: N > 0, μ_s = +μ(0) at breakaway, ξ > 0.
    let x = xi(0.2, lead_angle().tan());
    let unstable = [
        P::R(vr::I, 1e-6),
        P::R(vr::M, 20.0),
        P::R(vr::M1, 20.0),
        P::R(vr::F_LOAD, 100.0),
        P::R(vr::OMEGA_IN, 5.0),
    ];
    assert!(eff_56(1e-6, 20.0, 20.0, x) < 0.0);
    let msg = fails_with_instability(ModelKind::SupportCompliance, &unstable).expect("must fail");
    assert!(msg.contains("kinematic constraint instability"), "{msg}");
    // a light screw carriage (m1 = 0.5 kg) keeps the effective inertia positive: no instability
    let stable = [
        P::R(vr::I, 1e-6),
        P::R(vr::M, 20.0),
        P::R(vr::M1, 0.5),
        P::R(vr::F_LOAD, 100.0),
        P::R(vr::OMEGA_IN, 5.0),
    ];
    assert!(eff_56(1e-6, 20.0, 0.5, x) > 0.0);
    if let Some(msg) = fails_with_instability(ModelKind::SupportCompliance, &stable) {
        assert!(!msg.contains("kinematic constraint instability"), "{msg}");
    }
}

#[test]
fn painleve_in_nut_compliance() {
    let x = xi(0.2, lead_angle().tan());
    let unstable = [
        P::R(vr::M, 20.0),
        P::R(vr::F_LOAD, 100.0),
        P::R(vr::OMEGA_IN, 5.0),
    ];
    assert!(eff_58(2e-6, 20.0, 1e-5, x) < 0.0);
    let msg = fails_with_instability(ModelKind::NutCompliance, &unstable).expect("must fail");
    assert!(msg.contains("kinematic constraint instability"), "{msg}");
    let stable = [
        P::R(vr::M, 5.0),
        P::R(vr::F_LOAD, 100.0),
        P::R(vr::OMEGA_IN, 5.0),
    ];
    assert!(eff_58(2e-6, 5.0, 1e-5, x) > 0.0);
    if let Some(msg) = fails_with_instability(ModelKind::NutCompliance, &stable) {
        assert!(!msg.contains("kinematic constraint instability"), "{msg}");
    }
}

/// 5.5.1 with a contact exponent n > 0 (here n = 1, k_c in N/m²): the contact force
/// k_c (δ ∓ δ_b/2) g^n is conservative, so without friction and damping the energy with the
/// potential k_c g^(n+2)/(n+2) is conserved through the impacts.
#[test]
fn backlash_with_exponent_conserves_energy() {
    let (kc, n, gap, load) = (1e14, 1.0, 1e-5, -30.0);
    let mut set = frictionless();
    set.extend([
        P::R(vr::C_C, 0.0),
        P::R(vr::K_C, kc),
        P::R(vr::CONTACT_EXPONENT, n),
        P::R(vr::BACKLASH, gap),
        P::R(vr::F_LOAD, load),
        P::R(vr::OMEGA, 3.0),
    ]);
    let kind = ModelKind::Backlash;
    let p = Par {
        k_c: kc,
        n,
        gap,
        ..DEF
    };
    let mut inst = instance(kind, &set, 1e-12).expect("init");
    let e = |inst: &Instance| stored(kind, inst, &p, 0.0) - load * r(inst, vr::X);
    let e0 = e(&inst);
    let mut worst = 0.0f64;
    let mut contacts = 0;
    let mut last = false;
    run(&mut inst, 1e-4, 2000, |inst| {
        worst = worst.max(((e(inst) - e0) / e0).abs());
        let c = inst.get_boolean(vr::IN_CONTACT).expect("bool");
        if c != last {
            contacts += 1;
            last = c;
        }
    })
    .expect("steps");
    assert!(
        contacts >= 2,
        "the run must include contact changes ({contacts})"
    );
    assert!(worst < 1e-7, "relative energy drift {worst}");
}

/// 5.5.1 with `clamp_pull`: in contact, N never has the sign opposite to the flank in contact
/// (the damping term of (5.27) would pull while the flanks separate quickly); without the clamp
/// the book's law does pull in the same run.
#[test]
fn backlash_clamp_pull() {
    let run_pull = |clamp: bool| {
        let set = [
            P::R(vr::OMEGA_IN, 20.0),
            P::R(vr::F_LOAD, 0.0),
            P::R(vr::C_C, 2e4),
            P::B(vr::CLAMP_PULL, clamp),
        ];
        let mut inst = instance(ModelKind::Backlash, &set, 1e-10).expect("init");
        let mut pulls = 0;
        run(&mut inst, 1e-5, 3000, |inst| {
            let d = r(inst, vr::DELTA);
            let nf = r(inst, vr::N);
            if inst.get_boolean(vr::IN_CONTACT).expect("bool") && nf * d < 0.0 {
                pulls += 1;
            }
        })
        .expect("steps");
        pulls
    };
    assert_eq!(run_pull(true), 0, "clamped contact must never pull");
    assert!(
        run_pull(false) > 0,
        "the unclamped law pulls in this run (else the test shows nothing)"
    );
}

/// Every model is invariant under the rigid motion θ → θ + a, x → x + r_m tan λ a,
/// θ_i → θ_i + a. Started a = 1e5 rad away (a long run at speed) the drive must do what it does
/// at a = 0: the same torque, normal force and speed to round-off amplified by the dynamics,
/// and about the same integration work (integrating the absolute angle, the error test was
/// swamped by its round-off). Both a stick-slip run and a start-up at 20 rad/s, which passes
/// whole radians.
#[test]
fn invariant_under_rigid_motion() {
    let a = 1e5 + 0.37;
    let lead = 0.005 * lead_angle().tan();
    for &kind in ModelKind::ALL {
        let compliant = kind.variable(vr::X).is_some_and(|d| d.start.is_some());
        for (omega, n) in [(2.0, 30), (20.0, 150)] {
            let run_at = |offset: f64| {
                let mut set = vec![
                    P::R(vr::OMEGA_IN, omega),
                    P::R(vr::F_LOAD, -50.0),
                    P::R(vr::THETA_IN, offset),
                    P::R(vr::THETA, offset),
                ];
                if kind == ModelKind::Antibacklash {
                    set.push(P::R(vr::DELTA_N, 1e-2));
                }
                if compliant {
                    set.push(P::R(vr::X, lead * offset));
                }
                let mut inst = instance(kind, &set, 1e-10).expect("init");
                let mut trace = Vec::new();
                run(&mut inst, 1e-3, n, |inst| {
                    trace.push([
                        r(inst, vr::TAU_COUPLING),
                        r(inst, vr::N),
                        r(inst, vr::OMEGA),
                        r(inst, vr::THETA) - offset,
                    ])
                })
                .expect("steps");
                let s = inst.simulation().expect("initialized").stats();
                (trace, s.steps + s.rejected)
            };
            let (near, work0) = run_at(0.0);
            let (far, work) = run_at(a);
            for c in 0..4 {
                let scale = near.iter().fold(0.0f64, |m, x| m.max(x[c].abs()));
                // The two runs start from the same state but for round-off, so their step
                // sequences differ and they differ by up to twice the global error at rtol 1e-10
                // (about 1e-9 of each signal for the rigid models). Where the nut position is a
                // state, its far start value, 31.8 m, carries 3.6e-15 m of round-off, a relative
                // 1e-8 of the thread deflection, which the backlash impacts amplify. θ (minus the
                // offset) is compared on at least 1 rad.
                let rel = if compliant { 1e-6 } else { 1e-8 };
                let tol = rel * if c == 3 { scale.max(1.0) } else { scale };
                for (k, (x, y)) in near.iter().zip(&far).enumerate() {
                    assert!(
                        (x[c] - y[c]).abs() <= tol,
                        "{kind:?} omega_in {omega}, step {k}, output {c}: {} at θ = 0, {} at θ = {a}",
                        x[c],
                        y[c]
                    );
                }
            }
            assert!(
                (work as f64) < 1.5 * work0 as f64,
                "{kind:?} omega_in {omega}: {work} integrator steps at θ = {a} against {work0} at 0"
            );
        }
    }
}

/// Stiff compliant threads in stick-slip, where the screw-support and nut-bearing friction
/// stop together while the threads stick (their velocities are tied then): the drive runs
/// through 50 ms of stick-slip at every tolerance and stiffness without a mode error, and keeps
/// its energy balance. (A mode that let one of two tied groups "slip" on the sign of round-off
/// ended in "no consistent friction mode" at k_c = 1e10.)
#[test]
fn stiff_threads_stick_slip_with_tied_friction_groups() {
    for k_c in [1e8, 1e9, 1e10, 1e11] {
        for tol in [1e-5, 1e-8, 1e-10] {
            let kind = ModelKind::ThreadCompliance;
            let set = [
                P::R(vr::OMEGA_IN, 2.0),
                P::R(vr::F_LOAD, -50.0),
                P::R(vr::K_C, k_c),
            ];
            let par = Par { k_c, ..DEF };
            let mut inst = instance(kind, &set, tol).expect("init");
            let e0 = stored(kind, &inst, &par, 0.0);
            run(&mut inst, 1e-3, 50, |inst| {
                let e = stored(kind, inst, &par, 2.0 * inst.time());
                let w = r(inst, vr::W_INPUT);
                let d = r(inst, vr::E_DISSIPATED);
                // the balance is integrated to the tolerance: 1e3 tol of the input work
                assert!(
                    (w - (e - e0) - d).abs() <= (1e3 * tol).max(1e-6) * w.abs(),
                    "k_c {k_c}, tol {tol}, t {}: W {w} vs dE + D {}",
                    inst.time(),
                    e - e0 + d
                );
            })
            .unwrap_or_else(|e| panic!("k_c {k_c}, tol {tol}: {e:?}"));
            assert!(i(&inst, vr::EVENTS) > 100, "k_c {k_c}: stick-slip expected");
        }
    }
}

/// Every model is autonomous but for its inputs: started at t0 = 1e4 s (a long run) instead of
/// 0, with the same inputs, the drive does the same, to the same tolerances as the rigid-motion
/// test, with about the same integration work. (Stage times t0 + c h carry the round-off of
/// t0, which the motor angle θ_i = θ_i0 + ω (t − t_step) turns into ω ulp(t0) of angle noise:
/// the integrator counts time from a recent origin, see `Simulation::rebase`.)
#[test]
fn invariant_under_time_shift() {
    for &kind in ModelKind::ALL {
        for (omega, n) in [(2.0, 30), (20.0, 150)] {
            let run_at = |t0: f64| {
                let mut inst = Instance::new(kind);
                inst.setup_experiment(Some(1e-10), t0, None).expect("setup");
                for (v, x) in [(vr::OMEGA_IN, omega), (vr::F_LOAD, -50.0)] {
                    inst.set_real(v, x, Phase::Instantiated).expect("set");
                }
                if kind == ModelKind::Antibacklash {
                    inst.set_real(vr::DELTA_N, 1e-2, Phase::Instantiated)
                        .expect("set");
                }
                inst.enter_initialization().expect("enter");
                inst.exit_initialization().expect("exit");
                let mut trace = Vec::new();
                for k in 0..n {
                    inst.do_step(t0 + k as f64 * 1e-3, 1e-3).expect("step");
                    trace.push([
                        r(&inst, vr::TAU_COUPLING),
                        r(&inst, vr::N),
                        r(&inst, vr::OMEGA),
                        r(&inst, vr::THETA),
                    ]);
                }
                let s = inst.simulation().expect("initialized").stats();
                (trace, s.steps + s.rejected)
            };
            let (near, work0) = run_at(0.0);
            let (far, work) = run_at(1e4);
            for c in 0..4 {
                let scale = near.iter().fold(0.0f64, |m, x| m.max(x[c].abs()));
                // The master's grid at 1e4 s resolves time to ulp(1e4) = 1.8e-12 s, so each
                // 1 ms interval differs from its twin at t = 0 by up to 2e-9 (relative), which
                // the start-up transients amplify.
                let rel = 1e-6;
                let tol = rel * if c == 3 { scale.max(1.0) } else { scale };
                for (k, (x, y)) in near.iter().zip(&far).enumerate() {
                    assert!(
                        (x[c] - y[c]).abs() <= tol,
                        "{kind:?} omega_in {omega}, step {k}, output {c}: {} from t = 0, {} from t = 1e4 s",
                        x[c],
                        y[c]
                    );
                }
            }
            assert!(
                (work as f64) < 1.5 * work0 as f64,
                "{kind:?} omega_in {omega}: {work} integrator steps from t = 1e4 s against {work0} from 0"
            );
        }
    }
}

/// Accuracy through communication points, every model: 2 s of stick-slip (ω_in 2 rad/s,
/// F_load −50 N, more than 400 events) in 1 ms doSteps at rtol 1e-10 ends within 1e-10 rad
/// (2.5e-11 of θ) of the same run in one doStep at rtol 1e-12. With DOP853's own error estimate
/// unguarded (see `crates/numerics/src/integrator/dop853.rs`, `step`) it accepted grossly wrong
/// steps after breakaways near communication points.
#[test]
fn accurate_through_communication_points() {
    for &kind in ModelKind::ALL {
        let set = stick_slip_drive(kind);
        let theta_after = |tol: f64, h: f64, n: usize| {
            let mut inst = instance(kind, &set, tol).expect("init");
            run(&mut inst, h, n, |_| {}).expect("steps");
            let events = inst.simulation().expect("initialized").events();
            (r(&inst, vr::THETA), events)
        };
        let (reference, events) = theta_after(1e-12, 2.0, 1);
        let (theta, _) = theta_after(1e-10, 1e-3, 2000);
        assert!(events > 400, "{kind:?}: {events} events is no stick-slip");
        assert!(
            (theta - reference).abs() <= 1e-10,
            "{kind:?}: θ(2 s) = {theta} in 1 ms doSteps at rtol 1e-10, {reference} at 1e-12 ({} off)",
            theta - reference
        );
    }
}
