//! One running simulation: the kernel of the model, the integrator state, the mode, and the
//! event loop of a communication step (integrate to the first event, decide the new mode,
//! restart, until the communication point).

use crate::data::{ElementRole, ModelData, NG};
use crate::{
    EventKind, Excitation, Kernel, KernelError, Mode, ModeInfo, Outputs, Reading, MODE_EVENTS, NEV,
    NY,
};
use leadscrew_numerics::integrator::{Carry, Integrator, Ode, Start, Stats, Stop};

mod model_exchange;
pub use model_exchange::{EventUpdate, Indicators, MIN_LIFT, UNUSED_INDICATOR};

/// Events closer together than this many in one communication step, all at the same instant to
/// the event tolerance, are a Zeno accumulation: reported, not simulated.
pub const ZENO_LIMIT: u32 = 64;

/// After this many decisions at one instant, the stick test of the next holds to
/// [`Reading::SLIDING`] (a group that keeps stopping at once is at its threshold).
pub const SLIDING_AFTER: u32 = 4;

/// Absolute error scale of a velocity per unit of its coordinate's scale, 1/s: see
/// `Simulation::from_state`.
const VELOCITY_SCALE_PER_S: f64 = 1e3;

/// What a communication step needs from the inputs: the excitation polynomial.
pub type StepInputs = Excitation;

/// The kernel seen as an ODE in one mode.
struct InMode<'a> {
    kernel: &'a Kernel,
    info: &'a ModeInfo,
    exc: &'a Excitation,
    scale: [f64; NY],
    /// Return to the event loop after every accepted step (an FMI 3.0 intermediate update)
    pause: bool,
}

impl Ode<NY, NEV> for InMode<'_> {
    fn dim(&self) -> usize {
        self.kernel.ny()
    }
    #[inline(always)]
    fn rhs(&mut self, t: f64, y: &[f64; NY], dy: &mut [f64; NY]) {
        self.kernel.rhs(t, y, self.info, self.exc, dy);
    }
    fn nev(&self) -> usize {
        self.info.nev
    }
    fn events(&mut self, t: f64, y: &[f64; NY], g: &mut [f64; NEV]) {
        self.kernel.events(t, y, self.info, self.exc, g);
    }
    fn rhs_events(&mut self, t: f64, y: &[f64; NY], dy: &mut [f64; NY], g: &mut [f64; NEV]) {
        // N and A of the slipping closed form serve both
        let known = self.kernel.rhs_contact(t, y, self.info, self.exc, dy);
        if self.info.nev > 0 {
            self.kernel.events_with(t, y, self.info, self.exc, g, known);
        }
    }
    fn scale(&self, i: usize) -> f64 {
        self.scale[i]
    }
    fn event_slopes(&mut self, t: f64, y: &[f64; NY], dy: &[f64; NY], dg: &mut [f64; NEV]) {
        self.kernel.event_slopes(t, y, self.info, self.exc, dy, dg);
    }
    /// The breakaway trials of a mode in which other groups slip (docs/physics.md §6.3): their
    /// value follows the slipping groups' state and can fall through zero and rise again
    /// within one step (a stuck group's breakaway and a short slip excursion).
    fn dips_unseen(&self, i: usize) -> bool {
        !self.info.frozen && matches!(self.info.events[i], EventKind::Breakaway(..))
    }
    fn pause_after_step(&self) -> bool {
        self.pause
    }
}

/// Where [`Simulation::run`] stops besides the end of the step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Pauses {
    /// After the decision of every located event that changed the mode
    pub events: bool,
    /// After every accepted integrator step that holds no event
    pub steps: bool,
}

impl Pauses {
    /// No pause: the run goes to the end of the step (FMI 2.0's `fmi2DoStep`).
    pub const NONE: Pauses = Pauses {
        events: false,
        steps: false,
    };
}

/// Why [`Simulation::run`] returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pause {
    /// The end of the step is reached
    Reached,
    /// An event that changed the mode was located and decided: the state is just past it, in
    /// the new mode
    Event,
    /// An accepted integrator step ended here
    Step,
}

/// A communication step in progress ([`Simulation::begin_step`]): what its event loop keeps
/// between the pauses of [`Simulation::run`].
#[derive(Clone, Copy, Debug)]
pub struct StepRun {
    /// Where the step ends, s
    t_end: f64,
    /// The relative tolerance
    rtol: f64,
    /// The excitation in absolute angles
    abs_exc: Excitation,
    /// The excitation as the kernel sees it ([`Simulation::local`])
    exc: Excitation,
    /// The integrator's step count at which the work limit is reached
    limit: u64,
    /// Events decided at the instant of the last one (the Zeno count)
    same_time: u32,
    /// Time of the last event, s
    last_event_t: f64,
    /// The restart hint of the event that made the right-hand side fresh
    after: Option<usize>,
    /// Where the run pauses
    pauses: Pauses,
}

impl StepRun {
    /// Where the step ends, s.
    pub fn t_end(&self) -> f64 {
        self.t_end
    }

    /// Ends the step at `t` instead (an early return a master asked for, at a time between the
    /// current one and the end): the integrator's last step is cut to reach it.
    pub fn end_at(&mut self, t: f64) {
        if t < self.t_end {
            self.t_end = t;
        }
    }

    /// The excitation of the step, in absolute angles.
    pub fn excitation(&self) -> &Excitation {
        &self.abs_exc
    }
}

/// `exc` with θ_i counted from `offset` and time from `t_origin`.
fn shifted(exc: &Excitation, offset: f64, t_origin: f64) -> Excitation {
    let mut e = *exc;
    e.theta[0] -= offset;
    e.t0 -= t_origin;
    e
}

/// A simulation after initialization. What it records beyond its model is a
/// [`SimulationState`]: [`Simulation::state`] gives it and [`Simulation::from_state`] builds a
/// simulation from it (an FMU state is serialized that way); everything else is derived.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The kernel (model data)
    kernel: Kernel,
    /// Integrator state: p, ṗ, E_dissipated, W_input, and θ_i, θ̇_i in torque drive
    y: [f64; NY],
    /// Current mode and its event functions
    info: ModeInfo,
    /// Integrator (step size memory, counters)
    integ: Integrator,
    /// Time
    t: f64,
    /// Events located since the start that changed the mode
    events: u64,
    /// The right-hand side changed since the last step (choose the step size anew)
    fresh: bool,
    /// Absolute scales of the states
    scale: [f64; NY],
    /// Event log (only when enabled)
    log: Option<Vec<EventRecord>>,
    /// f and the event functions at the end of the last communication step, for the next one
    carry: Carry<NY, NEV>,
    /// The screw angle, rad (an integer), that the positions in `y` are counted from, with the
    /// nut moved along by the lead: see [`Simulation::rebase`]
    offset: f64,
    /// Pairs (θ_i, θ_i − offset as the kernel saw it) at the start and the end of the last
    /// communication step; see [`Simulation::local`]
    anchors: [(f64, f64); 2],
    /// The time, s, that the integrator and the kernel count from (see [`Simulation::rebase`])
    t_origin: f64,
    /// The time of the state since `t_origin`, s: exact, while `t` = t_origin + tau is rounded
    /// to the ulp of t (the kernel must see the time the state belongs to)
    tau: f64,
    /// What the right-hand side depended on when `carry` was made: the mode, and the excitation
    /// values θ_i, θ̇_i, R at `carry.t` (bits)
    carry_key: CarryKey,
    /// The restart hint of the event the last step ended at, for the first integrator step of
    /// the next (a step that returned early at an event, [`Simulation::end_early`]; always
    /// `None` after a step that reached its end)
    restart: Option<usize>,
}

/// What a [`Simulation`] records besides its model, field by field: the part of an FMU state
/// that is not the variable values. Everything else of a simulation (the mode's event functions,
/// the error scales) is derived from it and the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulationState {
    /// Time, s
    pub t: f64,
    /// Integrator state: p, ṗ, E_dissipated, W_input (and θ_i, θ̇_i in torque drive), with the
    /// positions counted from `offset`
    pub y: [f64; NY],
    /// The mode
    pub mode: Mode,
    /// The integrator's step-size memory, restart hints and counters
    pub integ: Integrator,
    /// Events located since the start that changed the mode
    pub events: u64,
    /// The right-hand side changed since the last step (the step size is chosen anew)
    pub fresh: bool,
    /// The screw angle, rad (a whole number), that the positions in `y` are counted from
    pub offset: f64,
    /// Pairs (θ_i, θ_i − offset as the kernel saw it) at the start and the end of the last
    /// communication step (NaN: none yet)
    pub anchors: [(f64, f64); 2],
    /// The time, s, that the integrator and the kernel count from
    pub t_origin: f64,
    /// The time of the state since `t_origin`, s (exact; `t` is t_origin + tau rounded)
    pub tau: f64,
    /// The restart hint slot the next step starts with: that of the event the last step
    /// ended at, if it returned early there ([`Simulation::end_early`]); `None` otherwise
    pub restart: Option<usize>,
}

/// Everything besides (t, y) that the right-hand side and the event functions of a mode read:
/// the mode's data and the excitation's values at that instant (the kernel reads the excitation
/// only through `theta_i(t)`, `load(t)` and `torque(t)`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct CarryKey {
    mode: Option<Mode>,
    det0: u64,
    nev: usize,
    exc: [u64; 4],
}

impl CarryKey {
    fn new(info: &ModeInfo, exc: &Excitation, t: f64) -> CarryKey {
        let (th, om) = exc.theta_i(t);
        CarryKey {
            mode: Some(info.mode),
            det0: info.det0.to_bits(),
            nev: info.nev,
            exc: [
                th.to_bits(),
                om.to_bits(),
                exc.load(t).to_bits(),
                exc.torque(t).to_bits(),
            ],
        }
    }
}

/// One located event, as the event log records it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventRecord {
    /// Its number since the start (1 for the first)
    pub number: u64,
    /// Time, s
    pub t: f64,
    /// The event function that fired
    pub kind: EventKind,
    /// The mode it ended
    pub from: Mode,
    /// The mode decided after it
    pub to: Mode,
    /// The thread normal force N right after it, N
    pub normal: f64,
    /// The coupling torque k (θ_i − θ) at it, N m
    pub tau: f64,
}

/// The name of friction group `g` of `md` as a user reads it: the parts whose friction elements
/// form it ("threads", "screw supports", "nut bearing"; "threads (with the screw supports)" when
/// several stick and slip as one).
pub fn group_name(md: &ModelData, g: usize) -> String {
    let names: Vec<&str> = (0..md.ne)
        .filter(|&j| md.group_of[j] == g)
        .map(|j| match md.elements[j].role {
            ElementRole::Thread => "threads",
            ElementRole::Support => "screw supports",
            ElementRole::Nut => "nut bearing",
        })
        .collect();
    match names.split_first() {
        None => format!("friction group {g}"),
        Some((first, [])) => first.to_string(),
        Some((first, rest)) => format!("{first} (with the {})", rest.join(" and the ")),
    }
}

/// The state of group `g` in `mode`: "stuck", "slipping forward" or "slipping backward", where
/// forward is the direction of the group's output (`mode`, `mode_support`, `mode_nut`: +1).
fn group_state(md: &ModelData, mode: &Mode, g: usize) -> &'static str {
    let alpha = (0..md.ne)
        .find(|&j| md.group_of[j] == g)
        .map_or(1.0, |j| md.alpha[j]);
    match (alpha.signum() as i8) * mode.slip[g] {
        0 => "stuck",
        d if d > 0 => "slipping forward",
        _ => "slipping backward",
    }
}

/// Whether the group's name takes a plural verb ("the threads stop", "the nut bearing stops").
fn plural(md: &ModelData, g: usize) -> bool {
    (0..md.ne)
        .find(|&j| md.group_of[j] == g)
        .is_none_or(|j| md.elements[j].role != ElementRole::Nut)
}

/// `mode` as a user reads it: the state of every friction group and the backlash contact where
/// there is one ("threads stuck, nut bearing slipping forward").
pub fn describe_mode(md: &ModelData, mode: &Mode) -> String {
    let mut parts: Vec<String> = (0..md.ng)
        .map(|g| format!("{} {}", group_name(md, g), group_state(md, mode, g)))
        .collect();
    if matches!(md.law, crate::contact::ContactLaw::Backlash { .. }) {
        parts.push(match mode.side {
            0 => "in the backlash gap".to_string(),
            s if s > 0 => "in contact on the upper flank".to_string(),
            _ => "in contact on the lower flank".to_string(),
        });
    }
    parts.join(", ")
}

impl EventRecord {
    /// The event as a user reads it, for the `logEvents` category: time, what happened, to which
    /// friction group, the new mode and the forces at that instant, e.g.
    /// `t = 0.000372181016401 s (event 1): the threads (with the screw supports and the nut
    /// bearing) break away (the friction force reached its static limit); now threads (with the
    /// screw supports and the nut bearing) slipping forward; N = -52.777248 N (on the - flank),
    /// coupling torque 0.074436 N.m`.
    pub fn describe(&self, md: &ModelData) -> String {
        let verb = |g: usize, many: &str, one: &str| {
            let v = if plural(md, g) { many } else { one };
            format!("the {} {v}", group_name(md, g))
        };
        let what = match self.kind {
            EventKind::SlipStop(g) => {
                format!("{} (slip velocity reaches zero)", verb(g, "stop", "stops"))
            }
            EventKind::Breakaway(g, _) => format!(
                "{} (the friction force reached its static limit)",
                verb(g, "break away", "breaks away")
            ),
            EventKind::Flank => {
                "the thread load moves to the other flank (N changes sign)".to_string()
            }
            EventKind::Painleve => "kinematic constraint instability".to_string(),
            EventKind::LiftOff => {
                "the main antibacklash nut half lifts off (N1 reaches 0)".to_string()
            }
            EventKind::Contact(_) if self.to.side != 0 => {
                "the thread flanks come into contact".to_string()
            }
            EventKind::Contact(_) => {
                "the thread flanks separate (into the backlash gap)".to_string()
            }
            EventKind::Unclamp => "the clamped backlash contact force pushes again".to_string(),
            EventKind::Indeterminate => {
                "the statically indeterminate stick cannot hold any more".to_string()
            }
            // (the kernel's frame is right-handed: for a left-hand thread the upper stop is
            // x_min)
            EventKind::StopContact(side) if self.to.stop != 0 => format!(
                "the nut reaches its {} end stop",
                if side > 0 { "upper" } else { "lower" }
            ),
            EventKind::StopContact(side) => format!(
                "the nut leaves its {} end stop",
                if side > 0 { "upper" } else { "lower" }
            ),
            EventKind::StopClamp => {
                "the end stop would pull: its force is held at zero".to_string()
            }
            EventKind::StopUnclamp => "the clamped end stop pushes again".to_string(),
        };
        let flank = if self.normal > 0.0 {
            "on the + flank"
        } else if self.normal < 0.0 {
            "on the - flank"
        } else {
            "no thread contact force"
        };
        format!(
            "t = {:.15} s (event {}): {what}; now {}; N = {:.6} N ({flank}), coupling torque {:.6} N.m",
            self.t,
            self.number,
            describe_mode(md, &self.to),
            self.normal,
            self.tau
        )
    }
}

/// Why a step failed.
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// The physics left the model's domain or became ill-posed.
    Kernel(KernelError),
    /// The integrator could not proceed.
    Numerics(String),
    /// The work limit of one communication step was reached; the state is valid at this time.
    Budget(f64),
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepError::Kernel(e) => write!(f, "{e}"),
            StepError::Numerics(s) => write!(f, "{s}"),
            StepError::Budget(t) => write!(
                f,
                "the work limit max_steps of this communication step was reached at t = {t:.15} s; the FMU state is valid at that time (fmi2LastSuccessfulTime). Raise the parameter max_steps, or loosen the tolerance of fmi2SetupExperiment, or take shorter communication steps"
            ),
        }
    }
}

impl Simulation {
    /// Starts at time t with the independent coordinates and velocities `p`, `pd` and, in
    /// torque drive, the rotor's angle and speed `motor` (ignored without a rotor), deciding the
    /// initial mode with the excitation of the first step.
    pub fn start(
        md: ModelData,
        t: f64,
        p: &[f64],
        pd: &[f64],
        motor: [f64; 2],
        exc: &Excitation,
    ) -> Result<Simulation, StepError> {
        let kernel = Kernel::new(md);
        let d = kernel.md.d;
        let mut y = [0.0; NY];
        y[..d].copy_from_slice(&p[..d]);
        y[d..2 * d].copy_from_slice(&pd[..d]);
        if let Some(r) = kernel.rotor_index() {
            y[r..r + 2].copy_from_slice(&motor);
        }
        let mode = kernel
            .decide(t, &mut y, None, None, exc, &Reading::START)
            .map_err(StepError::Kernel)?;
        let state = SimulationState {
            t,
            y,
            mode,
            integ: Integrator::default(),
            events: 0,
            fresh: true,
            offset: 0.0,
            anchors: [(f64::NAN, f64::NAN); 2],
            t_origin: 0.0,
            tau: t,
            restart: None,
        };
        let mut sim = Simulation::from_state(kernel.md, state, exc);
        sim.rebase(exc);
        Ok(sim)
    }

    /// A simulation of the model `md` from what [`Simulation::state`] gave (also a deserialized
    /// FMU state), with `exc` the excitation at its time in absolute angles: everything else
    /// (the mode's event functions, the error scales) is derived. The mode's cached data is
    /// derived at the time t − t_origin (which may differ from `tau` by a rounding), in the
    /// excitation counted from `offset` without the anchors.
    pub fn from_state(md: ModelData, state: SimulationState, exc: &Excitation) -> Simulation {
        let SimulationState {
            t,
            y,
            mode,
            integ,
            events,
            fresh,
            offset,
            anchors,
            t_origin,
            tau,
            restart,
        } = state;
        let mut kernel = Kernel::new(md);
        let ell = kernel.md.r_m * kernel.md.tan_l;
        if let Some(stops) = &mut kernel.md.stops {
            // the stops stay put while the frame moves with the offset (§3.8, §11.5)
            stops.origin = ell * offset;
        }
        let d = kernel.md.d;
        // Absolute error scales: those of the independent coordinates, for their velocities the
        // same over 1 ms (a coordinate's scale covered in a millisecond: the time scale of the
        // drive's modes), and 1e-6 J for the energies. A velocity scale equal to the position
        // scale (1e-6 m/s for a thread deformation) would sit below the round-off of the
        // velocities themselves, and the error test of the compliant models would reject steps
        // on round-off.
        let mut scale = [1e-6; NY];
        let mut k = 0;
        for i in 0..kernel.md.n {
            if d < kernel.md.n && i == crate::data::X {
                continue;
            }
            scale[k] = kernel.md.scale[i];
            scale[d + k] = kernel.md.scale[i] * VELOCITY_SCALE_PER_S;
            k += 1;
        }
        // the rotor's angle as the screw's
        if let Some(r) = kernel.rotor_index() {
            let th = kernel.md.scale[crate::data::THETA];
            scale[r] = th;
            scale[r + 1] = th * VELOCITY_SCALE_PER_S;
        }
        let info = kernel.mode_info(t - t_origin, &y, mode, &shifted(exc, offset, t_origin));
        Simulation {
            kernel,
            y,
            info,
            integ,
            t,
            events,
            fresh,
            scale,
            log: None,
            carry: Carry::default(),
            carry_key: CarryKey::default(),
            offset,
            anchors,
            t_origin,
            tau,
            restart: restart.filter(|&slot| slot < leadscrew_numerics::integrator::HINTS),
        }
    }

    /// What the simulation records besides its model (see [`SimulationState`]).
    pub fn state(&self) -> SimulationState {
        SimulationState {
            t: self.t,
            y: self.y,
            mode: self.info.mode,
            integ: self.integ,
            events: self.events,
            fresh: self.fresh,
            offset: self.offset,
            anchors: self.anchors,
            t_origin: self.t_origin,
            tau: self.tau,
            restart: self.restart,
        }
    }

    /// Sets the restart hint slot the next step starts with (see [`SimulationState::restart`]):
    /// a deserialized FMU state carries it apart from the rest. A slot that is no hint's is
    /// none.
    pub fn set_restart(&mut self, slot: Option<usize>) {
        self.restart = slot.filter(|&s| s < leadscrew_numerics::integrator::HINTS);
    }

    /// The kernel: the model data and its solver.
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    /// The model.
    pub fn model(&self) -> &ModelData {
        &self.kernel.md
    }

    /// Time of the state, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The integrator state: p, ṗ, E_dissipated, W_input (the positions counted from the angle
    /// offset, see [`Simulation::rebase`]; [`Simulation::outputs`] gives them absolute).
    pub fn y(&self) -> &[f64; NY] {
        &self.y
    }

    /// The energy dissipated since the start, J.
    pub fn energy_dissipated(&self) -> f64 {
        self.y[2 * self.kernel.md.d]
    }

    /// The work done by the inputs since the start, J.
    pub fn work_input(&self) -> f64 {
        self.y[2 * self.kernel.md.d + 1]
    }

    /// The current mode.
    pub fn mode(&self) -> &Mode {
        &self.info.mode
    }

    /// The current mode with its event functions.
    pub fn mode_info(&self) -> &ModeInfo {
        &self.info
    }

    /// The number of events located since the start that changed the mode.
    pub fn events(&self) -> u64 {
        self.events
    }

    /// Turns the event log on (empty) or off.
    pub fn set_event_log(&mut self, on: bool) {
        self.log = if on { Some(Vec::new()) } else { None };
    }

    /// The events of the log not yet taken, if the log is on.
    pub fn drain_log(&mut self) -> Option<std::vec::Drain<'_, EventRecord>> {
        self.log.as_mut().map(|log| log.drain(..))
    }

    /// The lead of the screw, m/rad: how far the nut moves along the rigid motion.
    fn lead(&self) -> f64 {
        self.kernel.md.r_m * self.kernel.md.tan_l
    }

    /// The time of the state as the kernel sees it.
    fn tl(&self) -> f64 {
        self.tau
    }

    /// A kernel error with its time made absolute again.
    fn absolute(&self, mut e: KernelError) -> StepError {
        match &mut e {
            KernelError::Painleve { t, .. }
            | KernelError::LiftOff { t, .. }
            | KernelError::Wedge { t, .. }
            | KernelError::Ambiguous { t, .. }
            | KernelError::NoMode { t } => *t += self.t_origin,
        }
        StepError::Kernel(e)
    }

    /// The excitation as the kernel sees it: θ_i counted from `offset`, time from `t_origin`.
    ///
    /// A speed drive hands each step the θ_i at which the last one ended; the kernel then
    /// continues from the value it had there in its own frame (an anchor), not from θ_i −
    /// offset, which rounds differently. The right-hand side at the start of the step is then
    /// bit for bit the one at the end of the last, and the first stage carried across the
    /// communication point stays valid.
    pub fn local(&self, exc: &Excitation) -> Excitation {
        let mut e = shifted(exc, self.offset, self.t_origin);
        for (abs, local) in self.anchors {
            if abs.to_bits() == exc.theta[0].to_bits() {
                e.theta[0] = local;
            }
        }
        e
    }

    /// Moves the whole number of radians of θ in `y` into `offset` (and the nut with it, by
    /// the lead, where x is a state), when θ has left [−1, 1] rad.
    ///
    /// Every model is invariant under the rigid motion θ → θ + a, x → x + r_m tan λ · a,
    /// θ_i → θ_i + a: the coupling twist θ_i − θ, the thread deflection, the constraint and
    /// the supports and nut mounting do not change. The end stops do not move: their limits
    /// are counted from the same origin as x (`EndStops::origin`). Integrating the absolute angle loses
    /// digits as it grows: at θ = 1000 rad a stage value carries 1e-13 rad of round-off, which
    /// the coupling turns into 1e-11 N m of torque noise; at rtol 1e-10 the error test of the
    /// velocities then rejects steps on noise, and the step size falls with 1/θ.
    /// Counted from a nearby whole angle (docs/physics.md §3.8), the positions keep their digits
    /// for any run length. The subtraction of a whole number from θ is exact (the two are within
    /// a factor 2 of each other for |θ| > 1, Sterbenz's lemma); the nut's shift by the lead
    /// rounds at the ulp of a fraction of a millimetre.
    /// The mode's cached data (the frozen breakaway functions are affine in θ_i) is rebuilt in
    /// the new frame; `exc` is the excitation in absolute angles.
    ///
    /// Time, likewise: a stage time t0 + c h carries the round-off of t, which the motor angle
    /// θ_i(t) = θ_i0 + ω τ turns into ω ulp(t) of angle (at t = 4 s, 50 rad/s: 4e-14 rad), the
    /// same noise growing with the time. When the state is more than 1 s past `t_origin`, the
    /// origin moves to the state's time, and the state's own time since the origin, `tau`, is
    /// kept exactly (t = t_origin + tau is rounded to the ulp of t; a mode decided at an event
    /// at the rounded time would see the excitation off the state by that rounding, which is
    /// enough for the stiff models to find no consistent mode).
    pub fn rebase(&mut self, exc: &Excitation) {
        let mut moved = false;
        if self.tau > 1.0 && self.t.is_finite() {
            self.t_origin = self.t;
            self.tau = 0.0;
            moved = true;
        }
        let th = self.y[0];
        if th.abs() > 1.0 && th.is_finite() {
            self.shift_angle(th.round());
            moved = true;
        }
        if moved {
            let mode = self.info.mode;
            self.info = self
                .kernel
                .mode_info(self.tl(), &self.y, mode, &self.local(exc));
        }
    }

    /// Books the work of a motor-side angle that does not go on from where the last step left
    /// it (docs/physics.md §8): an angle drive whose master sets `theta_in` to a new value, or
    /// keeps it while `omega_in` moved θ_i on during the step. The coupling's motor end then
    /// moves at once, and the motor does the work of the spring's energy change,
    /// ½ k ((θ_i' − θ)² − (θ_i − θ)²); the input work counted it nowhere else. `exc` is the
    /// new step's excitation in the kernel's frame.
    fn book_input_jump(&mut self, exc: &Excitation) {
        let (_, before) = self.anchors[1];
        // (in the torque drive θ_i is the rotor's state, which does not jump)
        if !before.is_finite() || self.kernel.md.rotor.is_some() {
            return;
        }
        let after = exc.theta_i(self.tl()).0;
        if after.to_bits() != before.to_bits() {
            let th = self.y[crate::data::THETA];
            let k = self.kernel.md.k_coupling;
            let d = self.kernel.md.d;
            self.y[2 * d + 1] += 0.5 * k * ((after - th).powi(2) - (before - th).powi(2));
        }
    }

    /// Moves `a` (a whole number of radians) from θ in `y` into `offset`.
    fn shift_angle(&mut self, a: f64) {
        let th = self.y[0];
        self.y[0] = th - a;
        let md = &self.kernel.md;
        if md.d == md.n {
            // x is a state (compliant threads): it moves with the screw
            self.y[1] -= self.lead() * a;
        }
        if let Some(r) = self.kernel.rotor_index() {
            // the rotor turns with the screw in the rigid motion (§3.8)
            self.y[r] -= a;
        }
        self.offset += a;
        let origin = self.lead() * self.offset;
        if let Some(stops) = &mut self.kernel.md.stops {
            stops.origin = origin;
        }
        for (_, local) in &mut self.anchors {
            *local -= a;
        }
    }

    /// Integrator counters.
    pub fn stats(&self) -> Stats {
        self.integ.stats
    }

    /// Integrates to `t_end` with the excitation `exc`, locating and handling every event.
    ///
    /// `max_steps` bounds the work of the call: at most that many integrator steps (accepted
    /// and rejected), whatever the interval's length, so that no parameter set (an absurdly
    /// stiff damper, a huge input derivative) and no step size (1e300 s) keeps the master
    /// waiting. It counts steps, not seconds, so it is deterministic; a step of these models
    /// costs microseconds, so the default bounds a call to seconds.
    pub fn advance(
        &mut self,
        t_end: f64,
        rtol: f64,
        exc: &Excitation,
        max_steps: u64,
    ) -> Result<(), StepError> {
        let mut run = self.begin_step(t_end, rtol, exc, max_steps, Pauses::NONE);
        // (with no pauses asked for, the run ends only at t_end)
        self.run(&mut run).map(|_| ())
    }

    /// The start of a communication step to `t_end` with the excitation `exc` (absolute
    /// angles), run by [`Simulation::run`], which stops where `pauses` asks besides the end:
    /// the rebase of the frames (§3.8), the work of a motor-side angle jump (§8.1), the work
    /// limit of `max_steps` (see [`Simulation::advance`]) and the carried first stage's check.
    pub fn begin_step(
        &mut self,
        t_end: f64,
        rtol: f64,
        exc: &Excitation,
        max_steps: u64,
        pauses: Pauses,
    ) -> StepRun {
        self.rebase(exc);
        let abs_exc = *exc;
        let local = self.local(exc);
        self.book_input_jump(&local);
        let limit = self
            .integ
            .stats
            .steps
            .saturating_add(self.integ.stats.rejected)
            .saturating_add(max_steps);
        // The carried first stage serves only if f is the same function at its state: same
        // mode, and the new excitation gives the same values there as the old one did.
        if self.carry.valid && CarryKey::new(&self.info, &local, self.carry.t) != self.carry_key {
            self.carry.valid = false;
        }
        StepRun {
            t_end,
            rtol,
            abs_exc,
            exc: local,
            limit,
            same_time: 0,
            last_event_t: f64::NAN,
            // the restart hint of an event the last step ended at (an early return), if any
            after: self.restart.take(),
            pauses,
        }
    }

    /// The event loop of the step `run` (from [`Simulation::begin_step`]): integrates to the
    /// first event, decides the new mode, restarts, until `run`'s end, or until a pause that
    /// `run` asked for: after the decision of an event that changed the mode
    /// ([`Pause::Event`]), after an accepted integrator step ([`Pause::Step`]). The state is
    /// valid at [`Simulation::time`] at every pause; called again, the run goes on from there
    /// exactly as it would have without the pause. To end the step at a pause instead, call
    /// [`Simulation::end_early`].
    pub fn run(&mut self, run: &mut StepRun) -> Result<Pause, StepError> {
        let (t_end, rtol, limit) = (run.t_end, run.rtol, run.limit);
        let abs_exc = run.abs_exc;
        let exc = &run.exc;
        loop {
            let start = match (self.fresh, run.after.take()) {
                (false, _) => Start::Continue,
                (true, None) => Start::Fresh,
                (true, Some(slot)) => Start::After(slot),
            };
            let stop = {
                let mut ode = InMode {
                    kernel: &self.kernel,
                    info: &self.info,
                    exc,
                    scale: self.scale,
                    pause: run.pauses.steps,
                };
                let mut t_loc = self.tl();
                let stop = self.integ.advance_carried(
                    &mut ode,
                    &mut t_loc,
                    &mut self.y,
                    t_end - self.t_origin,
                    rtol,
                    start,
                    limit,
                    &mut self.carry,
                );
                self.tau = t_loc;
                self.t = if stop == Stop::Reached {
                    t_end
                } else {
                    self.t_origin + t_loc
                };
                stop
            };
            self.fresh = false;
            match stop {
                Stop::Reached => {
                    if self.carry.valid {
                        self.carry_key = CarryKey::new(&self.info, exc, self.carry.t);
                    }
                    // (the instance hands the next step θ_i(t_end) of the absolute excitation)
                    let t_end_loc = t_end - self.t_origin;
                    self.anchors = [
                        (abs_exc.theta[0], exc.theta[0]),
                        (abs_exc.theta_i(t_end).0, exc.theta_i(t_end_loc).0),
                    ];
                    return Ok(Pause::Reached);
                }
                Stop::Budget => {
                    // the next step starts here, from θ_i of this excitation
                    self.anchors[1] = (abs_exc.theta_i(self.t).0, exc.theta_i(self.tl()).0);
                    return Err(StepError::Budget(self.t));
                }
                Stop::Paused => {
                    // (the carry holds the state: the next call continues the same step)
                    return Ok(Pause::Step);
                }
                Stop::StepTooSmall => {
                    // Approaching A = 0 the normal force grows like 1/A and the accelerations
                    // with it: the step size collapses before the Painlevé function reaches
                    // zero. That is the kinematic constraint instability, not a numerical failure.
                    let mut g = [0.0; NEV];
                    self.kernel
                        .events(self.tl(), &self.y, &self.info, exc, &mut g);
                    let near_singular = self.info.events[..self.info.nev]
                        .iter()
                        .zip(&g)
                        .any(|(e, v)| *e == EventKind::Painleve && v.abs() < 0.05);
                    if near_singular {
                        return Err(self.absolute(self.kernel.painleve(
                            self.tl(),
                            &self.y,
                            &self.info.mode,
                            exc,
                            "the effective inertia vanishes and N grows without bound, so there is no bounded value",
                        )));
                    }
                    return Err(StepError::Numerics(format!(
                        "the integrator's step size fell below round-off at t = {:.15} s ({}): \
                         loosen the tolerance of fmi2SetupExperiment, or use parameters of less extreme stiffness",
                        self.t,
                        describe_mode(&self.kernel.md, &self.info.mode)
                    )));
                }
                Stop::Event { index } => {
                    let kind = self.info.events[index];
                    if (self.t - run.last_event_t).abs()
                        <= 2.0 * leadscrew_numerics::integrator::event_tolerance(self.t)
                    {
                        run.same_time += 1;
                        if run.same_time > ZENO_LIMIT {
                            return Err(StepError::Numerics(format!(
                                "events accumulate at t = {:.15} s (more than {ZENO_LIMIT} at one instant, last {kind:?}): Zeno behaviour is not simulated",
                                self.t
                            )));
                        }
                    } else {
                        run.same_time = 0;
                    }
                    run.last_event_t = self.t;
                    let counted = self.events;
                    self.handle(kind, exc, rtol, true, run.same_time)?;
                    run.after = Some(kind.restart_slot());
                    if run.pauses.events && self.events != counted {
                        return Ok(Pause::Event);
                    }
                }
            }
        }
    }

    /// Ends the step of `run` at the current state, short of its end: after a pause of
    /// [`Simulation::run`] (an FMI 3.0 early return). The next step starts here as after a step
    /// cut short by the work limit (θ_i goes on from this excitation's value, §8.1), and with
    /// the restart hint of the event the step ended at, as the run would have gone on.
    pub fn end_early(&mut self, run: &StepRun) {
        self.anchors[1] = (run.abs_exc.theta_i(self.t).0, run.exc.theta_i(self.tl()).0);
        self.restart = run.after;
    }

    /// The inputs changed at a pause of `run` (an FMI 3.0 intermediate update set them): the
    /// run goes on from the current state with the excitation `exc` (absolute angles, counted
    /// from the current time), as a new communication step would start here, without a rebase
    /// and within the same work limit. A motor-side angle that does not go on from where the
    /// last excitation had it books its work (§8.1); the carried first stage serves only if the
    /// right-hand side is the same there.
    pub fn new_inputs(&mut self, run: &mut StepRun, exc: &Excitation) {
        let old = run.exc;
        self.anchors[1] = (run.abs_exc.theta_i(self.t).0, old.theta_i(self.tl()).0);
        let local = self.local(exc);
        self.book_input_jump(&local);
        if self.carry.valid
            && CarryKey::new(&self.info, &local, self.carry.t)
                != CarryKey::new(&self.info, &old, self.carry.t)
        {
            self.carry.valid = false;
        }
        run.abs_exc = *exc;
        run.exc = local;
        run.same_time = 0;
    }

    /// The velocity resolution of each friction group at the relative tolerance `rtol`: rtol
    /// times the group velocity's error scale (the combination of the velocities' absolute
    /// scales that gives it). A group held stuck whose velocity stays within it is at rest: its
    /// velocity is the round-off of the stick's constraint (Co-Simulation), or the drift of a
    /// master's integrator that was not re-initialised (Model Exchange). Beyond it the group
    /// moves (docs/physics.md §7.3).
    pub fn rest_velocities(&self, rtol: f64) -> [f64; NG] {
        let md = &self.kernel.md;
        let d = md.d;
        let mut rest = [0.0; NG];
        for (g, r) in rest.iter_mut().enumerate().take(md.ng) {
            *r = rtol
                * (0..d)
                    .map(|k| md.group_dir[g][k].abs() * self.scale[d + k])
                    .sum::<f64>();
        }
        rest
    }

    /// The decision after event `kind` at the current state (§7), with the velocity resolution
    /// of the relative tolerance `rtol`; `located`: the kernel's integrator located the crossing
    /// (see [`Reading`]); `same_time`: the decisions made before this one at the same instant
    /// (from [`SLIDING_AFTER`] on, the stick test holds to [`Reading::SLIDING`]). Painlevé and
    /// lift-off end the simulation (§6.4).
    fn handle(
        &mut self,
        kind: EventKind,
        exc: &Excitation,
        rtol: f64,
        located: bool,
        same_time: u32,
    ) -> Result<(), StepError> {
        let reading = Reading {
            rest: self.rest_velocities(rtol),
            located,
            sliding: if same_time >= SLIDING_AFTER {
                Reading::SLIDING
            } else {
                0.0
            },
        };
        let k = &self.kernel;
        match kind {
            EventKind::Painleve => {
                return Err(self.absolute(k.painleve(
                    self.tl(),
                    &self.y,
                    &self.info.mode,
                    exc,
                    "the effective inertia vanished, so there is no bounded value",
                )))
            }
            EventKind::LiftOff => {
                if let Some(half) = &k.md.preload {
                    let tl = self.tl();
                    // which of the half's two conditions closed (§4.2): its wedge margin,
                    // while the threads slip, or the main half's N1
                    let s = k.solve(tl, &self.y, &self.info.mode, exc);
                    let ms = s.mu * self.info.s_thread;
                    let slipping = self.info.s_thread != 0.0;
                    if slipping && half.wedge_margin(ms) <= s.normal {
                        return Err(self.absolute(half.wedge(tl, ms)));
                    }
                    return Err(self.absolute(half.lift_off(tl, exc.load(tl))));
                }
            }
            _ => {}
        }
        let prev = self.info.mode;
        let tl = self.tl();
        let mode = match k.decide(tl, &mut self.y, Some(&prev), Some(kind), exc, &reading) {
            Ok(m) => m,
            Err(e) => return Err(self.absolute(e)),
        };
        self.info = self.kernel.mode_info(tl, &self.y, mode, exc);
        self.fresh = true;
        // An event counts where it changes the mode. A crossing after which the same mode
        // holds (a group whose velocity only touched zero, and slips on in the same direction)
        // changes nothing in the drive: whether the integrator sees such a grazing touch, and
        // how often its round-off makes it fire again at the same instant, depends on where the
        // steps fall, so it is not counted (the restart there is numerical).
        if mode == prev {
            return Ok(());
        }
        self.events += 1;
        if self.log.is_some() {
            let o = self
                .kernel
                .outputs_in(tl, &self.y, &mode, Some(&self.info), exc);
            if let Some(log) = &mut self.log {
                log.push(EventRecord {
                    number: self.events,
                    t: self.t,
                    kind,
                    from: prev,
                    to: mode,
                    normal: o.normal,
                    tau: o.tau,
                });
            }
        }
        Ok(())
    }

    /// The event functions of the current mode at the current state, each > 0 inside the
    /// mode's domain (§6.2), then [`UNUSED_INDICATOR`] up to [`MODE_EVENTS`]: as the kernel's
    /// integrator watches them, in its own frame; `exc` is the excitation in absolute angles.
    pub fn event_functions(&self, exc: &Excitation) -> [f64; MODE_EVENTS] {
        let mut g = [0.0; NEV];
        self.kernel
            .events(self.tl(), &self.y, &self.info, &self.local(exc), &mut g);
        let mut out = [UNUSED_INDICATOR; MODE_EVENTS];
        let n = self.info.nev.min(MODE_EVENTS);
        out[..n].copy_from_slice(&g[..n]);
        out
    }

    /// The outputs at the current state.
    pub fn outputs(&self, exc: &Excitation) -> Outputs {
        let mut o = self.kernel.outputs_in(
            self.tl(),
            &self.y,
            &self.info.mode,
            Some(&self.info),
            &self.local(exc),
        );
        self.add_offset(&mut o);
        if self.kernel.md.rotor.is_none() {
            // the prescribed motor side as the instance gave it, not through the local frame
            let (th, om) = exc.theta_i(self.t);
            o.motor = [th, om];
        }
        o
    }

    /// Absolute positions in the outputs of the kernel, which counts them from `offset`.
    fn add_offset(&self, o: &mut Outputs) {
        o.q[crate::data::THETA] += self.offset;
        o.q[crate::data::X] += self.lead() * self.offset;
        o.motor[0] += self.offset;
    }

    /// The state derivative at the current state (for output derivatives).
    pub fn derivative(&self, exc: &Excitation) -> [f64; NY] {
        let mut dy = [0.0; NY];
        self.kernel
            .rhs(self.tl(), &self.y, &self.info, &self.local(exc), &mut dy);
        dy
    }

    /// The outputs at (t ± ε) along the flow of the current mode (central difference of the
    /// non-state outputs, for `fmi2GetRealOutputDerivatives`).
    pub fn outputs_along_flow(&self, exc: &Excitation, eps: f64) -> (Outputs, Outputs) {
        let dy = self.derivative(exc);
        let mut yp = self.y;
        let mut ym = self.y;
        for i in 0..self.kernel.ny() {
            yp[i] += eps * dy[i];
            ym[i] -= eps * dy[i];
        }
        let m = &self.info.mode;
        let local = self.local(exc);
        let (mut p, mut q) = (
            self.kernel.outputs(self.tl() + eps, &yp, m, &local),
            self.kernel.outputs(self.tl() - eps, &ym, m, &local),
        );
        self.add_offset(&mut p);
        self.add_offset(&mut q);
        (p, q)
    }
}
