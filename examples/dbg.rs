use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_fmu::model::{vr, ModelKind};
fn main() {
    for kind in ModelKind::ALL {
        for th in [0.5, 10.0, -10.0] {
            let mut inst = Instance::new(*kind);
            inst.setup_experiment(None, 0.0, None).unwrap();
            inst.set_real(vr::THETA_IN, th, Phase::Instantiated)
                .unwrap();
            inst.set_integer(vr::DRIVE, 1, Phase::Instantiated).unwrap();
            inst.enter_initialization().unwrap();
            let r = inst.exit_initialization();
            let r2 = if r.is_ok() {
                inst.do_step(0.0, 1e-3).err()
            } else {
                None
            };
            println!("{kind:?} th={th}: {:?} {:?}", r.err(), r2);
        }
    }
}
