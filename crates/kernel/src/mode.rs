//! The mode (docs/physics.md §5.1): the discrete state between events, the kinds of event that
//! end it (§6.2, §11.5) with the integrator's restart slot of each, and [`ModeInfo`], what the
//! kernel derives from a mode once, at its entry.

use crate::data::{ElementLaw, NG, NQ};
use crate::{sgn, Excitation, FrozenTrial, Kernel, NEV, NY};

/// The discrete state between events.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Mode {
    /// Per friction group: +1 slipping forward, −1 backward, 0 stuck.
    pub slip: [i8; NG],
    /// Sign of N held by the mode: ±1; 0 only with compliant contact when N ≡ 0 (backlash gap,
    /// or a pulling force clamped to zero).
    pub flank: i8,
    /// Backlash: +1 / −1 in contact on the upper / lower flank (|δ| > δ_b/2), 0 in the gap.
    /// Unused (0) for the other laws.
    pub side: i8,
    /// Bit G set: group G is stuck but its constraint is implied by the other stuck groups
    /// (a statically indeterminate stick, handled by [`Kernel`]'s interval test).
    pub implied: u8,
    /// End stops (docs/physics.md §11.5): 0 between the limits (or without stops); +1 / −1
    /// pushing against the upper / lower stop; +2 / −2 beyond that limit with the pull clamped.
    pub stop: i8,
}

/// What an event function watches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// A slipping group's velocity reaches zero.
    SlipStop(usize),
    /// A stuck group's breakaway acceleration in direction ±1 changes sign.
    Breakaway(usize, i8),
    /// N changes sign (the load moves to the other flank).
    Flank,
    /// The effective inertia (A of docs/physics.md §5.4) vanishes: kinematic constraint
    /// instability.
    Painleve,
    /// The main half of the antibacklash nut lifts off (N1 → 0).
    LiftOff,
    /// Backlash contact begins or ends (|δ| − δ_b/2 crosses zero), on side +1 or −1.
    Contact(i8),
    /// A clamped (pulling) backlash contact force would push again.
    Unclamp,
    /// The statically indeterminate stick has no admissible friction forces any more.
    Indeterminate,
    /// The nut reaches end stop +1 (upper) or −1 (lower), or is back inside that limit.
    StopContact(i8),
    /// A pushing end stop would pull: its force is clamped to zero.
    StopClamp,
    /// A clamped end stop would push again.
    StopUnclamp,
}

impl EventKind {
    /// Number of distinct [`EventKind::restart_slot`]s.
    pub const SLOTS: usize = 3 * NG + 11;

    /// A number per kind of event, group and direction (< [`EventKind::SLOTS`]): the integrator
    /// keeps the step size that suited the last restart after each (its restart hints), since
    /// the events of one kind tend to start the same motion again (each breakaway of a
    /// stick-slip cycle the same slip).
    pub fn restart_slot(self) -> usize {
        let g = |g: usize| g.min(NG - 1);
        match self {
            EventKind::SlipStop(i) => g(i),
            EventKind::Breakaway(i, dir) => NG + 2 * g(i) + usize::from(dir < 0),
            EventKind::Flank => 3 * NG,
            EventKind::Contact(side) => 3 * NG + 1 + usize::from(side < 0),
            EventKind::Unclamp => 3 * NG + 3,
            EventKind::Indeterminate => 3 * NG + 4,
            EventKind::Painleve => 3 * NG + 5,
            EventKind::LiftOff => 3 * NG + 6,
            EventKind::StopContact(side) => 3 * NG + 7 + usize::from(side < 0),
            EventKind::StopClamp => 3 * NG + 9,
            EventKind::StopUnclamp => 3 * NG + 10,
        }
    }
}

/// A mode with its event functions and the constants the right-hand side needs.
#[derive(Clone, Copy, Debug)]
pub struct ModeInfo {
    /// The mode
    pub mode: Mode,
    /// Event functions of the mode; each is > 0 inside the mode's domain
    pub events: [EventKind; NEV],
    /// Number of event functions
    pub nev: usize,
    /// Determinant of the mode's system with μ = 0 (normalises the Painlevé event function)
    pub det0: f64,
    /// The stuck groups hold every degree of freedom: the drive is at rest, p̈ = 0.
    pub frozen: bool,
    /// No group is stuck: the right-hand side takes the closed form (`Kernel::slipping`).
    pub slipping: bool,
    /// Σ −g_j F_j^max s_j over the slipping Coulomb elements (constant in the mode)
    pub f_coulomb: [f64; NQ],
    /// Sign of the thread slip velocity held by the mode (0: threads stuck)
    pub s_thread: f64,
    /// In a frozen mode: the breakaway function of group g in direction ±1 as an affine
    /// function of the excitation (see [`FrozenTrial`]), at slot [`trial_slot`]; unused otherwise
    pub trials: [FrozenTrial; 2 * NG],
}

/// Slot of the breakaway function of group `g` in direction `dir` in [`ModeInfo::trials`].
#[inline]
pub fn trial_slot(g: usize, dir: i8) -> usize {
    2 * g + usize::from(dir < 0)
}

impl Kernel {
    /// The event functions of a mode, and the determinant normaliser.
    pub fn mode_info(&self, t: f64, y: &[f64; NY], mode: Mode, exc: &Excitation) -> ModeInfo {
        let (ev, k) = self.mode_events(&mode);
        let det0 = self.det0(t, y, &mode, exc);
        let md = &self.md;
        let frozen = self.stuck_rank(&mode).0 == md.d;
        let slipping = (0..md.ng).all(|g| mode.slip[g] != 0);
        let mut f_coulomb = [0.0; NQ];
        for j in 0..md.ne {
            let e = &md.elements[j];
            let sg = mode.slip[md.group_of[j]];
            if let (ElementLaw::Coulomb(cap), true) = (e.law, sg != 0) {
                let s_j = md.alpha[j].signum() * sgn(sg);
                for i in 0..md.n {
                    f_coulomb[i] -= e.g[i] * cap * s_j;
                }
            }
        }
        let s_thread = md.alpha[md.thread].signum() * sgn(mode.slip[md.group_of[md.thread]]);
        let mut trials = [FrozenTrial::default(); 2 * NG];
        if frozen {
            for e in &ev[..k] {
                if let EventKind::Breakaway(g, dir) = *e {
                    trials[trial_slot(g, dir)] = self.frozen_trial(t, y, &mode, g, dir, exc);
                }
            }
        }
        ModeInfo {
            mode,
            events: ev,
            nev: k,
            det0,
            frozen,
            slipping,
            f_coulomb,
            s_thread,
            trials,
        }
    }
}
