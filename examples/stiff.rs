use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_models::{vr, ModelKind};
fn main() {
    for kc in [1e8, 1e9, 1e10] {
        let mut inst = Instance::new(ModelKind::ThreadCompliance);
        inst.setup_experiment(None, 0.0, None).unwrap();
        inst.set_real(vr::OMEGA_IN, 2.0, Phase::Instantiated)
            .unwrap();
        inst.set_real(vr::F_LOAD, -50.0, Phase::Instantiated)
            .unwrap();
        inst.set_real(vr::K_C, kc, Phase::Instantiated).unwrap();
        inst.enter_initialization().unwrap();
        inst.exit_initialization().unwrap();
        let t0 = std::time::Instant::now();
        let mut res = Ok(leadscrew_fmu::instance::Report::Ok);
        for i in 0..50 {
            res = inst.do_step(i as f64 * 1e-3, 1e-3);
            if res.is_err() {
                break;
            }
        }
        let s = inst.simulation().unwrap().stats();
        println!(
            "k_c {kc:e}: {:?} t={} events={} rhs={} steps={} rejected={} wall={:?}",
            res.err(),
            inst.time(),
            inst.get_integer(vr::EVENTS).unwrap(),
            s.rhs,
            s.steps,
            s.rejected,
            t0.elapsed()
        );
    }
}
