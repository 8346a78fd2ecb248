//! The profiling harness behind the callgrind numbers in the commit messages: one model, one
//! scenario, through the Rust API (no FMI layer), printing θ at the end, the integrator's
//! counters and the wall time.
//!
//! ```text
//! cargo build --release --example profile
//! # model index (ModelKind::ALL order), omega_in rad/s, end time s, communication step s, rtol,
//! # and optionally theta(0), omega(0), theta_in(0)
//! target/release/examples/profile 0 2 1 1 1e-10
//! valgrind --tool=callgrind target/release/examples/profile 0 2 1 1 1e-10
//! target/release/examples/profile 0 50 10 0.001 1e-10 -0.0005840022371942376 50   # steady sliding
//! ```
//!
//! F_load is −50 N; the antibacklash nut runs with delta_n = 1e-2 m (as in the benchmark).

use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_models::{vr, ModelKind};

fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap_or(f64::NAN))
        .collect();
    if a.len() < 5 || a.iter().any(|x| x.is_nan()) {
        eprintln!("usage: profile MODEL_INDEX OMEGA_IN T_END H RTOL [THETA0 OMEGA0 [THETA_IN0]]");
        std::process::exit(2);
    }
    let Some(&kind) = ModelKind::ALL.get(a[0] as usize) else {
        eprintln!("model index {} out of range", a[0]);
        std::process::exit(2);
    };
    let (omega, t_end, h, rtol) = (a[1], a[2], a[3], a[4]);
    let mut inst = Instance::new(kind);
    let mut run = || -> Result<(), leadscrew_fmu::instance::FmuError> {
        inst.setup_experiment(Some(rtol), 0.0, None)?;
        inst.set_real(vr::OMEGA_IN, omega, Phase::Instantiated)?;
        inst.set_real(vr::F_LOAD, -50.0, Phase::Instantiated)?;
        if kind == ModelKind::Antibacklash {
            inst.set_real(vr::DELTA_N, 1e-2, Phase::Instantiated)?;
        }
        inst.enter_initialization()?;
        if a.len() > 7 {
            inst.set_real(vr::THETA_IN, a[7], Phase::Initialization)?;
        }
        if a.len() > 6 {
            inst.set_real(vr::THETA, a[5], Phase::Initialization)?;
            inst.set_real(vr::OMEGA, a[6], Phase::Initialization)?;
        }
        inst.exit_initialization()?;
        let t0 = std::time::Instant::now();
        let n = (t_end / h).round() as usize;
        let mut t = 0.0;
        for _ in 0..n {
            inst.do_step(t, h)?;
            t += h;
        }
        let wall = t0.elapsed();
        let s = inst.simulation().map(|s| s.stats()).unwrap_or_default();
        println!(
            "{kind:?} theta={:.15e} events={} rhs={} steps={} rejected={} event_evals={} wall={wall:?}",
            inst.get_real(vr::THETA)?,
            inst.get_integer(vr::EVENTS)?,
            s.rhs,
            s.steps,
            s.rejected,
            s.event_evals
        );
        Ok(())
    };
    if let Err(e) = run() {
        eprintln!("{e:?}");
        std::process::exit(1);
    }
}
