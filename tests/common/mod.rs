//! Helpers of the integration tests that drive an `Instance` in process, as a master does (the
//! closed forms are `leadscrew_testkit::oracle`'s).
#![allow(dead_code)]

use leadscrew_fmu::instance::{FmuError, Instance, Phase};
use leadscrew_models::{vr, ModelKind};
#[allow(unused_imports)] // not every test uses both
pub use leadscrew_testkit::oracle::{xi, Basic};

/// A parameter or start value to set before initialization.
#[derive(Clone, Copy, Debug)]
pub enum P {
    R(u32, f64),
    I(u32, i32),
    B(u32, bool),
}

/// An initialized instance with these settings and tolerance.
pub fn instance(kind: ModelKind, set: &[P], tol: f64) -> Result<Instance, FmuError> {
    let mut inst = Instance::new(kind);
    inst.setup_experiment(Some(tol), 0.0, None)?;
    for p in set {
        match *p {
            P::R(v, x) => inst.set_real(v, x, Phase::Instantiated)?,
            P::I(v, x) => inst.set_integer(v, x, Phase::Instantiated)?,
            P::B(v, x) => inst.set_boolean(v, x, Phase::Instantiated)?,
        }
    }
    inst.enter_initialization()?;
    inst.exit_initialization()?;
    Ok(inst)
}

/// Steps `n` communication steps of `h`, calling `each` after every step.
pub fn run(
    inst: &mut Instance,
    h: f64,
    n: usize,
    mut each: impl FnMut(&Instance),
) -> Result<(), FmuError> {
    let t0 = inst.time();
    for i in 0..n {
        let t = t0 + i as f64 * h;
        inst.do_step(t, h)?;
        each(inst);
    }
    Ok(())
}

/// Reads a Real output.
pub fn r(inst: &Instance, v: u32) -> f64 {
    inst.get_real(v).expect("known real")
}

/// Reads an Integer output.
pub fn i(inst: &Instance, v: u32) -> i32 {
    inst.get_integer(v).expect("known integer")
}

/// The default lead angle of the table (2 mm per turn on r_m = 5 mm).
pub fn lead_angle() -> f64 {
    Basic::defaults().lambda
}

/// The Tustin law (5.1) with the defaults of the table (docs/physics.md §2.1).
pub fn mu_default(v_s: f64) -> f64 {
    Basic::defaults().tustin.mu(v_s)
}

/// Stored energy computed from the outputs, independently of the FMU's E_stored:
/// kinetic + coupling spring (rigid models; compliant and 3-coordinate terms are added by the
/// caller).
pub fn energy_basic(inst: &Instance, inertia: f64, mass: f64, k: f64, theta_i: f64) -> f64 {
    let w = r(inst, vr::OMEGA);
    let v = r(inst, vr::V);
    let th = r(inst, vr::THETA);
    0.5 * inertia * w * w + 0.5 * mass * v * v + 0.5 * k * (theta_i - th).powi(2)
}

/// The self-locking experiment of check 4 (docs/physics.md §9) on the basic model: the motor
/// side free (k = c = 0), no support or bearing friction, a constant thread coefficient
/// `mu_coulomb` and an assisting load of 50 N, with `extra` settings after those; 20 ms in
/// steps of 1 ms. Returns the instance after the run and `self_locking` as it read before it.
pub fn self_locking_run(mu_coulomb: f64, extra: &[P]) -> (Instance, bool) {
    let mut set = vec![
        P::R(vr::K, 0.0),
        P::R(vr::C, 0.0),
        P::R(vr::C_X, 0.0),
        P::R(vr::T0, 0.0),
        P::R(vr::F0, 0.0),
        P::R(vr::MU_STRIBECK, 0.0),
        P::R(vr::MU_VISCOUS, 0.0),
        P::R(vr::MU_COULOMB, mu_coulomb),
        P::R(vr::F_LOAD, 50.0),
    ];
    set.extend_from_slice(extra);
    let mut inst = instance(ModelKind::Basic, &set, 1e-10).expect("init");
    let locks = inst.get_boolean(vr::SELF_LOCKING).expect("boolean");
    run(&mut inst, 1e-3, 20, |_| {}).expect("steps");
    (inst, locks)
}

/// After [`self_locking_run`] that back-drives: θ̇ = θ̈ t with the acceleration of (5.18) for
/// k = c = c_x = T0 = F0 = 0, (I − r_m² tan λ ξ m) θ̈ = −r_m ξ R with ξ = ξ(μ_s) at the default
/// I, m, r_m and R = 50 N, to 1e-8; the threads slip forward (mode 1).
pub fn assert_back_drives_as_5_18(inst: &Instance, mu_s: f64) {
    let tl = lead_angle().tan();
    let w = r(inst, vr::OMEGA);
    assert_eq!(i(inst, vr::MODE), 1, "the threads slip forward");
    let x = xi(mu_s, tl);
    let acc = -0.005 * x * 50.0 / (2e-6 - 0.005f64.powi(2) * tl * x * 5.0);
    let t = inst.time();
    assert!(
        ((w - acc * t) / (acc * t)).abs() < 1e-8,
        "omega {w} vs {}",
        acc * t
    );
}

#[allow(unused_imports)]
pub use leadscrew_models::table::{configuration, drive};
