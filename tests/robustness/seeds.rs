//! The committed fuzz seeds (`tests/fuzz/seeds/`): valid serialized FMU states of every model
//! (fresh, initialized, after some steps, and after some steps in torque drive) and call-sequence
//! programs. The test
//! `fuzz_seeds_are_valid` checks them; `LEADSCREW_WRITE_SEEDS=1 cargo test --test robustness
//! fuzz_seeds` rewrites the state seeds (after a change of the serialization format).

use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_models::table::drive;
use leadscrew_models::{vr, ModelKind};
pub use leadscrew_testkit::paths::fuzz_seed_dir as dir;

/// The state seeds: (file name, bytes).
pub fn states() -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for &kind in ModelKind::ALL {
        let id = kind.def().identifier;
        let mut inst = Instance::new(kind);
        out.push((format!("{id}-fresh.bin"), inst.to_bytes()));
        inst.setup_experiment(Some(1e-6), 0.0, Some(100.0))
            .expect("setup");
        inst.set_real(vr::OMEGA_IN, 2.0, Phase::Instantiated)
            .expect("omega_in");
        inst.set_real(vr::F_LOAD, -50.0, Phase::Instantiated)
            .expect("F_load");
        inst.enter_initialization().expect("enter");
        if inst.exit_initialization().is_err() {
            continue;
        }
        out.push((format!("{id}-initialized.bin"), inst.to_bytes()));
        let h = 1e-3;
        for k in 0..50 {
            if inst.do_step(k as f64 * h, h).is_err() {
                break;
            }
        }
        out.push((format!("{id}-stepped.bin"), inst.to_bytes()));
        // the torque drive: the rotor's two states and the input derivative of tau_motor
        let mut inst = Instance::new(kind);
        inst.setup_experiment(Some(1e-6), 0.0, Some(100.0))
            .expect("setup");
        for (v, x) in [
            (vr::OMEGA_IN, 2.0),
            (vr::F_LOAD, -50.0),
            (vr::TAU_MOTOR, 0.12),
        ] {
            inst.set_real(v, x, Phase::Instantiated).expect("set");
        }
        inst.set_integer(vr::DRIVE, drive::TORQUE, Phase::Instantiated)
            .expect("drive");
        inst.enter_initialization().expect("enter");
        if inst.exit_initialization().is_err() {
            continue;
        }
        let h = 1e-3;
        for k in 0..50 {
            if inst.do_step(k as f64 * h, h).is_err() {
                break;
            }
        }
        inst.set_input_derivative(vr::TAU_MOTOR, 1, 0.5)
            .expect("derivative");
        out.push((format!("{id}-torque-stepped.bin"), inst.to_bytes()));
    }
    out
}
