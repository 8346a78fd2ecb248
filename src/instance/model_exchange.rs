//! The instance as a Model Exchange FMU (docs/physics.md §6.5): the master sets time and
//! continuous states, and reads derivatives and event indicators of the current mode; in event
//! mode, `fmi2NewDiscreteStates` decides the new mode with the kernel's decision of a
//! Co-Simulation step. The state vector is [`leadscrew_models::model_exchange::states`]: the
//! kernel's integrator state (p, ṗ, E_dissipated, W_input) and the motor side, θ_i and θ̇_i: the
//! rotor's angle and speed in torque drive (the kernel's states there, docs/physics.md §3.9); in
//! the angle and speed drives θ_i integrates omega_in and θ̇_i follows omega_in. A left-hand
//! thread negates the axial states (x, ẋ, x1, ẋ1) and their derivatives at this boundary, as
//! its axial outputs (§11.1): the kernel's states are right-handed.
//!
//! Inputs act at the instant they are set (no input derivatives: the master integrates); in
//! drive = angle, θ̇_i of the input power is omega_in, and a `theta_in` set in event mode that
//! leaves the continuation of its last value by omega_in moves the coupling's motor end at once:
//! its work is booked into W_input as in a Co-Simulation step (docs/physics.md §8.1, §6.5). In
//! continuous-time mode the inputs are continuous and nothing is booked. The master's copy of
//! the states lacks that work until it takes the states again (`fmi2GetContinuousStates`, which
//! `fmi2NewDiscreteStates` asks for): until then `fmi2SetContinuousStates` adds it to the
//! W_input the master sets.

use super::{FmuError, Instance};
use leadscrew_kernel::simulation::{Indicators, Simulation};
use leadscrew_kernel::{Excitation, MODE_EVENTS};
use leadscrew_models::model_exchange::{axial, states};
use leadscrew_models::table::drive;
use leadscrew_models::{defs, vr};
use std::borrow::Cow;

/// What a Model Exchange instance keeps besides a Co-Simulation one (the serialized FMU state
/// carries all of it but `dirty`).
#[derive(Clone, Debug)]
pub(crate) struct MeData {
    /// The zero-free offsets of the current mode's indicators and the indicators at the last
    /// accepted integrator step (or the entry into continuous-time mode), against which a
    /// crossing is judged
    pub(super) ind: Indicators,
    /// Mode decisions made at the current instant (event mode), against the Zeno limit
    pub(super) decisions: u32,
    /// The outputs do not belong to the current time, states and inputs yet
    dirty: bool,
    /// Input work of angle jumps booked into W_input that the master's copy of the states does
    /// not have yet (it has them again after `fmi2GetContinuousStates`)
    pub(super) jump_work: f64,
    /// (t, θ_i) where the angle drive's θ_i was last set: its continuation is θ_i + ω_in (t' − t)
    pub(super) anchor: (f64, f64),
}

impl Default for MeData {
    fn default() -> MeData {
        MeData {
            ind: Indicators::default(),
            decisions: 0,
            dirty: true,
            jump_work: 0.0,
            anchor: (0.0, 0.0),
        }
    }
}

/// `fmi2EventInfo`, as the instance answers it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EventInfo {
    /// Another `fmi2NewDiscreteStates` is due at this instant
    pub new_discrete_states_needed: bool,
    /// The continuous states changed (take them again with `fmi2GetContinuousStates`)
    pub values_of_continuous_states_changed: bool,
}

impl Instance {
    /// A fresh Model Exchange instance with the start values of the table.
    pub fn new_model_exchange(kind: leadscrew_models::ModelKind) -> Instance {
        let mut i = Instance::new(kind);
        i.me = Some(MeData::default());
        i
    }

    /// Whether this instance serves Model Exchange.
    pub fn is_model_exchange(&self) -> bool {
        self.me.is_some()
    }

    /// Makes this instance serve Model Exchange (`on`) or Co-Simulation (a deserialized FMU
    /// state takes the interface of the instance it is restored into). A Model Exchange state
    /// keeps what it carries; one of Co-Simulation starts Model Exchange from its current values,
    /// as `fmi2ExitInitializationMode` does.
    pub fn set_model_exchange(&mut self, on: bool) {
        if on != self.me.is_some() {
            self.me = on.then(MeData::default);
            if on {
                self.me_start();
            }
        }
    }

    /// Number of continuous states.
    pub fn state_count(&self) -> usize {
        states(self.kind).len()
    }

    /// Number of event indicators.
    pub fn indicator_count(&self) -> usize {
        MODE_EVENTS
    }

    /// Whether the motor side is the rotor of the torque drive (the kernel's two last states).
    fn torque_drive(&self) -> bool {
        self.values.int[vr::DRIVE as usize] == drive::TORQUE
    }

    /// The factor of each continuous state at the model's boundary: −1 for an axial state of a
    /// left-hand thread, else 1 (docs/physics.md §11.1).
    fn mirror(&self) -> impl Iterator<Item = f64> + '_ {
        let hand = defs::hand(&self.values);
        states(self.kind)
            .into_iter()
            .map(move |s| if axial(&s) { hand } else { 1.0 })
    }

    /// The excitation at the current instant: θ_i (drive = speed: the state; angle: theta_in)
    /// with θ̇_i = omega_in, the load (as the right-handed kernel sees it) and the motor torque.
    pub(super) fn me_excitation(&self) -> Excitation {
        let v = &self.values.real;
        let speed = self.values.int[vr::DRIVE as usize] == drive::SPEED;
        let th = if speed {
            self.theta_i
        } else {
            v[vr::THETA_IN as usize]
        };
        Excitation {
            t0: self.time,
            theta: [th, v[vr::OMEGA_IN as usize], 0.0],
            load: [defs::hand(&self.values) * v[vr::F_LOAD as usize], 0.0],
            torque: [v[vr::TAU_MOTOR as usize], 0.0],
        }
    }

    /// The simulation the Model Exchange functions answer from, with its indicators: the
    /// running one, or in initialization mode one started from the current values.
    fn me_sim(&self, what: &str) -> Result<(Cow<'_, Simulation>, Indicators), FmuError> {
        match (&self.sim, &self.me) {
            (Some(sim), Some(me)) => Ok((Cow::Borrowed(sim), me.ind)),
            _ => {
                let mut probe = Instance::clone(self);
                probe.theta_i = self.values.real[vr::THETA_IN as usize];
                let mut sim = probe
                    .start_simulation()
                    .map_err(|e| FmuError::Error(format!("{what}: {e}")))?;
                let ind = sim.into_absolute_frame(&probe.me_excitation());
                Ok((Cow::Owned(sim), ind))
            }
        }
    }

    /// The length check of an array argument of `n` elements against the model's count.
    fn me_length(what: &str, arg: &str, n: usize, expected: usize) -> Result<(), FmuError> {
        if n == expected {
            Ok(())
        } else {
            Err(FmuError::Error(format!(
                "{what}: {arg} = {n}, but the model has {expected} (numberOfContinuousStates / numberOfEventIndicators of modelDescription.xml)"
            )))
        }
    }

    /// After `fmi2ExitInitializationMode` of a Model Exchange instance: the simulation in the
    /// absolute frame and its zero-free indicators.
    pub(super) fn me_start(&mut self) {
        let exc = self.me_excitation();
        let anchor = (self.time, self.values.real[vr::THETA_IN as usize]);
        if let (Some(sim), Some(me)) = (self.sim.as_mut(), self.me.as_mut()) {
            me.ind = sim.into_absolute_frame(&exc);
            me.dirty = true;
            me.jump_work = 0.0;
            me.anchor = anchor;
        }
    }

    /// After `fmi2SetReal` of `vref` (its value was `old`) in event mode (`event`) or
    /// continuous-time mode: in the angle drive, a `theta_in` set in event mode off the
    /// continuation of its last value by omega_in is a jump of the coupling's motor end, whose
    /// work W_input books (docs/physics.md §8.1, §6.5); omega_in starts a new continuation. In
    /// continuous-time mode the inputs are continuous functions of time (a discontinuous change
    /// is an event, FMI 2.0.5 §3.1): a master sets them at every evaluation of its integrator,
    /// at trial states and times, and their work is the integral of τ ω_in in W_input, so a set
    /// there only moves the anchor of the continuation. Refuses (and restores `old`) a jump whose
    /// work overflows.
    pub(super) fn me_input_set(
        &mut self,
        vref: u32,
        old: f64,
        event: bool,
    ) -> Result<(), FmuError> {
        if vref != vr::THETA_IN && vref != vr::OMEGA_IN {
            return Ok(());
        }
        let angle = self.values.int[vr::DRIVE as usize] == drive::ANGLE;
        let t = self.time;
        let v = &self.values.real;
        let (Some(sim), Some(me), true) = (self.sim.as_mut(), self.me.as_mut(), angle) else {
            return Ok(());
        };
        let omega = if vref == vr::OMEGA_IN {
            old
        } else {
            v[vr::OMEGA_IN as usize]
        };
        let (t_a, theta_a) = me.anchor;
        let continuation = theta_a + omega * (t - t_a);
        if vref == vr::OMEGA_IN {
            me.anchor = (t, continuation);
            return Ok(());
        }
        let after = v[vr::THETA_IN as usize];
        if !event {
            me.anchor = (t, after);
            return Ok(());
        }
        let w = sim.angle_jump_work(continuation, after);
        let total = me.jump_work + w;
        if !(w.is_finite() && total.is_finite() && (sim.work_input() + w).is_finite()) {
            self.values.real[vref as usize] = old;
            return Err(FmuError::Error(format!(
                "fmi2SetReal: variable theta_in = {after:e} rad: the coupling's work of the jump from {continuation:e} rad is not a finite number; set inputs of physical size"
            )));
        }
        sim.book_angle_jump(continuation, after);
        me.jump_work = total;
        me.anchor = (t, after);
        Ok(())
    }

    /// The outputs for the current time, states and inputs (before `fmi2Get*`).
    pub fn refresh_outputs(&mut self) -> Result<(), FmuError> {
        if !self.me.as_ref().is_some_and(|m| m.dirty) {
            return Ok(());
        }
        let exc = self.me_excitation();
        if let Some(sim) = self.sim.as_ref() {
            Self::write_values(&mut self.values, self.kind, sim, &exc, self.flank_factor);
            if let Some(me) = self.me.as_mut() {
                me.dirty = false;
            }
            self.check_finite("fmi2GetReal")?;
        }
        Ok(())
    }

    /// Marks the outputs stale (an input, the time or the states changed).
    pub(super) fn me_touch(&mut self) {
        if let Some(me) = self.me.as_mut() {
            me.dirty = true;
        }
    }

    /// `fmi2SetTime`.
    pub fn me_set_time(&mut self, t: f64) -> Result<(), FmuError> {
        if !t.is_finite() {
            return Err(FmuError::Error(format!(
                "fmi2SetTime: time = {t}: must be finite"
            )));
        }
        if t < self.start_time {
            return Err(FmuError::Error(format!(
                "fmi2SetTime: time = {t:e} s is before startTime = {:e} s of fmi2SetupExperiment",
                self.start_time
            )));
        }
        self.time = t;
        if let Some(sim) = self.sim.as_mut() {
            sim.set_time_and_states(t, None);
        }
        self.me_touch();
        Ok(())
    }

    /// `fmi2SetContinuousStates`: the kernel's states (the axial ones mirrored for a left hand),
    /// and the motor side: the rotor's in torque drive; θ_i of the speed drive otherwise (θ̇_i
    /// follows omega_in there and is not read).
    pub fn me_set_states(&mut self, x: &[f64]) -> Result<(), FmuError> {
        let what = "fmi2SetContinuousStates";
        Self::me_length(what, "nx", x.len(), self.state_count())?;
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            let name = self.state_name(i);
            return Err(FmuError::Error(format!(
                "{what}: x[{i}] ({name}) = {}: states must be finite",
                x[i]
            )));
        }
        let mirrored: Vec<f64> = x.iter().zip(self.mirror()).map(|(v, m)| v * m).collect();
        let torque = self.torque_drive();
        let Some(sim) = self.sim.as_mut() else {
            return Err(FmuError::Error(format!(
                "{what}: the instance is not initialized"
            )));
        };
        // the kernel's states: p, ṗ and the energies, and the rotor in torque drive
        let n = sim.state_count();
        let t = self.time;
        sim.set_time_and_states(t, Some(&mirrored[..n]));
        if let Some(w) = self.me.as_ref().map(|m| m.jump_work).filter(|&w| w != 0.0) {
            // the master's W_input lacks the work of the angle jumps since it last took them
            sim.add_input_work(w);
        }
        let motor = mirrored.len() - 2;
        self.theta_i = if torque {
            sim.states()[motor]
        } else {
            mirrored[motor]
        };
        self.me_touch();
        Ok(())
    }

    /// The name of continuous state `i`.
    fn state_name(&self, i: usize) -> &'static str {
        states(self.kind)
            .get(i)
            .and_then(|s| self.kind.variable(s.state))
            .map_or("?", |d| d.name)
    }

    /// The motor side's two states (θ_i, θ̇_i) where the kernel does not hold them (the angle
    /// and speed drives): θ_i integrated from omega_in, θ̇_i = omega_in.
    fn prescribed_motor(&self) -> [f64; 2] {
        let th = if self.sim.is_some() {
            self.theta_i
        } else {
            self.values.real[vr::THETA_IN as usize]
        };
        [th, self.values.real[vr::OMEGA_IN as usize]]
    }

    /// `fmi2GetContinuousStates`: the master has the work of every angle jump booked so far.
    pub fn me_get_states(&mut self, out: &mut [f64]) -> Result<(), FmuError> {
        let what = "fmi2GetContinuousStates";
        Self::me_length(what, "nx", out.len(), self.state_count())?;
        let motor = self.prescribed_motor();
        let (sim, _) = self.me_sim(what)?;
        let x = sim.states();
        out[..x.len()].copy_from_slice(x);
        if x.len() + 2 == out.len() {
            out[x.len()..].copy_from_slice(&motor);
        }
        for (v, m) in out.iter_mut().zip(self.mirror()) {
            *v *= m;
        }
        if let Some(me) = self.me.as_mut() {
            me.jump_work = 0.0;
        }
        Ok(())
    }

    /// `fmi2GetNominalsOfContinuousStates`: the kernel's absolute error scales; the prescribed
    /// motor side has the scales of θ and θ̇.
    pub fn me_nominals(&self, out: &mut [f64]) -> Result<(), FmuError> {
        let what = "fmi2GetNominalsOfContinuousStates";
        Self::me_length(what, "nx", out.len(), self.state_count())?;
        let (sim, _) = self.me_sim(what)?;
        let s = sim.nominals();
        out[..s.len()].copy_from_slice(s);
        if s.len() + 2 == out.len() {
            let d = sim.model().d;
            out[s.len()] = s[0];
            out[s.len() + 1] = s[d];
        }
        Ok(())
    }

    /// A value the model cannot represent at this state (its numbers overflowed): fmi2Discard,
    /// so that a master whose trial state went far out can retry with a smaller step.
    fn unrepresentable(what: &str, name: &str, value: f64, t: f64) -> FmuError {
        FmuError::Discard(format!(
            "{what}: {name} = {value} at t = {t:e} s cannot be represented: the state the master set is so far out that the model's numbers overflow; take a smaller step (or check the magnitudes of the parameters, inputs and states)"
        ))
    }

    /// `fmi2GetDerivatives`: the kernel's ẏ (mirrored for a left hand), and the motor side's:
    /// the rotor's in torque drive, (omega_in, 0) otherwise.
    pub fn me_derivatives(&self, out: &mut [f64]) -> Result<(), FmuError> {
        let what = "fmi2GetDerivatives";
        Self::me_length(what, "nx", out.len(), self.state_count())?;
        let exc = self.me_excitation();
        let (sim, _) = self.me_sim(what)?;
        let dy = sim.derivatives(&exc);
        let n = sim.state_count();
        out[..n].copy_from_slice(&dy[..n]);
        if n + 2 == out.len() {
            out[n] = exc.theta[1];
            out[n + 1] = 0.0;
        }
        for (v, m) in out.iter_mut().zip(self.mirror()) {
            *v *= m;
        }
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            let name = format!("the derivative of {}", self.state_name(i));
            return Err(Self::unrepresentable(what, &name, out[i], self.time));
        }
        Ok(())
    }

    /// `fmi2GetEventIndicators`: the event functions of the current mode, zero-free, then
    /// constants.
    pub fn me_indicators(&self, out: &mut [f64]) -> Result<(), FmuError> {
        let what = "fmi2GetEventIndicators";
        Self::me_length(what, "ni", out.len(), MODE_EVENTS)?;
        let exc = self.me_excitation();
        let (sim, ind) = self.me_sim(what)?;
        out.copy_from_slice(&sim.indicators(&exc, &ind));
        // an infinite indicator would leave a master's root finder no bracket to bisect
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            let name = format!("event indicator {i}");
            return Err(Self::unrepresentable(what, &name, out[i], self.time));
        }
        Ok(())
    }

    /// `fmi2EnterEventMode`.
    pub fn me_enter_event_mode(&mut self) {
        if let Some(me) = self.me.as_mut() {
            me.decisions = 0;
        }
    }

    /// `fmi2EnterContinuousTimeMode` and `fmi2CompletedIntegratorStep`: the indicators at this
    /// state become the reference of the next crossing. Returns whether the state has left the
    /// current mode's domain (an indicator at or below zero, or a stuck group off its rest), in
    /// which case the master is to enter event mode.
    pub fn me_accept(&mut self) -> bool {
        let exc = self.me_excitation();
        let rtol = self.tolerance;
        let (Some(sim), Some(me)) = (self.sim.as_ref(), self.me.as_mut()) else {
            return false;
        };
        me.ind.reference = sim.indicators(&exc, &me.ind);
        sim.left_domain(&exc, &me.ind, &sim.rest_velocities(rtol))
    }

    /// `fmi2NewDiscreteStates`: if an event indicator of the mode has crossed zero, or a stuck
    /// group has left its rest, the new mode (the decision of a Co-Simulation step at an event,
    /// with its projection of the velocities) with zero-free indicators; Painlevé, lift-off, no
    /// consistent mode and Zeno are errors with the messages of `fmi2DoStep`. Called again with
    /// nothing changed, it changes nothing. The states have changed also if an angle jump's
    /// work is not in the master's copy of them yet.
    pub fn me_new_discrete_states(&mut self) -> Result<EventInfo, FmuError> {
        let exc = self.me_excitation();
        let rtol = self.tolerance;
        let (Some(sim), Some(me)) = (self.sim.as_mut(), self.me.as_mut()) else {
            return Err(FmuError::Error(
                "fmi2NewDiscreteStates: the instance is not initialized".into(),
            ));
        };
        let mut info = EventInfo::default();
        let rest = sim.rest_velocities(rtol);
        let event = sim
            .crossed(&exc, &me.ind)
            .or_else(|| sim.left_stuck_set(&rest));
        if let Some(kind) = event {
            me.decisions += 1;
            let result = sim.decide_event(kind, &exc, me.decisions, rtol, &mut me.ind);
            if let Some(log) = sim.drain_log() {
                self.log.extend(log);
            }
            let update =
                result.map_err(|e| FmuError::Error(format!("fmi2NewDiscreteStates: {e}")))?;
            info.new_discrete_states_needed = update.again;
            info.values_of_continuous_states_changed = update.states_changed;
        }
        info.values_of_continuous_states_changed |= me.jump_work != 0.0;
        me.dirty = true;
        self.refresh_outputs()?;
        Ok(info)
    }

    /// The value of a variable that is computed when it is read: the state derivatives and the
    /// motor side's states of Model Exchange (also readable in Co-Simulation, at the
    /// communication point). The axial accelerations of a left-hand thread are the kernel's
    /// negated (docs/physics.md §11.1).
    pub(super) fn derived_value(&self, vref: u32) -> Option<f64> {
        let derivative = |i: usize| -> Option<f64> {
            let sim = self.sim.as_ref()?;
            let exc = if self.me.is_some() {
                self.me_excitation()
            } else {
                self.excitation(self.time)
            };
            Some(sim.derivative(&exc)[i])
        };
        let sim_d = || self.sim.as_ref().map(|s| s.model().d);
        let third = || {
            let sim = self.sim.as_ref()?;
            let md = sim.model();
            // the third coordinate's index among p
            Some(md.d + if md.d < md.n { 1 } else { 2 })
        };
        let rotor = || self.sim.as_ref().and_then(|s| s.kernel().rotor_index());
        let torque = self.torque_drive() && self.sim.is_some();
        let hand = defs::hand(&self.values);
        match vref {
            // torque drive: the rotor's angle and speed (the outputs theta_motor, omega_motor)
            vr::THETA_I if torque => Some(self.values.real[vr::THETA_MOTOR as usize]),
            vr::OMEGA_I if torque => Some(self.values.real[vr::OMEGA_MOTOR as usize]),
            vr::ALPHA_I => Some(rotor().and_then(|r| derivative(r + 1)).unwrap_or(0.0)),
            vr::THETA_I | vr::OMEGA_I => {
                let [th, om] = self.prescribed_motor();
                Some(if vref == vr::THETA_I { th } else { om })
            }
            // (before initialization: nothing moves yet)
            vr::ALPHA => Some(sim_d().and_then(derivative).unwrap_or(0.0)),
            vr::A => Some(hand * sim_d().and_then(|d| derivative(d + 1)).unwrap_or(0.0)),
            vr::A1 => Some(hand * third().and_then(derivative).unwrap_or(0.0)),
            vr::ALPHA2 => Some(third().and_then(derivative).unwrap_or(0.0)),
            vr::P_DISSIPATED => Some(sim_d().and_then(|d| derivative(2 * d)).unwrap_or(0.0)),
            vr::P_INPUT => Some(sim_d().and_then(|d| derivative(2 * d + 1)).unwrap_or(0.0)),
            _ => None,
        }
    }
}
