//! The simulation seen by a Model Exchange master (docs/physics.md §6.5): the master integrates
//! the continuous states itself and the kernel answers for one instant at a time — the
//! right-hand side and the event functions of the current mode at the (t, y) the master set,
//! and at an event the same mode decision as a Co-Simulation step ([`Simulation::handle`]).
//!
//! The continuous states are the integrator state y of the kernel (p, ṗ, E_dissipated,
//! W_input), counted from angle 0 and time 0 (a Model Exchange simulation is never rebased:
//! the master owns the states). The mode is a discrete state: a stuck group's direction has a
//! zero derivative in its mode, and its Breakaway functions are event functions.

use super::{Simulation, StepError, ZENO_LIMIT};
use crate::{EventKind, Excitation, MODE_EVENTS, NEV, NY};

/// The value of an event indicator that the current mode does not use: constant and far from
/// zero, so that it never crosses.
pub const UNUSED_INDICATOR: f64 = 1.0;

/// What one mode decision of Model Exchange did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EventUpdate {
    /// The decision changed the continuous states (the projection of the velocities, §7.10, and
    /// the kinetic energy it books): the master must take them again.
    pub states_changed: bool,
    /// An event function of the decided mode is already negative at this state: another
    /// decision is due at the same instant (`newDiscreteStatesNeeded`).
    pub again: bool,
}

impl Simulation {
    /// The simulation in the absolute frame: angle offset and time origin zero (a Model
    /// Exchange master sees the absolute states; the frames of §3.8 serve the kernel's own
    /// integrator). `exc` is the excitation at the current time in absolute angles.
    pub fn into_absolute_frame(&mut self, exc: &Excitation) {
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
    }

    /// Number of continuous states of the kernel: 2 d + 2.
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

    /// The event indicators: the event functions of the current mode (each > 0 inside its
    /// domain), then [`UNUSED_INDICATOR`] up to [`MODE_EVENTS`].
    pub fn indicators(&self, exc: &Excitation) -> [f64; MODE_EVENTS] {
        let mut g = [0.0; NEV];
        self.kernel.events(self.t, &self.y, &self.info, exc, &mut g);
        let mut out = [UNUSED_INDICATOR; MODE_EVENTS];
        let n = self.info.nev.min(MODE_EVENTS);
        out[..n].copy_from_slice(&g[..n]);
        out
    }

    /// The event function of the current mode that has crossed zero at this state: of those
    /// not positive, the one furthest past zero relative to its value `reference` (the
    /// indicators at the last accepted integrator step), since the first to cross went
    /// furthest; `None` if every one is positive.
    pub fn crossed(&self, exc: &Excitation, reference: &[f64]) -> Option<EventKind> {
        let g = self.indicators(exc);
        let mut best: Option<(f64, EventKind)> = None;
        for i in 0..self.info.nev.min(MODE_EVENTS) {
            if g[i] > 0.0 {
                continue;
            }
            let r = reference.get(i).copied().unwrap_or(1.0).abs();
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

    /// One mode decision at the current state after `kind` crossed zero: the decision of a
    /// Co-Simulation step (§7: stick/breakaway rule, flank choice, contact), with the same
    /// errors (Painlevé, lift-off, no consistent mode). `decisions` counts the decisions made
    /// at this instant; past the Zeno limit of a Co-Simulation step it is an error.
    pub fn decide_event(
        &mut self,
        kind: EventKind,
        exc: &Excitation,
        decisions: u32,
    ) -> Result<EventUpdate, StepError> {
        if decisions > ZENO_LIMIT {
            return Err(StepError::Numerics(format!(
                "events accumulate at t = {:.15} s (more than {ZENO_LIMIT} at one instant, last {kind:?}): Zeno behaviour is not simulated",
                self.t
            )));
        }
        let before = self.y;
        let prev = self.info.mode;
        self.handle(kind, exc)?;
        let states_changed = before
            .iter()
            .zip(&self.y)
            .any(|(a, b)| a.to_bits() != b.to_bits());
        let g = self.indicators(exc);
        // (a decision that kept the mode has nothing more to decide here)
        let again =
            self.info.mode != prev && g[..self.info.nev.min(MODE_EVENTS)].iter().any(|&v| v < 0.0);
        Ok(EventUpdate {
            states_changed,
            again,
        })
    }
}
