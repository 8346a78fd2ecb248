//! The instance as an FMI 3.0 FMU, where FMI 3.0 asks more of it than FMI 2.0 does: a
//! Co-Simulation step that returns early ([`Instance::fmi3_begin_step`],
//! [`Instance::fmi3_run`]) and the variables only FMI 3.0 declares (the independent time and the
//! event indicators, [`Instance::fmi3_get_real`]).
//!
//! # A step of `fmi3DoStep`
//!
//! The step is the kernel's event loop of a communication step (docs/physics.md §6.3) with its
//! pauses (`Simulation::run`), driven by the FFI layer one segment at a time, so that the FFI
//! layer can call the master's intermediate-update callback between two segments with no
//! borrow of the instance held:
//!
//! - with intermediate updates, the run pauses after every accepted integrator step and after
//!   every event that changed the mode ([`Segment::Intermediate`]); the outputs are written at
//!   that state, so that the callback reads them there. A master may set the continuous inputs
//!   there: from that instant the step goes on with the new values held
//!   ([`Instance::fmi3_inputs_changed`]), as a new communication step would start there (an
//!   angle jump books its work, §8.1);
//! - with event mode (and early return allowed), the step ends right after the decision of the
//!   first event that changed the mode: `eventHandlingNeeded`, at the event's time, the state
//!   valid there and in the new mode ([`StepEnd::event`]); the next step starts there with the
//!   restart hint of that event, as the uninterrupted run would have gone on;
//! - an early return the master asks for in an intermediate update ends the step at the time it
//!   asks, or at once if that time has passed ([`Instance::fmi3_return_early`]);
//! - the work limit `max_steps`: where the master allows early return, the step ends early at
//!   the time reached (`fmi3Warning`, with the reason); where it does not, the step is
//!   discarded and the instance is as before the call (`fmi3Discard`: FMI 3.0's discard leaves
//!   the FMU in the state before the call).
//!
//! Without pauses the step is FMI 2.0's, to the bit: the same arithmetic in the same order.

use super::{FmuError, Instance, Report};
use leadscrew_kernel::simulation::{Pause, Pauses, SimulationState, StepError, StepRun};
use leadscrew_models::table::{drive, Causality, VarDef, VarType};
use leadscrew_models::values::Values;
use leadscrew_models::vr;

/// What an `fmi3DoStep` asks of its step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepOptions {
    /// End the step at the first event that changes the mode (`eventModeUsed` and
    /// `earlyReturnAllowed`)
    pub event_returns: bool,
    /// Pause for an intermediate update after every accepted integrator step and every event
    /// (an intermediate-update callback was given)
    pub intermediate: bool,
    /// The master allows early return (`earlyReturnAllowed`)
    pub early_return_allowed: bool,
}

/// What the instance was before a step, to go back to where the step is discarded.
#[derive(Clone, Debug)]
struct Before {
    sim: SimulationState,
    time: f64,
    theta_i: f64,
    log_len: usize,
    /// The values, where the step writes them before its end (intermediate updates)
    values: Option<Values>,
}

/// One `fmi3DoStep` in progress (see the module doc).
#[derive(Clone, Debug)]
pub struct Step3 {
    run: StepRun,
    /// The end the master asked for
    t_end: f64,
    options: StepOptions,
    /// Where the motor angle's last segment began, with θ_i and ω_in there (the angle and
    /// torque drives' θ_i integrates ω_in; inputs set in an intermediate update begin a new
    /// segment)
    segment: (f64, f64, f64),
    /// The step is to end at the current state when it goes on: `Some(true)` after an event
    /// (event mode), `Some(false)` where the master asked for it
    end_here: Option<bool>,
    before: Before,
}

/// Where a step stopped ([`Instance::fmi3_run`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Segment {
    /// An intermediate update is due at time `t`: after an accepted integrator step, or
    /// (`event`) after the decision of an event that changed the mode. The outputs are those
    /// at `t`.
    Intermediate {
        /// The time of the state, s
        t: f64,
        /// After an event (else after an accepted integrator step)
        event: bool,
    },
    /// The step is over.
    Done(StepEnd),
}

/// How a step ended.
#[derive(Clone, Debug, PartialEq)]
pub struct StepEnd {
    /// `lastSuccessfulTime`, s: the time of the state
    pub t: f64,
    /// The step ended before the end the master asked for (`earlyReturn`)
    pub early: bool,
    /// It ended at an event that changed the mode (`eventHandlingNeeded`)
    pub event: bool,
    /// The status to return: a warning says why the step ended early where the FMU chose to
    pub report: Report,
}

impl Instance {
    /// The start of an `fmi3DoStep` from `t` over `h` (the checks of `fmi2DoStep`).
    pub fn fmi3_begin_step(
        &mut self,
        t: f64,
        h: f64,
        options: StepOptions,
    ) -> Result<Step3, FmuError> {
        let (t_start, t_end) = self.step_interval(t, h)?;
        let exc = self.excitation(t_start);
        let rtol = self.tolerance;
        let max_steps = u64::try_from(self.values.int[vr::MAX_STEPS as usize])
            .unwrap_or(1)
            .max(1);
        let omega = self.values.real[vr::OMEGA_IN as usize];
        let values = options.intermediate.then(|| self.values.clone());
        let (time, theta_i, log_len) = (self.time, self.theta_i, self.log.len());
        let Some(sim) = self.sim.as_mut() else {
            return Err(FmuError::Error(
                "fmi2DoStep: the instance is not initialized".into(),
            ));
        };
        let before = Before {
            sim: sim.state(),
            time,
            theta_i,
            log_len,
            values,
        };
        let pauses = Pauses {
            events: options.event_returns || options.intermediate,
            steps: options.intermediate,
        };
        let run = sim.begin_step(t_end, rtol, &exc, max_steps, pauses);
        Ok(Step3 {
            run,
            t_end,
            options,
            segment: (t_start, theta_i, omega),
            end_here: None,
            before,
        })
    }

    /// Runs the step to its next stop (see the module doc).
    pub fn fmi3_run(&mut self, step: &mut Step3) -> Result<Segment, FmuError> {
        if let Some(event) = step.end_here.take() {
            return self.fmi3_end_early(step, event, Report::Ok);
        }
        let Some(sim) = self.sim.as_mut() else {
            return Err(FmuError::Error(
                "fmi2DoStep: the instance is not initialized".into(),
            ));
        };
        let result = sim.run(&mut step.run);
        if let Some(log) = sim.drain_log() {
            self.log.extend(log);
        }
        match result {
            Ok(Pause::Reached) => {
                let t = step.run.t_end();
                self.fmi3_finish(step, t)?;
                Ok(Segment::Done(StepEnd {
                    t,
                    early: t < step.t_end,
                    event: false,
                    report: Report::Ok,
                }))
            }
            Ok(Pause::Event) if step.options.event_returns && !step.options.intermediate => {
                self.fmi3_end_early(step, true, Report::Ok)
            }
            Ok(pause) => {
                let event = pause == Pause::Event;
                if event && step.options.event_returns {
                    // the master's intermediate update first, then the return at the event
                    step.end_here = Some(true);
                }
                Ok(Segment::Intermediate {
                    t: self.fmi3_pause(step),
                    event,
                })
            }
            Err(StepError::Budget(t)) => {
                let message = format!("fmi2DoStep: {}", StepError::Budget(t));
                if step.options.early_return_allowed {
                    // (the kernel left the state valid at t, the motor side's anchor with it)
                    self.fmi3_finish(step, t)?;
                    Ok(Segment::Done(StepEnd {
                        t,
                        early: true,
                        event: false,
                        report: Report::Warning(format!(
                            "{message}; the step returns early there (earlyReturn, lastSuccessfulTime = {t:e} s)"
                        )),
                    }))
                } else {
                    self.fmi3_rollback(step);
                    Err(FmuError::Discard(format!(
                        "{message}; the importer does not allow early return, so the step is discarded: the FMU is at t = {:e} s as before the call",
                        self.time
                    )))
                }
            }
            Err(e) => {
                let t = self.sim.as_ref().map_or(self.time, |s| s.time());
                let exc = *step.run.excitation();
                if let Some(sim) = self.sim.as_ref() {
                    Self::write_values(&mut self.values, self.kind, sim, &exc, self.flank_factor);
                }
                self.time = t;
                if self.values.int[vr::DRIVE as usize] == drive::SPEED {
                    self.theta_i = exc.theta_i(t).0;
                }
                Err(FmuError::Error(format!("fmi2DoStep: {e}")))
            }
        }
    }

    /// After an intermediate update in which the master asked for an early return at `at`: the
    /// step ends at the current state if `at` is not past it, else at `at` (if that is before
    /// the step's end).
    pub fn fmi3_return_early(&mut self, step: &mut Step3, at: f64) {
        let now = self.time;
        if at <= now {
            if step.end_here.is_none() {
                step.end_here = Some(false);
            }
        } else {
            step.run.end_at(at);
        }
    }

    /// After an intermediate update in which the master set inputs: the step goes on from the
    /// current state with the new values (see the module doc).
    pub fn fmi3_inputs_changed(&mut self, step: &mut Step3) {
        let t = self.time;
        let (t_seg, theta_seg, omega_seg) = step.segment;
        let speed = self.values.int[vr::DRIVE as usize] == drive::SPEED;
        if !speed {
            // (θ_i of the angle and torque drives integrates ω_in, which may have changed)
            self.theta_i = theta_seg + (t - t_seg) * omega_seg;
        }
        step.segment = (t, self.theta_i, self.values.real[vr::OMEGA_IN as usize]);
        let exc = self.excitation(t);
        if let Some(sim) = self.sim.as_mut() {
            sim.new_inputs(&mut step.run, &exc);
        }
        if let Some(sim) = self.sim.as_ref() {
            Self::write_values(&mut self.values, self.kind, sim, &exc, self.flank_factor);
        }
    }

    /// The instance at a pause of its step: time and θ_i of the state, outputs written there.
    /// Returns the time.
    fn fmi3_pause(&mut self, step: &Step3) -> f64 {
        let Some(sim) = self.sim.as_ref() else {
            return self.time;
        };
        let t = sim.time();
        let exc = *step.run.excitation();
        self.time = t;
        self.theta_i = if self.values.int[vr::DRIVE as usize] == drive::SPEED {
            exc.theta_i(t).0
        } else {
            let (t_seg, theta_seg, omega_seg) = step.segment;
            theta_seg + (t - t_seg) * omega_seg
        };
        Self::write_values(&mut self.values, self.kind, sim, &exc, self.flank_factor);
        t
    }

    /// Ends the step at the current state, short of its end (`event`: at an event).
    fn fmi3_end_early(
        &mut self,
        step: &mut Step3,
        event: bool,
        report: Report,
    ) -> Result<Segment, FmuError> {
        let Some(sim) = self.sim.as_mut() else {
            return Err(FmuError::Error(
                "fmi2DoStep: the instance is not initialized".into(),
            ));
        };
        sim.end_early(&step.run);
        let t = sim.time();
        self.fmi3_finish(step, t)?;
        Ok(Segment::Done(StepEnd {
            t,
            early: t < step.t_end,
            event,
            report,
        }))
    }

    /// The end of the step at `t`, the time of the state: as at the end of `fmi2DoStep`.
    fn fmi3_finish(&mut self, step: &Step3, t: f64) -> Result<(), FmuError> {
        let exc = *step.run.excitation();
        if self.values.int[vr::DRIVE as usize] == drive::SPEED {
            self.theta_i = exc.theta_i(t).0;
        } else {
            // (the variable theta_i integrates omega_in in either drive)
            let (t_seg, theta_seg, _) = step.segment;
            self.theta_i = theta_seg + (t - t_seg) * self.values.real[vr::OMEGA_IN as usize];
        }
        self.time = t;
        if let Some(sim) = self.sim.as_ref() {
            Self::write_values(&mut self.values, self.kind, sim, &exc, self.flank_factor);
        }
        self.check_finite("fmi2DoStep")
    }

    /// Back to the instance before the step (a discarded step).
    fn fmi3_rollback(&mut self, step: &mut Step3) {
        let before = &mut step.before;
        self.time = before.time;
        self.theta_i = before.theta_i;
        self.log.truncate(before.log_len);
        if let Some(values) = before.values.take() {
            self.values = values;
        }
        let exc = self.excitation(self.time);
        if let Some(sim) = self.sim.as_mut() {
            let md = sim.model().clone();
            *sim = leadscrew_kernel::simulation::Simulation::from_state(md, before.sim, &exc);
            sim.set_event_log(self.event_logging);
        }
    }

    /// The FMI 3.0 variable `vref`, if the model has it, checked to be of type `ty`: the
    /// errors of FMI 2.0's look-up, but for the variables of FMI 3.0 only.
    fn fmi3_lookup(&self, vref: u32, ty: VarType, what: &str) -> Result<&'static VarDef, FmuError> {
        match self.kind.variable_fmi3(vref) {
            Some(d) if d.fmi3_only => {
                if d.ty != ty {
                    return Err(FmuError::Error(format!(
                        "{what}: value reference {vref} is variable {}, an fmi3Float64, not an {}",
                        d.name,
                        fmi3_type_word(ty)
                    )));
                }
                Ok(d)
            }
            _ => self.lookup(vref, ty, what),
        }
    }

    /// `fmi3GetFloat64` for one variable: FMI 2.0's `fmi2GetReal`, and the variables of FMI
    /// 3.0 only: the time, and the event indicators (Model Exchange: the zero-free indicators
    /// of `fmi3GetEventIndicators`; Co-Simulation: the current mode's event functions as the
    /// FMU's integrator watches them).
    pub fn fmi3_get_real(&mut self, vref: u32) -> Result<f64, FmuError> {
        let d = self.fmi3_lookup(vref, VarType::Real, "fmi2GetReal")?;
        if !d.fmi3_only {
            return self.get_real(vref);
        }
        if vref == vr::TIME {
            return Ok(self.time);
        }
        // (the event indicators in table order: the k-th is the k-th event function)
        let Some(k) = self
            .kind
            .variables_fmi3()
            .filter(|v| v.fmi3_only && v.causality == Causality::Local)
            .position(|v| v.vr == vref)
        else {
            return Err(FmuError::Error(format!(
                "fmi2GetReal: value reference {vref} is variable {}, which has no value",
                d.name
            )));
        };
        let mut g = [0.0; leadscrew_kernel::MODE_EVENTS];
        if self.is_model_exchange() {
            self.me_indicators(&mut g)?;
        } else {
            let exc = self.excitation(self.time);
            match &self.sim {
                Some(sim) => g = sim.event_functions(&exc),
                None => {
                    let mut probe = Instance::clone(self);
                    let sim = probe
                        .start_simulation()
                        .map_err(|e| FmuError::Error(format!("fmi2GetReal: {e}")))?;
                    g = sim.event_functions(&exc);
                }
            }
        }
        let x = g.get(k).copied().unwrap_or(1.0);
        if !x.is_finite() {
            return Err(FmuError::Error(format!(
                "fmi2GetReal: variable {} = {x} is not a finite number: the values set overflow the model's arithmetic; set parameters and inputs of physical size",
                d.name
            )));
        }
        Ok(x)
    }

    /// `fmi3SetFloat64` for one variable: FMI 2.0's `fmi2SetReal`; the variables of FMI 3.0
    /// only are never set.
    pub fn fmi3_set_real(
        &mut self,
        vref: u32,
        value: f64,
        phase: super::Phase,
    ) -> Result<(), FmuError> {
        let d = self.fmi3_lookup(vref, VarType::Real, "fmi2SetReal")?;
        if d.fmi3_only {
            let rule = if d.causality == Causality::Independent {
                "the time is the FMU's: fmi3EnterInitializationMode sets the start, fmi3DoStep and fmi3SetTime advance it"
            } else {
                "it is calculated from the state"
            };
            return Err(FmuError::Error(format!(
                "fmi3SetFloat64: variable {} = {value} (causality {}, variability {}) cannot be set: {rule}",
                d.name,
                d.causality.name(),
                d.variability.name()
            )));
        }
        self.set_real(vref, value, phase)
    }

    /// `fmi3GetInt32` / `fmi3GetBoolean` of a variable of FMI 3.0 only are type errors; others
    /// are FMI 2.0's.
    pub fn fmi3_check_type(&self, vref: u32, ty: VarType, what: &str) -> Result<(), FmuError> {
        self.fmi3_lookup(vref, ty, what).map(|_| ())
    }
}

/// A base type as FMI 3.0's messages say it.
fn fmi3_type_word(t: VarType) -> &'static str {
    match t {
        VarType::Real => "fmi3Float64",
        VarType::Integer => "fmi3Int32",
        VarType::Boolean => "fmi3Boolean",
    }
}
