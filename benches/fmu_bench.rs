//! The FMU benchmark: every model driven through the FMI 2.0 Co-Simulation C ABI, as a master
//! drives it, with wall-clock timings, the integrator's counters and the heap
//! allocations inside `fmi2DoStep`; and the scipy peer of the basic model's stick-slip.
//!
//! ```text
//! cargo bench --bench fmu_bench                          # everything (about 15 minutes on 2 cores)
//! cargo bench --bench fmu_bench -- --no-scipy --reps 3   # without the Python peer
//! cargo bench --bench fmu_bench -- --only sweep --threads 2
//! venv/bin/python benches/scipy_peer.py --rtol 1e-10     # the peer alone
//! ```
//!
//! The scipy section compares the basic stick-slip with the peer at the same rtol, then runs the
//! FMU from loose to tight tolerances until its error at 10 s is no larger than the peer's and
//! quotes the time ratio at equal or better accuracy. Errors are against the FMU at rtol 1e-11,
//! cross-checked against scipy at 1e-13 (the reference uncertainty printed).
//!
//! What it loads: the library built with the cargo feature `bench-counters` (exported counters
//! and a counting global allocator), `cargo build --profile fmu-bench --lib --features
//! bench-counters --target-dir target/bench` (the shipped library's optimisation, with its
//! symbols), which the benchmark runs first (skip with `--no-build`; its own target folder, so
//! that the other feature set does not rebuild the FMU crate of `target/`).
//! The models, their GUIDs and value references are the variable table's
//! (`leadscrew_models::table`). `--packaged` loads instead the shared library inside the
//! packaged `target/fmu/LeadScrewBasic.fmu` (unzipped to a temporary folder; the benchmark runs
//! the packaging step, `cargo run --release -p packaging`, when it is missing): the shipped
//! binary, timed without counters; `--lib PATH` loads the shared library at PATH (e.g. a build
//! of another commit).
//!
//! Options: `--reps N` (repetitions per timing, median quoted; default 5), `--rtol X` (default
//! 1e-10), `--threads N` (threads of the sweep besides the 1-thread run; default 2),
//! `--sweep-reps N` (runs per sweep configuration, default 1), `--only NAME[,NAME]` (steady,
//! startup, stickslip, bigstep, stiff, sweep, scipy), `--models NAME[,NAME]` (e.g. `Basic`: only
//! these models' rows), `--no-scipy`, `--no-build`, `--packaged`, `--lib PATH`, `--python PATH`
//! (default `venv/bin/python`).
//!
//! Scenarios (drive = speed, θ_i integrates omega_in; from rest and in 1 ms communication steps unless
//! said otherwise):
//! - steady sliding: every model, omega_in = 50 rad/s, F_load = −50 N, 10 s, started sliding
//!   (omega = 50 rad/s, the coupling wound to the closed-form steady torque, the nut moving
//!   with the screw) and run 3 s untimed first (`STEADY_SETTLE`), so that the 10 s timed and
//!   counted are sliding in steady state;
//! - start-up (`--only startup`, not in the default set): the same from rest, a velocity step
//!   of 50 rad/s that rings the coupling through velocity reversals and flank changes;
//! - stick-slip: every model, omega_in = 2 rad/s, F_load = −50 N, 10 s;
//! - one big step: basic, stick-slip, 10 s in one `fmi2DoStep`;
//! - stiff threads: thread compliance with k_c = 1e10 N/m, omega_in = 2 rad/s, F_load = −50 N, 1 s;
//! - sweep: basic, 1000 instances, each 1 s of stick-slip at its own k (50 … 150 N m/rad), on 1
//!   thread and on `--threads` threads, and 250 / 500 / 1000 instances on 1 thread (linearity).
//!
//! The antibacklash model runs with delta_n = 1e-2 m (P = 1000 N, the default, stated here): with
//! a preload of 100 N the main nut half lifts off at the first stick-slip breakaway against
//! F_load = −50 N (reported by the FMU as fmi2Error "antibacklash contact lost", which is the
//! physics).

use std::ffi::c_int;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use leadscrew_models::table::MODELS;
use leadscrew_models::values::Values;
use leadscrew_models::vr::{DELTA_N, F_LOAD, K, K_C, K_N, OMEGA, OMEGA_IN, THETA, V, X};
use leadscrew_models::ModelKind;
// The C ABI, the loaded library (`Api`, with the counters of the feature build), the capturing
// logger and the closed forms: shared with the tests.
use leadscrew_testkit::ffi::{Api, Inst, Vr, OK};
use leadscrew_testkit::oracle::{nut_is_a_state, Basic};
use leadscrew_testkit::paths::{target_dir, workspace_root};

#[path = "floor/dopri5_basic.rs"]
mod floor;

/// Tolerance of the reference run of the accuracy comparison (see its use).
const REF_RTOL: f64 = 1e-11;

// ------------------------------------------------------------------------------ the models

/// The antibacklash nut's delta_n in every run (see the module doc): P = k_n delta_n = 1000 N.
const ANTIBACKLASH_DELTA_N: f64 = 1e-2;

/// The coupling torque of steady sliding of `kind` at input speed `omega` > 0 against the load
/// `load`, with the default parameters: closed-form check 1 of docs/physics.md §9 on the flank of
/// the consistent N; for the antibacklash nut (5.4) with its preload torque r_m (ξ1 + ξ2) P.
fn steady_torque(kind: ModelKind, omega: f64, load: f64) -> f64 {
    let b = Basic::defaults();
    if kind == ModelKind::Antibacklash {
        let k_n = Values::start(kind).real[K_N as usize];
        let (without, preload) =
            b.antibacklash_steady_torque(omega, load, k_n * ANTIBACKLASH_DELTA_N);
        return without + preload;
    }
    b.steady_torque(omega, load)
}

/// Start values of steady sliding at input speed `omega` against `load`: the screw turning at
/// `omega` with the coupling wound to the steady torque (θ(0) = −τ/k, θ_i(0) = 0) and the nut
/// moving with it (x = r_m tan λ θ, v = r_m tan λ ω where they are states), everything else at
/// rest: the drive settles into sliding within a few coupling periods.
fn sliding_start(kind: ModelKind, omega: f64, load: f64) -> Vec<(Vr, f64)> {
    let b = Basic::defaults();
    let theta = -steady_torque(kind, omega, load) / b.k;
    let mut v = vec![(THETA, theta), (OMEGA, omega)];
    if nut_is_a_state(kind) {
        let lead = b.lead();
        v.push((X, lead * theta));
        v.push((V, lead * omega));
    }
    v
}

/// Parameters every run of `kind` gets besides the scenario's (see the module doc).
fn model_parameters(kind: ModelKind) -> Vec<(Vr, f64)> {
    if kind == ModelKind::Antibacklash {
        vec![(DELTA_N, ANTIBACKLASH_DELTA_N)]
    } else {
        Vec::new()
    }
}

// ------------------------------------------------------------------------------- one instance

/// One FMU instance through the C ABI, and its time.
struct Fmu {
    inst: Inst,
    t: f64,
}

/// The counters of one instance (zero without the feature build).
#[derive(Clone, Copy, Debug, Default)]
struct Counters {
    rhs: u64,
    steps: u64,
    rejected: u64,
    event_evals: u64,
    events: u64,
}

impl Counters {
    /// The counts since `earlier` (of the same instance).
    fn since(self, earlier: Counters) -> Counters {
        Counters {
            rhs: self.rhs - earlier.rhs,
            steps: self.steps - earlier.steps,
            rejected: self.rejected - earlier.rejected,
            event_evals: self.event_evals - earlier.event_evals,
            events: self.events - earlier.events,
        }
    }
}

/// doSteps of 1 ms that the steady-sliding scenario runs, untimed and uncounted, before its
/// timed 10 s: the start values (the closed-form steady torque, every deflection zero) ring the
/// compliant models' slowest modes (5.7: 3 030 rad/s, damped at 7.8 /s), which take about
/// 3 s to settle to round-off. The timed part is then sliding in steady state.
const STEADY_SETTLE: usize = 3000;

impl Fmu {
    /// Instantiates `kind`, sets the parameters and inputs, initializes at t = 0 with `rtol`.
    /// `event_log`: only the category logEvents is enabled (for the accuracy runs).
    fn new(
        api: &'static Api,
        kind: ModelKind,
        reals: &[(Vr, f64)],
        rtol: f64,
        event_log: bool,
    ) -> Result<Fmu, String> {
        let inst = Inst::try_instantiate(api, kind, "bench", false, Some(c"file:///tmp"))?;
        let c = inst.c;
        let f = Fmu { inst, t: 0.0 };
        if event_log {
            let cats = [c"logEvents".as_ptr()];
            // SAFETY: live instance, one category string.
            f.check("fmi2SetDebugLogging", unsafe {
                (api.set_debug_logging)(c, 1, 1, cats.as_ptr())
            })?;
        }
        // SAFETY: live instance.
        f.check("fmi2SetupExperiment", unsafe {
            (api.setup_experiment)(c, 1, rtol, 0.0, 0, 0.0)
        })?;
        for &(vr, v) in reals {
            // SAFETY: live instance, arrays of one element.
            f.check("fmi2SetReal", unsafe { (api.set_real)(c, &vr, 1, &v) })?;
        }
        // SAFETY: live instance.
        f.check("fmi2EnterInitializationMode", unsafe {
            (api.enter_initialization_mode)(c)
        })?;
        // SAFETY: live instance.
        f.check("fmi2ExitInitializationMode", unsafe {
            (api.exit_initialization_mode)(c)
        })?;
        Ok(f)
    }

    fn check(&self, what: &str, status: c_int) -> Result<(), String> {
        if status == OK {
            Ok(())
        } else {
            Err(format!(
                "{what}: status {status}: {}",
                self.inst.capture.text()
            ))
        }
    }

    /// `n` steps of `h` from the current time; stops at the first status that is not OK.
    #[inline(never)]
    fn steps(&mut self, n: usize, h: f64) -> Result<(), String> {
        let t0 = self.t;
        let do_step = self.inst.api.do_step;
        let c = self.inst.c;
        for i in 0..n {
            let t = t0 + i as f64 * h;
            // SAFETY: live instance.
            let s = unsafe { do_step(c, t, h, 1) };
            if s != OK {
                return Err(format!(
                    "fmi2DoStep at t = {t}: status {s}: {}",
                    self.inst.capture.text()
                ));
            }
        }
        self.t = t0 + n as f64 * h;
        Ok(())
    }

    fn real(&self, vr: Vr) -> f64 {
        let mut v = f64::NAN;
        // SAFETY: live instance, arrays of one element.
        unsafe { (self.inst.api.get_real)(self.inst.c, &vr, 1, &mut v) };
        v
    }

    fn counters(&self) -> Counters {
        let Some(f) = self.inst.api.counters else {
            return Counters::default();
        };
        let mut out = [0u64; 6];
        // SAFETY: live instance; `out` has 6 elements.
        let n = unsafe { f(self.inst.c, out.as_mut_ptr(), out.len()) };
        if n < 5 {
            return Counters::default();
        }
        Counters {
            rhs: out[0],
            steps: out[1],
            rejected: out[2],
            event_evals: out[3],
            events: out[4],
        }
    }

    /// The times of the events logged (logEvents: "event N at t = T s: ...").
    fn event_times(&self) -> Vec<f64> {
        let msgs = self.inst.capture.messages();
        msgs.iter()
            .filter_map(|m| {
                let rest = m.strip_prefix("event ")?;
                let at = rest.find(" at t = ")?;
                let tail = &rest[at + 8..];
                let end = tail.find(' ')?;
                tail[..end].parse().ok()
            })
            .collect()
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: live instance (`Inst` frees it afterwards).
        unsafe { (self.inst.api.terminate)(self.inst.c) };
    }
}

// ----------------------------------------------------------------------------------- scenarios

/// A run: model, inputs and parameters, communication step, number of steps.
#[derive(Clone)]
struct Run {
    scenario: &'static str,
    model: ModelKind,
    reals: Vec<(Vr, f64)>,
    h: f64,
    n: usize,
    /// doSteps of size h before the timed ones, untimed and not counted (0: none)
    settle: usize,
}

/// What one scenario measured.
struct Measured {
    run: Run,
    walls: Vec<f64>,
    /// wall times of the last tenth of the steps (runs of 10 steps or more)
    tails: Vec<f64>,
    counters: Counters,
    /// heap allocations inside the timed `fmi2DoStep` calls of one repetition
    allocs_step: u64,
    /// heap allocations of instantiation and initialization
    allocs_init: u64,
    error: Option<String>,
    /// the run was cut short after this many steps (`RUN_CAP`)
    cut: Option<usize>,
}

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn measure(api: &'static Api, run: &Run, rtol: f64, reps: usize) -> Measured {
    let mut m = Measured {
        run: run.clone(),
        walls: Vec::new(),
        tails: Vec::new(),
        counters: Counters::default(),
        allocs_step: 0,
        allocs_init: 0,
        error: None,
        cut: None,
    };
    let mut reals = model_parameters(run.model);
    reals.extend_from_slice(&run.reals);
    for rep in 0..reps {
        let a0 = api.allocations();
        let mut fmu = match Fmu::new(api, run.model, &reals, rtol, false) {
            Ok(f) => f,
            Err(e) => {
                m.error = Some(e);
                return m;
            }
        };
        let a1 = api.allocations();
        // the untimed, uncounted lead-in (its allocations count with the timed steps')
        if let Err(e) = fmu.steps(run.settle, run.h) {
            m.error = Some(format!("settling: {e}"));
            return m;
        }
        let c0 = fmu.counters();
        // in chunks of a hundredth, so that a pathologically slow case can be cut short
        let chunk = (run.n / 100).max(1);
        let tail = if run.n >= 10 { run.n / 10 } else { 0 };
        let t0 = Instant::now();
        let mut t1 = t0;
        let mut done = 0;
        let mut r = Ok(());
        while done < run.n && r.is_ok() {
            if done == run.n - tail {
                t1 = Instant::now();
            }
            let k = chunk.min(run.n - done).min(if done < run.n - tail {
                run.n - tail - done
            } else {
                run.n
            });
            r = fmu.steps(k, run.h);
            done += k;
            if t0.elapsed().as_secs_f64() > RUN_CAP && done < run.n {
                break;
            }
        }
        let t2 = Instant::now();
        let wall = (t2 - t0).as_secs_f64();
        if done < run.n && r.is_ok() {
            m.cut = Some(done);
        }
        let a2 = api.allocations();
        if let Err(e) = r {
            m.error = Some(e);
            m.counters = fmu.counters().since(c0);
            return m;
        }
        m.walls.push(wall);
        if tail > 0 && m.cut.is_none() {
            m.tails.push((t2 - t1).as_secs_f64());
        }
        if rep == 0 {
            m.counters = fmu.counters().since(c0);
            m.allocs_init = a1 - a0;
            m.allocs_step = a2 - a1;
        } else {
            m.allocs_step = m.allocs_step.max(a2 - a1);
        }
        if m.cut.is_some() || m.walls.iter().sum::<f64>() > TIME_BUDGET {
            break; // enough of a slow case: quote what was measured
        }
    }
    m
}

/// Repetitions of one scenario stop once their wall times add up to this many seconds.
const TIME_BUDGET: f64 = 30.0;
/// A run is cut short after this many seconds (its rates are those of the part simulated).
const RUN_CAP: f64 = 60.0;

fn print_header(rtol: f64) {
    println!();
    println!("rtol {rtol:e}; wall times are medians of the repetitions (reps column); µs per doStep = wall / number of fmi2DoStep calls, also over the last tenth of the run alone; counters of one run");
    println!(
        "| scenario | model | steps × h | reps | ms per sim s | µs per doStep | µs per doStep, last tenth | RHS | RHS per sim s | int. steps | rejected | event evals | events | allocs in doStep (init) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
}

fn print_row(m: &Measured, counters: bool) {
    let n = m.cut.unwrap_or(m.run.n);
    let sim = n as f64 * m.run.h;
    let w = median(&m.walls);
    let c = &m.counters;
    let cnt = |x: u64| {
        if counters {
            x.to_string()
        } else {
            "-".into()
        }
    };
    let name = m.run.model.def().identifier.trim_start_matches("LeadScrew");
    let head = format!(
        "| {} | {name} | {}{} × {} s | {} |",
        m.run.scenario,
        m.run.n,
        m.cut
            .map_or(String::new(), |c| format!(" (cut at {c}, {RUN_CAP} s)")),
        m.run.h,
        m.walls.len()
    );
    match &m.error {
        Some(e) => println!(
            "{head} error: {e} | | | {} | | {} | {} | {} | {} | |",
            cnt(c.rhs),
            cnt(c.steps),
            cnt(c.rejected),
            cnt(c.event_evals),
            cnt(c.events)
        ),
        None => println!(
            "{head} {:.3} | {:.3} | {} | {} | {} | {} | {} | {} | {} | {} ({}) |",
            1e3 * w / sim,
            1e6 * w / n as f64,
            if m.tails.is_empty() {
                "-".into()
            } else {
                format!("{:.3}", 1e6 * median(&m.tails) / (m.run.n / 10) as f64)
            },
            cnt(c.rhs),
            if counters {
                format!("{:.0}", c.rhs as f64 / sim)
            } else {
                "-".into()
            },
            cnt(c.steps),
            cnt(c.rejected),
            cnt(c.event_evals),
            cnt(c.events),
            cnt(m.allocs_step),
            cnt(m.allocs_init),
        ),
    }
}

// ------------------------------------------------------------------------------------- sweep

/// Runs `count` instances of the sweep (instance i at its own k) on `threads` threads; returns
/// the wall time, the doStep time summed over instances, the heap allocations inside doStep
/// and the RHS evaluations.
fn sweep(
    api: &'static Api,
    kind: ModelKind,
    count: usize,
    threads: usize,
    rtol: f64,
) -> Result<(f64, f64, u64, u64), String> {
    let t0 = Instant::now();
    let chunks: Vec<Vec<usize>> = (0..threads)
        .map(|t| (0..count).filter(|i| i % threads == t).collect())
        .collect();
    let results: Vec<Result<(f64, u64, u64), String>> = std::thread::scope(|s| {
        let handles: Vec<_> = chunks
            .iter()
            .map(|idx| {
                s.spawn(move || -> Result<(f64, u64, u64), String> {
                    let mut step_time = 0.0;
                    let mut allocs = 0;
                    let mut rhs = 0;
                    for &i in idx {
                        let k = 50.0 + 100.0 * i as f64 / (count.max(2) - 1) as f64;
                        let reals = [(K, k), (OMEGA_IN, 2.0), (F_LOAD, -50.0)];
                        let mut fmu = Fmu::new(api, kind, &reals, rtol, false)?;
                        let a = api.allocations();
                        let ts = Instant::now();
                        fmu.steps(1000, 1e-3)?;
                        step_time += ts.elapsed().as_secs_f64();
                        allocs += api.allocations() - a;
                        rhs += fmu.counters().rhs;
                    }
                    Ok((step_time, allocs, rhs))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err("thread panicked".into())))
            .collect()
    });
    let wall = t0.elapsed().as_secs_f64();
    let mut step_time = 0.0;
    let mut allocs = 0;
    let mut rhs = 0;
    for r in results {
        let (s, a, n) = r?;
        step_time += s;
        allocs += a;
        rhs += n;
    }
    Ok((wall, step_time, allocs, rhs))
}

// ----------------------------------------------------------------------------- accuracy, scipy

/// θ(t_end), ω(t_end) and the event times of one run of the basic stick-slip (10 s); with
/// `h` = 10 s it is the one big step, else the 1 ms steps, with θ recorded after each.
struct Trajectory {
    theta: f64,
    omega: f64,
    events: Vec<f64>,
    grid: Vec<f64>,
}

fn trajectory(
    api: &'static Api,
    kind: ModelKind,
    rtol: f64,
    h: f64,
    t_end: f64,
) -> Result<Trajectory, String> {
    let reals = [(OMEGA_IN, 2.0), (F_LOAD, -50.0)];
    let mut fmu = Fmu::new(api, kind, &reals, rtol, true)?;
    let n = (t_end / h).round() as usize;
    let mut grid = Vec::new();
    for _ in 0..n {
        fmu.steps(1, h)?;
        grid.push(fmu.real(THETA));
    }
    Ok(Trajectory {
        theta: fmu.real(THETA),
        omega: fmu.real(OMEGA),
        events: fmu.event_times(),
        grid,
    })
}

/// Largest difference of two event-time lists (the count difference if they differ in length).
fn event_error(a: &[f64], b: &[f64]) -> String {
    if a.len() != b.len() {
        return format!("{} vs {} events", a.len(), b.len());
    }
    let e = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f64, f64::max);
    format!("{e:.2e} s")
}

fn grid_error(a: &[f64], b: &[f64]) -> String {
    if a.len() != b.len() || a.is_empty() {
        return format!("n/a ({} vs {} points)", a.len(), b.len());
    }
    let e = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f64, f64::max);
    format!("{e:.2e} rad")
}

/// What the scipy peer printed (`--json`), the fields used here.
struct Peer {
    wall: f64,
    nfev: u64,
    traj: Trajectory,
}

fn run_peer(python: &Path, script: &Path, rtol: f64, reps: usize) -> Result<Peer, String> {
    let out = Command::new(python)
        .arg(script)
        .args(["--json", "--rtol", &format!("{rtol:e}"), "--reps"])
        .arg(reps.to_string())
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    if !out.status.success() {
        return Err(format!(
            "scipy peer failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let json: serde_json::Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("scipy peer output is not JSON: {e}"))?;
    let get = |k: &str| {
        json[k]
            .as_f64()
            .ok_or_else(|| format!("peer output lacks the number {k}"))
    };
    let array = |k: &str| -> Result<Vec<f64>, String> {
        json[k]
            .as_array()
            .and_then(|v| v.iter().map(serde_json::Value::as_f64).collect())
            .ok_or_else(|| format!("peer output lacks the array of numbers {k}"))
    };
    Ok(Peer {
        wall: get("wall_median")?,
        nfev: get("nfev")? as u64,
        traj: Trajectory {
            theta: get("theta_end")?,
            omega: get("omega_end")?,
            events: array("event_times")?,
            grid: array("grid_theta")?,
        },
    })
}

// ------------------------------------------------------------------------------ build, paths

fn cargo(args: &[&str]) -> Result<(), String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(&cargo)
        .args(args)
        .current_dir(workspace_root())
        .status()
        .map_err(|e| format!("cargo: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("cargo {} failed", args.join(" ")))
    }
}

fn read_zip_entry(fmu: &Path, name: &str) -> Result<Vec<u8>, String> {
    let f = std::fs::File::open(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut z = zip::ZipArchive::new(f).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut e = z
        .by_name(name)
        .map_err(|e| format!("{}: {name}: {e}", fmu.display()))?;
    let mut v = Vec::new();
    e.read_to_end(&mut v).map_err(|e| e.to_string())?;
    Ok(v)
}

// ------------------------------------------------------------------------------------- main

struct Opts {
    reps: usize,
    rtol: f64,
    threads: usize,
    only: Option<Vec<String>>,
    scipy: bool,
    build: bool,
    packaged: bool,
    lib: Option<PathBuf>,
    python: PathBuf,
    sweep_reps: usize,
    models: Option<Vec<String>>,
}

fn parse() -> Result<Opts, String> {
    let mut o = Opts {
        reps: 5,
        rtol: 1e-10,
        threads: 2,
        only: None,
        scipy: true,
        build: true,
        packaged: false,
        lib: None,
        sweep_reps: 1,
        models: None,
        python: workspace_root().join("venv/bin/python"),
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut val = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--bench" => {} // passed by `cargo bench`
            "--reps" => o.reps = val("--reps")?.parse().map_err(|e| format!("--reps: {e}"))?,
            "--rtol" => o.rtol = val("--rtol")?.parse().map_err(|e| format!("--rtol: {e}"))?,
            "--threads" => {
                o.threads = val("--threads")?
                    .parse()
                    .map_err(|e| format!("--threads: {e}"))?
            }
            "--only" => o.only = Some(val("--only")?.split(',').map(String::from).collect()),
            "--python" => o.python = PathBuf::from(val("--python")?),
            "--lib" => o.lib = Some(PathBuf::from(val("--lib")?)),
            "--sweep-reps" => {
                o.sweep_reps = val("--sweep-reps")?
                    .parse()
                    .map_err(|e| format!("--sweep-reps: {e}"))?
            }
            "--models" => o.models = Some(val("--models")?.split(',').map(String::from).collect()),
            "--no-scipy" => o.scipy = false,
            "--no-build" => o.build = false,
            "--packaged" => o.packaged = true,
            "-h" | "--help" => {
                return Err("see the doc comment of benches/fmu_bench.rs for the options".into())
            }
            other => return Err(format!("unknown option {other}")),
        }
    }
    o.reps = o.reps.max(1);
    o.threads = o.threads.max(1);
    o.sweep_reps = o.sweep_reps.max(1);
    Ok(o)
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("fmu_bench: {e}");
        std::process::exit(1);
    }
}

fn real_main() -> Result<(), String> {
    let o = parse()?;
    let want = |s: &str| match &o.only {
        None => s != "startup",
        Some(v) => v.iter().any(|x| x == s),
    };
    let packaged = leadscrew_testkit::paths::packaged_fmu(ModelKind::Basic);
    if o.build && o.packaged && !packaged.exists() {
        cargo(&["run", "--release", "-p", "packaging"])?;
    }
    let bench_target = target_dir().join("bench");
    if o.build && !o.packaged && o.lib.is_none() {
        let td = bench_target.to_string_lossy().into_owned();
        cargo(&[
            "build",
            "--profile",
            "fmu-bench",
            "--lib",
            "-p",
            "leadscrew-fmu",
            "--features",
            "bench-counters",
            "--target-dir",
            &td,
        ])?;
    }
    let _tmp;
    let lib_path = if let Some(p) = &o.lib {
        p.clone()
    } else if o.packaged {
        let so = read_zip_entry(&packaged, "binaries/linux64/LeadScrewBasic.so")?;
        let dir = std::env::temp_dir().join(format!("fmu_bench_{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let p = dir.join("LeadScrewBasic.so");
        std::fs::write(&p, so).map_err(|e| e.to_string())?;
        _tmp = TempDir(dir);
        p
    } else {
        bench_target
            .join("fmu-bench")
            .join(leadscrew_testkit::paths::library_file_name())
    };
    // one library for the whole run (instances hold it as `&'static`)
    let api: &'static Api = Box::leak(Box::new(Api::load(&lib_path)?));
    let counters = api.counters.is_some();
    println!(
        "library: {}{}",
        lib_path.display(),
        if counters {
            " (feature bench-counters)"
        } else {
            " (no counters)"
        }
    );
    println!(
        "reps {} (median quoted), rtol {:e}, antibacklash with delta_n = 1e-2 m (P = 1000 N)",
        o.reps, o.rtol
    );

    let mut rows = Vec::new();
    print_header(o.rtol);
    let mut add = |r: Run, reps: usize| {
        if let Some(ms) = &o.models {
            let id = r.model.def().identifier;
            if !ms.iter().any(|m| id == m || id == format!("LeadScrew{m}")) {
                return;
            }
        }
        let m = measure(api, &r, o.rtol, reps);
        print_row(&m, counters);
        rows.push(m);
    };
    let sliding = vec![(OMEGA_IN, 50.0), (F_LOAD, -50.0)];
    let stick = vec![(OMEGA_IN, 2.0), (F_LOAD, -50.0)];
    if want("steady") {
        for m in MODELS.iter().map(|m| m.kind) {
            let mut reals = sliding.clone();
            reals.extend(sliding_start(m, 50.0, -50.0));
            add(
                Run {
                    scenario: "steady sliding",
                    model: m,
                    reals,
                    h: 1e-3,
                    n: 10_000,
                    settle: STEADY_SETTLE,
                },
                o.reps,
            );
        }
    }
    if want("startup") {
        for m in MODELS.iter().map(|m| m.kind) {
            add(
                Run {
                    scenario: "start-up to 50 rad/s from rest",
                    model: m,
                    reals: sliding.clone(),
                    h: 1e-3,
                    n: 10_000,
                    settle: 0,
                },
                o.reps,
            );
        }
    }
    if want("stickslip") {
        for m in MODELS.iter().map(|m| m.kind) {
            add(
                Run {
                    scenario: "stick-slip",
                    model: m,
                    reals: stick.clone(),
                    h: 1e-3,
                    n: 10_000,
                    settle: 0,
                },
                o.reps,
            );
        }
    }
    if want("bigstep") {
        add(
            Run {
                scenario: "one big step",
                model: ModelKind::Basic,
                reals: stick.clone(),
                h: 10.0,
                n: 1,
                settle: 0,
            },
            o.reps,
        );
    }
    if want("stiff") {
        let mut reals = stick.clone();
        reals.push((K_C, 1e10));
        add(
            Run {
                scenario: "stiff threads (k_c = 1e10)",
                model: ModelKind::ThreadCompliance,
                reals,
                h: 1e-3,
                n: 1000,
                settle: 0,
            },
            o.reps,
        );
    }

    if want("sweep") {
        let basic = ModelKind::Basic;
        // one run per configuration: the whole sweep is 1000 simulated seconds of stick-slip
        let reps = o.sweep_reps;
        println!();
        println!("sweep: basic, stick-slip (omega_in 2 rad/s, F_load -50 N), each instance 1 s in 1 ms steps at its own k in [50, 150] N m/rad; instantiate + initialize + 1000 doSteps + free per instance; median of {reps}");
        println!("| instances | threads | wall s | ms per instance | doStep time summed, s | RHS total | allocs in doStep |");
        println!("|---|---|---|---|---|---|---|");
        let mut one_thread = f64::NAN;
        let mut configs = vec![(250, 1), (500, 1), (1000, 1)];
        if o.threads != 1 {
            configs.push((1000, o.threads));
        }
        for (count, threads) in configs {
            let mut walls = Vec::new();
            let mut last = (0.0, 0.0, 0, 0);
            for _ in 0..reps {
                last = sweep(api, basic, count, threads, o.rtol)?;
                walls.push(last.0);
            }
            let w = median(&walls);
            if count == 1000 && threads == 1 {
                one_thread = w;
            }
            println!(
                "| {count} | {threads} | {w:.3} | {:.3} | {:.3} | {} | {} |",
                1e3 * w / count as f64,
                last.1,
                if counters {
                    last.3.to_string()
                } else {
                    "-".into()
                },
                if counters {
                    last.2.to_string()
                } else {
                    "-".into()
                },
            );
            if count == 1000 && threads != 1 {
                println!(
                    "speed-up on {threads} threads: {:.2}× (1 thread {one_thread:.3} s, {threads} threads {w:.3} s)",
                    one_thread / w
                );
            }
        }
    }

    if want("scipy") {
        let basic = ModelKind::Basic;
        println!();
        // The reference is the FMU at rtol 1e-11, not at 1e-13: there its evaluations accumulate
        // round-off (the FMU and scipy at 1e-13 are printed below as cross-checks).
        println!("accuracy of the basic stick-slip (omega_in 2 rad/s, F_load -50 N, 10 s) against the FMU at rtol {REF_RTOL:e} (one 10 s doStep; grid: 1 ms doSteps at {REF_RTOL:e})");
        let reference = trajectory(api, basic, REF_RTOL, 10.0, 10.0)?;
        let ref_grid = trajectory(api, basic, REF_RTOL, 1e-3, 10.0)?;
        let big = trajectory(api, basic, o.rtol, 10.0, 10.0)?;
        let small = trajectory(api, basic, o.rtol, 1e-3, 10.0)?;
        let big_wall = rows
            .iter()
            .find(|m| m.run.scenario == "one big step")
            .map(|m| median(&m.walls));
        let small_wall = rows
            .iter()
            .find(|m| m.run.scenario == "stick-slip" && m.run.model == ModelKind::Basic)
            .map(|m| median(&m.walls));
        println!("| run | wall s | RHS | events | |Δθ(10 s)| rad | |Δω(10 s)| rad/s | max |Δ event time| | max |Δθ| on the 1 ms grid |");
        println!("|---|---|---|---|---|---|---|---|");
        let line = |name: &str, wall: Option<f64>, rhs: String, t: &Trajectory| {
            println!(
                "| {name} | {} | {rhs} | {} | {:.2e} | {:.2e} | {} | {} |",
                wall.map_or("-".into(), |w| format!("{w:.4}")),
                t.events.len(),
                (t.theta - reference.theta).abs(),
                (t.omega - reference.omega).abs(),
                event_error(&t.events, &reference.events),
                if t.grid.len() > 1 {
                    grid_error(&t.grid, &ref_grid.grid)
                } else {
                    "-".into()
                },
            );
        };
        let rhs_of = |s: &str| {
            rows.iter()
                .find(|m| m.run.scenario == s && m.run.model == ModelKind::Basic)
                .map_or("-".into(), |m| m.counters.rhs.to_string())
        };
        line(
            &format!("FMU one 10 s doStep, rtol {:e}", o.rtol),
            big_wall,
            rhs_of("one big step"),
            &big,
        );
        line(
            &format!("FMU 1 ms doSteps, rtol {:e}", o.rtol),
            small_wall,
            rhs_of("stick-slip"),
            &small,
        );
        // The floor: a minimal DOPRI5 of the same model with events and no FMI
        // layer (benches/floor), timed in this same run.
        let mut floor_walls = Vec::new();
        let mut floor_run = None;
        for _ in 0..o.reps.max(1) {
            let t0 = Instant::now();
            let r = floor::simulate(2.0, -50.0, o.rtol, 10.0)?;
            floor_walls.push(t0.elapsed().as_secs_f64());
            floor_run = Some(r);
        }
        if let Some(f) = floor_run {
            let fw = median(&floor_walls);
            println!(
                "| floor: minimal DOPRI5 without FMI (benches/floor), rtol {:e} | {fw:.4} | {} | {} | {:.2e} | {:.2e} | - | - |",
                o.rtol,
                f.rhs,
                f.events,
                (f.theta - reference.theta).abs(),
                (f.omega - reference.omega).abs()
            );
            println!(
                "floor per 0.1 s simulated (on average): {:.2} ms, {} RHS evaluations, {} steps",
                fw * 10.0,
                f.rhs / 100,
                f.steps / 100
            );
            if let Some(bw) = big_wall {
                println!(
                    "time ratio FMU (one 10 s doStep) / floor, both rtol {:e}: {:.2} (RHS evaluations {:.2})",
                    o.rtol,
                    bw / fw,
                    rows.iter()
                        .find(|m| m.run.scenario == "one big step")
                        .map_or(f64::NAN, |m| m.counters.rhs as f64 / f.rhs as f64)
                );
            }
        }
        let script = workspace_root().join("benches/scipy_peer.py");
        if o.scipy && o.python.exists() {
            let peer = run_peer(&o.python, &script, o.rtol, o.reps.clamp(1, 3))?;
            line(
                &format!("scipy DOP853, rtol {:e}", o.rtol),
                Some(peer.wall),
                peer.nfev.to_string(),
                &peer.traj,
            );
            let peer_ref = run_peer(&o.python, &script, 1e-13, 1)?;
            line(
                "scipy DOP853, rtol 1e-13 (cross-check of the reference)",
                Some(peer_ref.wall),
                peer_ref.nfev.to_string(),
                &peer_ref.traj,
            );
            let fmu13 = trajectory(api, basic, 1e-13, 10.0, 10.0)?;
            line(
                "FMU one 10 s doStep, rtol 1e-13 (round-off of 22 M evaluations)",
                None,
                "-".into(),
                &fmu13,
            );
            if let Some(bw) = big_wall {
                println!(
                    "time ratio scipy / FMU (one 10 s doStep, both rtol {:e}): {:.0}×",
                    o.rtol,
                    peer.wall / bw
                );
            }
            if let Some(sw) = small_wall {
                println!(
                    "time ratio scipy / FMU (10 000 doSteps of 1 ms, both rtol {:e}): {:.0}×",
                    o.rtol,
                    peer.wall / sw
                );
            }
            // Equal or better accuracy: the loosest FMU tolerance whose error at 10 s is no larger
            // than the peer's.
            let peer_err = (peer.traj.theta - reference.theta).abs();
            println!(
                "reference uncertainty (|θ(10 s)| of the reference against scipy at 1e-13): {:.2e} rad",
                (peer_ref.traj.theta - reference.theta).abs()
            );
            // loose to tight, an eighth of a decade apart near the peer's error: the first
            // rtol whose error is no larger than the peer's is the equal-accuracy point
            for rtol in [
                1e-8, 3.2e-9, 1e-9, 5.6e-10, 4.2e-10, 3.2e-10, 2.4e-10, 1.8e-10, 1.3e-10, 1e-10,
                3.2e-11,
            ] {
                let run = Run {
                    scenario: "one big step",
                    model: ModelKind::Basic,
                    reals: vec![(OMEGA_IN, 2.0), (F_LOAD, -50.0)],
                    h: 10.0,
                    n: 1,
                    settle: 0,
                };
                let m = measure(api, &run, rtol, o.reps);
                let t = trajectory(api, basic, rtol, 10.0, 10.0)?;
                let err = (t.theta - reference.theta).abs();
                line(
                    &format!("FMU one 10 s doStep, rtol {rtol:.1e}"),
                    Some(median(&m.walls)),
                    m.counters.rhs.to_string(),
                    &t,
                );
                if err <= peer_err {
                    println!(
                        "time ratio scipy (rtol {:e}) / FMU (rtol {rtol:.1e}, one 10 s doStep) at equal or better accuracy (|Δθ(10 s)| {err:.2e} ≤ {peer_err:.2e} rad): {:.0}×",
                        o.rtol,
                        peer.wall / median(&m.walls)
                    );
                    break;
                }
            }
        } else if o.scipy {
            println!(
                "(scipy peer skipped: {} not found; run `{} --rtol {:e}` by hand)",
                o.python.display(),
                script.display(),
                o.rtol
            );
        }
    }
    Ok(())
}

/// Removes the temporary folder of `--packaged`.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
