//! The simulation seen by a Model Exchange master (docs/physics.md §6.5): the master integrates
//! the continuous states itself and the kernel answers for one instant at a time — the
//! right-hand side and the event indicators of the current mode at the (t, y) the master set,
//! and at an event the same mode decision as a Co-Simulation step ([`Simulation::handle`]).
//!
//! The continuous states are the integrator state y of the kernel (p, ṗ, E_dissipated,
//! W_input, and the rotor's θ_i, θ̇_i in torque drive), counted from angle 0 and time 0 (a Model
//! Exchange simulation is never rebased: the master owns the states). The mode is a discrete
//! state: a stuck group's direction has a zero acceleration in its mode, and its Breakaway
//! functions are event indicators.
//!
//! The master's integrator is someone else's. It may step past a switching surface before it
//! looks at the indicators (a fixed step), go on after an event without re-initialising
//! itself, or set any state. So the indicators are zero-free ([`Indicators`]: none sits at zero
//! when a mode begins), a crossing is judged against the indicators at the last accepted step,
//! a state that left a stuck group's rest without a crossing is decided anew
//! ([`Simulation::left_stuck_set`]), and every decision is made from the state the master
//! presents.

use super::{Simulation, StepError, ZENO_LIMIT};
use crate::data::NG;
use crate::{EventKind, Excitation, MODE_EVENTS, NEV, NY};

/// The value of an event indicator that the current mode does not use: constant and far from
/// zero, so that it never crosses.
pub const UNUSED_INDICATOR: f64 = 1.0;

/// The smallest lift a zero-free indicator gets at a mode's entry (in its own units): far above
/// the subnormal range, so that a master that compares the signs of two indicator values by
/// their product still finds a crossing to a value as small as 1e-200.
pub const MIN_LIFT: f64 = 1e-100;

/// How far along the new mode's flow, s, the rate of an indicator is taken by a secant when
/// its lift at the mode's entry is chosen (its size only needs the rate's magnitude).
const SECANT_SPAN: f64 = 1e-9;

/// The event indicators as a Model Exchange master sees them (docs/physics.md §6.5): the event
/// functions of the current mode, each with an offset that makes it zero-free at the mode's
/// entry, and their values at the last accepted integrator step, against which a crossing is
/// judged. The serialized FMU state carries both.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Indicators {
    /// Added to each event function of the current mode since the mode began
    pub offset: [f64; MODE_EVENTS],
    /// The indicators (offsets included) at the last accepted integrator step, or at the
    /// entry into continuous-time mode
    pub reference: [f64; MODE_EVENTS],
}

impl Default for Indicators {
    fn default() -> Indicators {
        Indicators {
            offset: [0.0; MODE_EVENTS],
            reference: [UNUSED_INDICATOR; MODE_EVENTS],
        }
    }
}

/// What a decision leaves behind for the zero-free offsets of the next mode: the previous mode's
/// event kinds, their offsets, the indicators the master saw before the decision, and the event
/// that was decided.
type Before<'a> = (
    &'a [EventKind],
    &'a [f64; MODE_EVENTS],
    &'a [f64; MODE_EVENTS],
    EventKind,
);

/// What one mode decision of Model Exchange did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EventUpdate {
    /// The master must take the continuous states again and restart its integrator from them:
    /// the decision changed them (the projection of the velocities, §7.10, and the kinetic
    /// energy it books), or it changed the mode, so that the derivatives jump here (a friction
    /// force reverses or appears, a contact begins). An integrator that went on from its
    /// history across such a jump would have to resolve it with its own error control, which
    /// CVODE's cannot at tight tolerances (docs/physics.md §6.5).
    pub states_changed: bool,
    /// A crossing the master stepped over is still pending in the decided mode (an indicator of
    /// both modes that was and is below zero): another decision is due at the same instant
    /// (`newDiscreteStatesNeeded`).
    pub again: bool,
}

impl Simulation {
    /// The simulation in the absolute frame: angle offset and time origin zero (a Model
    /// Exchange master sees the absolute states; the frames of §3.8 serve the kernel's own
    /// integrator). `exc` is the excitation at the current time in absolute angles. Returns the
    /// indicators of the current mode, zero-free.
    pub fn into_absolute_frame(&mut self, exc: &Excitation) -> Indicators {
        if self.offset != 0.0 {
            let a = self.offset;
            self.shift_angle(-a);
        }
        self.offset = 0.0;
        self.t_origin = 0.0;
        self.tau = self.t;
        self.anchors = [(f64::NAN, f64::NAN); 2];
        self.carry.valid = false;
        let mode = self.info.mode;
        self.info = self.kernel.mode_info(self.t, &self.y, mode, exc);
        self.fresh = true;
        let (offset, _) = self.entry_offsets(exc, None);
        let mut ind = Indicators {
            offset,
            ..Indicators::default()
        };
        ind.reference = self.indicators(exc, &ind);
        ind
    }

    /// Number of continuous states of the kernel: 2 d + 2, and 2 more in torque drive.
    pub fn state_count(&self) -> usize {
        self.kernel.ny()
    }

    /// The absolute error scales of the continuous states (the nominal values a master's
    /// integrator may scale its tolerance with).
    pub fn nominals(&self) -> &[f64] {
        &self.scale[..self.kernel.ny()]
    }

    /// The continuous states (Model Exchange: the absolute frame).
    pub fn states(&self) -> &[f64] {
        &self.y[..self.kernel.ny()]
    }

    /// Sets time and continuous states (the master's integrator): nothing else changes, the
    /// mode stays.
    pub fn set_time_and_states(&mut self, t: f64, x: Option<&[f64]>) {
        self.t = t;
        self.tau = t;
        if let Some(x) = x {
            let n = self.kernel.ny().min(x.len());
            self.y[..n].copy_from_slice(&x[..n]);
        }
    }

    /// Books into W_input the work of the motor side when the coupling's motor end moves at
    /// once from θ_i = `before` to `after` at the current state (docs/physics.md §8.1, the rule
    /// of a Co-Simulation step's start): ½ k ((θ_i' − θ)² − (θ_i − θ)²). Returns the work (zero
    /// in the torque drive, whose θ_i is the rotor's state and never jumps).
    pub fn book_angle_jump(&mut self, before: f64, after: f64) -> f64 {
        let w = self.angle_jump_work(before, after);
        self.add_input_work(w);
        w
    }

    /// The work [`Simulation::book_angle_jump`] would book, without booking it.
    pub fn angle_jump_work(&self, before: f64, after: f64) -> f64 {
        if self.kernel.md.rotor.is_some() || before.to_bits() == after.to_bits() {
            return 0.0;
        }
        let th = self.y[crate::data::THETA];
        0.5 * self.kernel.md.k_coupling * ((after - th).powi(2) - (before - th).powi(2))
    }

    /// Adds `w` to the input work W_input (a state of the integrator).
    pub fn add_input_work(&mut self, w: f64) {
        let d = self.kernel.md.d;
        self.y[2 * d + 1] += w;
    }

    /// ẏ at the current (t, y) in the current mode.
    pub fn derivatives(&self, exc: &Excitation) -> [f64; NY] {
        let mut dy = [0.0; NY];
        self.kernel.rhs(self.t, &self.y, &self.info, exc, &mut dy);
        dy
    }

    /// The event functions of the current mode at (t, y) (each > 0 inside its domain), then
    /// [`UNUSED_INDICATOR`] up to [`MODE_EVENTS`].
    fn raw_indicators(&self, t: f64, y: &[f64; NY], exc: &Excitation) -> [f64; MODE_EVENTS] {
        let mut g = [0.0; NEV];
        self.kernel.events(t, y, &self.info, exc, &mut g);
        let mut out = [UNUSED_INDICATOR; MODE_EVENTS];
        let n = self.info.nev.min(MODE_EVENTS);
        out[..n].copy_from_slice(&g[..n]);
        out
    }

    /// The event indicators at the current state: the event functions of the current mode with
    /// the offsets of `ind`, then [`UNUSED_INDICATOR`].
    pub fn indicators(&self, exc: &Excitation, ind: &Indicators) -> [f64; MODE_EVENTS] {
        let mut out = self.raw_indicators(self.t, &self.y, exc);
        for (v, o) in out.iter_mut().zip(&ind.offset) {
            *v += o;
        }
        out
    }

    /// The offsets that make the current mode's indicators zero-free at this state, its entry
    /// (docs/physics.md §6.5): an event function below its lift η is raised to η, where η is
    /// what the function changes by along the new mode's flow within the time resolution of an
    /// event (at least [`MIN_LIFT`]). The decision has just found the mode consistent here, so
    /// a function at or marginally below zero is zero to the decision's own tolerance: counted
    /// from η, it fires when it falls that far below its entry value, as the Co-Simulation
    /// integrator's start clamped at zero does (§6.3).
    ///
    /// `before`: the previous mode's kinds with their offsets and the indicators the master saw
    /// before the decision, and the event that was decided. A function of both modes that was
    /// below zero before and still is with its old offset, and that is not the one decided, is a
    /// second crossing the master stepped over: it keeps its old offset, and the returned flag
    /// asks for another decision at this instant.
    fn entry_offsets(
        &self,
        exc: &Excitation,
        before: Option<Before<'_>>,
    ) -> ([f64; MODE_EVENTS], bool) {
        let (t, y) = (self.t, &self.y);
        let n = self.info.nev.min(MODE_EVENTS);
        let g = self.raw_indicators(t, y, exc);
        // the rates along the mode's flow, by a secant over SECANT_SPAN
        let dy = self.derivatives(exc);
        let mut y1 = *y;
        for i in 0..self.kernel.ny() {
            y1[i] += SECANT_SPAN * dy[i];
        }
        let g1 = self.raw_indicators(t + SECANT_SPAN, &y1, exc);
        let dt_event = leadscrew_numerics::integrator::event_tolerance(t);
        let mut offset = [0.0; MODE_EVENTS];
        let mut pending = false;
        for i in 0..n {
            let kind = self.info.events[i];
            if let Some((kinds, old_offset, seen, decided)) = before {
                if let Some(j) = kinds.iter().position(|&k| k == kind) {
                    if kind != decided && seen[j] <= 0.0 && g[i] + old_offset[j] <= 0.0 {
                        offset[i] = old_offset[j];
                        pending = true;
                        continue;
                    }
                }
            }
            let rate = (g1[i] - g[i]) / SECANT_SPAN;
            let lift = (rate.abs() * dt_event).max(MIN_LIFT);
            if g[i] < lift || g[i].is_nan() {
                offset[i] = lift - g[i];
            }
        }
        // a NaN or an overflow here is the master's state, not a lift: none is given
        for o in &mut offset {
            if !o.is_finite() {
                *o = 0.0;
            }
        }
        (offset, pending)
    }

    /// The event function of the current mode that has crossed zero at this state: of those
    /// at or below zero (offsets included), the one furthest past zero relative to its value at
    /// the last accepted step, since the first to cross went furthest; `None` if every one is
    /// positive.
    pub fn crossed(&self, exc: &Excitation, ind: &Indicators) -> Option<EventKind> {
        let g = self.indicators(exc, ind);
        let mut best: Option<(f64, EventKind)> = None;
        for i in 0..self.info.nev.min(MODE_EVENTS) {
            if g[i] > 0.0 {
                continue;
            }
            let r = ind.reference[i].abs();
            let depth = if r > 0.0 && r.is_finite() {
                g[i] / r
            } else {
                g[i]
            };
            if best.is_none_or(|(d, _)| depth < d) {
                best = Some((depth, self.info.events[i]));
            }
        }
        best.map(|(_, kind)| kind)
    }

    /// A group held stuck by the current mode whose velocity has left its rest ±`rest`
    /// (see [`Simulation::rest_velocities`]) without any indicator's crossing, as the event
    /// that decides it: its breakaway in the direction it moves. A master's integrator that was
    /// not re-initialised after the stick began can drift off it, and a master may set any
    /// state; such a state is outside the stuck mode's domain.
    pub fn left_stuck_set(&self, rest: &[f64; NG]) -> Option<EventKind> {
        let md = &self.kernel.md;
        let d = md.d;
        let mode = &self.info.mode;
        (0..md.ng).find_map(|g| {
            let u = md.group_velocity(g, &self.y[d..2 * d]);
            let held = mode.slip[g] == 0 && mode.implied & (1 << g) == 0;
            (held && u.abs() > rest[g])
                .then_some(EventKind::Breakaway(g, if u > 0.0 { 1 } else { -1 }))
        })
    }

    /// Whether the state is outside the current mode's domain: an indicator at or below zero,
    /// or a stuck group off its rest (`fmi2CompletedIntegratorStep` asks for event mode then).
    pub fn left_domain(&self, exc: &Excitation, ind: &Indicators, rest: &[f64; NG]) -> bool {
        let n = self.info.nev.min(MODE_EVENTS);
        self.indicators(exc, ind)[..n]
            .iter()
            .any(|&g| g <= 0.0 || g.is_nan())
            || self.left_stuck_set(rest).is_some()
    }

    /// One mode decision at the current state after `kind` crossed zero: the decision of a
    /// Co-Simulation step (§7: stick/breakaway rule, flank choice, contact), with the same
    /// errors (Painlevé, lift-off, no consistent mode), and the zero-free indicators of the
    /// decided mode in `ind`. `decisions` counts the decisions made at this instant; past the
    /// Zeno limit of a Co-Simulation step it is an error. `rtol` sets the velocity resolution
    /// of the stuck groups.
    pub fn decide_event(
        &mut self,
        kind: EventKind,
        exc: &Excitation,
        decisions: u32,
        rtol: f64,
        ind: &mut Indicators,
    ) -> Result<EventUpdate, StepError> {
        if decisions > ZENO_LIMIT {
            return Err(StepError::Numerics(format!(
                "events accumulate at t = {:.15} s (more than {ZENO_LIMIT} at one instant, last {kind:?}): Zeno behaviour is not simulated",
                self.t
            )));
        }
        let before = self.y;
        let seen = self.indicators(exc, ind);
        let prev = self.info;
        self.handle(kind, exc, rtol, false, decisions.saturating_sub(1))?;
        let states_changed = self.info.mode != prev.mode
            || before
                .iter()
                .zip(&self.y)
                .any(|(a, b)| a.to_bits() != b.to_bits());
        let kinds = &prev.events[..prev.nev.min(MODE_EVENTS)];
        let (offset, again) = self.entry_offsets(exc, Some((kinds, &ind.offset, &seen, kind)));
        ind.offset = offset;
        ind.reference = self.indicators(exc, ind);
        Ok(EventUpdate {
            states_changed,
            again,
        })
    }
}
