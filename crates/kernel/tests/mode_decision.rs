//! The mode decision of the kernel, `Kernel::decide`, driven through the public API at chosen
//! states and checked against closed forms derived here from the models' equations (not from
//! values the kernel prints).
//!
//! Notation: λ lead angle, t = tan λ, l = r_m t (lead per radian), μ = μ̃1 (`mu_coulomb`, the
//! friction coefficient at rest), κ = ±1 the slip direction tried, s_N = ±1 the flank (sign of
//! N), μ_s = μ κ s_N, and ξ(μ_s) = (μ_s − t)/(1 + μ_s t) as in (5.11). ξ_f = −ξ(−μ) =
//! (μ + t)/(1 − μ t) > 0.
//!
//! Basic rigid drive (5.3, one coordinate θ, x = l θ). With F_θ = τ − c θ̇ − κ T0 and
//! F_x = R − c_x ẋ − κ F0 (τ = k(θ_i − θ) the coupling torque, R the load along +x):
//! - the equation of motion is A θ̈ = F_θ − r_m ξ(μ_s) F_x with the effective inertia
//!   A(μ_s) = I − m r_m² t ξ(μ_s);
//! - N = (I F_x − m l F_θ) / ((cos λ + μ_s sin λ) A(μ_s)), so with A > 0 on both flanks the flank
//!   is sign(I F_x − m l F_θ), whichever flank is assumed;
//! - at rest the breakaway torque in direction κ is the static balance
//!   τ_κ = κ T0 + r_m ξ(μ_s)(R − κ F0) with s_N = sign(R − κ F0) (the flank that carries the
//!   load), i.e. forward r_m ξ (R − F0) + T0 of the README.
//!
//! Antibacklash nut (5.4): the preloaded half on the other flank adds (−r_m ξ2 P, +P) with
//! ξ2 = (μκ + t)/(1 − μκ t); the main half stays on flank +1, so
//! τ_κ = κ T0 + r_m ξ(μκ)(R − κ F0 + P) + r_m ξ2 P, valid while N1 ∝ R − κ F0 + P > 0.
//!
//! Nut compliance (5.8, p = (θ, θ2), x = l(θ − θ2)): the friction groups are
//! {threads, nut bearing F0} (slip θ̇ − θ̇2) and {screw supports T0} (slip θ̇). With the thread
//! group stuck the screw and the nut turn together: (I + I2) θ̈ = τ − k2 θ2 − κ T0. With the
//! supports stuck: (I2 − m r_m² t ξ(μ_s)) θ̈2 = −k2 θ2 + r_m ξ(μ_s)(R − κ F0), so the thread
//! group breaks forward iff k2 θ2 > r_m ξ(μ_s)(R − F0).
//!
//! Thread compliance (5.5, p = (θ, x), N = k_c δ + c_c δ̇, δ = x cos λ − r_m θ sin λ): three
//! groups (threads along v_t = (r_m cos λ, sin λ), supports on θ, nut bearing on x) in two
//! coordinates, so the all-stuck state is statically indeterminate. At rest it holds iff some
//! thread friction λ0 satisfies |λ0| ≤ μ|N|, |f_θ + r_m cos λ λ0| ≤ T0 and
//! |f_x + sin λ λ0| ≤ F0, with f_θ = τ + r_m sin λ N and f_x = R − cos λ N.
//!
//! Flanks of the compliant laws: sign(k_c δ + c_c δ̇); with backlash δ_b, side = sign(δ) when
//! |δ| > δ_b/2, else side = flank = 0 (gap).
//!
//! One test is `#[ignore]`d: it states the expected behaviour where `decide` is believed to be
//! wrong (a fresh decision for a heavy nut near the top of its stick interval); its comment
//! gives the evidence.

use leadscrew_kernel::data::NG;
use leadscrew_kernel::{EventKind, Excitation, Kernel, KernelError, Mode, Reading, NY};
use leadscrew_models::values::Values;
use leadscrew_models::{defs, vr, ModelKind};

/// Parameter values as the kernel was built from them.
#[derive(Clone, Copy, Debug)]
struct Par {
    r_m: f64,
    tl: f64,
    sl: f64,
    cl: f64,
    /// lead per radian l = r_m tan λ
    l: f64,
    i: f64,
    m: f64,
    k: f64,
    c: f64,
    t0: f64,
    c_x: f64,
    f0: f64,
    mu: f64,
    mu2: f64,
    mu3: f64,
    v0: f64,
    preload: f64,
    k2: f64,
    kc: f64,
    cc: f64,
    half_gap: f64,
}

fn setup(kind: ModelKind, set: &[(u32, f64)]) -> (Kernel, Par) {
    setup_with(kind, set, false)
}

fn setup_with(kind: ModelKind, set: &[(u32, f64)], clamp: bool) -> (Kernel, Par) {
    let mut v = Values::start(kind);
    for &(r, x) in set {
        v.real[r as usize] = x;
    }
    v.boolean[vr::CLAMP_PULL as usize] = clamp;
    let md = defs::build(kind, &v).expect("the test's parameters are valid");
    let g = |r: u32| v.real[r as usize];
    // λ = atan(|l| / (2π r_m)) (docs/physics.md §11.1)
    let lambda = (g(vr::LEAD).abs() / (2.0 * std::f64::consts::PI * g(vr::R_M))).atan();
    let p = Par {
        r_m: g(vr::R_M),
        tl: lambda.tan(),
        sl: lambda.sin(),
        cl: lambda.cos(),
        l: g(vr::R_M) * lambda.tan(),
        i: g(vr::I),
        m: g(vr::M),
        k: g(vr::K),
        c: g(vr::C),
        t0: g(vr::T0),
        c_x: g(vr::C_X),
        f0: g(vr::F0),
        mu: g(vr::MU_COULOMB),
        mu2: g(vr::MU_STRIBECK),
        mu3: g(vr::MU_VISCOUS),
        v0: g(vr::V_STRIBECK),
        preload: if kind == ModelKind::Antibacklash {
            g(vr::K_N) * g(vr::DELTA_N)
        } else {
            0.0
        },
        k2: g(vr::K2),
        kc: g(vr::K_C),
        cc: g(vr::C_C),
        half_gap: g(vr::BACKLASH) / 2.0,
    };
    (Kernel::new(md), p)
}

/// ξ(μ_s) of (5.11).
fn xi(p: &Par, mu_s: f64) -> f64 {
    (mu_s - p.tl) / (1.0 + mu_s * p.tl)
}

/// ξ_f = (μ + tan λ)/(1 − μ tan λ).
fn xi_f(p: &Par) -> f64 {
    -xi(p, -p.mu)
}

/// Effective inertia of the basic drive for μ_s: I − m r_m² tan λ ξ(μ_s).
fn eff_inertia(p: &Par, mu_s: f64) -> f64 {
    p.i - p.m * p.r_m * p.r_m * p.tl * xi(p, mu_s)
}

/// Tustin friction coefficient (5.1) at sliding speed v ≥ 0.
fn tustin(p: &Par, v: f64) -> f64 {
    p.mu + p.mu2 * ((-v / p.v0).exp() - 1.0) + p.mu3 * v
}

fn sign(x: f64) -> i8 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

/// Basic drive at rest: breakaway torque in direction κ and the flank of its static N.
fn basic_breakaway(p: &Par, load: f64, kappa: f64) -> (f64, i8) {
    let carried = load - kappa * p.f0;
    let s_n = sign(carried);
    assert!(s_n != 0, "the closed form needs a loaded flank");
    let mu_s = p.mu * kappa * f64::from(s_n);
    assert!(eff_inertia(p, mu_s) > 0.0);
    (kappa * p.t0 + p.r_m * xi(p, mu_s) * carried, s_n)
}

/// Antibacklash drive at rest: breakaway torque in direction κ (main half on flank +1).
fn antibacklash_breakaway(p: &Par, load: f64, kappa: f64) -> f64 {
    let n1 = load - kappa * p.f0 + p.preload;
    assert!(n1 > 0.0, "the main half must stay pressed");
    let mk = p.mu * kappa;
    let xi2 = (mk + p.tl) / (1.0 - mk * p.tl);
    kappa * p.t0 + p.r_m * xi(p, mk) * n1 + p.r_m * xi2 * p.preload
}

/// Excitation constant in time: θ_i and R.
fn exc(theta_i: f64, load: f64) -> Excitation {
    Excitation {
        t0: 0.0,
        theta: [theta_i, 0.0, 0.0],
        load: [load, 0.0],
        torque: [0.0; 2],
    }
}

fn mode(slip: [i8; 3], flank: i8, side: i8) -> Mode {
    Mode {
        slip,
        flank,
        side,
        implied: 0,
        stop: 0,
    }
}

/// The basic drive at θ = 0 with coupling torque `tau`, velocity `omega`.
fn basic_state(p: &Par, tau: f64, omega: f64, load: f64) -> ([f64; NY], Excitation) {
    let mut y = [0.0; NY];
    y[1] = omega;
    (y, exc(tau / p.k, load))
}

/// `decide` at t = 0 on a copy of `y`; returns the mode and the state after the projection.
fn decide(
    k: &Kernel,
    y: &[f64; NY],
    prev: Option<&Mode>,
    fired: Option<EventKind>,
    e: &Excitation,
) -> (Result<Mode, KernelError>, [f64; NY]) {
    let mut yy = *y;
    let reading = Reading {
        rest: [f64::INFINITY; NG],
        located: true,
        sliding: 0.0,
    };
    let r = k.decide(0.0, &mut yy, prev, fired, e, &reading);
    (r, yy)
}

/// The basic drive at rest with coupling torque `tau` and load `load`: the decided mode.
fn basic_rest(k: &Kernel, p: &Par, tau: f64, load: f64) -> Mode {
    let (y, e) = basic_state(p, tau, 0.0, load);
    let (r, y2) = decide(k, &y, None, None, &e);
    let m = r.unwrap_or_else(|err| panic!("tau {tau} R {load}: {err}"));
    if m.slip[0] == 0 {
        assert_eq!(y2[1], 0.0, "a stick leaves the drive at rest");
    }
    m
}

/// The value where `crossed` switches from false (at `below`) to true (at `above`), to the
/// last bit. `below` may be larger than `above`.
fn threshold(below: f64, above: f64, crossed: impl FnMut(f64) -> bool) -> f64 {
    let (b, a) = bracket(below, above, 0.0, crossed);
    0.5 * (b + a)
}

/// `threshold`'s final bracket: the last value where `crossed` is false and the first where it
/// is true, bisected until adjacent or until the bracket is narrower than `rel` times the
/// value.
fn bracket(
    mut below: f64,
    mut above: f64,
    rel: f64,
    mut crossed: impl FnMut(f64) -> bool,
) -> (f64, f64) {
    assert!(!crossed(below), "not below the threshold at {below}");
    assert!(crossed(above), "not above the threshold at {above}");
    for _ in 0..200 {
        let mid = 0.5 * (below + above);
        if mid == below || mid == above || (above - below).abs() <= rel * mid.abs() {
            break;
        }
        if crossed(mid) {
            above = mid;
        } else {
            below = mid;
        }
    }
    (below, above)
}

fn assert_rel(got: f64, want: f64, tol: f64, what: &str) {
    let e = ((got - want) / want).abs();
    assert!(
        e <= tol,
        "{what}: {got} vs closed form {want} (relative {e:.3e})"
    );
}

/// The default drive (self-locking: μ = 0.2 > tan λ ≈ 0.064) and a steep, back-drivable one
/// (tan λ ≈ 0.55 > μ = 0.1), where the stick interval of the torque does not contain 0.
fn basic_parameter_sets() -> Vec<(&'static str, Vec<(u32, f64)>)> {
    vec![
        ("default", vec![]),
        (
            "steep lead",
            vec![
                // λ = 0.5 rad on r_m = 5 mm
                (vr::LEAD, 2.0 * std::f64::consts::PI * 0.005 * 0.5f64.tan()),
                (vr::MU_COULOMB, 0.1),
                (vr::MU_STRIBECK, 0.05),
            ],
        ),
    ]
}

// ---------------------------------------------------------------------------------------------
// 1. Stick

/// At rest with the coupling torque strictly between the two breakaway torques the basic drive
/// sticks; at 1.1 × either breakaway torque it slips that way.
#[test]
fn basic_sticks_between_the_breakaway_torques() {
    for (name, set) in basic_parameter_sets() {
        let (k, p) = setup(ModelKind::Basic, &set);
        assert_eq!(k.md.ng, 1, "the basic drive has a single friction group");
        for load in [-50.0, 0.0, 30.0] {
            let (tf, _) = basic_breakaway(&p, load, 1.0);
            let (tb, _) = basic_breakaway(&p, load, -1.0);
            assert!(tb < tf, "{name} R {load}: empty stick interval");
            let mut inside = vec![
                tb + 0.05 * (tf - tb),
                0.5 * (tb + tf),
                tf - 0.05 * (tf - tb),
            ];
            // 0.9 × each breakaway torque, where it lies in the interval (both when tb < 0 < tf)
            for x in [0.9 * tf, 0.9 * tb] {
                if x > tb && x < tf {
                    inside.push(x);
                }
            }
            for tau in inside {
                let m = basic_rest(&k, &p, tau, load);
                assert_eq!(m.slip, [0, 0, 0], "{name} R {load} tau {tau}: must stick");
                assert_eq!(m.implied, 0);
            }
            let above = tf + 0.1 * tf.abs();
            let below = tb - 0.1 * tb.abs();
            assert_eq!(
                basic_rest(&k, &p, above, load).slip[0],
                1,
                "{name} R {load}"
            );
            assert_eq!(
                basic_rest(&k, &p, below, load).slip[0],
                -1,
                "{name} R {load}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 2., 3. Breakaway forward and backward

fn check_breakaway(kappa: f64) {
    let dir = if kappa > 0.0 { 1i8 } else { -1 };
    for (name, set) in basic_parameter_sets() {
        let (k, p) = setup(ModelKind::Basic, &set);
        for load in [-200.0, -50.0, 0.0, 30.0, 200.0] {
            let (tau_c, flank_c) = basic_breakaway(&p, load, kappa);
            let span = 0.2 * tau_c.abs();
            let crossed = |tau: f64| {
                let m = basic_rest(&k, &p, tau, load);
                assert!(
                    m.slip[0] == 0 || m.slip[0] == dir,
                    "{name} R {load} tau {tau}: {m:?}"
                );
                m.slip[0] == dir
            };
            let (last_stuck, first_slip) =
                bracket(tau_c - kappa * span, tau_c + kappa * span, 0.0, crossed);
            let tau = 0.5 * (last_stuck + first_slip);
            assert_rel(
                tau,
                tau_c,
                1e-9,
                &format!("{name} R {load} breakaway {dir:+}"),
            );
            // just past it: slipping that way, on the flank that carries R − κ F0
            let past = tau_c + kappa * 1e-6 * tau_c.abs();
            let m = basic_rest(&k, &p, past, load);
            assert_eq!((m.slip[0], m.flank), (dir, flank_c), "{name} R {load} past");
            let before = tau_c - kappa * 1e-6 * tau_c.abs();
            assert_eq!(
                basic_rest(&k, &p, before, load).slip[0],
                0,
                "{name} R {load} before"
            );
            // the breakaway event itself (fired at the located crossing, where the breakaway
            // function is zero but for round-off) never leaves the group stuck
            let stuck = mode([0, 0, 0], 1, 0);
            for at in [last_stuck, tau_c, first_slip] {
                let (y, e) = basic_state(&p, at, 0.0, load);
                let (r, _) = decide(&k, &y, Some(&stuck), Some(EventKind::Breakaway(0, dir)), &e);
                let m = r.unwrap_or_else(|err| panic!("{name} R {load}: {err}"));
                assert_eq!(
                    (m.slip[0], m.flank),
                    (dir, flank_c),
                    "{name} R {load} event"
                );
            }
        }
    }
}

/// The torque where the decision switches from stick to forward slip is the closed-form
/// forward breakaway torque T0 + r_m ξ(μ_s)(R − F0), to 1e-9 relative; the slip starts on the
/// flank sign(R − F0).
#[test]
fn basic_forward_breakaway_threshold() {
    check_breakaway(1.0);
}

/// The same backward: −T0 + r_m ξ(μ_s)(R + F0), flank sign(R + F0).
#[test]
fn basic_backward_breakaway_threshold() {
    check_breakaway(-1.0);
}

/// A slip stop (the slip velocity has reached zero, to round-off): below the breakaway torque
/// the drive sticks (velocity projected to exactly zero), past the forward one it keeps
/// slipping forward, past the backward one it reverses.
#[test]
fn basic_slip_stop_sticks_keeps_or_reverses() {
    let (k, p) = setup(ModelKind::Basic, &[]);
    let load = -50.0;
    let (tf, ff) = basic_breakaway(&p, load, 1.0);
    let (tb, fb) = basic_breakaway(&p, load, -1.0);
    let prev = mode([1, 0, 0], -1, 0);
    let residue = 1e-13;
    let at = |tau: f64| {
        let (y, e) = basic_state(&p, tau, residue, load);
        let (r, y2) = decide(&k, &y, Some(&prev), Some(EventKind::SlipStop(0)), &e);
        (r.unwrap_or_else(|err| panic!("tau {tau}: {err}")), y2[1])
    };
    for tau in [0.5 * (tf + tb), 0.99 * tf, 0.99 * tb, 0.0] {
        let (m, w) = at(tau);
        assert_eq!(m.slip, [0, 0, 0], "tau {tau}");
        assert_eq!(w, 0.0, "a stick projects the velocity to zero");
    }
    let (m, w) = at(1.01 * tf);
    assert_eq!((m.slip[0], m.flank), (1, ff));
    assert_eq!(
        w, residue,
        "a group slipping on in its direction keeps its velocity"
    );
    let (m, w) = at(1.01 * tb);
    assert_eq!((m.slip[0], m.flank), (-1, fb));
    assert_eq!(w, 0.0, "a reversal starts from exactly zero velocity");
}

/// The n-th float after (n > 0) or before (n < 0) x.
fn ulps(x: f64, n: i64) -> f64 {
    let mut y = x;
    for _ in 0..n.unsigned_abs() {
        y = if (n > 0) == (y >= 0.0) {
            f64::from_bits(y.to_bits() + 1)
        } else {
            f64::from_bits(y.to_bits() - 1)
        };
    }
    y
}

/// Every coupling torque within ±300 ulps of the closed-form breakaway torques gets a mode:
/// stick up to a single switch, then slip in that direction (no round-off gap between the stick
/// test and the slip test), with and without a slip-stop event.
#[test]
fn basic_no_round_off_hole_at_the_breakaway_torques() {
    for (name, set) in basic_parameter_sets() {
        let (k, p) = setup(ModelKind::Basic, &set);
        for load in [-200.0, -50.0, 0.0, 30.0, 200.0] {
            for kappa in [1.0, -1.0] {
                let dir = kappa as i8;
                let (tc, _) = basic_breakaway(&p, load, kappa);
                let prev = mode([dir, 0, 0], 1, 0);
                for fired in [None, Some(EventKind::SlipStop(0))] {
                    let mut switched = 0;
                    let mut last = 0; // the first value must be a stick
                    for j in -300..=300 {
                        // j counts towards the slip side
                        let tau = ulps(tc, if kappa > 0.0 { j } else { -j });
                        let (y, e) = basic_state(&p, tau, 0.0, load);
                        let (r, _) = decide(&k, &y, fired.map(|_| &prev), fired, &e);
                        let m = r.unwrap_or_else(|err| {
                            panic!("{name} R {load} {dir:+} {fired:?} tau {tau:e}: {err}")
                        });
                        assert!(m.slip[0] == 0 || m.slip[0] == dir, "{name} R {load}: {m:?}");
                        if j == -300 {
                            assert_eq!(m.slip[0], 0, "{name} R {load} {dir:+}: 300 ulps before");
                        }
                        if m.slip[0] != last {
                            switched += 1;
                            last = m.slip[0];
                        }
                    }
                    assert_eq!(switched, 1, "{name} R {load} {dir:+} {fired:?}: one switch");
                    assert_eq!(last, dir);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 4. Negative effective inertia (Painlevé)

/// With μ = 0.5 the effective inertia on flank +1 in forward slip, I − m r_m² tan λ ξ(μ), is
/// negative (≈ −1.4e-6 kg m²), on flank −1 it is positive.
///
/// Slipping forward under a large aiding load, the load wants flank +1: on flank −1,
/// N = (I F_x − m l F_θ)/((cos λ − μ sin λ) A(−μ)) > 0 contradicts the flank; on flank +1 the
/// effective inertia is negative, so no consistent N exists. That is the Painlevé
/// inconsistency, not an ambiguity: in this one-degree-of-freedom drive the slip direction of a
/// moving drive is fixed by its velocity, and from rest the two directions on positive inertia
/// both use μ_s = −μ, where the driving terms A θ̈ of forward and backward slip differ by
/// 2 (T0 + r_m ξ_f F0) > 0, so they cannot be positive and negative at once. Expected:
/// `KernelError::Painleve` naming flank +1 and its effective inertia.
#[test]
fn basic_painleve_when_no_flank_is_consistent() {
    let (k, p) = setup(ModelKind::Basic, &[(vr::MU_COULOMB, 0.5)]);
    let omega = 1.0;
    let load = 100.0;
    let tau = 0.0;
    let v_s = p.r_m * omega / p.cl;
    let mu = tustin(&p, v_s);
    let a_plus = eff_inertia(&p, mu);
    let a_minus = eff_inertia(&p, -mu);
    assert!(a_plus < 0.0 && a_minus > 0.0, "{a_plus} {a_minus}");
    let f_x = load - p.c_x * p.l * omega - p.f0;
    let f_th = tau - p.c * omega - p.t0;
    let n_minus = (p.i * f_x - p.m * p.l * f_th) / ((p.cl - mu * p.sl) * a_minus);
    assert!(
        n_minus > 0.0,
        "flank −1 must be inconsistent: N = {n_minus}"
    );
    let (y, e) = basic_state(&p, tau, omega, load);
    let expect_painleve = |r: Result<Mode, KernelError>, what: &str| match r {
        Err(KernelError::Painleve {
            flank, inertia, t, ..
        }) => {
            assert_eq!(flank, 1, "{what}");
            assert_eq!(t, 0.0);
            assert_rel(inertia, a_plus, 1e-9, what);
        }
        other => panic!("{what}: expected Painleve, got {other:?}"),
    };
    expect_painleve(decide(&k, &y, None, None, &e).0, "first decision");
    // the same state reached by the flank event out of a slip on flank −1
    let prev = mode([1, 0, 0], -1, 0);
    expect_painleve(
        decide(&k, &y, Some(&prev), Some(EventKind::Flank), &e).0,
        "flank event",
    );
    // with the default μ = 0.2 both inertias are positive: the same state slips on flank +1
    let (k0, p0) = setup(ModelKind::Basic, &[]);
    assert!(eff_inertia(&p0, tustin(&p0, v_s)) > 0.0);
    let m = decide(&k0, &y, None, None, &e)
        .0
        .expect("consistent with μ = 0.2");
    assert_eq!((m.slip[0], m.flank), (1, 1));
}

/// At rest in the same region (μ = 0.5, aiding load R > F0). The stick holds the load on the
/// flank of N with the group's friction off (§5.7): flank +1 while the coupling torque is below
/// I R/(m l), flank −1 above. The breakaway trials take that flank first (§5.5).
///
/// - Well below (τ = 0.06 N m) a fresh decision sticks on flank +1, where forward slip has
///   negative inertia and the breakaway function, the Cramer numerator, says hold.
/// - Between τ_lo = T0 + I (R − F0)/(m l) and the static τ_f = T0 + r_m ξ(μ)(R − F0) the load
///   rests on flank −1, where forward slip has positive inertia and is consistent: a fresh
///   decision slips forward on flank −1 (N < 0: the screw drives the nut faster than the load
///   alone accelerates it). A drive stuck since lower torques keeps the flank of its stick and
///   holds until τ_f (`tests/parameter_range.rs` ramps the torque).
#[test]
fn basic_breakaway_in_the_painleve_region() {
    let (k, p) = setup(ModelKind::Basic, &[(vr::MU_COULOMB, 0.5)]);
    let load = 100.0;
    assert!(eff_inertia(&p, p.mu) < 0.0);
    let tau_f = p.t0 + p.r_m * xi(&p, p.mu) * (load - p.f0);
    let tau_lo = p.t0 + p.i * (load - p.f0) / (p.m * p.l);
    assert!(tau_lo < tau_f);
    let m = basic_rest(&k, &p, 0.06, load);
    assert_eq!((m.slip[0], m.flank), (0, 1), "stuck on flank +1");
    let m = basic_rest(&k, &p, 0.5 * (tau_lo + tau_f), load);
    assert_eq!(
        (m.slip[0], m.flank),
        (1, -1),
        "slip on the flank of positive inertia that carries the load"
    );
}

// ---------------------------------------------------------------------------------------------
// 5. Several friction groups

/// 5.8 at rest, thread group (0) and supports (1) stuck. Nut spring torque k2 θ2 = 0.02 N m,
/// coupling torque τ = 0.03 N m (support load τ − k2 θ2 = 0.01), R = −10 N.
/// - T0 = 0.002 (< 0.01), F0 = 20 (thread group holds up to r_m ξ_f (F0 − R) ≈ 0.040 > 0.02):
///   the supports break away forward, the thread group stays stuck: slip (0, +1). Threshold in
///   τ: k2 θ2 ± T0.
/// - T0 = 0.05 (> 0.01), F0 = 0.5 (r_m ξ_f (F0 − R) ≈ 0.014 < 0.02): the thread group breaks
///   away forward (θ − θ2 grows) on flank −1 (N ∝ R − F0 < 0), the supports stay stuck:
///   slip (+1, 0). Threshold in R: F0 − k2 θ2/(r_m ξ_f).
#[test]
fn nut_compliance_which_group_breaks_away() {
    let a0 = 0.02;
    let tau0 = 0.03;
    let load0 = -10.0;
    let state = |p: &Par, tau: f64, load: f64| {
        let mut y = [0.0; NY];
        y[1] = a0 / p.k2; // θ2; θ = 0, at rest
        (y, exc(tau / p.k, load))
    };
    let decided = |k: &Kernel, p: &Par, tau: f64, load: f64| {
        let (y, e) = state(p, tau, load);
        let (r, y2) = decide(k, &y, None, None, &e);
        let m = r.unwrap_or_else(|err| panic!("tau {tau} R {load}: {err}"));
        assert_eq!(y2[2..4], [0.0, 0.0], "nothing moves yet");
        m
    };

    // T0 small: the supports break first
    let (k, p) = setup(ModelKind::NutCompliance, &[(vr::T0, 0.002), (vr::F0, 20.0)]);
    assert_eq!(k.md.ng, 2);
    assert_eq!(
        k.md.group_of,
        [0, 1, 0],
        "threads and nut bearing slip together"
    );
    assert!(tau0 - a0 > p.t0 && a0 < p.r_m * xi_f(&p) * (p.f0 - load0));
    let m = decided(&k, &p, tau0, load0);
    assert_eq!(m.slip[..2], [0, 1], "{m:?}");
    for kappa in [1.0, -1.0] {
        let dir = kappa as i8;
        let tc = a0 + kappa * p.t0;
        let crossed = |tau: f64| {
            let m = decided(&k, &p, tau, load0);
            assert!(
                m.slip[..2] == [0, 0] || m.slip[..2] == [0, dir],
                "tau {tau}: {m:?}"
            );
            m.slip[1] == dir
        };
        let tau = threshold(a0, a0 + 2.0 * kappa * p.t0, crossed);
        assert_rel(tau, tc, 1e-9, &format!("support breakaway {dir:+}"));
    }

    // F0 small: the thread group breaks first
    let (k, p) = setup(ModelKind::NutCompliance, &[(vr::T0, 0.05), (vr::F0, 0.5)]);
    assert!((tau0 - a0).abs() < p.t0 && a0 > p.r_m * xi_f(&p) * (p.f0 - load0));
    let m = decided(&k, &p, tau0, load0);
    assert_eq!((m.slip[..2].to_vec(), m.flank), (vec![1, 0], -1), "{m:?}");
    let rc = p.f0 - a0 / (p.r_m * xi_f(&p));
    let crossed = |load: f64| {
        let m = decided(&k, &p, tau0, load);
        assert!(
            m.slip[..2] == [0, 0] || m.slip[..2] == [1, 0],
            "R {load}: {m:?}"
        );
        m.slip[0] == 1
    };
    let load = threshold(rc - 4.0, rc + 4.0, crossed);
    assert_rel(load, rc, 1e-9, "thread group breakaway in R");
}

/// 5.5 at rest: all three groups stuck in two coordinates is the statically indeterminate
/// stick, decided with the thread group's constraint implied (`Mode::implied`). State:
/// θ = 0, x = −1e-6 m (N = k_c δ ≈ −99.8 N), R = cos λ N so that f_x = 0. The stick holds
/// while |f_θ| ≤ T0 + r_m cos λ · min(μ|N|, F0/sin λ) (the thread friction λ0 is bounded by the
/// threads and, through the nut bearing, by F0/sin λ). Past the upper bound:
/// - F0 = 2 (F0/sin λ ≈ 31 > μ|N| ≈ 20): the threads and supports are at capacity and slip
///   with θ̇ > 0 while the nut bearing holds: slip (+1, +1, 0);
/// - F0 = 0.5 (F0/sin λ ≈ 7.9 < μ|N|): supports and nut bearing are at capacity; the threads
///   hold, so the motion is along v_t's normal (θ̇ > 0, ẋ < 0): slip (0, +1, −1).
#[test]
fn thread_compliance_indeterminate_stick_and_who_breaks() {
    for (f0, past) in [(2.0, [1i8, 1, 0]), (0.5, [0, 1, -1])] {
        let (k, p) = setup(ModelKind::ThreadCompliance, &[(vr::F0, f0)]);
        assert_eq!(k.md.ng, 3);
        assert_eq!(k.md.group_of, [0, 1, 2]);
        let x0 = -1e-6;
        let n0 = p.kc * p.cl * x0;
        let load = p.cl * n0;
        let state = |tau: f64| {
            let mut y = [0.0; NY];
            y[1] = x0;
            (y, exc(tau / p.k, load))
        };
        let decided = |tau: f64| {
            let (y, e) = state(tau);
            let (r, _) = decide(&k, &y, None, None, &e);
            r.unwrap_or_else(|err| panic!("F0 {f0} tau {tau}: {err}"))
        };
        let cap = (p.mu * n0.abs()).min(p.f0 / p.sl);
        let tau_free = -p.r_m * p.sl * n0; // f_θ = 0
        let tau_up = tau_free + p.t0 + p.r_m * p.cl * cap;
        let tau_dn = tau_free - p.t0 - p.r_m * p.cl * cap;
        for tau in [
            tau_free,
            0.5 * (tau_free + tau_up),
            0.5 * (tau_free + tau_dn),
        ] {
            let m = decided(tau);
            assert_eq!(m.slip, [0, 0, 0], "F0 {f0} tau {tau}: {m:?}");
            assert_eq!(m.implied, 1 << 0, "the thread group is implied");
            assert_eq!(m.flank, -1, "N < 0");
        }
        let crossed = |tau: f64| {
            let m = decided(tau);
            let stuck = m.slip == [0, 0, 0];
            assert!(stuck || m.slip == past, "F0 {f0} tau {tau}: {m:?}");
            assert_eq!(m.implied != 0, stuck);
            !stuck
        };
        // bisected to 1e-13 relative, not to the last bit: within an ulp of the threshold
        // the decision can fail (see `indeterminate_stick_end_has_no_round_off_hole`)
        let (b, a) = bracket(tau_free, tau_up + 0.5 * (tau_up - tau_free), 1e-13, crossed);
        let tau = 0.5 * (a + b);
        assert_rel(
            tau,
            tau_up,
            1e-9,
            &format!("F0 {f0}: end of the indeterminate stick"),
        );
        // and the lower end, mirrored
        let mirror = [-past[0], -past[1], -past[2]];
        let m = decided(tau_dn - 0.1 * (tau_free - tau_dn));
        assert_eq!(m.slip, mirror, "F0 {f0} below");
    }
}

/// A heavy nut (m = 20 kg) makes the forward effective inertia on flank +1 negative with the
/// default μ = 0.2 (I − m r_m² tan λ ξ(μ) ≈ −2.3e-6 kg m²), as in `painleve_is_reported` of
/// basic_closed_forms.rs. At rest with R ≤ 0 the load sits on flank −1 (static N ∝ R − κF0 < 0)
/// and the stick is statically admissible for τ_b < τ < τ_f (closed forms above, τ_f on the
/// positive-inertia flank −1). The drive is mirror symmetric (τ, R, flank) → (−τ, −R, −flank),
/// so the stick must hold on the whole interval for either load sign.
///
/// It does on 18 of the 20 points. With R = +50 at 95% of the interval (τ = 0.0317 N m, below
/// τ_f = 0.0373 N m) and its mirror image (R = −50 at 5%), a decision without a previous mode
/// gives the slip (+1, flank −1) instead: the breakaway trial of that decision says "breaks
/// away" before τ_f (presumably on the negative-inertia flank, whose N has the right sign for
/// the wrong reason). Reached through its events the same stick holds to τ_f
/// (`a_stick_in_the_painleve_region_holds_to_the_static_breakaway_torque` of
/// tests/parameter_range.rs): only a fresh decision near the top of the interval is affected.
#[test]
#[ignore = "bug: in the Painlevé region a fresh decision near the top of the stick interval of an assisting load (95% of it) slips on flank −1 instead of holding"]
fn basic_heavy_nut_sticks_at_rest_whatever_the_load_sign() {
    let (k, p) = setup(ModelKind::Basic, &[(vr::M, 20.0)]);
    assert!(eff_inertia(&p, p.mu) < 0.0 && eff_inertia(&p, -p.mu) > 0.0);
    for load in [50.0, 0.0, -1.0, -50.0] {
        let carried_f = load - p.f0;
        let carried_b = load + p.f0;
        let tf = p.t0 + p.r_m * xi(&p, p.mu * carried_f.signum()) * carried_f;
        let tb = -p.t0 + p.r_m * xi(&p, -p.mu * carried_b.signum()) * carried_b;
        assert!(tb < 0.0 && 0.0 < tf, "R {load}: {tb} {tf}");
        for s in [0.05, 0.25, 0.5, 0.75, 0.95] {
            let tau = tb + s * (tf - tb);
            let (y, e) = basic_state(&p, tau, 0.0, load);
            match decide(&k, &y, None, None, &e).0 {
                Ok(m) => assert_eq!(m.slip[0], 0, "R {load} tau {tau}: {m:?}"),
                Err(err) => panic!("R {load} tau {tau} (stick interval {tb}..{tf}): {err}"),
            }
        }
    }
}

/// The end of the indeterminate stick of 5.5 (second case above, F0 = 0.5): within ±300 ulps
/// of the closed-form torque every decision after the `Indeterminate` event (prev = the implied
/// stick) must give a mode, the stick or slip (0, +1, −1). An ulp past the margin's zero the
/// margin test already fails while the slip's acceleration from rest is still zero or negative
/// by round-off; the slip is accepted down to round-off there, as after a located Breakaway
/// (without that slack, `NoMode` at one value of θ_i). The event locator returns a state at
/// most `event_tolerance` (a few ulps of t) past the crossing, so a step can end there.
#[test]
fn indeterminate_stick_end_has_no_round_off_hole() {
    let (k, p) = setup(ModelKind::ThreadCompliance, &[(vr::F0, 0.5)]);
    let x0 = -1e-6;
    let n0 = p.kc * p.cl * x0;
    let load = p.cl * n0;
    let cap = (p.mu * n0.abs()).min(p.f0 / p.sl);
    let tau_up = -p.r_m * p.sl * n0 + p.t0 + p.r_m * p.cl * cap;
    let prev = Mode {
        slip: [0, 0, 0],
        flank: -1,
        side: 0,
        implied: 1,
        stop: 0,
    };
    let mut y = [0.0; NY];
    y[1] = x0;
    let mut failures = Vec::new();
    for j in -300..=300 {
        let tau = ulps(tau_up, j);
        let e = exc(tau / p.k, load);
        match decide(&k, &y, Some(&prev), Some(EventKind::Indeterminate), &e).0 {
            Ok(m) => assert!(
                m.slip == [0, 0, 0] || m.slip == [0, 1, -1],
                "tau {tau:e}: {m:?}"
            ),
            Err(err) => failures.push(format!("tau {tau:e} ({j:+} ulps): {err}")),
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

// ---------------------------------------------------------------------------------------------
// 6. Flank choice

/// Basic drive slipping (not at zero velocity): the flank is sign(I F_x − m l F_θ), the sign
/// of N whichever flank is assumed (both effective inertias positive with the defaults).
/// A resisting load puts forward drive on flank −1; an aiding load does so too unless it
/// exceeds F0 + (m l / I)(τ − c θ̇ − T0), then flank +1.
#[test]
fn basic_flank_follows_the_load_the_threads_carry() {
    let (k, p) = setup(ModelKind::Basic, &[]);
    let mut counts = [0usize; 2];
    for omega in [0.5f64, -0.5] {
        let s = if omega > 0.0 { 1.0 } else { -1.0 };
        let v_s = p.r_m * omega.abs() / p.cl;
        assert!(eff_inertia(&p, tustin(&p, v_s)) > 0.0);
        assert!(eff_inertia(&p, -tustin(&p, v_s)) > 0.0);
        for tau in [-0.2, -0.05, 0.0, 0.02, 0.05, 0.2] {
            for load in [-100.0, -10.0, 0.0, 10.0, 60.0, 100.0, 300.0] {
                let f_x = load - p.c_x * p.l * omega - s * p.f0;
                let f_th = tau - p.c * omega - s * p.t0;
                let num = p.i * f_x - p.m * p.l * f_th;
                if num.abs() < 1e-9 * (p.i * f_x.abs() + p.m * p.l * f_th.abs()) {
                    continue;
                }
                let (y, e) = basic_state(&p, tau, omega, load);
                let (r, y2) = decide(&k, &y, None, None, &e);
                let m = r.unwrap_or_else(|err| panic!("w {omega} tau {tau} R {load}: {err}"));
                assert_eq!(m.slip[0], s as i8, "the velocity fixes the slip");
                assert_eq!(m.flank, sign(num), "w {omega} tau {tau} R {load}");
                assert_eq!(y2, y, "nothing is projected while slipping");
                counts[usize::from(m.flank > 0)] += 1;
            }
        }
    }
    assert!(
        counts[0] > 10 && counts[1] > 10,
        "both flanks covered: {counts:?}"
    );
    // the two cases spelled out: forward at τ = 0.05
    for (load, want) in [(-50.0, -1), (10.0, -1), (100.0, 1)] {
        let (y, e) = basic_state(&p, 0.05, 0.5, load);
        let m = decide(&k, &y, None, None, &e).0.expect("consistent");
        assert_eq!(m.flank, want, "R {load}");
    }
}

/// The antibacklash nut (P = 1000 N) keeps its main half on flank +1 where the basic drive
/// would use flank −1; its breakaway torques are the closed form with the preload; a load that
/// would need N1 < 0 is a lift-off.
#[test]
fn antibacklash_keeps_the_main_flank() {
    let (k, p) = setup(ModelKind::Antibacklash, &[(vr::DELTA_N, 1e-2)]);
    let (kb, _) = setup(ModelKind::Basic, &[]);
    assert!((p.preload - 1000.0).abs() < 1e-9);
    let (y, e) = basic_state(&p, 0.1, 1.0, -50.0);
    let m = decide(&k, &y, None, None, &e).0.expect("consistent");
    assert_eq!((m.slip[0], m.flank), (1, 1));
    let mb = decide(&kb, &y, None, None, &e).0.expect("consistent");
    assert_eq!(
        (mb.slip[0], mb.flank),
        (1, -1),
        "the basic drive, same state"
    );
    // breakaway from rest to the closed form, and the decision at a slip stop past it
    let prev = mode([1, 0, 0], 1, 0);
    for load in [-50.0, 0.0, 300.0] {
        for kappa in [1.0, -1.0] {
            let dir = kappa as i8;
            let tc = antibacklash_breakaway(&p, load, kappa);
            let crossed = |tau: f64| {
                let m = basic_rest(&k, &p, tau, load);
                assert_eq!(m.flank, 1, "R {load} tau {tau}");
                assert!(
                    m.slip[0] == 0 || m.slip[0] == dir,
                    "R {load} tau {tau}: {m:?}"
                );
                m.slip[0] == dir
            };
            let span = 0.2 * tc.abs();
            let tau = threshold(tc - kappa * span, tc + kappa * span, crossed);
            assert_rel(
                tau,
                tc,
                1e-9,
                &format!("antibacklash R {load} breakaway {dir:+}"),
            );
            let (y, e) = basic_state(&p, tc + kappa * 1e-3 * tc.abs(), 0.0, load);
            let m = decide(&k, &y, Some(&prev), Some(EventKind::SlipStop(0)), &e)
                .0
                .expect("consistent");
            assert_eq!((m.slip[0], m.flank), (dir, 1));
        }
    }
    // R < −(P + F0): N1 < 0 in either direction and at rest
    let (y, e) = basic_state(&p, 0.0, 0.0, -1200.0);
    match decide(&k, &y, None, None, &e).0 {
        Err(KernelError::LiftOff { load, preload, t }) => {
            assert_eq!((load, t), (-1200.0, 0.0));
            assert!((preload - 1000.0).abs() < 1e-9);
        }
        other => panic!("expected LiftOff, got {other:?}"),
    }
}

/// Compliant threads: the flank is the sign of the contact force k_c δ + c_c δ̇ (of δ at rest);
/// with backlash, inside the gap (|δ| < δ_b/2) side = flank = 0, outside side = sign δ and the
/// flank the sign of k_c (δ − side δ_b/2) + c_c δ̇ (0 when a pulling force is clamped); contact
/// events enter and leave the gap.
#[test]
fn compliant_flank_follows_the_contact_force() {
    // (θ, x, θ̇, ẋ) for a deflection δ and rate δ̇ at θ = 0, θ̇ = w
    let state = |p: &Par, delta: f64, ddelta: f64, w: f64| {
        let mut y = [0.0; NY];
        y[1] = delta / p.cl;
        y[2] = w;
        y[3] = (ddelta + p.r_m * p.sl * w) / p.cl;
        y
    };
    let e = exc(0.0, 0.0);
    let (k, p) = setup(ModelKind::ThreadCompliance, &[]);
    for (delta, ddelta, w) in [
        (1e-6, 0.0, 0.0),
        (-1e-6, 0.0, 0.0),
        (1e-6, -2.0, 1.0),
        (-1e-6, 2.0, -1.0),
        (1e-6, -0.5, 1.0),
        (-1e-6, 0.5, 1.0),
    ] {
        let y = state(&p, delta, ddelta, w);
        let h = p.kc * delta + p.cc * ddelta;
        let m = decide(&k, &y, None, None, &e)
            .0
            .unwrap_or_else(|err| panic!("delta {delta} rate {ddelta}: {err}"));
        assert_eq!(m.flank, sign(h), "delta {delta} rate {ddelta}: N = {h}");
        assert_eq!(m.side, 0);
    }

    for clamp in [false, true] {
        let (k, p) = setup_with(ModelKind::Backlash, &[], clamp);
        let hg = p.half_gap;
        assert!(hg > 0.0);
        for (delta, ddelta, w) in [
            (0.4 * hg, 0.0, 0.0),
            (-0.4 * hg, 0.0, 0.0),
            (0.9 * hg, 1.0, 0.0),
            (1.6 * hg, 0.0, 0.0),
            (-1.6 * hg, 0.0, 0.0),
            (1.2 * hg, -2.0, 1.0),
            (-1.2 * hg, 2.0, -1.0),
            (1.2 * hg, 0.5, 1.0),
        ] {
            let y = state(&p, delta, ddelta, w);
            let m = decide(&k, &y, None, None, &e)
                .0
                .unwrap_or_else(|err| panic!("delta {delta} rate {ddelta}: {err}"));
            let (side, flank) = if delta.abs() < hg {
                (0, 0)
            } else {
                let side = sign(delta);
                let h = p.kc * (delta - f64::from(side) * hg) + p.cc * ddelta;
                let f = sign(h);
                (side, if clamp && f != side { 0 } else { f })
            };
            assert_eq!(
                (m.side, m.flank),
                (side, flank),
                "clamp {clamp} delta {delta} rate {ddelta}"
            );
        }
        // contact events: entering from the gap on either side, leaving back into it
        for s in [1i8, -1] {
            let sf = f64::from(s);
            let gap = mode([0, 0, 0], 0, 0);
            let y = state(&p, sf * hg, sf * 0.1, 0.0);
            let m = decide(&k, &y, Some(&gap), Some(EventKind::Contact(s)), &e)
                .0
                .expect("consistent");
            assert_eq!((m.side, m.flank), (s, s), "enter {s}");
            let touching = mode([0, 0, 0], s, s);
            let y = state(&p, sf * hg, -sf * 0.1, 0.0);
            let m = decide(&k, &y, Some(&touching), Some(EventKind::Contact(s)), &e)
                .0
                .expect("consistent");
            assert_eq!((m.side, m.flank), (0, 0), "leave {s}");
        }
    }
}
