use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_models::{vr, ModelKind};

fn main() {
    for kind in ModelKind::ALL {
        let mut inst = Instance::new(*kind);
        inst.setup_experiment(Some(1e-8), 0.0, None).unwrap();
        inst.set_real(vr::OMEGA_IN, 2.0, Phase::Instantiated)
            .unwrap();
        inst.set_real(vr::F_LOAD, -50.0, Phase::Instantiated)
            .unwrap();
        inst.enter_initialization().unwrap();
        if let Err(e) = inst.exit_initialization() {
            println!("{kind:?}: init error {e:?}");
            continue;
        }
        let t0 = std::time::Instant::now();
        let mut t = 0.0;
        let h = 1e-3;
        let mut stuck = 0;
        let mut err = None;
        for i in 0..50 {
            if let Err(e) = inst.do_step(t, h) {
                err = Some(e);
                break;
            }
            t = (i + 1) as f64 * h;
            if inst.get_integer(vr::MODE).unwrap() == 0 {
                stuck += 1;
            }
        }
        let s = inst.simulation().unwrap().stats();
        println!("{kind:?}: t={} err={err:?} events={} stuck_samples={stuck} tau={:.5} omega={:.4} N={:.3} W={:.6e} E={:.6e} D={:.6e} rhs={} steps={} rej={} wall={:?}",
            inst.time(), inst.get_integer(vr::EVENTS).unwrap(), inst.get_real(vr::TAU_COUPLING).unwrap(), inst.get_real(vr::OMEGA).unwrap(), inst.get_real(vr::N).unwrap(),
            inst.get_real(vr::W_INPUT).unwrap(), inst.get_real(vr::E_STORED).unwrap(), inst.get_real(vr::E_DISSIPATED).unwrap(), s.rhs, s.steps, s.rejected, t0.elapsed());
    }
}
