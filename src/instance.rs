//! One simulation instance, in safe Rust: the variable values, the experiment set-up, the
//! stepping (`do_step` drives the kernel to the communication point), FMU state snapshots and
//! their serialization. The FFI layer (`fmi2`) owns the FMI state machine and the callbacks; it
//! translates every C call into one call here and every [`FmuError`] into a status and a log line.

use leadscrew_kernel::data::{ElementRole, NQ, X};
use leadscrew_kernel::simulation::{EventRecord, Simulation};
use leadscrew_kernel::Excitation;
use leadscrew_models::table::{drive, Causality, Initial, VarDef, VarType, Variability};
use leadscrew_models::values::Values;
use leadscrew_models::{defs, vr, ModelKind};
use std::collections::VecDeque;

mod fmi3;
mod model_exchange;
mod serial;

pub use fmi3::{Segment, Step3, StepEnd, StepOptions};
pub use model_exchange::EventInfo;

/// Why a call failed: the status to return and the text to log.
#[derive(Clone, Debug, PartialEq)]
pub enum FmuError {
    /// `fmi2Error`: the instance must be reset or freed (for a rejected call whose arguments
    /// were wrong, the instance itself is unchanged).
    Error(String),
    /// `fmi2Discard`: the step was not done, the instance is as before it.
    Discard(String),
}

impl FmuError {
    /// The text to log.
    pub fn message(&self) -> &str {
        match self {
            FmuError::Error(m) | FmuError::Discard(m) => m,
        }
    }
}

/// What a successful call has to tell.
#[derive(Clone, Debug, PartialEq)]
pub enum Report {
    /// Nothing to tell: `fmi2OK`.
    Ok,
    /// `fmi2Warning` with this text (e.g. a tolerance that was clamped).
    Warning(String),
}

/// Where in the FMI state machine a `set` happens; decides which variables may be set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// After `fmi2Instantiate`, before `fmi2EnterInitializationMode`
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`
    Initialization,
    /// After `fmi2ExitInitializationMode` (Co-Simulation: step complete; Model Exchange:
    /// continuous-time mode, where inputs change continuously)
    Stepping,
    /// Model Exchange event mode: an input may change discontinuously here (FMI 2.0.5 §3.1: a
    /// discontinuous change of a continuous-time input is an event)
    Event,
}

/// One instance of one model.
#[derive(Clone, Debug)]
pub struct Instance {
    kind: ModelKind,
    /// Current values of every variable (parameters, inputs, outputs).
    pub(crate) values: Values,
    tolerance: f64,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    initialized: bool,
    /// First derivatives of theta_in, omega_in, F_load, tau_motor for the next step (`INPUTS`
    /// order)
    input_der: [f64; NIN],
    /// Whether each of them was set
    input_der_set: [bool; NIN],
    /// θ_i at the current time (drive = speed integrates omega_in into it)
    theta_i: f64,
    /// The running simulation, after initialization
    sim: Option<Simulation>,
    /// 1 / cos α_n of the thread form (docs/physics.md §11.2): `N_flank` = N times this
    pub(crate) flank_factor: f64,
    event_logging: bool,
    log: VecDeque<EventRecord>,
    /// Model Exchange: what the instance keeps besides (`None`: Co-Simulation)
    me: Option<model_exchange::MeData>,
}

/// Number of inputs.
const NIN: usize = 4;

/// The inputs with derivatives, in the order of `Instance::input_der`.
const INPUTS: [u32; NIN] = [vr::THETA_IN, vr::OMEGA_IN, vr::F_LOAD, vr::TAU_MOTOR];

/// How many spacings of the doubles at the FMU's time a master's currentCommunicationPoint may
/// be off it (the rounding of the master's own time sums).
const SLACK_ULPS: f64 = 16.0;

/// The fewest spacings of the doubles at t that a step t → t + h must span (1 % resolution of
/// the step's duration).
const MIN_STEP_ULPS: f64 = 100.0;

/// Relative tolerance when `fmi2SetupExperiment` gives none.
pub const DEFAULT_TOLERANCE: f64 = 1e-8;

impl Instance {
    /// A fresh instance with the start values of the table.
    pub fn new(kind: ModelKind) -> Instance {
        Instance {
            kind,
            values: Values::start(kind),
            tolerance: DEFAULT_TOLERANCE,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            initialized: false,
            input_der: [0.0; NIN],
            input_der_set: [false; NIN],
            theta_i: 0.0,
            sim: None,
            flank_factor: 1.0,
            event_logging: false,
            log: VecDeque::new(),
            me: None,
        }
    }

    /// The model of this instance.
    pub fn kind(&self) -> ModelKind {
        self.kind
    }

    /// Simulation time.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Whether `exit_initialization` has succeeded (after it, only inputs may be set).
    pub fn is_initialized(&self) -> bool {
        self.initialized
    }

    /// Turns the event log on or off (category `logEvents`); off by default, and off it costs
    /// nothing inside `do_step`.
    pub fn set_event_logging(&mut self, on: bool) {
        self.event_logging = on;
        if let Some(sim) = &mut self.sim {
            sim.set_event_log(on);
        }
    }

    /// The oldest message of the event log not yet taken, if any, as a user reads it
    /// ([`EventRecord::describe`]).
    pub fn pop_log(&mut self) -> Option<String> {
        let e = self.log.pop_front()?;
        Some(match &self.sim {
            Some(sim) => e.describe(sim.model()),
            None => format!("t = {:.15} s (event {})", e.t, e.number),
        })
    }

    /// The oldest event of the log not yet taken, if any (the event log as data).
    pub fn pop_event(&mut self) -> Option<EventRecord> {
        self.log.pop_front()
    }

    /// The running simulation (after initialization), for tests and benchmarks.
    pub fn simulation(&self) -> Option<&Simulation> {
        self.sim.as_ref()
    }

    /// The relative tolerance in force.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Back to the state right after `new`: start values, time, tolerance (`fmi2Reset`).
    pub fn reset(&mut self) {
        let logging = self.event_logging;
        let me = self.is_model_exchange();
        *self = Instance::new(self.kind);
        self.set_model_exchange(me);
        self.event_logging = logging;
    }

    fn lookup(&self, vref: u32, ty: VarType, what: &str) -> Result<&'static VarDef, FmuError> {
        let d = self.kind.variable(vref).ok_or_else(|| {
            FmuError::Error(format!(
                "{what}: unknown value reference {vref} for model {}",
                self.kind.def().identifier
            ))
        })?;
        if d.ty != ty {
            return Err(FmuError::Error(format!(
                "{what}: value reference {vref} is variable {}, an {}, not an {}: use fmi2Get{}/fmi2Set{}",
                d.name,
                type_word(d.ty),
                type_word(ty),
                d.ty.name(),
                d.ty.name()
            )));
        }
        Ok(d)
    }

    /// The FMI 2.0 rule of which variables may be set in which phase (state machine table of
    /// the standard, section 4.2.4): before/at initialization everything with a start value
    /// (initial exact or approx, and inputs); after it only inputs (no parameter is tunable).
    fn check_settable(d: &VarDef, phase: Phase, what: &str) -> Result<(), FmuError> {
        let has_start = matches!(d.initial, Some(Initial::Exact) | Some(Initial::Approx))
            || d.causality == Causality::Input;
        let ok = match phase {
            Phase::Instantiated | Phase::Initialization => {
                has_start && d.variability != Variability::Constant
            }
            Phase::Stepping | Phase::Event => {
                d.causality == Causality::Input
                    || (d.causality == Causality::Parameter
                        && d.variability == Variability::Tunable)
            }
        };
        if ok {
            Ok(())
        } else {
            let rule = match phase {
                Phase::Stepping | Phase::Event => "after initialization only inputs may be set",
                _ => {
                    "only variables with a start value (initial exact/approx) and inputs may be set"
                }
            };
            Err(FmuError::Error(format!(
                "{what}: variable {} (causality {}, variability {}) cannot be set now: {rule}",
                d.name,
                d.causality.name(),
                d.variability.name()
            )))
        }
    }

    /// `fmi2SetReal` for one variable.
    pub fn set_real(&mut self, vref: u32, value: f64, phase: Phase) -> Result<(), FmuError> {
        let d = self.lookup(vref, VarType::Real, "fmi2SetReal")?;
        Self::check_settable(d, phase, "fmi2SetReal")?;
        if !value.is_finite() {
            return Err(FmuError::Error(format!(
                "fmi2SetReal: variable {} = {value}: values must be finite",
                d.name
            )));
        }
        // An input's value and its derivative both describe the input at the start of the next
        // step, whichever of fmi2SetReal and fmi2SetRealInputDerivatives comes first: setting
        // the value keeps a derivative set since the last step. Derivatives last one step
        // (`do_step` resets them), so an input without one is held constant.
        let old = self.values.real[vref as usize];
        self.values.real[vref as usize] = value;
        if phase == Phase::Initialization {
            self.provisional_outputs();
        }
        if matches!(phase, Phase::Stepping | Phase::Event) {
            self.me_input_set(vref, old, phase == Phase::Event)?;
        }
        self.me_touch();
        Ok(())
    }

    /// `fmi2SetInteger` for one variable.
    pub fn set_integer(&mut self, vref: u32, value: i32, phase: Phase) -> Result<(), FmuError> {
        let d = self.lookup(vref, VarType::Integer, "fmi2SetInteger")?;
        Self::check_settable(d, phase, "fmi2SetInteger")?;
        self.values.int[vref as usize] = value;
        if phase == Phase::Initialization {
            self.provisional_outputs();
        }
        Ok(())
    }

    /// `fmi2SetBoolean` for one variable.
    pub fn set_boolean(&mut self, vref: u32, value: bool, phase: Phase) -> Result<(), FmuError> {
        let d = self.lookup(vref, VarType::Boolean, "fmi2SetBoolean")?;
        Self::check_settable(d, phase, "fmi2SetBoolean")?;
        self.values.boolean[vref as usize] = value;
        if phase == Phase::Initialization {
            self.provisional_outputs();
        }
        Ok(())
    }

    /// `fmi2GetReal` for one variable.
    pub fn get_real(&self, vref: u32) -> Result<f64, FmuError> {
        let d = self.lookup(vref, VarType::Real, "fmi2GetReal")?;
        let x = self
            .derived_value(vref)
            .unwrap_or(self.values.real[vref as usize]);
        if !x.is_finite() {
            // Only outputs computed from values of absurd size get here (in initialization
            // mode, before the parameter rules have run: k = 1e300 turns any twist into an
            // infinite torque); a number that is not one is never returned with fmi2OK.
            return Err(FmuError::Error(format!(
                "fmi2GetReal: variable {} = {x} is not a finite number: the values set overflow the model's arithmetic; set parameters and inputs of physical size",
                d.name
            )));
        }
        Ok(x)
    }

    /// `fmi2GetInteger` for one variable.
    pub fn get_integer(&self, vref: u32) -> Result<i32, FmuError> {
        self.lookup(vref, VarType::Integer, "fmi2GetInteger")?;
        Ok(self.values.int[vref as usize])
    }

    /// `fmi2GetBoolean` for one variable.
    pub fn get_boolean(&self, vref: u32) -> Result<bool, FmuError> {
        self.lookup(vref, VarType::Boolean, "fmi2GetBoolean")?;
        Ok(self.values.boolean[vref as usize])
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<Report, FmuError> {
        if !start_time.is_finite() {
            return Err(FmuError::Error(format!(
                "fmi2SetupExperiment: startTime = {start_time}: must be finite"
            )));
        }
        if let Some(stop) = stop_time {
            if !stop.is_finite() || stop < start_time {
                return Err(FmuError::Error(format!(
                    "fmi2SetupExperiment: stopTime = {stop}: must be finite and >= startTime = {start_time}"
                )));
            }
        }
        let mut report = Report::Ok;
        match tolerance {
            None => self.tolerance = DEFAULT_TOLERANCE,
            Some(t) if !t.is_finite() || t <= 0.0 => {
                return Err(FmuError::Error(format!(
                    "fmi2SetupExperiment: tolerance = {t}: must be finite and > 0"
                )));
            }
            Some(t) => {
                let clamped = t.clamp(MIN_TOLERANCE, MAX_TOLERANCE);
                if clamped != t {
                    report = Report::Warning(format!(
                        "fmi2SetupExperiment: tolerance = {t} is outside [{MIN_TOLERANCE:e}, {MAX_TOLERANCE:e}]: using {clamped:e}"
                    ));
                }
                self.tolerance = clamped;
            }
        }
        self.start_time = start_time;
        self.stop_time = stop_time;
        self.time = start_time;
        Ok(report)
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Result<(), FmuError> {
        self.provisional_outputs();
        Ok(())
    }

    /// Outputs from the start values, so that `fmi2GetReal` in initialization mode gives the
    /// initial outputs; parameters that do not validate leave them as they are (the error is
    /// reported by `fmi2ExitInitializationMode`).
    fn provisional_outputs(&mut self) {
        if let Ok(sim) = self.start_simulation() {
            let exc = self.excitation(self.time);
            self.write_outputs(&sim, &exc);
        }
    }

    /// The simulation from the start values, with the calculated parameters written and the
    /// flank factor taken (docs/physics.md §11).
    fn start_simulation(&mut self) -> Result<Simulation, String> {
        let calc = defs::calculated(&self.values)?;
        let md = defs::build(self.kind, &self.values)?;
        calc.write(&mut self.values);
        self.flank_factor = calc.flank_factor;
        let mut p = [0.0; NQ];
        let mut pd = [0.0; NQ];
        let mut k = 0;
        // the model's coordinates as (position, velocity) value references, q's order; the
        // kernel is right-handed, so a left hand's axial start values enter negated (§11.1)
        for (i, &(pos, vel)) in defs::coordinates(self.kind).iter().enumerate() {
            if md.d < md.n && i == X {
                continue; // eliminated by the kinematic constraint
            }
            let h = if defs::AXIAL.contains(&pos) {
                calc.hand
            } else {
                1.0
            };
            p[k] = h * self.values.real[pos as usize];
            pd[k] = h * self.values.real[vel as usize];
            k += 1;
        }
        let r = &self.values.real;
        let exc = Excitation {
            t0: self.time,
            theta: [r[vr::THETA_IN as usize], 0.0, 0.0],
            load: [calc.hand * r[vr::F_LOAD as usize], 0.0],
            torque: [r[vr::TAU_MOTOR as usize], 0.0],
        };
        // torque drive: the rotor starts at theta_in, turning at omega_in
        let motor = [r[vr::THETA_IN as usize], r[vr::OMEGA_IN as usize]];
        Simulation::start(md, self.time, &p, &pd, motor, &exc).map_err(|e| e.to_string())
    }

    /// `fmi2ExitInitializationMode`: validates the parameters and computes the initial outputs.
    pub fn exit_initialization(&mut self) -> Result<(), FmuError> {
        self.theta_i = self.values.real[vr::THETA_IN as usize];
        let mut sim = self
            .start_simulation()
            .map_err(|e| FmuError::Error(format!("fmi2ExitInitializationMode: {e}")))?;
        if self.event_logging {
            sim.set_event_log(true);
        }
        let exc = self.excitation(self.time);
        self.write_outputs(&sim, &exc);
        self.check_finite("fmi2ExitInitializationMode")?;
        self.sim = Some(sim);
        self.initialized = true;
        self.me_start();
        Ok(())
    }

    /// θ_i(t) and R(t) over the step starting at t0, from the inputs and their derivatives; R as
    /// the right-handed kernel sees it (negated for a left hand, docs/physics.md §11.1).
    fn excitation(&self, t0: f64) -> Excitation {
        let v = &self.values.real;
        let om = v[vr::OMEGA_IN as usize];
        let theta = if self.values.int[vr::DRIVE as usize] == drive::SPEED {
            [self.theta_i, om, 0.5 * self.input_der[1]]
        } else {
            let slope = if self.input_der_set[0] {
                self.input_der[0]
            } else {
                om
            };
            [v[vr::THETA_IN as usize], slope, 0.0]
        };
        let hand = defs::hand(&self.values);
        Excitation {
            t0,
            theta,
            load: [hand * v[vr::F_LOAD as usize], hand * self.input_der[2]],
            torque: [v[vr::TAU_MOTOR as usize], self.input_der[3]],
        }
    }

    fn write_outputs(&mut self, sim: &Simulation, exc: &Excitation) {
        Self::write_values(&mut self.values, self.kind, sim, exc, self.flank_factor);
    }

    /// The outputs of `sim` into `values` (an associated function, so that it can borrow the
    /// instance's simulation and its values at once: moving the simulation out and back cost
    /// two copies of it per doStep).
    fn write_values(
        values: &mut Values,
        kind: ModelKind,
        sim: &Simulation,
        exc: &Excitation,
        flank_factor: f64,
    ) {
        let o = sim.outputs(exc);
        let md = sim.model();
        let r = &mut values.real;
        for (i, &(pos, vel)) in defs::coordinates(kind).iter().enumerate() {
            r[pos as usize] = o.q[i];
            r[vel as usize] = o.qd[i];
        }
        r[vr::N as usize] = o.normal;
        r[vr::N1 as usize] = o.normal;
        r[vr::N2 as usize] = o.n2;
        r[vr::F_FRICTION as usize] = o.f_thread;
        r[vr::V_SLIP as usize] = o.v_s;
        r[vr::TAU_COUPLING as usize] = o.tau;
        r[vr::THETA_MOTOR as usize] = o.motor[0];
        r[vr::OMEGA_MOTOR as usize] = o.motor[1];
        r[vr::E_DISSIPATED as usize] = sim.energy_dissipated();
        r[vr::W_INPUT as usize] = sim.work_input();
        r[vr::E_STORED as usize] = o.e_stored;
        r[vr::DELTA as usize] = o.delta;
        r[vr::N_FLANK as usize] = o.normal * flank_factor;
        r[vr::F_STOP as usize] = o.f_stop;
        if defs::hand(values) < 0.0 {
            // the mirror of the right-handed kernel's axial outputs (§11.1)
            for vref in defs::AXIAL {
                values.real[vref as usize] = -values.real[vref as usize];
            }
        }
        let mode = sim.mode();
        let role_mode = |role: ElementRole| -> i32 {
            (0..md.ne)
                .find(|&j| md.elements[j].role == role)
                .map_or(0, |j| {
                    (md.alpha[j].signum() as i32) * i32::from(mode.slip[md.group_of[j]])
                })
        };
        values.int[vr::MODE as usize] = role_mode(ElementRole::Thread);
        values.int[vr::MODE_SUPPORT as usize] = role_mode(ElementRole::Support);
        values.int[vr::MODE_NUT as usize] = role_mode(ElementRole::Nut);
        values.int[vr::EVENTS as usize] = i32::try_from(sim.events()).unwrap_or(i32::MAX);
        values.boolean[vr::IN_CONTACT as usize] = o.in_contact;
    }

    /// `fmi2DoStep` from `t` (must equal the instance's time) over `h` > 0.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<Report, FmuError> {
        let (t_start, t_end) = self.step_interval(t, h)?;
        self.step_to(t_start, t_end)
    }

    /// The interval of a communication step from the master's `t` over `h`: it starts at the
    /// FMU's own time and ends at `t` + `h`; errors for a step that does not follow the last
    /// one, one the doubles at `t` cannot resolve, or one past the stop time.
    fn step_interval(&self, t: f64, h: f64) -> Result<(f64, f64), FmuError> {
        if !t.is_finite() || !h.is_finite() || h <= 0.0 {
            return Err(FmuError::Error(format!(
                "fmi2DoStep: currentCommunicationPoint = {t}, communicationStepSize = {h}: the step size must be finite and > 0"
            )));
        }
        // The master's t may miss the FMU's time by the rounding of its own sums (t_prev + h
        // against k h): a few ulps. Anything more is a step that does not follow the last one.
        let slack = SLACK_ULPS * f64::EPSILON * t.abs().max(self.time.abs());
        if (t - self.time).abs() > slack {
            return Err(FmuError::Error(format!(
                "fmi2DoStep: currentCommunicationPoint = {t:e} s does not match the FMU's time {:e} s (off by {:e} s, more than the {slack:e} s that rounding explains): a step must start where the last one ended; pass that time, or restore an FMU state taken at {t:e} s with fmi2SetFMUstate",
                self.time,
                t - self.time
            )));
        }
        // A step must be resolved by the doubles around t: its end t + h must lie at least
        // MIN_STEP_ULPS spacings of them past t, or the step would be a silent no-op (t + h = t
        // at t = 1e15 s for h = 1 ms) or integrate a duration rounded by percents.
        let end = t + h;
        if !end.is_finite() {
            return Err(FmuError::Error(format!(
                "fmi2DoStep: the step's end currentCommunicationPoint + communicationStepSize = {t:e} + {h:e} s overflows: take a smaller step"
            )));
        }
        let spacing = f64::EPSILON * t.abs();
        if end - t < MIN_STEP_ULPS * spacing {
            return Err(FmuError::Error(format!(
                "fmi2DoStep: communicationStepSize = {h:e} s is below the time resolution at currentCommunicationPoint = {t:e} s (doubles there are {spacing:e} s apart; a step must span at least {MIN_STEP_ULPS} of them): start the experiment at a smaller startTime, or take steps of at least {:e} s",
                MIN_STEP_ULPS * spacing
            )));
        }
        // The step starts at the FMU's own time, which the master's currentCommunicationPoint
        // may miss by a few ulps (t_prev + h against k h): restarting at the master's value
        // would move the state to another instant and throw away the first stage carried from
        // the last step (a third of all doSteps did). It ends at the master's t + h, so the
        // two clocks do not drift apart.
        let t_start = self.time;
        let t_end = if end > t_start { end } else { t_start + h };
        if let Some(stop) = self.stop_time {
            if t_end > stop + 1e-9 * stop.abs().max(1.0) {
                return Err(FmuError::Error(format!(
                    "fmi2DoStep: the step to {t_end} goes past stopTime = {stop} set by fmi2SetupExperiment"
                )));
            }
        }
        Ok((t_start, t_end))
    }

    /// The step of `fmi2DoStep` over [`Instance::step_interval`]'s interval.
    fn step_to(&mut self, t_start: f64, t_end: f64) -> Result<Report, FmuError> {
        let exc = self.excitation(t_start);
        let rtol = self.tolerance;
        let Some(sim) = self.sim.as_mut() else {
            return Err(FmuError::Error(
                "fmi2DoStep: the instance is not initialized".into(),
            ));
        };
        // (sim.time() is the FMU's time already: t_start)
        let max_steps = u64::try_from(self.values.int[vr::MAX_STEPS as usize])
            .unwrap_or(1)
            .max(1);
        let result = sim.advance(t_end, rtol, &exc, max_steps);
        if let Some(log) = sim.drain_log() {
            self.log.extend(log);
        }
        if let Err(e) = result {
            let sim_t = sim.time();
            if let Some(sim) = self.sim.as_ref() {
                Self::write_values(&mut self.values, self.kind, sim, &exc, self.flank_factor);
            }
            self.time = sim_t;
            if self.values.int[vr::DRIVE as usize] == drive::SPEED {
                self.theta_i = exc.theta_i(sim_t).0;
            }
            let msg = format!("fmi2DoStep: {e}");
            // only part of the interval was computed: fmi2Discard, with fmi2LastSuccessfulTime
            return Err(match e {
                leadscrew_kernel::simulation::StepError::Budget(_) => FmuError::Discard(msg),
                _ => FmuError::Error(msg),
            });
        }
        // θ_i at the end of the step (speed drive: the integral of omega_in)
        let (th_end, _) = exc.theta_i(t_end);
        if self.values.int[vr::DRIVE as usize] == drive::SPEED {
            self.theta_i = th_end;
        } else {
            // (the variable theta_i integrates omega_in in either drive)
            self.theta_i += (t_end - t_start) * self.values.real[vr::OMEGA_IN as usize];
        }
        self.time = t_end;
        self.input_der = [0.0; NIN];
        self.input_der_set = [false; NIN];
        if let Some(sim) = self.sim.as_ref() {
            Self::write_values(&mut self.values, self.kind, sim, &exc, self.flank_factor);
        }
        self.check_finite("fmi2DoStep")?;
        Ok(Report::Ok)
    }

    /// An error naming the first output of the model whose value is not finite (the numbers
    /// overflowed: parameters of absurd magnitude, or an absurd time), if there is one. The
    /// instance goes to `error` with it: a non-finite number is never returned with fmi2OK.
    fn check_finite(&self, what: &str) -> Result<(), FmuError> {
        for d in self.kind.variables() {
            if d.causality == Causality::Output && d.ty == VarType::Real {
                let x = self.values.real[d.vr as usize];
                if !x.is_finite() {
                    return Err(FmuError::Error(format!(
                        "{what}: output {} = {x} at t = {:e} s is not finite: the model's numbers overflowed; check the magnitudes of the parameters (and of the inputs and the time)",
                        d.name, self.time
                    )));
                }
            }
        }
        Ok(())
    }

    /// `fmi2SetRealInputDerivatives` for one input; only order 1 is supported.
    pub fn set_input_derivative(
        &mut self,
        vref: u32,
        order: i32,
        value: f64,
    ) -> Result<(), FmuError> {
        let what = "fmi2SetRealInputDerivatives";
        let d = self.lookup(vref, VarType::Real, what)?;
        let Some(k) = INPUTS.iter().position(|&v| v == vref) else {
            return Err(FmuError::Error(format!(
                "{what}: variable {} is not an input",
                d.name
            )));
        };
        if order != 1 {
            return Err(FmuError::Error(format!(
                "{what}: variable {}, order {order}: only first derivatives (order 1) are supported",
                d.name
            )));
        }
        if !value.is_finite() {
            return Err(FmuError::Error(format!(
                "{what}: variable {} derivative = {value}: values must be finite",
                d.name
            )));
        }
        self.input_der[k] = value;
        self.input_der_set[k] = true;
        Ok(())
    }

    /// The inputs that have a derivative for the next step, as a person reads them (for the
    /// `logCalls` line of `fmi2DoStep`): `F_load(t) = -50 + -1000·(t - t0)`; `None` when no
    /// derivative is set, so every input is held constant over the step.
    pub fn input_plan(&self) -> Option<String> {
        let parts: Vec<String> = INPUTS
            .iter()
            .zip(self.input_der_set)
            .zip(self.input_der)
            .filter(|((_, set), _)| *set)
            .map(|((&v, _), d)| {
                let name = self
                    .kind
                    .variables()
                    .find(|x| x.vr == v)
                    .map_or("?", |x| x.name);
                format!(
                    "{name}(t) = {} + {d}·(t - t0)",
                    self.values.real[v as usize]
                )
            })
            .collect();
        (!parts.is_empty()).then(|| {
            format!(
                "inputs over the step from t0 = {}: {}; the other inputs are held constant",
                self.time,
                parts.join(", ")
            )
        })
    }

    /// `fmi2GetRealOutputDerivatives` for one output; only order 1 is supported. States give
    /// their exact derivative; the other outputs a central difference along the flow of the
    /// current mode over ±1e-7 s.
    pub fn output_derivative(&self, vref: u32, order: i32) -> Result<f64, FmuError> {
        let what = "fmi2GetRealOutputDerivatives";
        let d = self.lookup(vref, VarType::Real, what)?;
        if d.causality != Causality::Output {
            return Err(FmuError::Error(format!(
                "{what}: variable {} is not an output",
                d.name
            )));
        }
        if order != 1 {
            return Err(FmuError::Error(format!(
                "{what}: variable {}, order {order}: only first derivatives (order 1) are supported",
                d.name
            )));
        }
        let Some(sim) = &self.sim else {
            return Err(FmuError::Error(format!(
                "{what}: the instance is not initialized"
            )));
        };
        let exc = self.excitation(self.time);
        let eps = 1e-7;
        let (p, m) = sim.outputs_along_flow(&exc, eps);
        let diff = |a: f64, b: f64| (a - b) / (2.0 * eps);
        // the axial outputs of a left hand are the kernel's negated (§11.1)
        let hand = if defs::AXIAL.contains(&vref) {
            defs::hand(&self.values)
        } else {
            1.0
        };
        let md = sim.model();
        let dd = md.d;
        let y = sim.y();
        let dy = sim.derivative(&exc);
        let idx = |i: usize| -> usize {
            // index of coordinate i among the independent coordinates
            if dd < md.n && i > X {
                i - 1
            } else {
                i
            }
        };
        // θ̇_i: the rotor's speed (torque drive), the prescribed one otherwise
        let om_i = match sim.kernel().rotor_index() {
            Some(ri) => y[ri + 1],
            None => exc.theta_i(self.time).1,
        };
        let v = match vref {
            vr::THETA => y[dd],
            vr::OMEGA => dy[dd],
            vr::X | vr::V if dd < md.n => {
                let (a, b) = if vref == vr::X {
                    (p.q[1], m.q[1])
                } else {
                    (p.qd[1], m.qd[1])
                };
                diff(a, b)
            }
            vr::X => y[dd + 1],
            vr::V => dy[dd + 1],
            vr::X1 | vr::THETA2 => y[dd + idx(2)],
            vr::V1 | vr::OMEGA2 => dy[dd + idx(2)],
            vr::E_DISSIPATED => dy[2 * dd],
            vr::W_INPUT => dy[2 * dd + 1],
            vr::N | vr::N1 => diff(p.normal, m.normal),
            vr::N2 => diff(p.n2, m.n2),
            vr::F_FRICTION => diff(p.f_thread, m.f_thread),
            vr::V_SLIP => diff(p.v_s, m.v_s),
            // exact: k (θ̇_i − θ̇), and dE/dt = input power − dissipated power
            vr::TAU_COUPLING => md.k_coupling * (om_i - y[dd]),
            vr::THETA_MOTOR => om_i,
            vr::OMEGA_MOTOR => match sim.kernel().rotor_index() {
                Some(ri) => dy[ri + 1],
                None => 2.0 * exc.theta[2],
            },
            vr::E_STORED => dy[2 * dd + 1] - dy[2 * dd],
            vr::DELTA => diff(p.delta, m.delta),
            vr::N_FLANK => self.flank_factor * diff(p.normal, m.normal),
            vr::F_STOP => diff(p.f_stop, m.f_stop),
            _ => {
                return Err(FmuError::Error(format!(
                    "{what}: variable {} has no derivative",
                    d.name
                )))
            }
        };
        let v = hand * v;
        if !v.is_finite() {
            return Err(FmuError::Error(format!(
                "{what}: the derivative of variable {} = {v} is not a finite number: the state's numbers overflow",
                d.name
            )));
        }
        Ok(v)
    }

    /// Serialized FMU state: self-contained bytes (see `serial`).
    pub fn to_bytes(&self) -> Vec<u8> {
        serial::to_bytes(self)
    }

    /// An instance from bytes of `to_bytes`; rejects anything else with `FmuError::Error`.
    pub fn from_bytes(kind: ModelKind, bytes: &[u8]) -> Result<Instance, FmuError> {
        serial::from_bytes(kind, bytes)
            .map_err(|e| FmuError::Error(format!("fmi2DeSerializeFMUstate: {e}")))
    }
}

/// A base type as the messages say it ("an fmi2Real").
fn type_word(t: VarType) -> &'static str {
    match t {
        VarType::Real => "fmi2Real",
        VarType::Integer => "fmi2Integer",
        VarType::Boolean => "fmi2Boolean",
    }
}

/// Smallest relative tolerance accepted (below it, round-off dominates the error estimate).
pub const MIN_TOLERANCE: f64 = 1e-13;
/// Largest relative tolerance accepted (above it, events would be located too coarsely).
pub const MAX_TOLERANCE: f64 = 1e-3;
