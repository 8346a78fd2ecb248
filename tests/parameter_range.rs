//! The edges of the valid parameter range: a heavy carriage (docs/physics.md §5.4, the
//! kinematic constraint instability of a rigid pair and its compliant limit), a wedging preloaded
//! antibacklash half (§4.2), and the other designs at the edge that must either run with their
//! physics or be refused by name.

mod common;
use common::*;
use leadscrew_models::{vr, ModelKind};

/// The threshold mass of the basic drive's Painlevé instability with the breakaway coefficient,
/// from (5.18): I − r_m² tan λ ξ m = 0 with ξ = (μ̃1 − tan λ)/(1 + μ̃1 tan λ) (the assisting
/// flank, μ_s = +μ̃1), at the defaults I = 2e-6 kg m², r_m = 5 mm, 2 mm per turn, μ̃1 = 0.2.
fn basic_threshold_mass() -> f64 {
    let tl = lead_angle().tan();
    let mu = 0.2;
    let xi = (mu - tl) / (1.0 + mu * tl);
    2e-6 / (0.005f64.powi(2) * tl * xi)
}

/// A heavy carriage at rest is a consistent stuck state whatever its mass: with m = 20 kg, twice
/// the basic drive's threshold (9.33 kg), every model initialises and holds the load of 50 N
/// with the motor side at rest for 20 ms with finite outputs; the one-body drives (5.3, 5.4)
/// stay stuck (the compliant threads, supports and nut mounting of the others settle onto the
/// load first). (The breakaway trial of the flank that does
/// not carry the load at rest has a negative effective inertia there; the stick was refused as
/// "kinematic constraint instability" at fmi2ExitInitializationMode.)
#[test]
fn a_heavy_carriage_is_held_at_rest_in_every_model() {
    assert!((basic_threshold_mass() - 9.3344).abs() < 1e-3);
    for &kind in ModelKind::ALL {
        let mut set = vec![
            P::R(vr::M, 20.0),
            P::R(vr::F_LOAD, -50.0),
            P::R(vr::OMEGA_IN, 0.0),
        ];
        if kind == ModelKind::Antibacklash {
            set.push(P::R(vr::DELTA_N, 1e-2));
        }
        let rigid = matches!(kind, ModelKind::Basic | ModelKind::Antibacklash);
        let mut inst =
            instance(kind, &set, 1e-8).unwrap_or_else(|e| panic!("{kind:?}: {}", e.message()));
        run(&mut inst, 1e-3, 20, |inst| {
            assert!(!rigid || r(inst, vr::OMEGA) == 0.0, "{kind:?}: moves");
        })
        .unwrap_or_else(|e| panic!("{kind:?}: {}", e.message()));
        assert!(r(&inst, vr::N).is_finite(), "{kind:?}");
        if rigid {
            assert_eq!(i(&inst, vr::EVENTS), 0, "{kind:?}: held stuck");
        }
    }
}

/// Driven, the heavy basic drive breaks away and later meets the instability itself: the error
/// says so in the user's terms, naming the carriage's mass, what its inertia reflected through
/// the lead takes from the screw's, and the threshold mass of the design (the closed form of
/// `basic_threshold_mass`), and it points to the model that runs (LeadScrewThreadCompliance).
#[test]
fn the_instability_names_the_carriage_and_the_threshold_mass() {
    let set = [
        P::R(vr::M, 20.0),
        P::R(vr::F_LOAD, -50.0),
        P::R(vr::OMEGA_IN, 2.0),
    ];
    let mut inst = instance(ModelKind::Basic, &set, 1e-10).expect("the stuck start");
    let err = run(&mut inst, 1e-4, 100, |_| {}).expect_err("the instability");
    let msg = err.message();
    let m_star = format!("{:.4} kg", basic_threshold_mass());
    assert!(msg.contains("kinematic constraint instability"), "{msg}");
    assert!(msg.contains("The carriage (m = 20 kg)"), "{msg}");
    assert!(
        msg.contains(&format!("only with m below {m_star}")),
        "{msg}"
    );
    assert!(msg.contains("LeadScrewThreadCompliance"), "{msg}");
    assert!(i(&inst, vr::EVENTS) >= 1, "it broke away first");
}

/// θ at 10 ms of the driven drive (2 rad/s against 50 N, rtol 1e-10, steps of 0.1 ms): the basic
/// model, or ThreadCompliance with contact stiffness `k_c` and a contact damping of 5 % of
/// critical.
fn theta_10ms(kind: ModelKind, m: f64, k_c: f64) -> Result<f64, String> {
    let mut set = vec![
        P::R(vr::M, m),
        P::R(vr::F_LOAD, -50.0),
        P::R(vr::OMEGA_IN, 2.0),
    ];
    if kind == ModelKind::ThreadCompliance {
        set.push(P::R(vr::K_C, k_c));
        set.push(P::R(vr::C_C, 2.0 * 0.05 * (k_c * m).sqrt()));
    }
    let mut inst = instance(kind, &set, 1e-10).map_err(|e| e.message().to_string())?;
    run(&mut inst, 1e-4, 100, |_| {}).map_err(|e| e.message().to_string())?;
    Ok(r(&inst, vr::THETA))
}

/// The compliant-thread model is the limit that tells a genuine instability from a numerical
/// one (docs/physics.md §5.4, check 5 (b)): below the threshold mass (m = 5 kg) ThreadCompliance
/// tends to the basic drive as k_c grows (θ(10 ms) within 2e-5 rad of it at k_c = 1e11, the last
/// decade moving it by less than 5e-5 rad; measured 1.2e-5 and 2.0e-5); above it (m = 20 kg) the
/// basic drive reports the instability and ThreadCompliance does not converge: the last decade
/// of k_c still moves θ(10 ms) by more than 2e-4 rad (measured 7.5e-4), its flank force swinging
/// between the flanks as the contact stiffens.
#[test]
fn compliant_threads_tend_to_the_rigid_drive_only_below_the_threshold_mass() {
    let basic = theta_10ms(ModelKind::Basic, 5.0, 0.0).expect("light carriage");
    let t10 = theta_10ms(ModelKind::ThreadCompliance, 5.0, 1e10).expect("k_c 1e10");
    let t11 = theta_10ms(ModelKind::ThreadCompliance, 5.0, 1e11).expect("k_c 1e11");
    assert!((t11 - basic).abs() < 2e-5, "{t11} vs {basic}");
    assert!((t11 - t10).abs() < 5e-5, "{t11} vs {t10}");
    let err = theta_10ms(ModelKind::Basic, 20.0, 0.0).expect_err("heavy: the instability");
    assert!(err.contains("kinematic constraint instability"), "{err}");
    let h10 = theta_10ms(ModelKind::ThreadCompliance, 20.0, 1e10).expect("k_c 1e10");
    let h11 = theta_10ms(ModelKind::ThreadCompliance, 20.0, 1e11).expect("k_c 1e11");
    assert!((h11 - h10).abs() > 2e-4, "{h11} vs {h10}: converges");
}

/// The Painlevé region of the basic drive from rest (μ̃1 = 0.5, an aiding load of 100 N): a
/// coupling torque ramped up from zero at 0.05 rad/s holds the drive stuck with the load on
/// flank +1 (where forward slip has a negative effective inertia) until the static breakaway
/// torque τ_f = T0 + r_m ξ(μ̃1)(R − F0) of (5.18) with ξ at μ_s = +μ̃1: the first event is the
/// breakaway, at that torque to 1e-6 (docs/physics.md §5.5: the breakaway function is the
/// Cramer numerator, with no pole where the effective inertia vanishes).
#[test]
fn a_stick_in_the_painleve_region_holds_to_the_static_breakaway_torque() {
    let set = [
        P::R(vr::MU_COULOMB, 0.5),
        P::R(vr::F_LOAD, 100.0),
        P::R(vr::OMEGA_IN, 0.05),
    ];
    let mut inst = instance(ModelKind::Basic, &set, 1e-10).expect("init");
    inst.set_event_logging(true);
    let tl = lead_angle().tan();
    let xi = (0.5 - tl) / (1.0 + 0.5 * tl);
    let tau_f = 0.005 + 0.005 * xi * (100.0 - 2.0);
    let mut first = None;
    for k in 0..5000 {
        let _ = inst.do_step(k as f64 * 1e-3, 1e-3);
        if let Some(e) = inst.pop_event() {
            first = Some(e);
            break;
        }
    }
    let e = first.expect("a breakaway within 5 s");
    assert!(
        matches!(e.kind, leadscrew_kernel::EventKind::Breakaway(0, 1)),
        "{e:?}"
    );
    assert!((e.tau - tau_f).abs() < 1e-6 * tau_f, "{} vs {tau_f}", e.tau);
}

/// A preloaded antibacklash half that wedges is refused by name at initialization: its normal
/// force N2 = P / (cos λ − μ' s sin λ) (docs/physics.md §4.2) has no positive value once
/// μ' tan λ ≥ 1 at the breakaway coefficient. A screw radius of 10 µm with the default 2 mm
/// lead (tan λ = 31.8, μ' tan λ = 6.4) and a flank angle of 89.99° (μ' = μ̃1 / cos α_n ≈ 1140
/// at the default tan λ = 0.064) both wedge; the default design (μ' tan λ = 0.013) does not.
#[test]
fn a_wedging_preloaded_half_is_refused_at_initialization() {
    for set in [
        vec![P::R(vr::R_M, 1e-5)],
        vec![
            P::R(vr::I, 9.4e-4),
            P::R(vr::FLANK_ANGLE, 89.99f64.to_radians()),
        ],
    ] {
        let err = instance(ModelKind::Antibacklash, &set, 1e-8).expect_err("a wedging half");
        let msg = err.message();
        assert!(msg.contains("the preloaded nut half wedges"), "{msg}");
        assert!(msg.contains("mu' tan(lambda) < 1"), "{msg}");
    }
    let inst = instance(ModelKind::Antibacklash, &[], 1e-8).expect("the default design");
    assert!(r(&inst, vr::N2) > 0.0);
}

/// A rigid thread pair that wedges is refused at initialization as a wedge, not as a heavy
/// carriage: with r_m = 10 µm (tan λ = 31.8, μ' tan λ = 6.4 ≥ 1) turning the screw against the
/// flank whose friction points along the lead has cos λ + μ_s sin λ = cos λ (1 − μ' tan λ) < 0,
/// and no finite normal force moves the pair whatever the inertias (docs/physics.md §5.4). The
/// message names the wedge and no threshold mass (m = 5 kg is far below the 105 kg it named,
/// even with no load and the motor at rest). Compliant threads keep the contact force bounded
/// and run the same design with the power balance holding and positive dissipation.
#[test]
fn a_wedging_rigid_thread_pair_is_refused_as_a_wedge() {
    let set = [P::R(vr::R_M, 1e-5)];
    for kind in [
        ModelKind::Basic,
        ModelKind::SupportCompliance,
        ModelKind::NutCompliance,
    ] {
        for extra in [vec![], vec![P::R(vr::F_LOAD, 0.0), P::R(vr::OMEGA_IN, 0.0)]] {
            let all: Vec<P> = set.iter().copied().chain(extra).collect();
            let err = instance(kind, &all, 1e-8).expect_err("a wedging rigid pair");
            let msg = err.message();
            assert!(msg.contains("the rigid threads wedge"), "{kind:?}: {msg}");
            assert!(msg.contains("mu' tan(lambda) = 6.36"), "{kind:?}: {msg}");
            assert!(!msg.contains("only with m below"), "{kind:?}: {msg}");
        }
        // the same design with μ' tan λ just below 1 initialises
        let mu = 0.99 / (0.002 / (2.0 * std::f64::consts::PI * 1e-5));
        instance(
            kind,
            &[set[0], P::R(vr::MU_COULOMB, mu), P::R(vr::MU_STRIBECK, 0.0)],
            1e-8,
        )
        .unwrap_or_else(|e| panic!("{kind:?} mu' tan(lambda) = 0.99: {}", e.message()));
    }
    for kind in [
        ModelKind::ThreadCompliance,
        ModelKind::ThreadSupportCompliance,
    ] {
        let mut inst =
            instance(kind, &set, 1e-8).unwrap_or_else(|e| panic!("{kind:?}: {}", e.message()));
        let e0 = r(&inst, vr::E_STORED);
        run(&mut inst, 0.01, 100, |_| {}).unwrap_or_else(|e| panic!("{kind:?}: {}", e.message()));
        // W_input (drive and load) = ΔE_stored + E_dissipated, with E_dissipated ≥ 0
        let (w, e, d) = (
            r(&inst, vr::W_INPUT),
            r(&inst, vr::E_STORED),
            r(&inst, vr::E_DISSIPATED),
        );
        assert!(d > 0.0, "{kind:?}: E_dissipated {d}");
        assert!(
            (w - (e - e0) - d).abs() <= 1e-6 * w.abs(),
            "{kind:?}: W_input {w}, E_stored {e0} -> {e}, E_dissipated {d}"
        );
    }
}
