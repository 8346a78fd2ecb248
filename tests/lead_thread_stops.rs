//! What engineers specify beyond the book (docs/physics.md §11), for every model: the lead and
//! its hand (§11.1: a left hand is the right hand mirrored), the thread form (§11.2: μ' =
//! μ / cos α_n in check 1, the self-locking boundary and the Painlevé report), the calculated
//! efficiencies and self-locking (§11.3, checks 3 and 4 with μ'), and the end stops (§11.5: the
//! stall against a stop and its static balance, the energy balance through repeated impacts,
//! the restitution of a bounce).

mod common;
use common::*;
use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_kernel::EventKind;
use leadscrew_models::{vr, ModelKind};
use leadscrew_testkit::oracle::Tustin;
use std::f64::consts::PI;

/// 1 / cos α_n with tan α_n = tan α cos λ (docs/physics.md §11.2), at the default lead angle.
fn flank_factor(alpha: f64) -> f64 {
    let tan_an = alpha.tan() * lead_angle().cos();
    (1.0 + tan_an * tan_an).sqrt()
}

/// The oracle's basic model with every Tustin coefficient scaled by `f` (μ' = f μ).
fn basic_with_factor(b: Basic, f: f64) -> Basic {
    Basic {
        tustin: Tustin {
            mu_coulomb: f * b.tustin.mu_coulomb,
            mu_stribeck: f * b.tustin.mu_stribeck,
            mu_viscous: f * b.tustin.mu_viscous,
            ..b.tustin
        },
        ..b
    }
}

/// The antibacklash nut keeps contact on its main half under these loads with P = 1000 N.
fn preload_for(kind: ModelKind) -> Vec<P> {
    if kind == ModelKind::Antibacklash {
        vec![P::R(vr::DELTA_N, 1e-2)]
    } else {
        Vec::new()
    }
}

fn real_or_zero(inst: &Instance, v: u32) -> f64 {
    inst.get_real(v).unwrap_or(0.0)
}

/// The default lead, 2 mm per turn on r_m = 5 mm, gives the lead angle the book's default had
/// (the same bits: every trajectory of the default parameters is unchanged), and it is a
/// calculated parameter: readable, not settable.
#[test]
fn lead_angle_is_calculated_from_the_lead() {
    let mut inst = Instance::new(ModelKind::Basic);
    assert!(inst
        .set_real(vr::LEAD_ANGLE, 0.1, Phase::Instantiated)
        .is_err());
    inst.set_real(vr::LEAD, -0.005, Phase::Instantiated)
        .expect("a left-hand lead is a parameter");
    inst.enter_initialization().expect("init mode");
    let expected = (0.005f64 / (2.0 * PI * 0.005)).atan();
    assert_eq!(r(&inst, vr::LEAD_ANGLE), expected);
    let inst = instance(ModelKind::Basic, &[], 1e-8).expect("init");
    assert_eq!(r(&inst, vr::LEAD_ANGLE), 0.06357618167828312);
    assert_eq!(r(&inst, vr::LEAD_ANGLE), lead_angle());
}

/// One run of `kind` as a list of the outputs per communication point: stick-slip at 2 rad/s
/// against `load`, with the end stops at `stops` (None: off).
fn trajectory(kind: ModelKind, lead: f64, load: f64, stops: Option<(f64, f64)>) -> Vec<Vec<f64>> {
    let mut set = preload_for(kind);
    set.extend([
        P::R(vr::LEAD, lead),
        P::R(vr::OMEGA_IN, 2.0),
        P::R(vr::F_LOAD, load),
        P::R(vr::FLANK_ANGLE, 0.2618),
    ]);
    if let Some((lo, hi)) = stops {
        set.extend([
            P::B(vr::END_STOPS, true),
            P::R(vr::X_MIN, lo),
            P::R(vr::X_MAX, hi),
            P::R(vr::K_STOP, 1e6),
            P::R(vr::C_STOP, 1e3),
        ]);
    }
    let mut inst = instance(kind, &set, 1e-9).expect("init");
    let names = [
        vr::THETA,
        vr::OMEGA,
        vr::X,
        vr::V,
        vr::X1,
        vr::V1,
        vr::THETA2,
        vr::OMEGA2,
        vr::N,
        vr::N_FLANK,
        vr::F_FRICTION,
        vr::V_SLIP,
        vr::TAU_COUPLING,
        vr::E_STORED,
        vr::E_DISSIPATED,
        vr::W_INPUT,
        vr::F_STOP,
        vr::DELTA,
        vr::A,
        vr::A1,
    ];
    let mut out = Vec::new();
    run(&mut inst, 2e-3, 150, |inst| {
        let mut row: Vec<f64> = names.iter().map(|&v| real_or_zero(inst, v)).collect();
        row.push(f64::from(i(inst, vr::EVENTS)));
        row.push(f64::from(i(inst, vr::MODE)));
        out.push(row);
    })
    .expect("steps");
    out
}

/// A left-hand screw is the right-hand one mirrored (docs/physics.md §11.1): with F_load (and
/// the stop limits) negated, x, v, x1, v1, their accelerations a, a1 and F_stop are negated and
/// every other output (θ, ω,
/// θ2, ω2, N, N_flank, the friction, the slip speed, the coupling torque, the energies, δ, the
/// events and the mode) is the same number, for every model, with and without end stops. And the
/// left hand moves the nut the other way: v = −ℓ ω with rigid threads.
#[test]
fn left_hand_is_the_mirrored_right_hand() {
    const AXIAL: [usize; 7] = [2, 3, 4, 5, 16, 18, 19];
    for &kind in ModelKind::ALL {
        for stops in [None, Some((-2e-4, 1e-4))] {
            let right = trajectory(kind, 0.002, -30.0, stops);
            let left = trajectory(kind, -0.002, 30.0, stops.map(|(lo, hi)| (-hi, -lo)));
            assert!(
                right.last().is_some_and(|row| row[20] > 3.0),
                "{kind:?}: the comparison must include events"
            );
            if stops.is_some() {
                assert!(
                    right.iter().any(|row| row[16] != 0.0),
                    "{kind:?}: the run must reach a stop"
                );
            }
            for (k, (a, b)) in right.iter().zip(&left).enumerate() {
                for j in 0..a.len() {
                    let mirrored = if AXIAL.contains(&j) { -b[j] } else { b[j] };
                    assert!(
                        a[j] == mirrored,
                        "{kind:?} stops {stops:?}, step {k}, output {j}: right {} left {}",
                        a[j],
                        b[j]
                    );
                }
            }
        }
    }
    // the direction: θ̇ > 0 moves a left-hand nut towards −x, at v = −(|l| / 2π) θ̇
    let set = [P::R(vr::LEAD, -0.002), P::R(vr::OMEGA_IN, 20.0)];
    let mut inst = instance(ModelKind::Basic, &set, 1e-10).expect("init");
    let mut fastest = 0.0f64;
    run(&mut inst, 1e-3, 50, |inst| {
        let (w, v) = (r(inst, vr::OMEGA), r(inst, vr::V));
        fastest = fastest.max(w);
        assert!(
            (v + 0.002 / (2.0 * PI) * w).abs() <= 1e-12 * w.abs(),
            "v {v} for omega {w}"
        );
    })
    .expect("steps");
    assert!(fastest > 10.0);
}

/// Check 1 with a flank angle (docs/physics.md §11.2): steady sliding of the basic model with a
/// metric trapezoidal thread (α = 15°) has the coupling torque of check 1 with every Tustin
/// coefficient scaled by 1 / cos α_n, the friction force μ'_s N, and N_flank = N / cos α_n.
#[test]
fn flank_angle_scales_thread_friction_in_check1() {
    let alpha = 15f64.to_radians();
    let f = flank_factor(alpha);
    let c = 1e-3;
    let b = basic_with_factor(
        Basic {
            c,
            ..Basic::defaults()
        },
        f,
    );
    for (omega, load) in [(50.0, -50.0), (20.0, 30.0), (-40.0, -20.0)] {
        let set = [
            P::R(vr::OMEGA_IN, omega),
            P::R(vr::F_LOAD, load),
            P::R(vr::C, c),
            P::R(vr::FLANK_ANGLE, alpha),
        ];
        let mut inst = instance(ModelKind::Basic, &set, 1e-10).expect("init");
        run(&mut inst, 1e-3, 600, |_| {}).expect("steps");
        let expected = b.steady_torque(omega, load);
        let got = r(&inst, vr::TAU_COUPLING);
        assert!(
            ((got - expected) / expected).abs() < 1e-6,
            "omega {omega} load {load}: tau {got} vs check 1 with mu' {expected}"
        );
        // and not the square thread's
        let square = Basic {
            c,
            ..Basic::defaults()
        }
        .steady_torque(omega, load);
        assert!(((got - square) / square).abs() > 1e-3);
        let n = r(&inst, vr::N);
        let nf = r(&inst, vr::N_FLANK);
        assert!(
            (nf - n * f).abs() <= 1e-12 * nf.abs(),
            "N_flank {nf} vs N / cos a_n {}",
            n * f
        );
        let mu_s = b.tustin.mu(b.slip_speed(omega)) * omega.signum() * n.signum();
        let ff = r(&inst, vr::F_FRICTION);
        assert!(
            (ff - mu_s * n).abs() <= 1e-9 * ff.abs(),
            "F_friction {ff} vs {}",
            mu_s * n
        );
    }
    // the square thread: N_flank is N
    let mut inst = instance(ModelKind::Basic, &[P::R(vr::OMEGA_IN, 5.0)], 1e-8).expect("init");
    run(&mut inst, 1e-3, 20, |inst| {
        assert_eq!(r(inst, vr::N_FLANK), r(inst, vr::N));
    })
    .expect("steps");
}

/// The calculated parameters of docs/physics.md §11.3 against their closed forms, for every
/// model, hand and several flank angles: efficiency_forward, efficiency_backward at
/// μ' = (μ̃1 − μ̃2) / cos α_n and self_locking at μ̃1 / cos α_n ≥ tan λ.
#[test]
fn calculated_parameters_follow_their_closed_forms() {
    for &kind in ModelKind::ALL {
        for (lead, alpha, mu1, mu2) in [
            (0.002, 0.0, 0.2, 0.08),
            (-0.002, 0.2618, 0.2, 0.08),
            (0.02, std::f64::consts::FRAC_PI_6, 0.1, 0.0),
            (0.01, 0.0, 0.05, 0.02),
        ] {
            let mut set = preload_for(kind);
            set.extend([
                P::R(vr::LEAD, lead),
                P::R(vr::FLANK_ANGLE, alpha),
                P::R(vr::MU_COULOMB, mu1),
                P::R(vr::MU_STRIBECK, mu2),
            ]);
            let inst = instance(kind, &set, 1e-8).expect("init");
            let lambda = (lead.abs() / (2.0 * PI * 0.005)).atan();
            let tl = lambda.tan();
            let f = (1.0 + (alpha.tan() * lambda.cos()).powi(2)).sqrt();
            let mu = (mu1 - mu2) * f;
            let eta_f = tl * (1.0 - mu * tl) / (tl + mu);
            let eta_b = (tl - mu) / (tl * (1.0 + mu * tl));
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
            assert!(close(r(&inst, vr::LEAD_ANGLE), lambda), "{kind:?} lambda");
            assert!(
                close(r(&inst, vr::EFFICIENCY_FORWARD), eta_f),
                "{kind:?} eta_f"
            );
            assert!(
                close(r(&inst, vr::EFFICIENCY_BACKWARD), eta_b),
                "{kind:?} eta_b"
            );
            assert_eq!(
                inst.get_boolean(vr::SELF_LOCKING).expect("boolean"),
                mu1 * f >= tl,
                "{kind:?} lead {lead} alpha {alpha} mu1 {mu1}"
            );
        }
    }
}

/// The efficiencies against simulated steady motion, for every model (check 3 with μ', and its
/// backward form, docs/physics.md §11.3): T0 = F0 = c_x = 0, no viscous slope; a little support
/// damping c lets the start transient die out, and its torque c ω is taken off the input.
/// Forward, the screw drives a resisting load: η = −R v / ((τ − c ω) ω) is efficiency_forward.
/// Backward, a drive that is not self-locking is held at speed against an assisting load that
/// drives it: η = −(τ − c ω) ω / (R v) is efficiency_backward. The antibacklash nut's preloaded
/// half adds its own torque (§4.2), so there the coupling torque is checked against check 1
/// with μ' plus that preload torque instead.
#[test]
fn efficiencies_match_steady_motion() {
    let alpha = 0.2618;
    let (omega, c) = (40.0, 2e-3);
    for &kind in ModelKind::ALL {
        for (load, mu1, mu2) in [(-50.0, 0.2, 0.08), (50.0, 0.03, 0.01)] {
            let mut set = preload_for(kind);
            set.extend(
                [vr::T0, vr::F0, vr::C_X, vr::MU_VISCOUS]
                    .iter()
                    .map(|&v| P::R(v, 0.0)),
            );
            // the threads alone, with μ' (the closed forms of check 1 and of §4.2)
            let b = basic_with_factor(
                Basic {
                    c: 0.0,
                    t0: 0.0,
                    f0: 0.0,
                    c_x: 0.0,
                    tustin: Tustin {
                        mu_coulomb: mu1,
                        mu_stribeck: mu2,
                        mu_viscous: 0.0,
                        ..Basic::defaults().tustin
                    },
                    ..Basic::defaults()
                },
                flank_factor(alpha),
            );
            let (main, pre) = b.antibacklash_steady_torque(omega, load, 1000.0);
            // started sliding at ω_in with the coupling near its steady twist, so that the run
            // settles into steady sliding (from rest the preloaded nut keeps a stick-slip cycle)
            let tau0 = if kind == ModelKind::Antibacklash {
                main + pre
            } else {
                b.steady_torque(omega, load)
            } + c * omega;
            set.extend([
                P::R(vr::C, c),
                P::R(vr::OMEGA_IN, omega),
                P::R(vr::OMEGA, omega),
                P::R(vr::THETA_IN, tau0 / 100.0),
                P::R(vr::F_LOAD, load),
                P::R(vr::FLANK_ANGLE, alpha),
                P::R(vr::MU_COULOMB, mu1),
                P::R(vr::MU_STRIBECK, mu2),
            ]);
            if leadscrew_testkit::oracle::nut_is_a_state(kind) {
                set.push(P::R(vr::V, b.lead() * omega));
            }
            if kind.variable(vr::X1).is_some() {
                // the supports carry the load at steady motion: k1 x1 = R
                set.push(P::R(vr::X1, load / 1e8));
            }
            let mut inst = instance(kind, &set, 1e-10).expect("init");
            // (the slowest transient, of the compliant threads on the compliant supports of 5.7,
            // has decayed to 1e-8 after 2 s)
            run(&mut inst, 1e-3, 2000, |_| {}).expect("steps");
            let w = r(&inst, vr::OMEGA);
            let tau = r(&inst, vr::TAU_COUPLING) - c * w;
            let p_load = load * r(&inst, vr::V);
            assert!(
                (w - omega).abs() < 1e-6 * omega,
                "{kind:?} load {load}: not steady, omega {w}"
            );
            if kind == ModelKind::Antibacklash {
                let expected = main + pre;
                assert!(
                    ((tau - expected) / expected).abs() < 1e-6,
                    "{kind:?} load {load}: tau {tau} vs {expected}"
                );
                continue;
            }
            let (eta, expected) = if load < 0.0 {
                (-p_load / (tau * w), r(&inst, vr::EFFICIENCY_FORWARD))
            } else {
                assert!(
                    tau < 0.0,
                    "{kind:?}: the load must drive the screw, tau {tau}"
                );
                (-tau * w / p_load, r(&inst, vr::EFFICIENCY_BACKWARD))
            };
            assert!(
                ((eta - expected) / expected).abs() < 1e-6,
                "{kind:?} load {load}: efficiency {eta} vs calculated {expected}"
            );
        }
    }
}

/// Check 4 with μ' (docs/physics.md §11.3): with the motor side free (k = 0), no support or
/// bearing friction and an assisting load, a square thread with μ(0) slightly below tan λ
/// back-drives, and the same thread with a 15° flank (μ'(0) slightly above tan λ) stays at rest;
/// `self_locking` says which.
#[test]
fn flank_angle_moves_the_self_locking_boundary() {
    let tl = lead_angle().tan();
    let mu1 = 0.975 * tl;
    let alpha = 15f64.to_radians();
    assert!(mu1 < tl && mu1 * flank_factor(alpha) > tl);
    for (a, locks) in [(0.0, false), (alpha, true)] {
        let (inst, said) = self_locking_run(mu1, &[P::R(vr::FLANK_ANGLE, a)]);
        assert_eq!(said, locks, "alpha {a}: self_locking");
        if locks {
            assert_eq!(r(&inst, vr::OMEGA), 0.0, "alpha {a}: must self-lock");
            assert_eq!(i(&inst, vr::MODE), 0);
        } else {
            assert_back_drives_as_5_18(&inst, mu1);
        }
    }
}

/// The Painlevé report uses μ' (docs/physics.md §11.2, §5.4): a thread with μ = 0.3 keeps the
/// effective inertia positive under an assisting load as a square thread, and a 30° V thread
/// (μ' = 0.346) makes it negative. The report names the effective inertia of ξ at μ'.
#[test]
fn painleve_report_uses_the_flank_friction() {
    let run_with = |alpha: f64| {
        let set = [
            P::R(vr::MU_COULOMB, 0.3),
            P::R(vr::MU_STRIBECK, 0.0),
            P::R(vr::MU_VISCOUS, 0.0),
            P::R(vr::F_LOAD, 100.0),
            P::R(vr::OMEGA_IN, 5.0),
            P::R(vr::FLANK_ANGLE, alpha),
        ];
        let mut inst = instance(ModelKind::Basic, &set, 1e-8).expect("init");
        run(&mut inst, 1e-3, 100, |_| {}).map_err(|e| e.message().to_string())
    };
    let tl = lead_angle().tan();
    let ieff = |mu: f64| 2e-6 - 0.005f64.powi(2) * tl * xi(mu, tl) * 5.0;
    assert!(ieff(0.3) > 0.0);
    run_with(0.0).expect("the square thread stays well posed");
    let alpha = 30f64.to_radians();
    let mu_prime = 0.3 * flank_factor(alpha);
    assert!(ieff(mu_prime) < 0.0);
    let msg = run_with(alpha).expect_err("the V thread must report the instability");
    assert!(msg.contains("kinematic constraint instability"), "{msg}");
    let key = "xi m = ";
    let at = msg.find(key).expect("effective inertia in the message") + key.len();
    let rest = &msg[at..];
    let reported: f64 = rest[..rest.find(' ').unwrap_or(rest.len())]
        .parse()
        .expect("a number");
    assert!(
        (reported - ieff(mu_prime)).abs() <= 1e-6 * ieff(mu_prime).abs(),
        "reported {reported} vs I - r_m^2 tan(lambda) xi(mu') m = {}",
        ieff(mu_prime)
    );
}

/// End stop parameters for the tests below.
fn stops(lo: f64, hi: f64, k: f64, c: f64) -> [P; 5] {
    [
        P::B(vr::END_STOPS, true),
        P::R(vr::X_MIN, lo),
        P::R(vr::X_MAX, hi),
        P::R(vr::K_STOP, k),
        P::R(vr::C_STOP, c),
    ]
}

/// Stall against a stop (docs/physics.md §11.5): the basic drive runs at constant speed into
/// its upper stop and sticks there (self-locking threads: the compressed stop cannot push it
/// back). While it is stuck θ stays put, the stop force is constant and the coupling torque
/// rises at k ω_in; it breaks away where the torque reaches check 1 at ω = 0 with the stop force
/// added to the load, r_m ξ(−μ̃1) (R + F_s − F0) + T0, and advances further into the stop.
/// The stop lies 1.5 rad of screw rotation ahead, so the angle offset of §3.8 moves the frame
/// on the way.
#[test]
fn stall_against_a_stop_rises_at_k_omega_and_breaks_away_at_the_static_balance() {
    let (omega, load, k) = (0.5, -20.0, 100.0);
    let x_max = 1.5 * lead_angle().tan() * 0.005;
    let mut set = vec![P::R(vr::OMEGA_IN, omega), P::R(vr::F_LOAD, load)];
    set.extend(stops(-1.0, x_max, 1e6, 2e3));
    let mut inst = instance(ModelKind::Basic, &set, 1e-10).expect("init");
    inst.set_event_logging(true);
    let b = Basic::defaults();
    // per communication point: (t, θ, τ, F_stop, mode)
    let mut samples = Vec::new();
    let mut breakaways = Vec::new();
    run(&mut inst, 1e-4, 60_000, |inst| {
        samples.push((
            inst.time(),
            r(inst, vr::THETA),
            r(inst, vr::TAU_COUPLING),
            r(inst, vr::F_STOP),
            i(inst, vr::MODE),
        ));
    })
    .map_err(|e| e.message().to_string())
    .expect("steps");
    while let Some(e) = inst.pop_event() {
        if matches!(e.kind, EventKind::Breakaway(_, 1)) {
            breakaways.push(e.t);
        }
    }
    // stuck intervals against the stop: θ constant, F_stop constant, τ rising at k ω_in
    let mut checked = 0;
    for w in samples.windows(2) {
        let ((t1, th1, tau1, f1, m1), (t2, th2, tau2, f2, m2)) = (w[0], w[1]);
        if m1 == 0 && m2 == 0 && f1 < 0.0 {
            assert_eq!(th1, th2, "stuck at t = {t1}: theta moved");
            assert_eq!(f1, f2, "stuck at t = {t1}: the stop force changed");
            let rate = (tau2 - tau1) / (t2 - t1);
            assert!(
                (rate - k * omega).abs() <= 1e-6 * k * omega,
                "stuck at t = {t1}: dtau/dt = {rate} vs k omega_in = {}",
                k * omega
            );
            checked += 1;
        }
    }
    assert!(
        checked > 100,
        "only {checked} stuck intervals against the stop"
    );
    // each breakaway from a stick against the stop: the torque at the event is the static
    // balance with the stop force of that stick
    let mut balanced = 0;
    for &tb in &breakaways {
        // the last sample before the breakaway, stuck against the stop
        let Some(&(_, th, _, fs, m)) = samples.iter().rev().find(|s| s.0 < tb) else {
            continue;
        };
        if m != 0 || fs >= 0.0 {
            continue;
        }
        let tau_b = k * (omega * tb - th);
        let expected = b.breakaway_torque(load + fs, 1.0, -1.0);
        assert!(
            ((tau_b - expected) / expected).abs() < 1e-8,
            "breakaway at {tb} s: tau {tau_b} vs r_m xi (R + F_s - F0) + T0 = {expected} (F_s = {fs})"
        );
        balanced += 1;
    }
    assert!(balanced >= 3, "only {balanced} breakaways against the stop");
    // the stop force grows as the motor winds on
    let last = samples.last().expect("samples");
    assert!(last.3 < -100.0, "F_stop {} at the end", last.3);
}

/// The energy balance W_input = ΔE_stored + E_dissipated through repeated impacts on both stops
/// (docs/physics.md §11.5, §8.4), for every model: the motor swings the nut into each stop in
/// turn (θ_i ≈ 2 sin(4π t) rad), with friction and damping on; the pushing and the clamped phases of every contact
/// are both passed. For the basic model E_stored is also computed here from the outputs, with
/// the stop's ½ k_s d².
#[test]
fn energy_balance_holds_through_repeated_impacts() {
    let (amp, freq) = (2.0, 2.0);
    let wq = 2.0 * PI * freq;
    let (x_lim, k_s) = (5e-4, 1e5);
    for &kind in ModelKind::ALL {
        let mut set = preload_for(kind);
        set.extend(stops(-x_lim, x_lim, k_s, 300.0));
        let mut inst = instance(kind, &set, 1e-10).expect("init");
        // speed drive: θ_i integrates omega_in, held over each step (continuous θ_i)
        let mut th_i = 0.0;
        let (mut contacts, mut clamped) = (0, 0);
        let mut was_in = false;
        let mut worst = 0.0f64;
        let e0 = r(&inst, vr::E_STORED);
        let h = 1e-3;
        for n in 0..1500 {
            let t = n as f64 * h;
            let om = amp * wq * (wq * t).cos();
            inst.set_real(vr::OMEGA_IN, om, Phase::Stepping)
                .expect("input");
            inst.do_step(t, h)
                .map_err(|e| e.message().to_string())
                .expect("step");
            th_i += om * h;
            let (x, fs) = (r(&inst, vr::X), r(&inst, vr::F_STOP));
            let beyond = x.abs() > x_lim;
            if beyond && !was_in {
                contacts += 1;
            }
            was_in = beyond;
            if beyond && fs == 0.0 {
                clamped += 1;
            }
            let w = r(&inst, vr::W_INPUT);
            let es = r(&inst, vr::E_STORED);
            let d = r(&inst, vr::E_DISSIPATED);
            worst = worst.max((w - (es - e0) - d).abs() / w.abs().max(d).max(1e-3));
            if kind == ModelKind::Basic {
                let pen = x.abs() - x_lim;
                let stop_energy = if pen > 0.0 {
                    0.5 * k_s * pen * pen
                } else {
                    0.0
                };
                let e = energy_basic(&inst, 2e-6, 5.0, 100.0, th_i) + stop_energy;
                assert!(
                    (e - es).abs() <= 1e-9 * (1e-3 + e.abs()),
                    "t {t}: E_stored {es} vs {e}"
                );
            }
        }
        assert!(contacts >= 5, "{kind:?}: only {contacts} impacts");
        assert!(clamped >= 1, "{kind:?}: no clamped phase sampled");
        assert!(
            worst < 1e-6,
            "{kind:?}: energy balance off by {worst} (relative)"
        );
    }
}

/// Restitution of a bounce (docs/physics.md §11.5): the frictionless, undamped basic drive
/// coasts (k = 0) into its upper stop at 10 rad/s. The stop sees m_e = m + I/ℓ²; with
/// ζ = c_s / (2 √(k_s m_e)) = 0.05 it pushes for t_c = (π − 2 asin ζ) / (ω_s √(1 − ζ²)) and
/// returns the nut at e = exp(−ζ (π − 2 asin ζ) / √(1 − ζ²)) of its speed, having dissipated
/// ½ m_e v0² (1 − e²); then the nut coasts back through the clamped phase.
#[test]
fn bounce_off_a_stop_has_the_restitution_of_k_and_c() {
    let (inertia, m, k_s, zeta, omega0) = (2e-6, 5.0, 1e6, 0.05, 10.0);
    let ell = 0.005 * lead_angle().tan();
    let m_e = m + inertia / (ell * ell);
    let c_s = 2.0 * zeta * (k_s * m_e).sqrt();
    let x_max = 1e-4;
    let mut set: Vec<P> = [
        vr::K,
        vr::C,
        vr::C_X,
        vr::T0,
        vr::F0,
        vr::MU_COULOMB,
        vr::MU_STRIBECK,
        vr::MU_VISCOUS,
        // no load and the motor at rest (the inputs' defaults are the stick-slip scenario)
        vr::F_LOAD,
        vr::OMEGA_IN,
    ]
    .iter()
    .map(|&v| P::R(v, 0.0))
    .collect();
    set.push(P::R(vr::OMEGA, omega0));
    set.extend(stops(-1.0, x_max, k_s, c_s));
    let mut inst = instance(ModelKind::Basic, &set, 1e-12).expect("init");
    inst.set_event_logging(true);
    run(&mut inst, 1e-4, 1000, |_| {}).expect("steps");
    let v0 = ell * omega0;
    let v1 = r(&inst, vr::V);
    let beta = (1.0 - zeta * zeta).sqrt();
    let phase = PI - 2.0 * zeta.asin();
    let e = (-zeta * phase / beta).exp();
    assert!(
        ((-v1 / v0) - e).abs() < 1e-8,
        "restitution {} vs exp(-zeta (pi - 2 asin zeta) / beta) = {e}",
        -v1 / v0
    );
    let mut times = Vec::new();
    while let Some(ev) = inst.pop_event() {
        times.push((ev.kind, ev.t));
    }
    let at = |kind: EventKind| {
        times
            .iter()
            .find(|(k, _)| *k == kind)
            .map(|&(_, t)| t)
            .expect("event logged")
    };
    let t_in = at(EventKind::StopContact(1));
    let t_clamp = at(EventKind::StopClamp);
    let t_c = phase / ((k_s / m_e).sqrt() * beta);
    assert!(
        ((t_clamp - t_in) - t_c).abs() < 1e-8 * t_c,
        "push phase {} s vs {t_c} s",
        t_clamp - t_in
    );
    assert!((t_in - x_max / v0).abs() < 1e-9, "contact at {t_in} s");
    let dissipated = 0.5 * m_e * v0 * v0 * (1.0 - e * e);
    let d = r(&inst, vr::E_DISSIPATED);
    assert!(
        ((d - dissipated) / dissipated).abs() < 1e-7,
        "dissipated {d} vs {dissipated}"
    );
    // the nut is back inside and free: no stop force, nothing stored in the stop
    assert!(r(&inst, vr::X) < x_max);
    assert_eq!(r(&inst, vr::F_STOP), 0.0);
}

/// Parameters that the rules refuse, each named with its value and the rule; the stop
/// parameters are checked only with end_stops on.
#[test]
fn bad_lead_thread_and_stop_parameters_are_errors() {
    let fails = |set: &[P], names: &[&str]| {
        let msg = match instance(ModelKind::Basic, set, 1e-8) {
            Err(e) => e.message().to_string(),
            Ok(_) => panic!("accepted: {names:?}"),
        };
        for name in names {
            assert!(msg.contains(&format!("{name} =")), "{msg}");
        }
    };
    fails(&[P::R(vr::LEAD, 0.0)], &["lead"]);
    fails(&[P::R(vr::LEAD, 1e-310)], &["lead"]);
    fails(
        &[P::R(vr::LEAD, 1e300), P::R(vr::R_M, 1e-300)],
        &["lead", "r_m"],
    );
    fails(&[P::R(vr::FLANK_ANGLE, -0.1)], &["flank_angle"]);
    fails(&[P::R(vr::FLANK_ANGLE, PI / 2.0)], &["flank_angle"]);
    fails(&stops(0.1, 0.1, 1e6, 1e3), &["x_min", "x_max"]);
    fails(&stops(0.2, 0.1, 1e6, 1e3), &["x_min", "x_max"]);
    fails(&stops(-0.1, 0.1, 0.0, 1e3), &["k_stop"]);
    fails(&stops(-0.1, 0.1, 1e6, -1.0), &["c_stop"]);
    // without end stops their parameters do not matter
    let off = [
        P::R(vr::X_MIN, 0.2),
        P::R(vr::X_MAX, 0.1),
        P::R(vr::K_STOP, 0.0),
    ];
    instance(ModelKind::Basic, &off, 1e-8).expect("end_stops = false ignores the stops");
}

/// An FMU state taken against a stop, after the angle offset of §3.8 has moved the frame (the
/// stop lies 2 rad of screw rotation out), and restored into a fresh instance, continues bit for
/// bit as the original does: the stop's place is derived from the offset, not stored twice.
#[test]
fn fmu_state_against_a_stop_resumes_identically() {
    let x_max = 2.0 * lead_angle().tan() * 0.005;
    for kind in [ModelKind::Basic, ModelKind::ThreadCompliance] {
        let mut set = vec![
            P::R(vr::LEAD, -0.002),
            P::R(vr::OMEGA_IN, 5.0),
            P::R(vr::F_LOAD, 10.0),
        ];
        // a left hand: its nut travels towards −x, into the stop at x_min
        set.extend(stops(-x_max, 1.0, 1e6, 1e3));
        let mut a = instance(kind, &set, 1e-9).expect("init");
        run(&mut a, 1e-3, 450, |_| {}).expect("steps");
        assert!(r(&a, vr::F_STOP) > 0.0, "{kind:?}: against the lower stop");
        let mut b = Instance::from_bytes(kind, &a.to_bytes()).expect("state");
        let t = a.time();
        for k in 0..100 {
            let tk = t + k as f64 * 1e-3;
            a.do_step(tk, 1e-3).expect("step");
            b.do_step(tk, 1e-3).expect("step");
            for v in [
                vr::THETA,
                vr::X,
                vr::F_STOP,
                vr::TAU_COUPLING,
                vr::E_DISSIPATED,
            ] {
                assert_eq!(r(&a, v).to_bits(), r(&b, v).to_bits(), "{kind:?} step {k}");
            }
        }
    }
}
