//! The basic model (5.3) against the closed-form checks 1–5 of docs/physics.md §9, through the
//! safe `Instance` API (the C ABI is covered by the FMI and Python tests). The closed forms are
//! `leadscrew_testkit::oracle`'s.

mod common;
use common::*;
use leadscrew_models::{vr, ModelKind};

const B: ModelKind = ModelKind::Basic;

/// Check 1 (docs/physics.md §9): steady sliding at constant input speed against a constant load,
/// k(θ_i − θ) = (c − r_m² tan λ ξ c_x) ω + r_m ξ (R − F0 s) + T0 s, on the flank of the
/// consistent N, and N itself as (5.19) corrected.
#[test]
fn check1_steady_sliding_torque() {
    let c = 1e-3;
    let b = Basic {
        c,
        ..Basic::defaults()
    };
    for (omega, load) in [(50.0, -50.0), (20.0, 30.0), (-40.0, -20.0)] {
        let mut inst = instance(
            B,
            &[
                P::R(vr::OMEGA_IN, omega),
                P::R(vr::F_LOAD, load),
                P::R(vr::C, c),
            ],
            1e-10,
        )
        .expect("init");
        run(&mut inst, 1e-3, 600, |_| {}).expect("steps");
        let s: f64 = omega.signum();
        // consistent flank: N has the sign of the numerator of N (A > 0 here)
        let n = r(&inst, vr::N);
        let sigma = n.signum();
        let expected = b.steady_torque_on(omega, load, sigma);
        let got = r(&inst, vr::TAU_COUPLING);
        assert!(
            ((got - expected) / expected).abs() < 1e-6,
            "omega {omega} load {load}: tau {got} vs closed form {expected}"
        );
        assert_eq!(
            expected,
            b.steady_torque(omega, load),
            "omega {omega} load {load}: the FMU's flank {sigma} is the consistent one"
        );
        assert_eq!(i(&inst, vr::MODE), s as i32);
        // the sign of N: the flank that carries R plus the friction forces
        let twist = b.k * (r(&inst, vr::THETA) - omega * inst.time());
        let expected_n = b.normal_force(omega, load, twist, sigma);
        assert!(
            ((n - expected_n) / expected_n).abs() < 1e-6,
            "N {n} vs (5.19 corrected) {expected_n}"
        );
    }
}

/// Check 2: frictionless and undamped, θ_i fixed, R constant: ½Iθ̇² + ½mẋ² + ½k(θ_i − θ)² − R x
/// is conserved, nothing is dissipated.
#[test]
fn check2_energy_conserved_without_friction() {
    let load = -20.0;
    let zero = [
        vr::MU_COULOMB,
        vr::MU_STRIBECK,
        vr::MU_VISCOUS,
        vr::T0,
        vr::F0,
        vr::C,
        vr::C_X,
        vr::OMEGA_IN, // θ_i held
    ];
    let mut set: Vec<P> = zero.iter().map(|&v| P::R(v, 0.0)).collect();
    set.push(P::R(vr::F_LOAD, load));
    set.push(P::R(vr::OMEGA, 3.0));
    let mut inst = instance(B, &set, 1e-12).expect("init");
    let e = |inst: &leadscrew_fmu::instance::Instance| {
        energy_basic(inst, 2e-6, 5.0, 100.0, 0.0) - load * r(inst, vr::X)
    };
    let e0 = e(&inst);
    let es0 = r(&inst, vr::E_STORED);
    let mut worst = 0.0f64;
    // the drive's period is 2π sqrt(I_eff / k) ≈ 1 ms: 1000 periods
    run(&mut inst, 1e-3, 1000, |inst| {
        worst = worst.max(((e(inst) - e0) / e0).abs())
    })
    .expect("steps");
    assert!(worst < 1e-7, "relative energy drift {worst}");
    assert!(r(&inst, vr::E_DISSIPATED).abs() < 1e-15);
    // and the FMU's own balance: W_input = ΔE_stored
    let w = r(&inst, vr::W_INPUT);
    let de = r(&inst, vr::E_STORED) - es0;
    assert!((w - de).abs() < 1e-7 * e0.abs(), "W_input {w} vs dE {de}");
}

/// Check 3 (docs/physics.md §9): efficiency of the threads at steady motion against a resisting
/// load, η = tan λ (1 − μ tan λ)/(tan λ + μ). The supports get a little damping so that the start
/// transient dies out; its torque c ω is taken off the input.
#[test]
fn check3_efficiency() {
    let (omega, load, c) = (40.0, -50.0, 2e-3);
    let mut set: Vec<P> = [vr::T0, vr::F0, vr::C_X]
        .iter()
        .map(|&v| P::R(v, 0.0))
        .collect();
    set.extend([
        P::R(vr::C, c),
        P::R(vr::OMEGA_IN, omega),
        P::R(vr::F_LOAD, load),
    ]);
    let mut inst = instance(B, &set, 1e-10).expect("init");
    run(&mut inst, 1e-3, 300, |_| {}).expect("steps");
    let b = Basic::defaults();
    let tl = b.tan_lambda();
    let mu = b.tustin.mu(b.slip_speed(omega));
    let eta = tl * (1.0 - mu * tl) / (tl + mu);
    let w = r(&inst, vr::OMEGA);
    let p_in = (r(&inst, vr::TAU_COUPLING) - c * w) * w;
    let p_out = -load * r(&inst, vr::V);
    assert!(
        ((p_out / p_in - eta) / eta).abs() < 1e-6,
        "efficiency {} vs {eta}",
        p_out / p_in
    );
}

/// Check 4 (docs/physics.md §9): self-locking. With the motor side free (k = 0), no support or bearing friction and
/// an assisting load, the drive stays at rest when μ(0) > tan λ and back-drives when μ(0) < tan λ.
#[test]
fn check4_self_locking_both_sides() {
    let tl = lead_angle().tan();
    for (factor, locks) in [(1.01, true), (0.99, false)] {
        let (inst, _) = self_locking_run(factor * tl, &[]);
        let w = r(&inst, vr::OMEGA);
        if locks {
            assert_eq!(w, 0.0, "mu(0) = {factor} tan(lambda) must self-lock");
            assert_eq!(i(&inst, vr::MODE), 0);
        } else {
            assert!(
                w > 0.0,
                "mu(0) = {factor} tan(lambda) must back-drive, omega = {w}"
            );
            // sgn(v_s N) = +1: μ_s = μ(0)
            assert_back_drives_as_5_18(&inst, factor * tl);
        }
    }
}

/// Check 5 (f) (docs/physics.md §9): the configurations 5.3.1–5.3.3 give identical trajectories
/// for equal I and m.
#[test]
fn check5_configurations_identical() {
    let run_cfg = |cfg: i32| {
        let set = [
            P::I(vr::CONFIGURATION, cfg),
            P::R(vr::OMEGA_IN, 2.0),
            P::R(vr::F_LOAD, -50.0),
        ];
        let mut inst = instance(B, &set, 1e-8).expect("init");
        let mut out = Vec::new();
        run(&mut inst, 1e-3, 30, |inst| {
            out.push((
                r(inst, vr::THETA),
                r(inst, vr::OMEGA),
                r(inst, vr::N),
                i(inst, vr::EVENTS),
            ))
        })
        .expect("steps");
        out
    };
    let reference = run_cfg(configuration::STANDARD);
    assert!(
        reference.last().is_some_and(|x| x.3 > 5),
        "the comparison must include stick-slip events"
    );
    for cfg in [
        configuration::INVERTED,
        configuration::FIXED_NUT,
        configuration::FIXED_SCREW,
    ] {
        assert_eq!(run_cfg(cfg), reference, "configuration {cfg}");
    }
}

/// The stick phases of the stick-slip demonstration: while mode == 0 the screw does not turn and
/// the coupling torque stays below the breakaway torque (docs/physics.md §9, check 1 with μ(0),
/// ω → 0).
#[test]
fn stick_slip_stick_phases_hold_below_breakaway() {
    let load = -50.0;
    let set = [P::R(vr::OMEGA_IN, 2.0), P::R(vr::F_LOAD, load)];
    let mut inst = instance(B, &set, 1e-8).expect("init");
    // forward breakaway, N < 0
    let breakaway = Basic::defaults().breakaway_torque(load, 1.0, -1.0);
    let mut stuck = 0;
    run(&mut inst, 1e-4, 500, |inst| {
        if i(inst, vr::MODE) == 0 {
            stuck += 1;
            assert_eq!(r(inst, vr::OMEGA), 0.0);
            let tau = r(inst, vr::TAU_COUPLING);
            assert!(
                tau <= breakaway * (1.0 + 1e-9),
                "stuck with tau {tau} > breakaway {breakaway}"
            );
        }
    })
    .expect("steps");
    assert!(
        stuck > 20,
        "stick phases expected, found {stuck} stuck samples"
    );
    assert!(i(&inst, vr::EVENTS) > 10);
}

/// Energy balance with friction and damping on: W_input = ΔE_stored + E_dissipated, and the
/// stored energy that the FMU reports equals the one computed here from its outputs.
#[test]
fn energy_balance_with_friction() {
    let load = -50.0;
    let set = [P::R(vr::OMEGA_IN, 2.0), P::R(vr::F_LOAD, load)];
    let mut inst = instance(B, &set, 1e-10).expect("init");
    run(&mut inst, 1e-3, 100, |inst| {
        let th_i = 2.0 * inst.time();
        let e = energy_basic(inst, 2e-6, 5.0, 100.0, th_i);
        let es = r(inst, vr::E_STORED);
        assert!(
            (e - es).abs() <= 1e-12 + 1e-9 * e.abs(),
            "E_stored {es} vs {e}"
        );
        let w = r(inst, vr::W_INPUT);
        let d = r(inst, vr::E_DISSIPATED);
        assert!(
            (w - e - d).abs() <= 1e-6 * w.abs(),
            "W {w} vs E + D = {}",
            e + d
        );
    })
    .expect("steps");
}

/// The Painlevé case: a heavy nut, an assisting load and forward drive make the effective inertia
/// I − r_m² tan λ ξ m vanish; the step fails with the kinematic constraint instability.
#[test]
fn painleve_is_reported() {
    let set = [
        P::R(vr::M, 20.0),
        P::R(vr::F_LOAD, 100.0),
        P::R(vr::OMEGA_IN, 5.0),
    ];
    let inst = instance(B, &set, 1e-8);
    let msg = match inst {
        Err(e) => e.message().to_string(),
        Ok(mut inst) => match run(&mut inst, 1e-3, 100, |_| {}) {
            Err(e) => e.message().to_string(),
            Ok(()) => panic!("no instability reported"),
        },
    };
    assert!(msg.contains("kinematic constraint instability"), "{msg}");
    assert!(msg.contains("effective inertia"), "{msg}");
    // the effective inertia at the breakaway coefficient for the positive flank (N > 0 with an
    // assisting load, forward slip: μ_s = +μ): I − r_m² tan λ ξ m < 0
    let b = Basic::defaults();
    let tl = b.tan_lambda();
    let x = xi(b.tustin.mu_coulomb, tl);
    assert!(2e-6 - 0.005f64.powi(2) * tl * x * 20.0 < 0.0);
    // self-locked at rest, it stays stuck until the forward breakaway torque is reached, and the
    // instability comes after that, where the named effective inertia is <= 0 or vanishing
    let t_break = b.breakaway_torque(100.0, 1.0, 1.0) / (b.k * 5.0);
    let num = |key: &str| -> f64 {
        let i = msg.find(key).expect("key in message") + key.len();
        let rest = msg[i..].trim_start();
        let end = rest.find(' ').unwrap_or(rest.len());
        rest[..end].parse().expect("a number")
    };
    let t = num("at t = ");
    assert!(
        t > t_break,
        "reported at {t} s, before the breakaway at {t_break} s: {msg}"
    );
    let ieff = num("xi m = ");
    assert!(
        ieff <= 1e-3 * 2e-6,
        "effective inertia {ieff} is not <= 0 or vanishing: {msg}"
    );
}

/// `fmi2GetRealOutputDerivatives` (maxOutputDerivativeOrder = 1): θ' = ω exactly; while stuck
/// the coupling torque rises at k ω_in and ω' = 0; at steady sliding τ' = 0. Order 2 is refused.
#[test]
fn output_derivatives() {
    let set = [P::R(vr::OMEGA_IN, 2.0), P::R(vr::F_LOAD, -50.0)];
    let mut inst = instance(B, &set, 1e-10).expect("init");
    let mut seen_stuck = false;
    run(&mut inst, 1e-4, 100, |inst| {
        let d = |v| inst.output_derivative(v, 1).expect("derivative");
        assert_eq!(d(vr::THETA), r(inst, vr::OMEGA));
        if i(inst, vr::MODE) == 0 {
            seen_stuck = true;
            assert_eq!(d(vr::OMEGA), 0.0);
            let dt = d(vr::TAU_COUPLING);
            assert!(
                (dt - 100.0 * 2.0).abs() < 1e-6 * 200.0,
                "stuck: dtau/dt {dt} vs k omega_in = 200"
            );
        }
    })
    .expect("steps");
    assert!(seen_stuck);
    assert!(inst.output_derivative(vr::THETA, 2).is_err());

    let set = [
        P::R(vr::OMEGA_IN, 50.0),
        P::R(vr::F_LOAD, -50.0),
        P::R(vr::C, 1e-3),
    ];
    let mut inst = instance(B, &set, 1e-10).expect("init");
    run(&mut inst, 1e-3, 600, |_| {}).expect("steps");
    let dt = inst
        .output_derivative(vr::TAU_COUPLING, 1)
        .expect("derivative");
    let expected = 100.0 * (50.0 - r(&inst, vr::OMEGA));
    assert!(
        (dt - expected).abs() < 1e-9,
        "dtau/dt {dt} vs k (omega_in - omega) = {expected}"
    );
    assert!(dt.abs() < 1e-3, "steady sliding: dtau/dt = {dt}");
    let dx = inst.output_derivative(vr::X, 1).expect("derivative");
    assert!(
        (dx - r(&inst, vr::V)).abs() <= 1e-9 * dx.abs(),
        "dx/dt {dx} vs v"
    );
}
