//! The hostile-master harness: what a master nobody here wrote may do to the shared library,
//! each case in a process of its own, under a timeout, through the C ABI.
//!
//! Three kinds of case, each a child run of this test binary (`hostile_child`, with the case in
//! the environment variable `HOSTILE_CASE`), so that a crash or a hang of one is seen as that
//! case's failure and cannot hide the others:
//!
//! - `params <model> <seed>`: a random parameter set of one model, its inputs and its tolerance,
//!   from near the defaults to the extremes of the doubles. The FMU either refuses it at
//!   initialization with an error it logs, or runs: then every step's Real outputs are finite
//!   and W_input = ΔE_stored + E_dissipated holds to the tolerance (docs/physics.md §8) until
//!   the run ends, or a step ends in fmi2Error (logged) or fmi2Discard (the work limit).
//! - `calls <model> <seed>`: a random sequence of calls, every one of the 34 functions with
//!   arguments good and bad (unknown value references, NULL arrays, NaN, steps off the FMU's
//!   time, forged and corrupted FMU states), with a logger that calls back into the instance
//!   while it logs (reads, sets, steps, resets, frees it). Every status is one of the four a
//!   synchronous FMU returns, every fmi2Error is logged, and every Real read with fmi2OK is
//!   finite.
//! - `me <model> <seed> <n>`: the same on a Model Exchange instance, with the ten Model Exchange
//!   functions among the calls: times and continuous states set at random or by a forward Euler
//!   step from the last derivatives (so that the states move and indicators cross), event-mode
//!   iterations, NULL and wrong-length arrays. Derivatives, event indicators, states and nominals
//!   read with fmi2OK are finite too.
//! - `scripted <n>`: a logger that, on every message of a stepping instance, does one fixed
//!   re-entrant thing (the heap corruption such loggers caused is what these were made for).
//!
//! `hostile_master_harness` runs a few hundred cases (about a minute); the long tier
//! (`LEADSCREW_LONG=1 bash tests/run`) runs `long_hostile_master_soak`, twenty times as many
//! parameter sets and call sequences, each sequence five times as long. A failing case prints
//! the command that repeats it alone.

use std::cell::{Cell, RefCell};
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::io::Read;
use std::process::{Command, Stdio};
use std::ptr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use leadscrew_models::table::{Causality, Start, VarDef, VarType};
use leadscrew_models::{vr, ModelKind};
use leadscrew_testkit::ffi::{
    api, as_logger, calloc, free, Api, Callbacks, Comp, EventInfo, FmuState, Inst, Vr,
    CO_SIMULATION, DISCARD, DO_STEP_STATUS, ERROR, LAST_SUCCESSFUL_TIME, MODEL_EXCHANGE, OK,
    RESOURCES, WARNING,
};

/// How long one case may take before it counts as a hang (a case takes well under a second;
/// the margin is for a loaded CI machine).
const CASE_TIMEOUT: Duration = Duration::from_secs(120);

/// The sizes of one run of the harness.
struct Plan {
    params_per_model: u64,
    sequences_per_model: u64,
    /// Model Exchange call sequences per model
    me_sequences_per_model: u64,
    calls_per_sequence: u64,
}

const CI: Plan = Plan {
    params_per_model: 150,
    sequences_per_model: 30,
    me_sequences_per_model: 20,
    calls_per_sequence: 1000,
};

const SOAK: Plan = Plan {
    params_per_model: 3000,
    sequences_per_model: 600,
    me_sequences_per_model: 400,
    calls_per_sequence: 5000,
};

/// The most calls a logger makes back into its instance in one case.
const REENTRANT_BUDGET: u64 = 2000;

/// Cases the soak found defects with, run every time. The `calls` ones each read a non-finite
/// output with fmi2OK (an output = inf after absurd but finite settings); the `me` ones read an
/// infinite event indicator with fmi2OK after huge states. The seeds name call sequences over
/// the variable list of the models: a new variable changes them, and these are to be found
/// again (run the soak with the checks in `Instance::get_real` and `Instance::me_indicators`
/// disabled).
const REGRESSIONS: [&str; 5] = [
    "calls 2 269 5000",
    "calls 3 97 5000",
    "calls 4 16 5000",
    "me 0 245 5000",
    "me 6 272 5000",
];

/// The scripted re-entrant loggers (`scripted <n>`, n < this).
const SCRIPTED: u64 = 8;

#[test]
fn hostile_master_harness() {
    run_plan(&CI);
}

#[test]
#[ignore = "long: the soak, twenty times the harness's cases"]
fn long_hostile_master_soak() {
    run_plan(&SOAK);
}

// ------------------------------------------------------------------------------ the parent

/// What the children report, summed.
#[derive(Default, Debug)]
struct Totals {
    cases: u64,
    parameter_sets: u64,
    refused: u64,
    ran_to_end: u64,
    step_errors: u64,
    discards: u64,
    calls: u64,
    reentrant_calls: u64,
    /// Why parameter sets were refused or their runs ended in an error, with counts
    why: std::collections::BTreeMap<String, u64>,
    failures: Vec<String>,
}

impl Totals {
    fn add(&mut self, line: &str) {
        for field in line.split_whitespace() {
            let Some((key, value)) = field.split_once('=') else {
                continue;
            };
            let n: u64 = value.parse().unwrap_or(0);
            match key {
                "sets" => self.parameter_sets += n,
                "refused" => self.refused += n,
                "ran" => self.ran_to_end += n,
                "step_errors" => self.step_errors += n,
                "discards" => self.discards += n,
                "calls" => self.calls += n,
                "reentrant" => self.reentrant_calls += n,
                "why" => *self.why.entry(value.to_string()).or_default() += 1,
                _ => {}
            }
        }
    }
}

fn run_plan(plan: &Plan) {
    let mut cases = Vec::new();
    for (m, _) in ModelKind::ALL.iter().enumerate() {
        for seed in 0..plan.params_per_model {
            cases.push(format!("params {m} {seed}"));
        }
        for seed in 0..plan.sequences_per_model {
            cases.push(format!("calls {m} {seed} {}", plan.calls_per_sequence));
        }
        for seed in 0..plan.me_sequences_per_model {
            cases.push(format!("me {m} {seed} {}", plan.calls_per_sequence));
        }
    }
    for n in 0..SCRIPTED {
        cases.push(format!("scripted {n}"));
    }
    cases.extend(REGRESSIONS.iter().map(|c| c.to_string()));
    let exe = std::env::current_exe().expect("the test binary");
    let next = AtomicUsize::new(0);
    let totals = Mutex::new(Totals::default());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get().min(4));
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(case) = cases.get(k) else { break };
                let outcome = run_child(&exe, case);
                let Ok(mut t) = totals.lock() else { break };
                t.cases += 1;
                match outcome {
                    Ok(line) => t.add(&line),
                    Err(why) => t.failures.push(format!(
                        "{case}: {why}\n  repeat: HOSTILE_CASE='{case}' cargo test --release --test hostile_harness -- --ignored --exact hostile_child --nocapture"
                    )),
                }
            });
        }
    });
    let t = totals.into_inner().expect("no worker panicked");
    println!(
        "hostile master: {} cases, {} parameter sets ({} refused at initialization, {} ran to the end, {} ended in a step error, {} in the work limit), {} calls ({} of them from inside the logger), {} failures",
        t.cases,
        t.parameter_sets,
        t.refused,
        t.ran_to_end,
        t.step_errors,
        t.discards,
        t.calls,
        t.reentrant_calls,
        t.failures.len()
    );
    println!("refusals and step errors by kind: {:?}", t.why);
    assert!(t.failures.is_empty(), "{}", t.failures.join("\n"));
    assert_eq!(t.cases as usize, cases.len());
    // the parameter sets reach the physics, not only the parameter rules
    assert!(t.ran_to_end > t.parameter_sets / 4, "{t:?}");
    assert!(t.reentrant_calls > 0, "{t:?}");
}

/// Runs one case in a child process; its report line, or why it failed (its exit status or
/// signal, a timeout, and what it printed).
fn run_child(exe: &std::path::Path, case: &str) -> Result<String, String> {
    let mut child = Command::new(exe)
        .args(["--ignored", "--exact", "hostile_child", "--nocapture"])
        .arg("--test-threads=1")
        .env("HOSTILE_CASE", case)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start the child: {e}"))?;
    // read the pipes on threads so that a child writing much cannot block on them
    let mut out = child.stdout.take().expect("piped");
    let mut err = child.stderr.take().expect("piped");
    let out_t = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let err_t = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Some(status),
            Ok(None) if start.elapsed() > CASE_TIMEOUT => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(2)),
            Err(e) => return Err(format!("wait: {e}")),
        }
    };
    let out = out_t.join().unwrap_or_default();
    let err = err_t.join().unwrap_or_default();
    let tail = |s: &str| s.lines().rev().take(12).collect::<Vec<_>>().join(" / ");
    match status {
        None => Err(format!("hung: no answer after {CASE_TIMEOUT:?}")),
        Some(s) if s.success() => out
            .lines()
            .find_map(|l| l.find("HOSTILE ").map(|i| l[i..].to_string()))
            .ok_or_else(|| format!("the child ran no case: {}", tail(&out))),
        Some(s) => Err(format!("{s}: {} {}", tail(&out), tail(&err))),
    }
}

// ------------------------------------------------------------------------------ the child

#[test]
#[ignore = "one case of hostile_master_harness, in a process of its own (HOSTILE_CASE)"]
fn hostile_child() {
    let Ok(case) = std::env::var("HOSTILE_CASE") else {
        return;
    };
    let w: Vec<&str> = case.split_whitespace().collect();
    let num = |i: usize| -> u64 { w.get(i).and_then(|s| s.parse().ok()).unwrap_or(0) };
    let kind = ModelKind::ALL[num(1) as usize % ModelKind::ALL.len()];
    let report = match w.first() {
        Some(&"params") => params_case(kind, num(2)),
        Some(&"calls") => calls_case(kind, num(2), num(3), false),
        Some(&"me") => calls_case(kind, num(2), num(3), true),
        Some(&"scripted") => scripted_case(num(1)),
        _ => panic!("unknown case {case}"),
    };
    println!("HOSTILE {report}");
}

/// 10^u for u uniform in [a, b].
fn log_uniform(rng: &mut fastrand::Rng, a: f64, b: f64) -> f64 {
    10f64.powf(a + (b - a) * rng.f64())
}

/// A value for the Real parameter `d`: within a factor 3 of its start value (`wide` false), or
/// anywhere in the doubles (zero, negative, huge, tiny, subnormal).
fn random_real(rng: &mut fastrand::Rng, d: &VarDef, wide: bool) -> f64 {
    let start = match d.start {
        Some(Start::Real(x)) => x,
        _ => 0.0,
    };
    if !wide {
        return if start != 0.0 {
            start * log_uniform(rng, -0.5, 0.5)
        } else if rng.bool() {
            0.0
        } else {
            log_uniform(rng, -3.0, 1.0)
        };
    }
    match rng.u8(0..6) {
        0 => 0.0,
        1 => -start.abs().max(1.0) * log_uniform(rng, -3.0, 3.0),
        2 => log_uniform(rng, -300.0, 300.0),
        3 => 1e-310 * rng.f64(),
        _ => start.abs().max(1e-3) * log_uniform(rng, -6.0, 6.0),
    }
}

/// What an error message is about, in one word for the tally: the rule or the event it names.
fn kind_of_error(message: &str) -> String {
    let kinds = [
        ("kinematic constraint", "painleve"),
        ("contact lost", "lift-off"),
        ("accumulate", "zeno"),
        ("below round-off", "step-size"),
        ("no consistent", "no-mode"),
        ("ambiguous", "ambiguous"),
        ("not finite", "non-finite"),
        ("overflow", "overflow"),
    ];
    if let Some((_, k)) = kinds.iter().find(|(s, _)| message.contains(s)) {
        return (*k).to_string();
    }
    // a parameter rule: "parameter <name> = ..."
    match message.split("parameter ").nth(1) {
        Some(rest) => format!("rule:{}", rest.split_whitespace().next().unwrap_or("?")),
        None => "other".into(),
    }
}

/// One random parameter set, run (see the module doc).
fn params_case(kind: ModelKind, seed: u64) -> String {
    let mut rng = fastrand::Rng::with_seed(seed.wrapping_mul(0x9E37_79B9) ^ kind as u64);
    let wide = rng.u8(0..10) < 3;
    let inst = Inst::named(kind, "hostile", false);
    let a = inst.api;
    let tol = log_uniform(&mut rng, -12.0, -4.0);
    // SAFETY: live instance, valid arguments.
    assert_eq!(
        unsafe { (a.setup_experiment)(inst.c, 1, tol, 0.0, 0, 0.0) },
        OK
    );
    let mut refused = false;
    let mut set = Vec::new();
    for d in kind.variables() {
        let status = match (d.causality, d.ty) {
            (Causality::Parameter, VarType::Real) => {
                if rng.u8(0..3) == 0 {
                    continue; // keep the default
                }
                let x = random_real(&mut rng, d, wide);
                set.push(format!("{}={x:e}", d.name));
                inst.set_real(d.vr, x)
            }
            (Causality::Parameter, VarType::Integer) => {
                let start = match d.start {
                    Some(Start::Integer(n)) => n as c_int,
                    _ => 0,
                };
                let n = if d.vr == vr::MAX_STEPS && rng.u8(0..5) == 0 {
                    rng.i32(1..200_000)
                } else if wide || rng.u8(0..5) == 0 {
                    start + rng.i32(-2..3)
                } else {
                    start
                };
                set.push(format!("{}={n}", d.name));
                inst.set_integer(d.vr, n)
            }
            (Causality::Parameter, VarType::Boolean) => {
                let b = c_int::from(rng.bool());
                // SAFETY: live instance, one value.
                unsafe { (a.set_boolean)(inst.c, [d.vr].as_ptr(), 1, [b].as_ptr()) }
            }
            (Causality::Input, VarType::Real) => {
                let x = match d.vr {
                    vr::OMEGA_IN => 20.0 * (2.0 * rng.f64() - 1.0),
                    vr::F_LOAD => 500.0 * (2.0 * rng.f64() - 1.0),
                    _ => 2.0 * rng.f64() - 1.0,
                };
                set.push(format!("{}={x:e}", d.name));
                inst.set_real(d.vr, x)
            }
            _ => continue,
        };
        if status != OK {
            assert_eq!(status, ERROR, "set {}: status {status}", d.name);
            assert!(
                !inst.errors().is_empty(),
                "set {}: an unlogged error",
                d.name
            );
            refused = true;
            break;
        }
    }
    let ctx = format!("{kind:?} tol {tol:e} {}", set.join(" "));
    if !refused {
        // SAFETY: live instance.
        let st = unsafe {
            let s = (a.enter_initialization_mode)(inst.c);
            if s == OK {
                (a.exit_initialization_mode)(inst.c)
            } else {
                s
            }
        };
        if st != OK {
            assert_eq!(st, ERROR, "{ctx}: initialization status {st}");
            let e = inst.errors();
            let first = e.first().expect("a logged initialization error");
            return format!("sets=1 refused=1 why={}", kind_of_error(first));
        }
    }
    if refused {
        return "sets=1 refused=1 why=set".into();
    }
    let outputs: Vec<Vr> = kind
        .variables()
        .filter(|d| d.ty == VarType::Real)
        .map(|d| d.vr)
        .collect();
    let read = |ctx: &str| -> Vec<f64> {
        let mut v = vec![0.0; outputs.len()];
        // SAFETY: arrays of the length given.
        let st = unsafe { (a.get_real)(inst.c, outputs.as_ptr(), outputs.len(), v.as_mut_ptr()) };
        assert_eq!(st, OK, "{ctx}: fmi2GetReal");
        for (x, &r) in v.iter().zip(&outputs) {
            assert!(
                x.is_finite(),
                "{ctx}: value reference {r} = {x} with fmi2OK"
            );
        }
        v
    };
    let at = |v: &[f64], r: Vr| v[outputs.iter().position(|&o| o == r).expect("an output")];
    let v0 = read(&ctx);
    let e0 = at(&v0, vr::E_STORED);
    let h = log_uniform(&mut rng, -4.0, -2.5);
    let mut t = 0.0;
    for k in 0..40 {
        // SAFETY: live instance.
        let st = unsafe { (a.do_step)(inst.c, t, h, 0) };
        let ctx = format!("{ctx}, step {k} at t {t:e} of h {h:e}");
        match st {
            OK => {}
            DISCARD => {
                let mut last = f64::NAN;
                // SAFETY: one value.
                let s = unsafe { (a.get_real_status)(inst.c, LAST_SUCCESSFUL_TIME, &mut last) };
                assert!(s == OK && last >= t && last <= t + h, "{ctx}: last {last}");
                return "sets=1 discards=1".into();
            }
            ERROR => {
                let errors = inst.errors();
                let first = errors.first().expect("a logged step error");
                return format!("sets=1 step_errors=1 why={}", kind_of_error(first));
            }
            s => panic!("{ctx}: status {s}"),
        }
        t += h;
        let v = read(&ctx);
        let (w, e, d) = (
            at(&v, vr::W_INPUT),
            at(&v, vr::E_STORED) - e0,
            at(&v, vr::E_DISSIPATED),
        );
        let scale = w.abs().max(e.abs()).max(d.abs());
        assert!(
            (w - e - d).abs() <= (1e3 * tol).max(1e-6) * scale + 1e-12,
            "{ctx}: W_input {w:e} against dE_stored {e:e} + E_dissipated {d:e}"
        );
        assert!(d >= -1e-9 * scale - 1e-15, "{ctx}: E_dissipated {d:e} < 0");
    }
    "sets=1 ran=1".into()
}

// ------------------------------------------------------------- calls and re-entrant loggers

/// What the hostile logger knows: the instance it logs for and what it may do to it.
struct Env {
    api: &'static Api,
    c: Cell<Comp>,
    /// The logger freed the instance: the master must not touch it again.
    freed: Cell<bool>,
    /// Inside a call made from the logger (the harness does not nest deeper)
    inside: Cell<bool>,
    rng: RefCell<fastrand::Rng>,
    /// What the logger does on each message: a scripted action, or random (`None`)
    script: Option<u64>,
    /// How often a message makes the logger call back (in 1/256)
    rate: u8,
    reentrant: Cell<u64>,
    errors_logged: Cell<u64>,
    violations: RefCell<Vec<String>>,
}

impl Env {
    fn violation(&self, what: String) {
        self.violations.borrow_mut().push(what);
    }
}

extern "C" fn hostile_logger(
    env: *mut c_void,
    _name: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    let _ = std::panic::catch_unwind(|| {
        if env.is_null() {
            return;
        }
        // SAFETY: `env` is the case's Env, which outlives the instance.
        let e = unsafe { &*(env as *const Env) };
        // SAFETY: the FMU passes NUL-terminated strings.
        let (cat, msg) = unsafe {
            (
                CStr::from_ptr(category).to_string_lossy().into_owned(),
                CStr::from_ptr(message).to_string_lossy().into_owned(),
            )
        };
        if !(OK..=ERROR).contains(&status) || msg.is_empty() || cat.is_empty() {
            e.violation(format!(
                "a logged message of status {status} [{cat}] {msg:?}"
            ));
        }
        if status == ERROR {
            e.errors_logged.set(e.errors_logged.get() + 1);
        }
        if std::env::var_os("HOSTILE_TRACE").is_some() {
            eprintln!("  logged {status} [{cat}] {msg}");
        }
        if e.inside.get() || e.freed.get() || e.c.get().is_null() {
            return;
        }
        // every call-back logs (logCalls), and its messages reach the logger again once the
        // call is over: a budget ends the chain
        if e.reentrant.get() >= REENTRANT_BUDGET {
            return;
        }
        let action = match e.script {
            Some(n) => n,
            None => {
                let mut rng = e.rng.borrow_mut();
                if rng.u8(..) >= e.rate {
                    return;
                }
                rng.u64(0..SCRIPTED)
            }
        };
        e.inside.set(true);
        e.reentrant.set(e.reentrant.get() + 1);
        reenter(e, action);
        e.inside.set(false);
    });
}

/// One re-entrant call of the logger (the scripted cases' `n`).
fn reenter(e: &Env, n: u64) {
    let (a, c) = (e.api, e.c.get());
    let mut r = [0.0f64; 3];
    let mut k = [0 as c_int; 2];
    let vrs = [vr::THETA, vr::N, vr::TAU_COUPLING];
    // SAFETY: `c` is live (not freed); arrays of the lengths given.
    let st = unsafe {
        match n {
            0 => (a.get_real)(c, vrs.as_ptr(), 3, r.as_mut_ptr()),
            1 => (a.get_integer)(c, [vr::MODE, vr::EVENTS].as_ptr(), 2, k.as_mut_ptr()),
            2 => (a.get_real_status)(c, LAST_SUCCESSFUL_TIME, r.as_mut_ptr()),
            3 => (a.set_real)(c, [vr::F_LOAD].as_ptr(), 1, [-60.0].as_ptr()),
            4 => (a.do_step)(c, 0.0, 1e-3, 0),
            5 => {
                let mut s: FmuState = ptr::null_mut();
                let st = (a.get_fmu_state)(c, &mut s);
                if st == OK {
                    (a.free_fmu_state)(c, &mut s)
                } else {
                    st
                }
            }
            6 => (a.reset)(c),
            _ => {
                (a.free_instance)(c);
                e.freed.set(true);
                OK
            }
        }
    };
    if !(OK..=ERROR).contains(&st) {
        e.violation(format!("re-entrant call {n}: status {st}"));
    }
    if n == 0 && st == OK && r.iter().any(|x| !x.is_finite()) {
        e.violation(format!("re-entrant fmi2GetReal gave {r:?} with fmi2OK"));
    }
}

/// A new Co-Simulation instance of `kind` logging every category into the hostile logger of
/// `env`.
fn instantiate(env: &Env, kind: ModelKind, name: &CStr) -> Comp {
    instantiate_as(env, kind, name, CO_SIMULATION)
}

/// [`instantiate`] for the interface `fmu_type`.
fn instantiate_as(env: &Env, kind: ModelKind, name: &CStr, fmu_type: c_int) -> Comp {
    let cb = Callbacks {
        logger: Some(as_logger(hostile_logger)),
        allocate_memory: Some(calloc),
        free_memory: Some(free),
        step_finished: None,
        component_environment: env as *const Env as *mut c_void,
    };
    let guid = CString::new(kind.def().guid).expect("no NUL");
    // SAFETY: valid arguments; the FMU copies them.
    let c = unsafe {
        (env.api.instantiate)(
            name.as_ptr(),
            fmu_type,
            guid.as_ptr(),
            RESOURCES.as_ptr(),
            &cb,
            0,
            1,
        )
    };
    env.c.set(c);
    env.freed.set(false);
    c
}

/// A scripted re-entrant logger: every message of a stick-slip run (logEvents on) calls back
/// with action `n`; the run goes on until the logger frees or breaks the instance.
fn scripted_case(n: u64) -> String {
    let env = new_env(Some(n), 0);
    let kind = ModelKind::Basic;
    let c = instantiate(&env, kind, c"scripted");
    assert!(!c.is_null());
    let a = env.api;
    let mut calls = 1;
    // SAFETY: live instance until the logger frees it (then `freed` stops the loop).
    unsafe {
        let cats = [c"logEvents".as_ptr(), c"logCalls".as_ptr()];
        (a.set_debug_logging)(c, 1, 2, cats.as_ptr());
        (a.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0);
        (a.set_real)(
            c,
            [vr::OMEGA_IN, vr::F_LOAD].as_ptr(),
            2,
            [2.0, -50.0].as_ptr(),
        );
        (a.enter_initialization_mode)(c);
        (a.exit_initialization_mode)(c);
        calls += 5;
        let mut t = 0.0;
        for _ in 0..20 {
            if env.freed.get() {
                break;
            }
            let st = (a.do_step)(c, t, 1e-3, 0);
            calls += 1;
            check_status(&env, "fmi2DoStep", st);
            if st == OK {
                t += 1e-3;
            }
        }
        if !env.freed.get() {
            (a.free_instance)(c);
        }
    }
    finish(&env, calls)
}

fn new_env(script: Option<u64>, seed: u64) -> Env {
    Env {
        api: api(),
        c: Cell::new(ptr::null_mut()),
        freed: Cell::new(false),
        inside: Cell::new(false),
        rng: RefCell::new(fastrand::Rng::with_seed(seed)),
        script,
        rate: 24,
        reentrant: Cell::new(0),
        errors_logged: Cell::new(0),
        violations: RefCell::new(Vec::new()),
    }
}

fn check_status(env: &Env, what: &str, st: c_int) {
    if !(OK..=ERROR).contains(&st) {
        env.violation(format!("{what}: status {st}"));
    }
}

fn finish(env: &Env, calls: u64) -> String {
    let v = env.violations.borrow();
    assert!(v.is_empty(), "{}", v.join("\n"));
    format!("calls={calls} reentrant={}", env.reentrant.get())
}

/// A random call sequence (see the module doc); `me`: on a Model Exchange instance, with the
/// Model Exchange functions among the calls.
fn calls_case(kind: ModelKind, seed: u64, n: u64, me: bool) -> String {
    let env = new_env(None, seed ^ 0x5EED);
    let mut rng = fastrand::Rng::with_seed(seed.wrapping_mul(31) + kind as u64);
    let a = env.api;
    let fmu_type = if me { MODEL_EXCHANGE } else { CO_SIMULATION };
    let mut c = instantiate_as(&env, kind, c"calls", fmu_type);
    let (nx, nz) = leadscrew_testkit::me::counts(kind);
    // the master's view of the Model Exchange instance: time, states and derivatives last read
    let (mut t_me, mut x, mut dx) = (0.0f64, vec![0.0f64; nx], vec![0.0f64; nx]);
    // what a master does next after an event mode is reached (mostly: a hostile call may cut
    // in): the event iteration, continuous-time mode, then a few integrator steps
    let mut queue: Vec<u8> = Vec::new();
    const EVENT_ITERATION: [u8; 2] = [43, 44];
    const INTEGRATE: [u8; 15] = [40, 37, 35, 37, 39, 45, 35, 37, 39, 45, 35, 37, 39, 45, 42];
    assert!(!c.is_null());
    let vrs: Vec<Vr> = kind.variables().map(|d| d.vr).collect();
    let mut states: Vec<FmuState> = Vec::new();
    let mut bytes: Vec<c_char> = Vec::new();
    let mut t = 0.0f64;
    let mut calls = 1;
    // HOSTILE_TRACE=1 prints every call of the sequence (to read how a failure came about)
    let trace = std::env::var_os("HOSTILE_TRACE").is_some();
    let real = |rng: &mut fastrand::Rng| -> f64 {
        match rng.u8(0..12) {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => 1e300,
            3 => 1e-310,
            4 => 0.0,
            _ => 100.0 * (2.0 * rng.f64() - 1.0),
        }
    };
    for _ in 0..n {
        if env.freed.get() || c.is_null() {
            c = instantiate_as(&env, kind, c"calls", fmu_type);
            states.clear();
            t = 0.0;
            t_me = 0.0;
            calls += 1;
        }
        let m = rng.usize(1..4);
        let v: Vec<Vr> = (0..m)
            .map(|_| {
                if rng.u8(0..8) == 0 {
                    rng.u32(..)
                } else {
                    vrs[rng.usize(..vrs.len())]
                }
            })
            .collect();
        let null_vr = rng.u8(0..30) == 0;
        let vp = if null_vr { ptr::null() } else { v.as_ptr() };
        let mut r = vec![0.0f64; m];
        let mut k = vec![0 as c_int; m];
        let mut s: Vec<*const c_char> = vec![ptr::null(); m];
        let reals: Vec<f64> = (0..m).map(|_| real(&mut rng)).collect();
        let ints: Vec<c_int> = (0..m).map(|_| rng.i32(-3..6)).collect();
        let before = env.errors_logged.get();
        let started = Instant::now();
        // the Co-Simulation sequences draw as they always did (their seeds name defects found);
        // a Model Exchange sequence draws its ten functions half of the time, and initializes
        // and resets often enough to reach continuous-time and event mode between its errors
        let which = if me && !queue.is_empty() && rng.u8(0..8) != 0 {
            queue.remove(0)
        } else if me {
            match rng.u8(0..20) {
                0..=9 => rng.u8(34..46),
                10 => 2,
                11 => 3,
                12 => 5,
                13 => rng.u8(23..34), // the Co-Simulation functions, refused
                _ => rng.u8(0..23),
            }
        } else {
            rng.u8(0..34)
        };
        // a length as the model has it, or now and then a wrong one
        let len = |n: usize, rng: &mut fastrand::Rng| match rng.u8(0..16) {
            0 => 0,
            1 => n + 1,
            2 => n.saturating_sub(1),
            _ => n,
        };
        let finite_or_violation = |what: &str, st: c_int, v: &[f64]| {
            if st == OK && v.iter().any(|x| !x.is_finite()) {
                env.violation(format!("{what} gave {v:?} with fmi2OK"));
            }
        };
        // SAFETY: `c` is live (re-instantiated above if the logger freed it); every array has
        // the length given, or is NULL (which the FMU must refuse for a nonzero length).
        let st = unsafe {
            match which {
                0 => {
                    let cats = [
                        c"logEvents".as_ptr(),
                        c"logCalls".as_ptr(),
                        c"bogus".as_ptr(),
                    ];
                    (a.set_debug_logging)(
                        c,
                        c_int::from(rng.bool()),
                        rng.usize(0..4),
                        cats.as_ptr(),
                    )
                }
                1 => (a.setup_experiment)(c, 1, log_uniform(&mut rng, -15.0, 0.0), 0.0, 0, 0.0),
                2 => (a.enter_initialization_mode)(c),
                3 => (a.exit_initialization_mode)(c),
                4 => (a.terminate)(c),
                5 => {
                    t = 0.0;
                    (a.reset)(c)
                }
                6 | 7 => {
                    let st = (a.get_real)(c, vp, m, r.as_mut_ptr());
                    if st == OK && r.iter().any(|x| !x.is_finite()) {
                        env.violation(format!("fmi2GetReal {v:?} gave {r:?} with fmi2OK"));
                    }
                    st
                }
                8 => (a.get_integer)(c, vp, m, k.as_mut_ptr()),
                9 => (a.get_boolean)(c, vp, m, k.as_mut_ptr()),
                10 => (a.get_string)(c, vp, m, s.as_mut_ptr()),
                11..=13 => (a.set_real)(c, vp, m, reals.as_ptr()),
                14 => (a.set_integer)(c, vp, m, ints.as_ptr()),
                15 => (a.set_boolean)(c, vp, m, ints.as_ptr()),
                16 => {
                    let strs = [c"x".as_ptr(); 4];
                    (a.set_string)(c, vp, m, strs.as_ptr())
                }
                17 => {
                    let mut p: FmuState = ptr::null_mut();
                    let st = (a.get_fmu_state)(c, &mut p);
                    if st == OK && !p.is_null() {
                        states.push(p);
                    }
                    st
                }
                18 => match states.last() {
                    Some(&p) => (a.set_fmu_state)(c, p),
                    // a pointer to memory that is no FMU state of this instance
                    None => (a.set_fmu_state)(c, r.as_mut_ptr().cast()),
                },
                19 => match states.pop() {
                    Some(mut p) => (a.free_fmu_state)(c, &mut p),
                    None => (a.free_fmu_state)(c, ptr::null_mut()),
                },
                20 | 21 => match states.last() {
                    Some(&p) => {
                        let mut size = 0usize;
                        let st = (a.serialized_fmu_state_size)(c, p, &mut size);
                        if st == OK && size < 1 << 20 {
                            bytes = vec![0; size];
                            (a.serialize_fmu_state)(c, p, bytes.as_mut_ptr(), bytes.len())
                        } else {
                            st
                        }
                    }
                    None => (a.serialized_fmu_state_size)(c, ptr::null_mut(), ptr::null_mut()),
                },
                22 => {
                    // the last serialization, perhaps with a byte changed or cut short
                    let mut b = bytes.clone();
                    if !b.is_empty() && rng.bool() {
                        let i = rng.usize(..b.len());
                        b[i] = b[i].wrapping_add(rng.i8(1..));
                    }
                    if !b.is_empty() && rng.u8(0..4) == 0 {
                        b.truncate(rng.usize(..b.len()));
                    }
                    let mut p: FmuState = ptr::null_mut();
                    let st = (a.deserialize_fmu_state)(c, b.as_ptr(), b.len(), &mut p);
                    if st == OK && !p.is_null() {
                        states.push(p);
                    }
                    st
                }
                23 => (a.get_directional_derivative)(
                    c,
                    vp,
                    m,
                    v.as_ptr(),
                    m,
                    reals.as_ptr(),
                    r.as_mut_ptr(),
                ),
                24 => (a.set_real_input_derivatives)(c, vp, m, ints.as_ptr(), reals.as_ptr()),
                25 => (a.get_real_output_derivatives)(c, vp, m, ints.as_ptr(), r.as_mut_ptr()),
                26..=29 => {
                    let h = if rng.u8(0..10) == 0 {
                        real(&mut rng)
                    } else {
                        log_uniform(&mut rng, -5.0, -2.0)
                    };
                    let at = if rng.u8(0..10) == 0 {
                        real(&mut rng)
                    } else {
                        t
                    };
                    if trace {
                        eprintln!("  fmi2DoStep({at:e}, {h:e}) ...");
                    }
                    let st = (a.do_step)(c, at, h, 0);
                    if st == OK {
                        t = at + h;
                    }
                    st
                }
                30 => (a.cancel_step)(c),
                31 => (a.get_status)(c, rng.i32(-1..5), k.as_mut_ptr()),
                32 => (a.get_real_status)(c, rng.i32(-1..5), r.as_mut_ptr()),
                33 => (a.get_integer_status)(c, DO_STEP_STATUS, k.as_mut_ptr()),
                34 => {
                    let at = if rng.u8(0..6) == 0 {
                        real(&mut rng)
                    } else {
                        t_me + log_uniform(&mut rng, -7.0, -3.0)
                    };
                    let st = (a.set_time)(c, at);
                    if st == OK {
                        t_me = at;
                    }
                    st
                }
                35 => {
                    // a forward Euler step from the last derivatives
                    let h = log_uniform(&mut rng, -7.0, -4.0);
                    let st = (a.set_time)(c, t_me + h);
                    if st == OK {
                        t_me += h;
                        let y: Vec<f64> = x.iter().zip(&dx).map(|(x, d)| x + h * d).collect();
                        (a.set_continuous_states)(c, y.as_ptr(), y.len())
                    } else {
                        st
                    }
                }
                36 => {
                    // the last states with some of them replaced by hostile values
                    let mut y = x.clone();
                    for _ in 0..rng.usize(1..3) {
                        let j = rng.usize(..nx);
                        y[j] = real(&mut rng);
                    }
                    let n = len(nx, &mut rng);
                    y.resize(n, 0.0);
                    let p = if rng.u8(0..20) == 0 {
                        ptr::null()
                    } else {
                        y.as_ptr()
                    };
                    (a.set_continuous_states)(c, p, n)
                }
                37 | 38 => {
                    let mut d = vec![0.0; len(nx, &mut rng)];
                    let st = (a.get_derivatives)(c, d.as_mut_ptr(), d.len());
                    finite_or_violation("fmi2GetDerivatives", st, &d);
                    if st == OK && d.len() == nx {
                        dx = d;
                    }
                    st
                }
                39 => {
                    let mut z = vec![0.0; len(nz, &mut rng)];
                    let st = (a.get_event_indicators)(c, z.as_mut_ptr(), z.len());
                    finite_or_violation("fmi2GetEventIndicators", st, &z);
                    st
                }
                40 => {
                    let mut y = vec![0.0; len(nx, &mut rng)];
                    let st = (a.get_continuous_states)(c, y.as_mut_ptr(), y.len());
                    finite_or_violation("fmi2GetContinuousStates", st, &y);
                    if st == OK && y.len() == nx {
                        x = y;
                    }
                    st
                }
                41 => {
                    let mut y = vec![0.0; len(nx, &mut rng)];
                    let st = (a.get_nominals_of_continuous_states)(c, y.as_mut_ptr(), y.len());
                    finite_or_violation("fmi2GetNominalsOfContinuousStates", st, &y);
                    if st == OK && y.iter().any(|v| *v <= 0.0) {
                        env.violation(format!("nominals {y:?} not positive"));
                    }
                    st
                }
                42 => (a.enter_event_mode)(c),
                43 => {
                    let mut info = EventInfo::default();
                    let p = if rng.u8(0..20) == 0 {
                        ptr::null_mut()
                    } else {
                        &mut info as *mut EventInfo
                    };
                    (a.new_discrete_states)(c, p)
                }
                44 => (a.enter_continuous_time_mode)(c),
                _ => {
                    let (mut enter, mut stop) = (0, 0);
                    (a.completed_integrator_step)(c, 1, &mut enter, &mut stop)
                }
            }
        };
        calls += 1;
        if me && st == OK {
            match which {
                3 | 42 => queue = EVENT_ITERATION.to_vec(),
                44 => queue = INTEGRATE.to_vec(),
                _ => {}
            }
        }
        if trace {
            eprintln!(
                "call {which}: vrs {v:?} reals {reals:?} ints {ints:?} t {t:e} -> {st} ({:.3} s)",
                started.elapsed().as_secs_f64()
            );
        }
        check_status(&env, &format!("call {which}"), st);
        if st == ERROR && !env.freed.get() && env.errors_logged.get() == before {
            env.violation(format!(
                "call {which} returned fmi2Error and logged no error"
            ));
        }
        if st == WARNING && which != 1 {
            env.violation(format!("call {which} returned fmi2Warning"));
        }
    }
    if !env.freed.get() {
        // SAFETY: live instance; the snapshots are its own.
        unsafe {
            for mut p in states {
                (a.free_fmu_state)(c, &mut p);
            }
            (a.free_instance)(c);
        }
    }
    finish(&env, calls)
}
