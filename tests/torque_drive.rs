//! The torque drive (docs/physics.md §3.9): the motor's rotor J_m θ̈_i = τ_m − k(θ_i − θ) −
//! c_m θ̇_i inside every model. Its energy balance (§8), steady sliding at constant τ_m against
//! check 1 (§9) plus c_m ω, the limit J_m → ∞ that is the speed drive, and the rotor's states in
//! a serialized FMU state.

mod common;
use common::*;
use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_models::{vr, ModelKind};

/// The torque drive with a motor torque `tau`, the rotor starting at `omega0`, and `extra`.
fn torque_drive(tau: f64, omega0: f64, extra: &[P]) -> Vec<P> {
    let mut set = vec![
        P::I(vr::DRIVE, drive::TORQUE),
        P::R(vr::TAU_MOTOR, tau),
        P::R(vr::OMEGA_IN, omega0),
    ];
    set.extend(extra.iter().map(|p| match *p {
        P::R(v, x) => P::R(v, x),
        P::I(v, x) => P::I(v, x),
        P::B(v, x) => P::B(v, x),
    }));
    set
}

/// The model's own extra settings for a stick-slip run: the antibacklash nut preloaded to
/// P = 1000 N (with its default 100 N the main half lifts off at the first breakaway).
fn model_extra(kind: ModelKind) -> Vec<P> {
    if kind == ModelKind::Antibacklash {
        vec![P::R(vr::DELTA_N, 1e-2)]
    } else {
        Vec::new()
    }
}

/// Stored energy from the outputs and the parameters at their defaults (k = 100, I = 2e-6,
/// m = 5, k_c = 1e8, δ_b = 1e-5 with n = 0, m1 = 0.5, k1 = 1e8, I2 = 1e-5, k2 = 1e4), with the
/// rotor's kinetic energy ½ J_m θ̇_i² and the coupling from the rotor's angle `theta_motor`:
/// independent of the FMU's E_stored.
fn stored(kind: ModelKind, inst: &Instance, j_motor: f64) -> f64 {
    let l = lead_angle();
    let (th, w, x, v) = (
        r(inst, vr::THETA),
        r(inst, vr::OMEGA),
        r(inst, vr::X),
        r(inst, vr::V),
    );
    let (th_i, w_i) = (r(inst, vr::THETA_MOTOR), r(inst, vr::OMEGA_MOTOR));
    let mut e = 0.5 * 2e-6 * w * w
        + 0.5 * 5.0 * v * v
        + 0.5 * 100.0 * (th_i - th).powi(2)
        + 0.5 * j_motor * w_i * w_i;
    let mut x1 = 0.0;
    if matches!(
        kind,
        ModelKind::SupportCompliance | ModelKind::ThreadSupportCompliance
    ) {
        x1 = r(inst, vr::X1);
        let v1 = r(inst, vr::V1);
        e += 0.5 * 0.5 * v1 * v1 + 0.5 * 1e8 * x1 * x1;
    }
    if kind == ModelKind::NutCompliance {
        let (t2, w2) = (r(inst, vr::THETA2), r(inst, vr::OMEGA2));
        e += 0.5 * 1e-5 * w2 * w2 + 0.5 * 1e4 * t2 * t2;
    }
    let delta = (x - x1) * l.cos() - 0.005 * th * l.sin();
    match kind {
        ModelKind::ThreadCompliance | ModelKind::ThreadSupportCompliance => {
            e += 0.5 * 1e8 * delta * delta
        }
        ModelKind::Backlash => {
            let g = delta.abs() - 1e-5 / 2.0;
            if g > 0.0 {
                e += 1e8 * g * g / 2.0;
            }
        }
        _ => {}
    }
    e
}

/// Every model in torque drive, a stick-slip run with friction and damping on and a damped
/// rotor: the input work is τ_m Δθ_i + R Δx (constant τ_m and R: the closed form of §8.1), and
/// it equals ΔE + E_dissipated (§8.4) to 1e-6, with E from the outputs. The antibacklash nut,
/// preloaded, breaks away at about 1.45 N m; its rotor is damped more, so that the speed stays
/// low enough for the main half to keep its flank.
#[test]
fn energy_balance_in_torque_drive() {
    let (load, j_motor) = (-50.0, 5e-5);
    for &kind in ModelKind::ALL {
        let (tau, c_m) = if kind == ModelKind::Antibacklash {
            (1.5, 0.03)
        } else {
            (0.12, 2e-3)
        };
        let mut extra = model_extra(kind);
        extra.push(P::R(vr::F_LOAD, load));
        extra.push(P::R(vr::C_MOTOR, c_m));
        let mut inst = instance(kind, &torque_drive(tau, 2.0, &extra), 1e-10).expect("init");
        let e0 = stored(kind, &inst, j_motor);
        let (th0, x0) = (r(&inst, vr::THETA_MOTOR), r(&inst, vr::X));
        let mut worst = 0.0f64;
        run(&mut inst, 1e-3, 100, |inst| {
            let w = r(inst, vr::W_INPUT);
            let w_closed = tau * (r(inst, vr::THETA_MOTOR) - th0) + load * (r(inst, vr::X) - x0);
            assert!(
                (w - w_closed).abs() <= 1e-7 * w_closed.abs().max(1e-3),
                "{kind:?} at {}: W_input {w} vs tau_m dtheta_i + R dx {w_closed}",
                inst.time()
            );
            let e = stored(kind, inst, j_motor);
            let d = r(inst, vr::E_DISSIPATED);
            worst = worst.max((w - (e - e0) - d).abs() / w.abs());
            // the FMU's own E_stored is the same energy
            let e_fmu = r(inst, vr::E_STORED);
            assert!(
                (e_fmu - e).abs() <= 1e-9 + 1e-9 * e.abs(),
                "{kind:?}: E_stored {e_fmu} vs {e} from the outputs"
            );
        })
        .unwrap_or_else(|e| panic!("{kind:?}: {e:?}"));
        assert!(
            worst < 1e-6,
            "{kind:?}: energy balance off by {worst} of W_input"
        );
        assert!(
            i(&inst, vr::EVENTS) > 2,
            "{kind:?}: the run must stick and slip ({} events)",
            i(&inst, vr::EVENTS)
        );
    }
}

/// Check 1 in torque drive: at constant τ_m = k(θ_i − θ)* + c_m ω, with k(θ_i − θ)* the steady
/// coupling torque of check 1 at speed ω, the basic drive settles at speed ω (screw and rotor),
/// with the coupling torque of check 1, from a start 5 % off that speed.
#[test]
fn steady_sliding_at_constant_motor_torque_is_check_1() {
    let c = 1e-3;
    let c_m = 2e-3;
    let b = Basic {
        c,
        ..Basic::defaults()
    };
    for (omega, load) in [(50.0, -50.0), (20.0, 30.0), (-40.0, -20.0)] {
        let steady = b.steady_torque(omega, load);
        let tau = steady + c_m * omega;
        let w0 = 0.95 * omega;
        let mut inst = instance(
            ModelKind::Basic,
            &torque_drive(
                tau,
                w0,
                &[
                    P::R(vr::F_LOAD, load),
                    P::R(vr::C, c),
                    P::R(vr::C_MOTOR, c_m),
                    P::R(vr::OMEGA, w0),
                    P::R(vr::THETA_IN, steady / b.k),
                ],
            ),
            1e-10,
        )
        .expect("init");
        run(&mut inst, 1e-3, 800, |_| {}).expect("steps");
        for (name, v) in [("omega", vr::OMEGA), ("omega_motor", vr::OMEGA_MOTOR)] {
            let got = r(&inst, v);
            assert!(
                ((got - omega) / omega).abs() < 1e-6,
                "omega {omega} load {load}: {name} {got}"
            );
        }
        let got = r(&inst, vr::TAU_COUPLING);
        assert!(
            ((got - steady) / steady).abs() < 1e-6,
            "omega {omega} load {load}: tau_coupling {got} vs check 1 {steady}"
        );
        assert_eq!(i(&inst, vr::MODE), omega.signum() as i32);
    }
}

/// Coupling torque and screw angle over a run, every step.
fn trace(kind: ModelKind, set: &[P], n: usize) -> Vec<[f64; 2]> {
    let mut inst = instance(kind, set, 1e-10).expect("init");
    let mut out = Vec::with_capacity(n);
    run(&mut inst, 1e-3, n, |inst| {
        out.push([r(inst, vr::TAU_COUPLING), r(inst, vr::THETA)])
    })
    .unwrap_or_else(|e| panic!("{kind:?}: {e:?}"));
    out
}

fn max_diff(a: &[[f64; 2]], b: &[[f64; 2]], k: usize) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x[k] - y[k]).abs())
        .fold(0.0, f64::max)
}

/// J_m → ∞ with an initial speed ω is the speed drive at ω: a rotor that no torque can slow
/// down. In the stick-slip run of every model (ω = 2 rad/s, R = −50 N, τ_m = 0), the coupling
/// torque and the screw angle approach those of the speed drive as 1/J_m: from J_m = 1e4 to
/// 1e6 kg m² the largest difference falls by a factor 100 (at least 30), and at 1e6 it is below
/// 1e-4 of the coupling torque's range (and 1e-4 of the screw's turn).
#[test]
fn infinite_rotor_inertia_is_the_speed_drive() {
    let n = 150;
    for &kind in ModelKind::ALL {
        let mut base = model_extra(kind);
        base.push(P::R(vr::F_LOAD, -50.0));
        base.push(P::R(vr::OMEGA_IN, 2.0));
        let speed = trace(kind, &base, n);
        let mut diffs = Vec::new();
        for j in [1e4, 1e6] {
            let mut set = torque_drive(0.0, 2.0, &base);
            set.push(P::R(vr::J_MOTOR, j));
            diffs.push(trace(kind, &set, n));
        }
        let d_tau: Vec<f64> = diffs.iter().map(|t| max_diff(t, &speed, 0)).collect();
        let d_th: Vec<f64> = diffs.iter().map(|t| max_diff(t, &speed, 1)).collect();
        println!("{kind:?}: max |d tau| {d_tau:?}, max |d theta| {d_th:?} at J_m = 1e4, 1e6");
        let (lo, hi) = speed
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x[0]), b.max(x[0])));
        // the run sticks and slips, so that the limit is not trivially met
        assert!(
            hi - lo > 0.01,
            "{kind:?}: the coupling torque hardly varies"
        );
        let turn = speed[n - 1][1] - speed[0][1];
        assert!(
            d_tau[1] < 1e-4 * (hi - lo) && d_tau[0] > 30.0 * d_tau[1],
            "{kind:?}: tau_coupling off the speed drive by {d_tau:?} at J_m = 1e4, 1e6"
        );
        assert!(
            d_th[1] < 1e-4 * turn && d_th[0] > 30.0 * d_th[1],
            "{kind:?}: theta off the speed drive by {d_th:?} at J_m = 1e4, 1e6"
        );
    }
}

/// The rotor's angle and speed are part of the FMU state: a serialized state taken mid-run
/// and restored in a fresh instance continues bit for bit as the original, and restores the
/// rotor's values of its time (not the start values of theta_in, omega_in).
#[test]
fn serialized_state_carries_the_rotor() {
    for &kind in ModelKind::ALL {
        let mut extra = model_extra(kind);
        extra.push(P::R(vr::F_LOAD, -50.0));
        let mut a = instance(kind, &torque_drive(0.15, 1.0, &extra), 1e-8).expect("init");
        run(&mut a, 1e-3, 20, |_| {}).expect("steps");
        let bytes = a.to_bytes();
        let at_save = [r(&a, vr::THETA_MOTOR), r(&a, vr::OMEGA_MOTOR)];
        assert!(
            at_save[0] != 0.0 && at_save[1] != 1.0,
            "{kind:?}: the rotor moved"
        );
        let mut b = Instance::from_bytes(kind, &bytes).expect("deserialize");
        assert_eq!(
            [r(&b, vr::THETA_MOTOR), r(&b, vr::OMEGA_MOTOR)],
            at_save,
            "{kind:?}"
        );
        // a torque change after the restore reaches the rotor in both alike
        for inst in [&mut a, &mut b] {
            inst.set_real(vr::TAU_MOTOR, 0.05, Phase::Stepping)
                .expect("tau_motor");
        }
        let mut ta = Vec::new();
        let mut tb = Vec::new();
        run(&mut a, 1e-3, 20, |i| {
            ta.push([
                r(i, vr::THETA_MOTOR),
                r(i, vr::OMEGA_MOTOR),
                r(i, vr::THETA),
            ])
        })
        .expect("steps a");
        run(&mut b, 1e-3, 20, |i| {
            tb.push([
                r(i, vr::THETA_MOTOR),
                r(i, vr::OMEGA_MOTOR),
                r(i, vr::THETA),
            ])
        })
        .expect("steps b");
        assert_eq!(ta, tb, "{kind:?}: the restored instance goes its own way");
    }
}

/// In the angle and speed drives `theta_motor` and `omega_motor` are the prescribed motor side.
#[test]
fn motor_outputs_in_angle_and_speed_drive() {
    let mut s = instance(
        ModelKind::Basic,
        &[P::R(vr::OMEGA_IN, 3.0), P::R(vr::THETA_IN, 0.5)],
        1e-8,
    )
    .expect("init");
    run(&mut s, 1e-3, 10, |_| {}).expect("steps");
    assert!((r(&s, vr::THETA_MOTOR) - (0.5 + 3.0 * 0.01)).abs() < 1e-14);
    assert_eq!(r(&s, vr::OMEGA_MOTOR), 3.0);
    let mut a = instance(
        ModelKind::Basic,
        &[P::I(vr::DRIVE, drive::ANGLE), P::R(vr::THETA_IN, 0.25)],
        1e-8,
    )
    .expect("init");
    a.set_real(vr::THETA_IN, 0.3, Phase::Stepping)
        .expect("theta_in");
    a.set_real(vr::OMEGA_IN, 2.0, Phase::Stepping)
        .expect("omega_in");
    a.do_step(0.0, 1e-3).expect("step");
    assert!((r(&a, vr::THETA_MOTOR) - (0.3 + 2.0 * 1e-3)).abs() < 1e-15);
    assert_eq!(r(&a, vr::OMEGA_MOTOR), 2.0);
}

/// J_motor must be > 0 and c_motor ≥ 0 (docs/physics.md §3.9): anything else is refused at
/// fmi2ExitInitializationMode with a message that names the variable, its value and the rule.
#[test]
fn rotor_parameters_are_checked() {
    for (v, x, rule) in [
        (vr::J_MOTOR, 0.0, "J_motor = 0: must be > 0"),
        (vr::J_MOTOR, -1e-5, "J_motor = -0.00001: must be > 0"),
        (vr::C_MOTOR, -1e-3, "c_motor = -0.001: must be >= 0"),
    ] {
        let err = instance(
            ModelKind::Basic,
            &[P::I(vr::DRIVE, drive::TORQUE), P::R(v, x)],
            1e-8,
        )
        .err()
        .unwrap_or_else(|| panic!("{rule}: accepted"));
        assert!(err.message().contains(rule), "{}", err.message());
    }
}
