//! The call sequences of FMI 2.0 for Model Exchange as the standard states them, written here
//! independently of the FMU's own table (`src/fmi2/states.rs`); driving a Model Exchange instance
//! into each state a master can reach and calling each of the 44 functions there; and a small
//! explicit integrator with event handling that simulates a Model Exchange instance through the
//! C ABI, as a master does.
//!
//! The source of [`TABLE`] is FMI 2.0.5, section 3.2.3 "State Machine of Calling Sequence": its
//! table of the functions allowed in each state of a Model Exchange instance. The Co-Simulation
//! functions have no row there: on a Model Exchange instance they are illegal in every state,
//! and this FMU refuses them by name ("a Co-Simulation function").

use std::ffi::c_int;
use std::ptr;

use leadscrew_models::{vr, ModelKind};

use crate::ffi::{api, EventInfo, FmuState, Inst, ERROR, OK};

/// A state of the standard's Model Exchange table (startAndEnd: no instance).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum State {
    StartAndEnd,
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
    Fatal,
}

impl State {
    /// The columns of the standard's table, in its order.
    pub const ALL: [State; 8] = [
        State::StartAndEnd,
        State::Instantiated,
        State::InitializationMode,
        State::EventMode,
        State::ContinuousTimeMode,
        State::Terminated,
        State::Error,
        State::Fatal,
    ];

    /// The states a master can reach (fatal never happens: internal failures are fmi2Error).
    pub const REACHABLE: [State; 6] = [
        State::Instantiated,
        State::InitializationMode,
        State::EventMode,
        State::ContinuousTimeMode,
        State::Terminated,
        State::Error,
    ];

    /// The state's name as the standard writes it (and the FMU logs it).
    pub const fn name(self) -> &'static str {
        match self {
            State::StartAndEnd => "startAndEnd",
            State::Instantiated => "instantiated",
            State::InitializationMode => "initializationMode",
            State::EventMode => "eventMode",
            State::ContinuousTimeMode => "continuousTimeMode",
            State::Terminated => "terminated",
            State::Error => "error",
            State::Fatal => "fatal",
        }
    }
}

/// The table of FMI 2.0.5 §3.2.3, as printed, one row per C function name, then the nine
/// Co-Simulation functions with no cell allowed. Columns: startAndEnd, instantiated,
/// initializationMode, eventMode, continuousTimeMode, terminated, error, fatal; ' ' not allowed,
/// 'x' allowed, a digit allowed under that numbered condition (1, 3, 4, 5: which variables may
/// be set; 2: outputs and initial unknowns; 7: for debugging only).
#[rustfmt::skip]
pub const TABLE: [(&str, &str); 44] = [
    //                                                  columns: sIMVKTEZ
    ("fmi2GetTypesPlatform",              "xxxxxxx "),
    ("fmi2GetVersion",                    "xxxxxxx "),
    ("fmi2SetDebugLogging",               " xxxxxx "),
    ("fmi2Instantiate",                   "x       "),
    ("fmi2FreeInstance",                  " xxxxxx "),
    ("fmi2SetupExperiment",               " x      "),
    ("fmi2EnterInitializationMode",       " x      "),
    ("fmi2ExitInitializationMode",        "  x     "),
    ("fmi2Terminate",                     "   xx   "),
    ("fmi2Reset",                         " xxxxxx "),
    ("fmi2GetReal",                       "  2xxx7 "),
    ("fmi2GetInteger",                    "  2xxx7 "),
    ("fmi2GetBoolean",                    "  2xxx7 "),
    ("fmi2GetString",                     "  2xxx7 "),
    ("fmi2SetReal",                       " 1345   "),
    ("fmi2SetInteger",                    " 134    "),
    ("fmi2SetBoolean",                    " 134    "),
    ("fmi2SetString",                     " 134    "),
    ("fmi2GetFMUstate",                   " xxxxx7 "),
    ("fmi2SetFMUstate",                   " xxxxxx "),
    ("fmi2FreeFMUstate",                  " xxxxxx "),
    ("fmi2SerializedFMUstateSize",        " xxxxxx "),
    ("fmi2SerializeFMUstate",             " xxxxxx "),
    ("fmi2DeSerializeFMUstate",           " xxxxxx "),
    ("fmi2GetDirectionalDerivative",      "  xxxx7 "),
    ("fmi2SetRealInputDerivatives",       "        "),
    ("fmi2GetRealOutputDerivatives",      "        "),
    ("fmi2DoStep",                        "        "),
    ("fmi2CancelStep",                    "        "),
    ("fmi2GetStatus",                     "        "),
    ("fmi2GetRealStatus",                 "        "),
    ("fmi2GetIntegerStatus",              "        "),
    ("fmi2GetBooleanStatus",              "        "),
    ("fmi2GetStringStatus",               "        "),
    ("fmi2EnterEventMode",                "   xx   "),
    ("fmi2NewDiscreteStates",             "   x    "),
    ("fmi2EnterContinuousTimeMode",       "   x    "),
    ("fmi2CompletedIntegratorStep",       "    x   "),
    ("fmi2SetTime",                       "   xx   "),
    ("fmi2SetContinuousStates",           "    x   "),
    ("fmi2GetEventIndicators",            "  xxxx7 "),
    ("fmi2GetContinuousStates",           "  xxxx7 "),
    ("fmi2GetDerivatives",                "  xxxx7 "),
    ("fmi2GetNominalsOfContinuousStates", " x xxx7 "),
];

/// Whether the standard allows `name` in `state` on a Model Exchange instance.
pub fn allowed(name: &str, state: State) -> bool {
    TABLE
        .iter()
        .find(|(n, _)| *n == name)
        .is_some_and(|(_, cells)| cells.as_bytes()[state as usize] != b' ')
}

/// Whether `name` is one of the nine functions of Co-Simulation only (no cell allowed).
pub fn co_simulation_only(name: &str) -> bool {
    TABLE
        .iter()
        .any(|(n, cells)| *n == name && cells.trim().is_empty())
}

/// The state this FMU is in after an allowed call of `name` in `state` that returned fmi2OK;
/// `initialized`: whether the snapshot given to `fmi2SetFMUstate` had left initialization mode.
/// `fmi2SetFMUstate` departs from the standard as in Co-Simulation
/// ([`crate::fmi2::Deviation::SetFmuStateByInitialization`]): an initialized snapshot restores
/// event or continuous-time mode if the instance is in one of them, else event mode; one that
/// was not initialized, instantiated.
pub fn after_ok(name: &str, state: State, initialized: bool) -> State {
    match name {
        "fmi2EnterInitializationMode" => State::InitializationMode,
        "fmi2ExitInitializationMode" | "fmi2EnterEventMode" => State::EventMode,
        "fmi2EnterContinuousTimeMode" => State::ContinuousTimeMode,
        "fmi2Terminate" => State::Terminated,
        "fmi2Reset" => State::Instantiated,
        "fmi2FreeInstance" => State::StartAndEnd,
        "fmi2SetFMUstate" => match (initialized, state) {
            (false, _) => State::Instantiated,
            (true, s @ (State::EventMode | State::ContinuousTimeMode)) => s,
            (true, _) => State::EventMode,
        },
        _ => state,
    }
}

/// A Model Exchange instance of [`crate::calls::MODEL`] driven into `state` by legal calls
/// (error: straight from instantiated, by a NaN parameter), its log cleared; `None` for a state
/// no call sequence reaches.
pub fn drive(state: State) -> Option<Inst> {
    let a = api();
    let i = Inst::model_exchange(crate::calls::MODEL);
    // SAFETY: live instance, valid arguments.
    unsafe {
        match state {
            State::Instantiated => {}
            State::Error => assert_eq!(i.set_real(vr::R_M, f64::NAN), ERROR),
            State::InitializationMode
            | State::EventMode
            | State::ContinuousTimeMode
            | State::Terminated => {
                assert_eq!((a.setup_experiment)(i.c, 0, 0.0, 0.0, 0, 0.0), OK);
                assert_eq!((a.enter_initialization_mode)(i.c), OK);
                if state != State::InitializationMode {
                    assert_eq!((a.exit_initialization_mode)(i.c), OK, "{:?}", i.errors());
                }
                if state == State::ContinuousTimeMode {
                    assert_eq!((a.enter_continuous_time_mode)(i.c), OK);
                }
                if state == State::Terminated {
                    assert_eq!((a.terminate)(i.c), OK);
                }
            }
            _ => return None,
        }
    }
    i.clear_log();
    Some(i)
}

/// Asserts that the FMU says the Model Exchange instance `i` is in `state`: a function the
/// standard forbids there (and that belongs to Model Exchange) must log "`<fn>`: Illegal call
/// sequence (state `<state>`)". This FMU keeps the state after that (as in Co-Simulation), but
/// make it the last check on an instance, or reset it afterwards.
pub fn assert_state_named(i: &Inst, state: State, ctx: &str) {
    let a = api();
    i.clear_log();
    let mut info = EventInfo::default();
    let (name, st) = match state {
        // SAFETY: live instance, valid pointer.
        State::EventMode => ("fmi2SetContinuousStates", unsafe {
            (a.set_continuous_states)(i.c, ptr::null(), 0)
        }),
        // SAFETY: live instance, valid pointer.
        _ => ("fmi2NewDiscreteStates", unsafe {
            (a.new_discrete_states)(i.c, &mut info)
        }),
    };
    assert!(!allowed(name, state));
    assert_eq!(st, ERROR, "{ctx}: {name} in {}", state.name());
    let want = format!("{name}: Illegal call sequence (state {})", state.name());
    assert!(
        i.errors().contains(&want),
        "{ctx}: the FMU is not in {}: {:?}",
        state.name(),
        i.errors()
    );
}

/// Calls `name` on the Model Exchange instance `i` with harmless, valid arguments (the 34
/// functions of [`crate::calls::call`] and the 10 of Model Exchange); `None` for
/// fmi2FreeInstance.
pub fn call(i: &mut Inst, name: &str, snapshot: FmuState) -> Option<c_int> {
    let a = api();
    let c = i.c;
    let (nx, nz) = counts(crate::calls::MODEL);
    let mut buf = vec![0.0f64; nx.max(nz)];
    let mut info = EventInfo::default();
    let (mut enter, mut terminate) = (0 as c_int, 0 as c_int);
    // SAFETY: live instance; every array has the length given.
    let st = unsafe {
        match name {
            "fmi2EnterEventMode" => (a.enter_event_mode)(c),
            "fmi2NewDiscreteStates" => (a.new_discrete_states)(c, &mut info),
            "fmi2EnterContinuousTimeMode" => (a.enter_continuous_time_mode)(c),
            "fmi2CompletedIntegratorStep" => {
                (a.completed_integrator_step)(c, 1, &mut enter, &mut terminate)
            }
            "fmi2SetTime" => (a.set_time)(c, 0.0),
            "fmi2SetContinuousStates" => {
                // the states the instance has where it can tell them (harmless: nothing
                // changes), else zeros (the call is refused anyway)
                if (a.get_continuous_states)(c, buf.as_mut_ptr(), nx) != OK {
                    buf.fill(0.0);
                }
                i.clear_log();
                (a.set_continuous_states)(c, buf.as_ptr(), nx)
            }
            "fmi2GetEventIndicators" => (a.get_event_indicators)(c, buf.as_mut_ptr(), nz),
            "fmi2GetContinuousStates" => (a.get_continuous_states)(c, buf.as_mut_ptr(), nx),
            "fmi2GetDerivatives" => (a.get_derivatives)(c, buf.as_mut_ptr(), nx),
            "fmi2GetNominalsOfContinuousStates" => {
                (a.get_nominals_of_continuous_states)(c, buf.as_mut_ptr(), nx)
            }
            _ => {
                let func = crate::fmi2::Func::ALL
                    .into_iter()
                    .find(|f| f.name() == name)
                    .unwrap_or_else(|| panic!("no function {name}"));
                return crate::calls::call(i, func, snapshot);
            }
        }
    };
    Some(st)
}

/// (numberOfContinuousStates, numberOfEventIndicators) of `kind`, as its modelDescription.xml
/// declares them.
pub fn counts(kind: ModelKind) -> (usize, usize) {
    (
        leadscrew_models::model_exchange::states(kind).len(),
        leadscrew_models::model_exchange::EVENT_INDICATORS,
    )
}

/// A master's simulation of a Model Exchange instance: the classical fourth-order Runge-Kutta
/// method at a fixed step, state events located by bisection of the step to `EVENT_TIME_TOL`,
/// and at each event the event-mode iteration of FMI 2.0.5 §3.2 (fmi2NewDiscreteStates until
/// it needs no more, the states taken again when it says they changed).
pub struct Master<'a> {
    pub i: &'a Inst,
    pub t: f64,
    pub x: Vec<f64>,
    nz: usize,
    /// State events handled (event mode entered for a crossing)
    pub events: usize,
    /// fmi2NewDiscreteStates calls that reported changed continuous states
    pub state_changes: usize,
    /// Continuous inputs the master sets at every evaluation, as a function of time: value
    /// references and their values at t
    pub inputs: Option<(Vec<u32>, InputFn)>,
    /// Check the FMI rules of every event iteration ([`Master::event_iteration`]): once no new
    /// one is needed, fmi2NewDiscreteStates again changes nothing, and every indicator of the
    /// new mode is above zero
    pub strict: bool,
    /// The largest rise of E_stored and the largest fall of E_dissipated over one event
    /// iteration (J): at an event the decision only removes kinetic energy (docs/physics.md
    /// §7.10), so both stay at round-off
    pub worst_event_energy: (f64, f64),
}

/// Values of continuous inputs at a time.
pub type InputFn = fn(f64) -> Vec<f64>;

/// How closely the master locates an event in time (s).
pub const EVENT_TIME_TOL: f64 = 1e-13;

impl<'a> Master<'a> {
    /// Starts on an instance in event mode right after fmi2ExitInitializationMode: the event
    /// iteration, continuous-time mode, the initial states.
    pub fn start(i: &'a Inst, kind: ModelKind) -> Master<'a> {
        let (nx, nz) = counts(kind);
        let mut m = Master {
            i,
            t: 0.0,
            x: vec![0.0; nx],
            nz,
            events: 0,
            state_changes: 0,
            inputs: None,
            strict: false,
            worst_event_energy: (0.0, 0.0),
        };
        m.event_iteration();
        m.read_states();
        m
    }

    /// A master that goes on from (t, x) on an instance in continuous-time mode (restored from an
    /// FMU state, say).
    pub fn resume(i: &'a Inst, kind: ModelKind, t: f64, x: Vec<f64>) -> Master<'a> {
        Master {
            i,
            t,
            x,
            nz: counts(kind).1,
            events: 0,
            state_changes: 0,
            inputs: None,
            strict: false,
            worst_event_energy: (0.0, 0.0),
        }
    }

    fn check(&self, what: &str, st: c_int) {
        assert_eq!(st, OK, "{what} at t = {:e}: {:?}", self.t, self.i.errors());
    }

    fn read_states(&mut self) {
        // SAFETY: live instance; x has nx elements.
        let st = unsafe {
            (self.i.api.get_continuous_states)(self.i.c, self.x.as_mut_ptr(), self.x.len())
        };
        self.check("fmi2GetContinuousStates", st);
    }

    /// Event mode at the current instant: fmi2NewDiscreteStates until no new one is needed,
    /// then continuous-time mode. With `strict`, the rules of [`Master::strict`] are asserted.
    pub fn event_iteration(&mut self) {
        let a = self.i.api;
        let stored = self.i.get_real(leadscrew_models::vr::E_STORED);
        let dissipated = self.i.get_real(leadscrew_models::vr::E_DISSIPATED);
        for _ in 0..100 {
            let mut info = EventInfo::default();
            // SAFETY: live instance, valid pointer.
            let st = unsafe { (a.new_discrete_states)(self.i.c, &mut info) };
            self.check("fmi2NewDiscreteStates", st);
            if info.values_of_continuous_states_changed != 0 {
                self.state_changes += 1;
                self.read_states();
            }
            if info.new_discrete_states_needed == 0 {
                if self.strict {
                    self.assert_settled();
                }
                let (de, dd) = (
                    self.i.get_real(leadscrew_models::vr::E_STORED) - stored,
                    self.i.get_real(leadscrew_models::vr::E_DISSIPATED) - dissipated,
                );
                self.worst_event_energy.0 = self.worst_event_energy.0.max(de);
                self.worst_event_energy.1 = self.worst_event_energy.1.max(-dd);
                // SAFETY: live instance.
                let st = unsafe { (a.enter_continuous_time_mode)(self.i.c) };
                self.check("fmi2EnterContinuousTimeMode", st);
                if self.strict {
                    let z = self.indicators();
                    assert!(
                        z.iter().all(|&v| v > 0.0),
                        "t = {:e}: an indicator of the new mode is not above zero: {z:?}",
                        self.t
                    );
                }
                return;
            }
        }
        panic!("t = {:e}: the event iteration does not end", self.t);
    }

    /// After an event iteration that needs no more: fmi2NewDiscreteStates once more (a master
    /// iterating several FMUs to a fixed point calls it again) changes nothing: no new mode, no
    /// event counted, the same states and indicators.
    fn assert_settled(&mut self) {
        let a = self.i.api;
        let events = self.i.get_integer(leadscrew_models::vr::EVENTS);
        let z = self.indicators();
        let mut x = vec![0.0; self.x.len()];
        // SAFETY: live instance; x has nx elements.
        unsafe { (a.get_continuous_states)(self.i.c, x.as_mut_ptr(), x.len()) };
        let mut info = EventInfo::default();
        // SAFETY: live instance, valid pointer.
        let st = unsafe { (a.new_discrete_states)(self.i.c, &mut info) };
        self.check("fmi2NewDiscreteStates (again)", st);
        assert_eq!(
            (
                info.new_discrete_states_needed,
                info.values_of_continuous_states_changed
            ),
            (0, 0),
            "t = {:e}: a second fmi2NewDiscreteStates with nothing changed",
            self.t
        );
        assert_eq!(self.i.get_integer(leadscrew_models::vr::EVENTS), events);
        assert_eq!(self.indicators(), z, "t = {:e}", self.t);
        let mut x2 = vec![0.0; x.len()];
        // SAFETY: live instance; x2 has nx elements.
        unsafe { (a.get_continuous_states)(self.i.c, x2.as_mut_ptr(), x2.len()) };
        assert_eq!(x, x2, "t = {:e}", self.t);
    }

    /// Sets (t, x) and returns ẋ.
    pub fn derivatives(&self, t: f64, x: &[f64]) -> Vec<f64> {
        let a = self.i.api;
        let mut dx = vec![0.0; x.len()];
        // SAFETY: live instance; arrays of nx elements.
        unsafe {
            self.check("fmi2SetTime", (a.set_time)(self.i.c, t));
            if let Some((vrs, u)) = &self.inputs {
                let values = u(t);
                self.check(
                    "fmi2SetReal",
                    (a.set_real)(self.i.c, vrs.as_ptr(), vrs.len(), values.as_ptr()),
                );
            }
            self.check(
                "fmi2SetContinuousStates",
                (a.set_continuous_states)(self.i.c, x.as_ptr(), x.len()),
            );
            self.check(
                "fmi2GetDerivatives",
                (a.get_derivatives)(self.i.c, dx.as_mut_ptr(), dx.len()),
            );
        }
        dx
    }

    /// The event indicators at the (t, x) last set.
    pub fn indicators(&self) -> Vec<f64> {
        let mut z = vec![0.0; self.nz];
        // SAFETY: live instance; z has nz elements.
        let st = unsafe { (self.i.api.get_event_indicators)(self.i.c, z.as_mut_ptr(), z.len()) };
        self.check("fmi2GetEventIndicators", st);
        z
    }

    /// One RK4 step of `h` from (t, x); leaves (t + h, the result) set in the instance.
    fn rk4(&self, t: f64, x: &[f64], h: f64) -> Vec<f64> {
        let add = |x: &[f64], k: &[f64], s: f64| -> Vec<f64> {
            x.iter().zip(k).map(|(a, b)| a + s * b).collect()
        };
        let k1 = self.derivatives(t, x);
        let k2 = self.derivatives(t + 0.5 * h, &add(x, &k1, 0.5 * h));
        let k3 = self.derivatives(t + 0.5 * h, &add(x, &k2, 0.5 * h));
        let k4 = self.derivatives(t + h, &add(x, &k3, h));
        let y: Vec<f64> = (0..x.len())
            .map(|j| x[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]))
            .collect();
        // the instance at the step's end (for the indicators and fmi2CompletedIntegratorStep)
        self.derivatives(t + h, &y);
        y
    }

    /// Whether an indicator is at or below zero at the (t, x) last set.
    fn crossed(&self) -> bool {
        self.indicators().iter().any(|&z| z <= 0.0)
    }

    /// One step of at most `h`: to the first event inside it (located by bisection, then
    /// handled in event mode), else the whole step.
    pub fn step(&mut self, h: f64) {
        let y = self.rk4(self.t, &self.x, h);
        self.finish_step(h, y);
    }

    /// [`Master::step`] from its RK4 result `y` of the whole step, with the instance set at
    /// (t + h, y).
    fn finish_step(&mut self, h: f64, y: Vec<f64>) {
        let (t_end, y) = if self.crossed() {
            let (mut lo, mut hi) = (0.0, h);
            let mut y_hi = y;
            while hi - lo > EVENT_TIME_TOL {
                let mid = 0.5 * (lo + hi);
                let y_mid = self.rk4(self.t, &self.x, mid);
                if self.crossed() {
                    hi = mid;
                    y_hi = y_mid;
                } else {
                    lo = mid;
                }
            }
            self.derivatives(self.t + hi, &y_hi);
            (self.t + hi, y_hi)
        } else {
            (self.t + h, y)
        };
        self.t = t_end;
        self.x = y;
        let event = self.crossed();
        let a = self.i.api;
        if event {
            // SAFETY: live instance.
            let st = unsafe { (a.enter_event_mode)(self.i.c) };
            self.check("fmi2EnterEventMode", st);
            self.events += 1;
            self.event_iteration();
        } else {
            let (mut enter, mut stop) = (0, 0);
            // SAFETY: live instance, valid pointers.
            let st = unsafe { (a.completed_integrator_step)(self.i.c, 1, &mut enter, &mut stop) };
            self.check("fmi2CompletedIntegratorStep", st);
            assert_eq!((enter, stop), (0, 0), "t = {:e}", self.t);
        }
    }

    /// The FMU's nominal values of the continuous states.
    pub fn nominals(&self) -> Vec<f64> {
        let mut n = vec![0.0; self.x.len()];
        // SAFETY: live instance; n has nx elements.
        let st = unsafe {
            (self.i.api.get_nominals_of_continuous_states)(self.i.c, n.as_mut_ptr(), n.len())
        };
        self.check("fmi2GetNominalsOfContinuousStates", st);
        n
    }

    /// Steps until `t_end` with RK4 under step-doubling error control: a step of h is taken (with
    /// the event location of [`Master::step`]) only where it agrees with two steps of h/2 to
    /// `tol` relative to max(|x|, nominal) in every state; otherwise h is halved, and after an
    /// easy step doubled again up to `h_max`. An error-controlled master does not step over a
    /// zero crossing into the far side of a mode's domain, where the mode's right-hand side need
    /// not be smooth (a slipping mode carried past zero velocity, say, docs/physics.md §6.5).
    pub fn advance_controlled(&mut self, t_end: f64, h_max: f64, tol: f64) {
        let nominal = self.nominals();
        let mut h = h_max;
        while self.t < t_end - 1e-15 {
            let hs = h.min(t_end - self.t);
            let full = self.rk4(self.t, &self.x, hs);
            let half = self.rk4(self.t, &self.x, 0.5 * hs);
            let two = self.rk4(self.t + 0.5 * hs, &half, 0.5 * hs);
            let err = (0..full.len())
                .map(|j| (full[j] - two[j]).abs() / (tol * nominal[j].max(two[j].abs())))
                .fold(0.0, f64::max);
            if (err > 1.0 || err.is_nan()) && hs > 1e-12 {
                h = 0.5 * hs;
                continue;
            }
            // the step of h from `full` (the instance is at `two` now: set it back)
            self.derivatives(self.t + hs, &full);
            self.finish_step(hs, full);
            if err < 1.0 / 32.0 {
                h = (2.0 * h).min(h_max);
            }
        }
        self.derivatives(self.t, &self.x.clone());
    }

    /// Classical RK4 at the fixed step `h` until `t_end` without locating events: after each
    /// step fmi2CompletedIntegratorStep and the indicators' signs against those after the last
    /// step, and event mode where either asks for it (a master that handles every event late,
    /// by up to a step).
    pub fn advance_rk4_unlocated(&mut self, t_end: f64, h: f64) {
        self.derivatives(self.t, &self.x.clone());
        let mut z_prev = self.indicators();
        while self.t < t_end - 1e-15 {
            let step = h.min(t_end - self.t);
            let y = self.rk4(self.t, &self.x, step);
            self.t += step;
            self.x = y;
            z_prev = self.after_unlocated_step(z_prev);
        }
        self.derivatives(self.t, &self.x.clone());
    }

    /// Forward Euler at the fixed step `h` until `t_end`, as the simplest masters integrate
    /// (the FMU Compliance Checker, fmusim's `euler`): no event location; after each step
    /// `fmi2CompletedIntegratorStep`, then the signs of the indicators against those after the
    /// last step, and event mode where either asks for it. Every step lands where it lands:
    /// past a slip stop, a flank change, a contact or a stop by up to a step's worth.
    pub fn advance_euler(&mut self, t_end: f64, h: f64) {
        self.derivatives(self.t, &self.x.clone());
        let mut z_prev = self.indicators();
        while self.t < t_end - 1e-15 {
            let step = h.min(t_end - self.t);
            let dx = self.derivatives(self.t, &self.x.clone());
            let x: Vec<f64> = self.x.iter().zip(&dx).map(|(x, d)| x + step * d).collect();
            self.t += step;
            self.x = x;
            self.derivatives(self.t, &self.x.clone());
            z_prev = self.after_unlocated_step(z_prev);
        }
        self.derivatives(self.t, &self.x.clone());
    }

    /// What a master without event location does after each step: fmi2CompletedIntegratorStep,
    /// then the indicators' signs against `z_prev` (those after the last step), and event mode
    /// with the event iteration where either asks for it. Returns the indicators to compare the
    /// next step with.
    fn after_unlocated_step(&mut self, z_prev: Vec<f64>) -> Vec<f64> {
        let a = self.i.api;
        let (mut enter, mut stop) = (0, 0);
        // SAFETY: live instance, valid pointers.
        let st = unsafe { (a.completed_integrator_step)(self.i.c, 1, &mut enter, &mut stop) };
        self.check("fmi2CompletedIntegratorStep", st);
        let z = self.indicators();
        let crossed = z
            .iter()
            .zip(&z_prev)
            .any(|(now, before)| (*now > 0.0) != (*before > 0.0));
        if enter == 0 && !crossed {
            return z;
        }
        // SAFETY: live instance.
        let st = unsafe { (a.enter_event_mode)(self.i.c) };
        self.check("fmi2EnterEventMode", st);
        self.events += 1;
        self.event_iteration();
        self.indicators()
    }

    /// Steps of `h` (the last one shorter) until `t_end`.
    pub fn advance_to(&mut self, t_end: f64, h: f64) {
        while self.t < t_end - 1e-15 {
            let step = h.min(t_end - self.t);
            self.step(step);
        }
        // the instance at the master's current (t, x) (its outputs are read there)
        self.derivatives(self.t, &self.x.clone());
    }
}
