//! Dormand–Prince 5(4) with its 4th-order dense output (Hairer, Nørsett & Wanner, *Solving ODEs
//! I*, II.5 and II.6, the `dopri5` code), Dormand–Prince 8(5,3) with its 7th-order dense output
//! (*Solving ODEs I*, II.10, the `dop853` code: the module `dop853`, used at rtol ≤
//! [`DOP853_BELOW`]), and
//! the Illinois root finder that locates event functions on the dense output.
//!
//! Why two methods: at tight tolerances the 5th-order DOPRI5 takes many small steps, and its
//! global error per unit of rtol is large; the 8th-order DOP853 needs about as many or fewer
//! right-hand-side evaluations there and is far more accurate at the same rtol (see
//! [`DOP853_BELOW`]). The method is chosen from rtol alone, so the state kept between calls
//! ([`Integrator`]: step size, error memory, counters) is the same for both and nothing more is
//! serialized with an FMU state.
//!
//! Written by hand rather than taken from a crate: the integrator has to stop at the first
//! sign change of a *mode-dependent* set of event functions, return the state just past it, and
//! be restarted in a new mode; it must also run without touching the heap and keep its step size
//! between calls (one call per `fmi2DoStep`). The ODE crates on crates.io either allocate per
//! call (`Vec` states), or have event handling that only stops without reporting the bracket, or
//! cannot be driven one communication step at a time with fixed-size arrays.

mod dop853;
#[cfg(test)]
mod tests;

/// At rtol ≤ this (the FMU's default 1e-8 among them), [`Integrator::advance_carried`]
/// integrates with DOP853 (the module `dop853`); above it, with DOPRI5. From 1e-6 down DOP853
/// needs fewer right-hand-side evaluations for the same rtol and is orders of magnitude more
/// accurate; at 1e-4 and above DOPRI5 is the cheaper of the two (the measurements behind the
/// threshold: docs/performance.md, "Integrator by tolerance").
pub const DOP853_BELOW: f64 = 1e-6;

/// A step's interpolant, y(t) for t within the step.
trait Interpolant<const NY: usize> {
    fn eval(&self, t: f64, y: &mut [f64; NY]);
}

/// The ODE as the integrator sees it.
pub trait Ode<const NY: usize, const NEV: usize> {
    /// Number of states in use (≤ NY).
    fn dim(&self) -> usize;
    /// ẏ = f(t, y).
    fn rhs(&mut self, t: f64, y: &[f64; NY], dy: &mut [f64; NY]);
    /// Number of event functions in use (≤ NEV).
    fn nev(&self) -> usize;
    /// Event functions at (t, y); an event is a change from ≥ 0 to < 0.
    fn events(&mut self, t: f64, y: &[f64; NY], g: &mut [f64; NEV]);
    /// f(t, y) and, when there are event functions, their values at (t, y): the first stage of
    /// the next step and the events at the end of an accepted one, where an ODE may share work
    /// between the two. The values must be those of `rhs` and `events`, bit for bit.
    fn rhs_events(&mut self, t: f64, y: &[f64; NY], dy: &mut [f64; NY], g: &mut [f64; NEV]) {
        self.rhs(t, y, dy);
        if self.nev() > 0 {
            self.events(t, y, g);
        }
    }
    /// Absolute scale of state i: the error of state i is measured against
    /// rtol · (scale_i + |y_i|).
    fn scale(&self, i: usize) -> f64;
    /// The time derivatives of the event functions at (t, y), given dy = f(t, y), where the ODE
    /// knows them in closed form (NaN where it does not, the default). With them each accepted
    /// step looks for a pair of crossings that leaves the sign at both of its ends unchanged
    /// (see [`hidden_dip`]).
    fn event_slopes(&mut self, t: f64, y: &[f64; NY], dy: &[f64; NY], dg: &mut [f64; NEV]) {
        let _ = (t, y, dy);
        dg.fill(f64::NAN);
    }
    /// Whether event function i, which has no slope in closed form, may dip below zero and
    /// back within a step, so that DOP853 estimates its slopes from its last three values for
    /// the dip test, samples the first step of a run in the middle, and shortens a step after a
    /// fall (false, the default: the function is tested at the step's ends only).
    fn dips_unseen(&self, i: usize) -> bool {
        let _ = i;
        false
    }
    /// Whether the integrator is to return after every accepted step that neither ends the
    /// call nor holds an event ([`Stop::Paused`]), so that the caller can look at the state
    /// between steps (an FMI 3.0 intermediate update). The default, false, never pauses. A call
    /// made again after a pause, with [`Start::Continue`] and the carry it left, takes the very
    /// steps the uninterrupted call would have taken.
    fn pause_after_step(&self) -> bool {
        false
    }
}

/// Where an event function that is ≥ 0 at both ends of a step may dip below zero inside it:
/// the parameter s ∈ (0, 1) of the minimum of the cubic Hermite interpolant p(s) with p(0) =
/// `g0`, p(1) = `g1`, p′(0) = `d0`, p′(1) = `d1` (the slopes scaled by the step, h dg/dt), if
/// that minimum is interior and below −`floor`; None otherwise, and when a slope is not finite.
/// The floor is the accuracy to which the step knows the function (the caller passes rtol times
/// its values at the ends): a dip within it is a touch, not a pair of crossings, and taking it
/// for one made a stiff model at a loose tolerance fire the same touch again and again.
///
/// Why this finds what it claims: p matches the event function's values and first derivatives
/// at both ends, so it differs from the function by at most h⁴/384 · max|g⁗| over the step. A
/// pair of crossings whose dip is deeper than that makes p dip below zero too, and the caller
/// then finds the negative value on the dense output. What it can miss: a dip shallower than
/// the interpolation error (a tangency to within it), a pair of crossings in the first step
/// after the function was found at zero (g0 = 0), and any pair of crossings of an event
/// function whose slope the ODE does not know.
pub fn hidden_dip(g0: f64, g1: f64, d0: f64, d1: f64, floor: f64) -> Option<f64> {
    // g0 = 0: the step starts on the function's zero (a restart where the mode decision found
    // the function's mode consistent at the crossing, its value clamped at zero): a dip right
    // after it is that same touch seen again through round-off, not a new pair of crossings.
    if !(d0.is_finite() && d1.is_finite()) || g0 <= 0.0 || g1 < 0.0 {
        return None;
    }
    // p(s) = g0 + d0 s + a s² + b s³ with p(1) = g1, p′(1) = d1
    let a = 3.0 * (g1 - g0) - 2.0 * d0 - d1;
    let b = 2.0 * (g0 - g1) + d0 + d1;
    let p = |s: f64| g0 + s * (d0 + s * (a + s * b));
    // interior stationary points: p′(s) = d0 + 2 a s + 3 b s² = 0, a minimum where p″ > 0
    let mut best: Option<(f64, f64)> = None;
    let mut consider = |s: f64| {
        if s > 0.0 && s < 1.0 && 2.0 * a + 6.0 * b * s > 0.0 {
            let v = p(s);
            if v < -floor && best.is_none_or(|(_, bv)| v < bv) {
                best = Some((s, v));
            }
        }
    };
    if b == 0.0 {
        if a != 0.0 {
            consider(-d0 / (2.0 * a));
        }
    } else {
        let disc = a * a - 3.0 * b * d0;
        if disc >= 0.0 {
            let r = disc.sqrt();
            consider((-a + r) / (3.0 * b));
            consider((-a - r) / (3.0 * b));
        }
    }
    best.map(|(s, _)| s)
}

/// Counters, for benchmarks and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Right-hand-side evaluations
    pub rhs: u64,
    /// Accepted steps
    pub steps: u64,
    /// Rejected steps
    pub rejected: u64,
    /// Evaluations of the event functions
    pub event_evals: u64,
}

/// The first stage and the event values at the state where a call of [`Integrator::advance`]
/// reached `t_end`, carried to the next call: the next communication step starts at that very
/// state, and when its right-hand side is the same function there (same mode, same excitation
/// values at that instant: the caller decides, see `Simulation::advance`), f(t, y) and the event
/// functions need not be evaluated again (DOPRI5's first-same-as-last, across calls). The values
/// are bit-for-bit those a fresh evaluation would give, so the trajectory does not change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Carry<const NY: usize, const NEV: usize> {
    /// Whether the rest holds a state (cleared when used, and by anything that changes f)
    pub valid: bool,
    /// Time of the state
    pub t: f64,
    /// The state
    pub y: [f64; NY],
    /// f(t, y)
    pub k1: [f64; NY],
    /// The event functions at (t, y), as evaluated (not yet clamped at zero)
    pub g: [f64; NEV],
    /// The start of the step that ended at (t, y) and the event functions there, for the dip
    /// test of the next call's first step (DOP853; see `parabola_slopes` there)
    pub prev: Option<(f64, [f64; NEV])>,
}

impl<const NY: usize, const NEV: usize> Default for Carry<NY, NEV> {
    fn default() -> Carry<NY, NEV> {
        Carry {
            valid: false,
            t: 0.0,
            y: [0.0; NY],
            k1: [0.0; NY],
            g: [0.0; NEV],
            prev: None,
        }
    }
}

impl<const NY: usize, const NEV: usize> Carry<NY, NEV> {
    /// Whether this holds exactly the state (t, y), bit for bit.
    fn holds(&self, t: f64, y: &[f64; NY]) -> bool {
        self.valid
            && self.t.to_bits() == t.to_bits()
            && self
                .y
                .iter()
                .zip(y)
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

/// How `advance` stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// `t_end` reached.
    Reached,
    /// Event function `index` changed sign; the state returned is just past the crossing (the
    /// right end of the final bracket, at most `event_tolerance` after the crossing).
    Event {
        /// Index of the event function
        index: usize,
    },
    /// The step size fell below round-off at time t (the ODE is not integrable there).
    StepTooSmall,
    /// The step limit of the call was reached before `t_end` (the state is valid at `t`).
    Budget,
    /// An accepted step ended at `t`, short of `t_end`, with no event in it, and the ODE asked
    /// to pause after each step ([`Ode::pause_after_step`]). The carry holds the state, so that
    /// the next call ([`Start::Continue`]) goes on exactly as if there had been no pause.
    Paused,
}

/// Number of restart hints an [`Integrator`] keeps ([`Integrator::hints`]).
pub const HINTS: usize = 20;

/// How a call of [`Integrator::advance_carried`] starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// The right-hand side is that of the previous call: the step size carries on.
    Continue,
    /// The right-hand side is new (the start, a restored state): the step size is chosen anew
    /// (Hairer's `hinit`).
    Fresh,
    /// The right-hand side is new after an event of the kind numbered `slot` (< [`HINTS`]): the
    /// first step is the hint left by the last restart of that kind, `hinit` where there is none.
    After(usize),
}

/// Integrator state kept between calls: step size and the error of the last step.
/// [`Integrator::advance_carried`] integrates with DOPRI5 above [`DOP853_BELOW`] and with DOP853
/// at and below it (rtol decides; the fields mean the same for both).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Integrator {
    /// Step size to try next (0: choose one)
    pub h: f64,
    /// Error norm of the last accepted step (memory of DOPRI5's PI controller)
    pub err_old: f64,
    /// Step size to start with after an event of each kind (0: none yet): the first accepted
    /// step of the last restart of that kind, scaled by the controller's verdict on it. In a
    /// stick-slip cycle every breakaway starts the same slip, and `hinit` guesses its first
    /// step far too large (the Stribeck term acts on a time scale v_s / acceleration that a
    /// second-derivative estimate does not see), which costs rejected steps at every breakaway.
    pub hints: [f64; HINTS],
    /// Counters
    pub stats: Stats,
}

// Butcher tableau of DOPRI5.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (contd5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// The interpolant of one accepted step: y(t0 + θ h).
#[derive(Clone, Copy, Debug)]
pub struct Dense<const NY: usize> {
    t0: f64,
    h: f64,
    n: usize,
    r: [[f64; NY]; 5],
}

impl<const NY: usize> Interpolant<NY> for Dense<NY> {
    #[inline]
    fn eval(&self, t: f64, y: &mut [f64; NY]) {
        Dense::eval(self, t, y)
    }
}

impl<const NY: usize> Dense<NY> {
    /// The interpolated state at time t (within the step).
    #[inline]
    pub fn eval(&self, t: f64, y: &mut [f64; NY]) {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        for i in 0..self.n {
            let r = &self.r;
            y[i] = r[0][i] + th * (r[1][i] + th1 * (r[2][i] + th * (r[3][i] + th1 * r[4][i])));
        }
    }
}

/// Evaluations of the golden-section search for a dip's minimum on the dense output, when the
/// Hermite interpolant's minimum is not negative there itself (the bracket shrinks to 0.618^n of
/// the step).
const DIP_SEARCH: usize = 24;

/// Time resolution of event location: a few ulps of t (1e-15 s near t = 0). Illinois converges
/// superlinearly, so resolving to round-off costs only a couple of iterations more than 1e-12 s,
/// and two models that differ only in which event functions they watch then still agree to
/// round-off (e.g. backlash with δ_b = 0 and thread compliance).
pub fn event_tolerance(t: f64) -> f64 {
    1e-15f64.max(8.0 * f64::EPSILON * t.abs())
}

impl Integrator {
    fn norm<const NY: usize, const NEV: usize, O: Ode<NY, NEV>>(
        ode: &O,
        rtol: f64,
        y0: &[f64; NY],
        y1: &[f64; NY],
        e: &[f64; NY],
    ) -> f64 {
        let n = ode.dim();
        let mut s = 0.0;
        for i in 0..n {
            let sc = rtol * (ode.scale(i) + y0[i].abs().max(y1[i].abs()));
            let r = e[i] / sc;
            s += r * r;
        }
        (s / n as f64).sqrt()
    }

    /// The start of a call of either method: f(t, y) and the event functions at the state (from
    /// `carry` when it holds exactly this state, which it then gives up), the events clamped at
    /// zero (a function that starts a mode marginally negative, consistent to round-off, counts
    /// as zero: falling further is an event); and, when the right-hand side is `fresh` (or there
    /// is no usable step size), the initial step of a method of order 1/`expo`: the hint of
    /// the restart's kind where there is one. Returns f, the event values, and the hint slot the
    /// first accepted step is to update.
    #[allow(clippy::too_many_arguments)]
    fn begin<const NY: usize, const NEV: usize, O: Ode<NY, NEV>>(
        &mut self,
        ode: &mut O,
        t: f64,
        y: &[f64; NY],
        t_end: f64,
        rtol: f64,
        start: Start,
        expo: f64,
        carry: &mut Carry<NY, NEV>,
    ) -> ([f64; NY], [f64; NEV], [f64; NEV], Option<usize>) {
        let nev = ode.nev();
        let reuse = carry.holds(t, y);
        carry.valid = false;
        let mut k1 = [0.0; NY];
        if reuse {
            k1 = carry.k1;
        } else {
            ode.rhs(t, y, &mut k1);
            self.stats.rhs += 1;
        }
        let mut g_old = [0.0; NEV];
        if nev > 0 {
            if reuse {
                g_old = carry.g;
            } else {
                ode.events(t, y, &mut g_old);
                self.stats.event_evals += 1;
            }
            for g in &mut g_old[..nev] {
                *g = g.max(0.0);
            }
        }
        // (the slopes serve the dip test of `scan`, which DOP853 alone makes)
        let mut dg_old = [f64::NAN; NEV];
        if nev > 0 && rtol <= DOP853_BELOW {
            ode.event_slopes(t, y, &k1, &mut dg_old);
        }
        let slot = match start {
            Start::After(slot) if slot < HINTS => Some(slot),
            _ => None,
        };
        if start != Start::Continue || self.h <= 0.0 || !self.h.is_finite() {
            let span = (t_end - t).max(0.0);
            let hint = slot.map_or(0.0, |s| self.hints[s]);
            self.h = if hint > 0.0 && hint.is_finite() {
                hint.min(span)
            } else {
                self.initial_step(ode, t, y, &k1, rtol, span, expo)
            };
            self.err_old = 1e-4;
        }
        (k1, g_old, dg_old, slot)
    }

    /// The first accepted step after a restart (`record` = its hint slot, then cleared): the
    /// hint becomes this step size times the controller's factor for it, 0.9 / err^expo
    /// (`fac11` = err^expo) within [0.5, 2], so that repeated restarts of one kind settle on a
    /// first step that is accepted with some margin. A step truncated to end the call says
    /// nothing about the size it could have had and leaves the hint alone.
    fn remember(&mut self, record: &mut Option<usize>, h: f64, fac11: f64, last: bool) {
        if let Some(slot) = record.take() {
            if !last {
                self.hints[slot] = h * (0.9 / fac11).clamp(0.5, 2.0);
            }
        }
    }

    /// The size of the next step from `t` towards `t_end` and whether it is the last (truncated
    /// to end exactly there), or why there is none: `t_end` reached (then `t` is set to it), the
    /// step size below round-off (also a NaN one, which would otherwise loop for ever), or the
    /// step limit.
    fn next_step(&self, t: &mut f64, t_end: f64, step_limit: u64) -> Result<(f64, bool), Stop> {
        let remaining = t_end - *t;
        if remaining <= event_tolerance(t_end) * 0.5 {
            *t = t_end;
            return Err(Stop::Reached);
        }
        let mut h = self.h;
        let last = h >= remaining * 0.999_999;
        if last {
            h = remaining;
        } else {
            // As many equal steps to t_end as the proposal needs, instead of full steps and a
            // short last one: the count is the same, but a short step's small error made the
            // controller propose a much larger next step, rejected where the step size is held
            // by stability (the compliant models in steady sliding, rejected steps per 1 ms
            // doStep: 5.8 1.16 -> 0.24, 5.7 0.94 -> 0.27).
            h = remaining / (remaining / h).ceil();
        }
        if h.is_nan() || h < 16.0 * f64::EPSILON * t.abs().max(1.0) || !t.is_finite() {
            return Err(Stop::StepTooSmall);
        }
        if self.stats.steps.saturating_add(self.stats.rejected) >= step_limit {
            return Err(Stop::Budget);
        }
        Ok((h, last))
    }

    /// The end of an accepted step of either method at (t, y) with its f and event values:
    /// the next step size from the controller's proposal `hnew` (no larger than this one right
    /// after a rejection), and, for the last step of the call, the carry for the next call.
    /// Returns whether `t_end` is reached.
    #[allow(clippy::too_many_arguments)]
    fn accepted<const NY: usize, const NEV: usize>(
        &mut self,
        mut hnew: f64,
        h: f64,
        err: f64,
        reject: &mut bool,
        last: bool,
        t: &mut f64,
        t_end: f64,
        y: &[f64; NY],
        k1: &[f64; NY],
        g: &[f64; NEV],
        carry: &mut Carry<NY, NEV>,
    ) -> bool {
        if *reject {
            hnew = hnew.min(h);
            *reject = false;
        }
        self.err_old = err.max(1e-4);
        if !last {
            self.h = hnew;
            return false;
        }
        // keep the controller's proposal, not the truncated last step
        self.h = hnew.max(self.h.min(hnew * 2.0));
        *t = t_end;
        *carry = Carry {
            valid: true,
            t: *t,
            y: *y,
            k1: *k1,
            g: *g,
            prev: None,
        };
        true
    }

    /// Initial step size (Hairer's `hinit`) for a method of order 1/`expo`: two extra
    /// right-hand-side evaluations.
    #[allow(clippy::too_many_arguments)]
    fn initial_step<const NY: usize, const NEV: usize, O: Ode<NY, NEV>>(
        &mut self,
        ode: &mut O,
        t: f64,
        y: &[f64; NY],
        k1: &[f64; NY],
        rtol: f64,
        hmax: f64,
        expo: f64,
    ) -> f64 {
        let n = ode.dim();
        let mut dnf = 0.0;
        let mut dny = 0.0;
        for i in 0..n {
            let sc = rtol * (ode.scale(i) + y[i].abs());
            dnf += (k1[i] / sc).powi(2);
            dny += (y[i] / sc).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(hmax);
        let mut y1 = [0.0; NY];
        for i in 0..n {
            y1[i] = y[i] + h * k1[i];
        }
        let mut k2 = [0.0; NY];
        ode.rhs(t + h, &y1, &mut k2);
        self.stats.rhs += 1;
        let mut der2 = 0.0;
        for i in 0..n {
            let sc = rtol * (ode.scale(i) + y[i].abs());
            der2 += ((k2[i] - k1[i]) / sc).powi(2);
        }
        let der2 = der2.sqrt() / h;
        if !der2.is_finite() {
            // the trial stage blew up (e.g. exp of a speed far beyond the mode's domain): the
            // guess was far too large
            return (0.01 * h).max(1e-12).min(hmax);
        }
        let der12 = der2.max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(expo)
        };
        // Hairer bounds the guess by 100 h; where the state is ~0 (a start from rest, right
        // after an event at t = 0) h itself is ~0, so that bound gets a floor of 1e-9 s.
        (100.0 * h).max(1e-9).min(h1).min(hmax)
    }

    /// Integrates from (t, y) towards `t_end`, stopping at the first event. `fresh`: the
    /// right-hand side changed (start or new mode), so the step size is chosen anew
    /// ([`Start::Fresh`]; [`Start::Continue`] otherwise).
    #[allow(clippy::too_many_arguments)]
    pub fn advance<const NY: usize, const NEV: usize, O: Ode<NY, NEV>>(
        &mut self,
        ode: &mut O,
        t: &mut f64,
        y: &mut [f64; NY],
        t_end: f64,
        rtol: f64,
        fresh: bool,
        step_limit: u64,
    ) -> Stop {
        self.advance_carried(
            ode,
            t,
            y,
            t_end,
            rtol,
            if fresh { Start::Fresh } else { Start::Continue },
            step_limit,
            &mut Carry::default(),
        )
    }

    /// [`Integrator::advance`], starting from `carry` when it holds exactly (t, y) (the caller
    /// guarantees that the right-hand side and event functions are those `carry` was made with),
    /// and leaving in it the first stage and event values at `t_end` when that is reached by a
    /// step (otherwise it is left invalid).
    #[allow(clippy::too_many_arguments)]
    pub fn advance_carried<const NY: usize, const NEV: usize, O: Ode<NY, NEV>>(
        &mut self,
        ode: &mut O,
        t: &mut f64,
        y: &mut [f64; NY],
        t_end: f64,
        rtol: f64,
        start: Start,
        step_limit: u64,
        carry: &mut Carry<NY, NEV>,
    ) -> Stop {
        if rtol <= DOP853_BELOW {
            return self.advance_dop853(ode, t, y, t_end, rtol, start, step_limit, carry);
        }
        let n = ode.dim();
        let nev = ode.nev();
        let (mut k1, mut g_old, mut dg_old, mut record) =
            self.begin(ode, *t, y, t_end, rtol, start, 0.2, carry);
        let (mut k2, mut k3, mut k4, mut k5, mut k6, mut k7) = (
            [0.0; NY], [0.0; NY], [0.0; NY], [0.0; NY], [0.0; NY], [0.0; NY],
        );
        let mut yt = [0.0; NY];
        let mut y1 = [0.0; NY];
        let mut e = [0.0; NY];
        let mut g_new = [0.0; NEV];
        // DOPRI5 makes no dip test (see `scan`): no slopes
        let dg_new = [f64::NAN; NEV];
        let mut reject = false;
        loop {
            let (h, last) = match self.next_step(t, t_end, step_limit) {
                Ok(step) => step,
                Err(stop) => return stop,
            };
            let t0 = *t;
            for i in 0..n {
                yt[i] = y[i] + h * A21 * k1[i];
            }
            ode.rhs(t0 + C2 * h, &yt, &mut k2);
            for i in 0..n {
                yt[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
            }
            ode.rhs(t0 + C3 * h, &yt, &mut k3);
            for i in 0..n {
                yt[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
            }
            ode.rhs(t0 + C4 * h, &yt, &mut k4);
            for i in 0..n {
                yt[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
            }
            ode.rhs(t0 + C5 * h, &yt, &mut k5);
            for i in 0..n {
                yt[i] = y[i]
                    + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
            }
            let t1 = if last { t_end } else { t0 + h };
            ode.rhs(t1, &yt, &mut k6);
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
            }
            ode.rhs(t1, &y1, &mut k7);
            self.stats.rhs += 6;
            for i in 0..n {
                e[i] = h
                    * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            }
            let err = Self::norm(ode, rtol, y, &y1, &e);
            // Step size control: Hairer's PI controller of dopri5 (beta = 0.04).
            let fac11 = err.powf(0.2 - 0.04 * 0.75);
            if err.is_nan() || err > 1.0 {
                // rejected (also when err is NaN: halve)
                self.stats.rejected += 1;
                let fac = if err.is_finite() {
                    (fac11 / 0.9).min(5.0)
                } else {
                    2.0
                };
                self.h = h / fac;
                reject = true;
                continue;
            }
            // Accepted: look for events.
            self.remember(&mut record, h, fac11, last);
            let mut first: Option<(usize, f64, f64)> = None;
            let mut interp: Option<Dense<NY>> = None;
            if nev > 0 {
                ode.events(t1, &y1, &mut g_new);
                self.stats.event_evals += 1;
                let mut make = |_: &mut O| {
                    let mut dense = Dense {
                        t0,
                        h,
                        n,
                        r: [[0.0; NY]; 5],
                    };
                    for k in 0..n {
                        let ydiff = y1[k] - y[k];
                        let bspl = h * k1[k] - ydiff;
                        dense.r[0][k] = y[k];
                        dense.r[1][k] = ydiff;
                        dense.r[2][k] = bspl;
                        dense.r[3][k] = ydiff - h * k7[k] - bspl;
                        dense.r[4][k] = h
                            * (D1 * k1[k]
                                + D3 * k3[k]
                                + D4 * k4[k]
                                + D5 * k5[k]
                                + D6 * k6[k]
                                + D7 * k7[k]);
                    }
                    dense
                };
                first = self.scan(
                    ode,
                    &mut interp,
                    &mut make,
                    0,
                    (t0, t1, h),
                    (&g_old, &g_new),
                    (&dg_old, &dg_new),
                    None,
                    rtol,
                );
            }
            if let (Some((index, _a, b)), Some(dense)) = (first, interp.as_ref()) {
                // Restart just past the crossing; the step size stays as a hint.
                dense.eval(b, y);
                *t = b;
                self.stats.steps += 1;
                return Stop::Event { index };
            }
            self.stats.steps += 1;
            *t = t1;
            *y = y1;
            k1 = k7;
            g_old = g_new;
            dg_old = dg_new;
            let mut fac = fac11 / self.err_old.powf(0.04);
            fac = (fac / 0.9).clamp(0.1, 5.0);
            if self.accepted(
                h / fac,
                h,
                err,
                &mut reject,
                last,
                t,
                t_end,
                y,
                &k1,
                &g_old,
                carry,
            ) {
                return Stop::Reached;
            }
            if ode.pause_after_step() {
                return Self::pause(carry, *t, y, &k1, &g_old);
            }
        }
    }

    /// [`Stop::Paused`] at (t, y) with its f and event values left in `carry`, from which the
    /// next call starts as the loop would have gone on.
    fn pause<const NY: usize, const NEV: usize>(
        carry: &mut Carry<NY, NEV>,
        t: f64,
        y: &[f64; NY],
        k1: &[f64; NY],
        g: &[f64; NEV],
    ) -> Stop {
        *carry = Carry {
            valid: true,
            t,
            y: *y,
            k1: *k1,
            g: *g,
            prev: None,
        };
        Stop::Paused
    }

    /// The earliest crossing of any event function inside the accepted step [t0, t1] of size
    /// `h`: where the sign changes from `g_old` (≥ 0) to `g_new` (< 0), and where the sign is
    /// the same at both ends but the function's values and slopes (`dg_old`, `dg_new`, dg/dt)
    /// say that it dips below zero in between ([`hidden_dip`]); such a dip is confirmed on the
    /// dense output before it counts (at rtol ≤ [`DOP853_BELOW`] only: the looser DOPRI5 runs'
    /// 4th-order dense output does not resolve a stiff model's event functions to their dips,
    /// and a dip it shows can be a touch the mode decision then keeps, over and over). The
    /// interpolant is built once, by `make`, when a crossing
    /// needs it (`extra_rhs`: the right-hand-side evaluations that costs). Returns the index of
    /// the event function and the final bracket (a, b) of its crossing.
    #[allow(clippy::too_many_arguments)]
    fn scan<const NY: usize, const NEV: usize, O: Ode<NY, NEV>, D: Interpolant<NY>>(
        &mut self,
        ode: &mut O,
        interp: &mut Option<D>,
        make: &mut dyn FnMut(&mut O) -> D,
        extra_rhs: u64,
        (t0, t1, h): (f64, f64, f64),
        (g_old, g_new): (&[f64; NEV], &[f64; NEV]),
        (dg_old, dg_new): (&[f64; NEV], &[f64; NEV]),
        unseen: Option<&[bool; NEV]>,
        rtol: f64,
    ) -> Option<(usize, f64, f64)> {
        let mut first: Option<(usize, f64, f64)> = None;
        for i in 0..ode.nev() {
            let (g0, g1) = (g_old[i], g_new[i]);
            if g0 < 0.0 {
                continue;
            }
            let dip = if g1 < 0.0 || rtol > DOP853_BELOW {
                None
            } else {
                // The slopes of a function whose dips the ends may not show (`unseen`) are
                // estimated from its last three values: they show the curvature but not the
                // depth, so a dip they bring within a tenth of the function's values of zero is
                // looked for on the dense output, which decides.
                let floor = if unseen.is_some_and(|e| e[i]) {
                    -0.1 * g0.max(g1)
                } else {
                    rtol * g0.max(g1)
                };
                hidden_dip(g0, g1, h * dg_old[i], h * dg_new[i], floor)
            };
            if g1 >= 0.0 && dip.is_none() {
                continue;
            }
            if interp.is_none() {
                *interp = Some(make(ode));
                self.stats.rhs += extra_rhs;
            }
            let Some(d) = interp.as_ref() else {
                continue;
            };
            let end = match dip {
                None => Some((t1, g1)),
                Some(s) => self.dip(ode, d, i, (t0, t1), t0 + s * h, rtol * g0.max(g1)),
            };
            if let Some((te, ge)) = end {
                let (a, b) = self.locate(ode, d, i, t0, te, g0, ge);
                if first.is_none_or(|(_, _, fb)| b < fb) {
                    first = Some((i, a, b));
                }
            }
        }
        first
    }

    /// A point of [t0, t1] where event function `i` is below −`floor` on the dense output,
    /// looked for from the suspected minimum `tm` of its Hermite interpolant: `tm` itself, then a
    /// golden-section search for the minimum (at most [`DIP_SEARCH`] evaluations). None if the
    /// dip does not reach below it.
    fn dip<const NY: usize, const NEV: usize, O: Ode<NY, NEV>, D: Interpolant<NY>>(
        &mut self,
        ode: &mut O,
        dense: &D,
        i: usize,
        (t0, t1): (f64, f64),
        tm: f64,
        floor: f64,
    ) -> Option<(f64, f64)> {
        let mut yt = [0.0; NY];
        let mut g = [0.0; NEV];
        let mut at = |c: f64, stats: &mut Stats| {
            dense.eval(c, &mut yt);
            ode.events(c, &yt, &mut g);
            stats.event_evals += 1;
            g[i]
        };
        let gm = at(tm, &mut self.stats);
        if gm < -floor {
            return Some((tm, gm));
        }
        // golden section on [t0, t1], which holds the minimum if the interpolant was right
        const R: f64 = 0.618_033_988_749_894_9;
        let (mut a, mut b) = (t0, t1);
        let (mut c, mut d) = (b - R * (b - a), a + R * (b - a));
        let (mut gc, mut gd) = (at(c, &mut self.stats), at(d, &mut self.stats));
        for _ in 0..DIP_SEARCH {
            if gc < -floor {
                return Some((c, gc));
            }
            if gd < -floor {
                return Some((d, gd));
            }
            if gc < gd {
                b = d;
                d = c;
                gd = gc;
                c = b - R * (b - a);
                gc = at(c, &mut self.stats);
            } else {
                a = c;
                c = d;
                gc = gd;
                d = a + R * (b - a);
                gd = at(d, &mut self.stats);
            }
        }
        None
    }

    /// Illinois on event function `i` along the interpolant, between t0 (g ≥ 0) and t1 (g < 0).
    /// Returns the final bracket (a, b) with g(a) ≥ 0 > g(b) and b − a ≤ `event_tolerance`.
    #[allow(clippy::too_many_arguments)]
    fn locate<const NY: usize, const NEV: usize, O: Ode<NY, NEV>, D: Interpolant<NY>>(
        &mut self,
        ode: &mut O,
        dense: &D,
        i: usize,
        t0: f64,
        t1: f64,
        g0: f64,
        g1: f64,
    ) -> (f64, f64) {
        let mut yt = [0.0; NY];
        let mut g = [0.0; NEV];
        let stats = &mut self.stats;
        let f = |c: f64| {
            dense.eval(c, &mut yt);
            ode.events(c, &yt, &mut g);
            stats.event_evals += 1;
            g[i]
        };
        illinois(f, (t0, g0), (t1, g1), event_tolerance(t1), 200)
    }
}

/// The Illinois variant of regula falsi (Dowell & Jarratt 1971) on `f` over the bracket
/// `a = (x, f(x))` with f ≥ 0 and `b` with f < 0 (f(b) = 0 is tolerated: the bracket then closes
/// on b). Superlinear like the secant method, but it never loses the bracket; the end that is
/// kept twice in a row has its value halved. Returns the final bracket (a, b) with f(a) ≥ 0,
/// f(b) < 0 (or b the starting b), and b − a ≤ `tol` unless `max_iter` ran out. Both the event
/// location on the dense output and the kernel's stick-force search use it.
pub fn illinois(
    mut f: impl FnMut(f64) -> f64,
    a: (f64, f64),
    b: (f64, f64),
    tol: f64,
    max_iter: usize,
) -> (f64, f64) {
    let ((mut a, mut fa), (mut b, mut fb)) = (a, b);
    let mut side = 0i8;
    for _ in 0..max_iter {
        if b - a <= tol {
            break;
        }
        let mut c = if fa - fb != 0.0 {
            b - fb * (b - a) / (fb - fa)
        } else {
            0.5 * (a + b)
        };
        // Keep c inside the bracket, at least tol/2 from either end: when the estimate falls on
        // an end (f = 0 there exactly, or converged onto it), the probe then lands just on the
        // other side of the root and closes the bracket at once. (A breakaway function at rest
        // is affine in t: the first secant hits its root exactly, f = 0 makes it the left end,
        // and without the nudge every later secant would return that end, closing the bracket
        // by bisection.)
        let half = 0.5 * tol;
        if c.is_nan() {
            c = 0.5 * (a + b);
        } else if c - a < half {
            c = a + half;
        } else if b - c < half {
            c = b - half;
        }
        let fc = f(c);
        if fc < 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    (a, b)
}
