//! The mode decision at an accepted state (docs/physics.md §7), in its steps: the contact
//! sub-mode (§7.2) and the end stops' (§11.5), the groups at zero velocity (§7.3), the
//! enumeration of the candidates (§7.6), the consistency of each (§7.4), the flank choice and
//! the ties (§7.6, §7.7), the error when no candidate is consistent (§7.11), and the projection
//! of the velocities (§7.10). [`Kernel::decide`] adds the first decision from rest of a compliant contact (§7.9).

use crate::data::{PreloadedHalf, ND, NG, NQ};
use crate::{sgn, EventKind, Excitation, Kernel, KernelError, Mode, System, NY};

impl Kernel {
    /// Decides the mode at an accepted state: at the start, or after `fired` crossed zero.
    /// Velocities of stuck groups are projected to exactly zero in `y`. `reading` says how the
    /// state was reached (§7.3).
    pub fn decide(
        &self,
        t: f64,
        y: &mut [f64; NY],
        prev: Option<&Mode>,
        fired: Option<EventKind>,
        exc: &Excitation,
        reading: &Reading,
    ) -> Result<Mode, KernelError> {
        let first = self.decide_with(t, y, prev, fired, exc, reading, None)?;
        if prev.is_none() {
            if let Some(contact) = self.unloaded_start(t, y, &first, exc) {
                return self.decide_with(t, y, prev, fired, exc, reading, Some(contact));
            }
        }
        Ok(first)
    }

    /// The first decision from rest of a compliant contact (§7.9): a contact without play that
    /// starts exactly unloaded (δ = δ̇ = 0, as from rest at t = 0) has no flank yet. This is the
    /// one the deflection moves to, sgn δ̈ in the `first` decision, as (side, flank); `None` when
    /// the contact is loaded, has play, is rigid, or δ̈ = 0.
    fn unloaded_start(
        &self,
        t: f64,
        y: &[f64; NY],
        first: &Mode,
        exc: &Excitation,
    ) -> Option<(i8, i8)> {
        if self.is_rigid() {
            return None;
        }
        let md = &self.md;
        let d = md.d;
        let mut q = [0.0; NQ];
        let mut qd = [0.0; NQ];
        md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
        let (delta, ddelta) = md.deflection(&q, &qd);
        if delta == 0.0 && ddelta == 0.0 && md.law.half_gap() == 0.0 {
            let s = self.solve(t, y, first, exc);
            let mut qdd = [0.0; NQ];
            let mut zero = [0.0; NQ];
            md.expand(&s.pdd, &[0.0; ND], &mut qdd, &mut zero);
            let (dd, _) = md.deflection(&qdd, &zero);
            if dd != 0.0 {
                let sign = if dd > 0.0 { 1 } else { -1 };
                let side = if md.law.has_sides() { sign } else { 0 };
                return Some((side, sign));
            }
        }
        None
    }

    /// One decision; `contact` overrides the contact sub-mode (side, flank).
    ///
    /// A state a master reported (Model Exchange) may lie a step past several switches. It is
    /// read as it is first (a slipping group whose velocity has passed zero slips the way it
    /// moves now); where nothing is consistent so, such a group is read as one at zero (it
    /// overshot its slip stop, and the consistency of §7.4 is that of a group at rest); and
    /// where nothing is consistent then, the decision is taken again where the groups at zero
    /// are at rest exactly (their velocities projected as at a stick, §7.10, its energy
    /// booked), the state a located crossing would have given.
    #[allow(clippy::too_many_arguments)]
    fn decide_with(
        &self,
        t: f64,
        y: &mut [f64; NY],
        prev: Option<&Mode>,
        fired: Option<EventKind>,
        exc: &Excitation,
        reading: &Reading,
        contact: Option<(i8, i8)>,
    ) -> Result<Mode, KernelError> {
        let choose = |y: &[f64; NY], reading: &Reading, overshoot: bool| {
            self.choose_at(t, y, prev, fired, exc, reading, overshoot, contact)
        };
        let (mode, at_zero) = match choose(y, reading, false) {
            Ok(decided) => decided,
            Err((e, _)) if reading.located => return Err(e),
            Err((e, _)) => match choose(y, reading, true) {
                Ok(decided) => decided,
                Err((_, at_zero)) => {
                    let mut held = prev.copied().unwrap_or(Mode {
                        slip: [1; NG],
                        flank: 0,
                        side: 0,
                        implied: 0,
                        stop: 0,
                    });
                    for g in 0..self.md.ng {
                        if at_zero[g] {
                            held.slip[g] = 0;
                        }
                    }
                    held.implied = 0;
                    let mut at_rest = *y;
                    self.project_velocities(&mut at_rest, &held, &at_zero);
                    let decided = match choose(&at_rest, reading, false) {
                        Ok(decided) => decided,
                        // Compliant threads have a consistent mode at every state the drive
                        // can reach (§7.11); a master's state where none is found has lost
                        // its digits (an unstable integration at 1e30 rad/s): the groups at
                        // zero stay at rest and the others slip the way they move, and the
                        // indicators of that mode take it on from there.
                        Err((KernelError::NoMode { .. }, _)) => {
                            Decision::new(self, t, &at_rest, prev, fired, exc, reading, false)
                                .at_rest(contact)
                        }
                        Err(_) => return Err(e),
                    };
                    *y = at_rest;
                    decided
                }
            },
        };
        self.project_velocities(y, &mode, &at_zero);
        Ok(mode)
    }

    /// The choice of [`Kernel::decide_with`] at `y`, without the projection: the mode and the
    /// groups that were at zero, or the error with those groups. `overshoot`: a slipping group
    /// whose velocity has passed zero against its slip is at zero (see `decide_with`).
    #[allow(clippy::too_many_arguments)]
    fn choose_at(
        &self,
        t: f64,
        y: &[f64; NY],
        prev: Option<&Mode>,
        fired: Option<EventKind>,
        exc: &Excitation,
        reading: &Reading,
        overshoot: bool,
        contact: Option<(i8, i8)>,
    ) -> Result<(Mode, [bool; NG]), (KernelError, [bool; NG])> {
        let mut dec = Decision::new(self, t, y, prev, fired, exc, reading, overshoot);
        let (side, flank) = contact.unwrap_or_else(|| dec.contact());
        // A breakaway function that crossed zero under a contact or end-stop sub-mode that the
        // state no longer has says nothing: it was the stick's test with the other flank's
        // friction direction (a master's step that went over a flank change and a breakaway
        // at once). The group then has the full choice again.
        if let (Some(p), false) = (prev, reading.located) {
            let contact_changed = !self.is_rigid() && (p.side, p.flank) != (side, flank);
            if contact_changed || p.stop != dec.stop {
                dec.forced = None;
            }
        }
        let decided = match dec.choose(side, flank) {
            // A crossing reported by a master (Model Exchange) may lie a step past several
            // switches: the breakaway it names was the test of the previous mode, whose other
            // groups may have changed since. Where no consistent mode slips that way, the group
            // has its full choice.
            Err(_) if !reading.located && dec.forced.is_some() => {
                dec.forced = None;
                dec.choose(side, flank)
            }
            decided => decided,
        };
        decided
            .map(|m| (m, dec.at_zero))
            .map_err(|e| (e, dec.at_zero))
    }

    /// The projection of §7.10: the velocities of the groups that stick, or slip from rest
    /// against the sign of their residual velocity, are set to exactly zero (they are zero to
    /// the root finder's accuracy already, or a Model Exchange master's step overshot the
    /// stop), and all of them when the stuck groups hold every degree of freedom. The
    /// projection is orthogonal in the metric of the kinetic energy ½ ṗᵀ M̂ ṗ: the velocity
    /// change is the inelastic impulse of the held groups, which never raises the kinetic
    /// energy; the energy it removes is booked in E_dissipated (§8), so that W_input =
    /// ΔE_stored + E_dissipated holds through every decision. A slipping group that the
    /// impulse would push back through zero (one that has just broken away, whose velocity is
    /// still of the size of the residuals) is held at zero too, and the projection is taken
    /// again from the original velocities: it slips on from rest, as its mode says.
    fn project_velocities(&self, y: &mut [f64; NY], mode: &Mode, at_zero: &[bool; NG]) {
        let md = &self.md;
        let d = md.d;
        let mut pd0 = [0.0; ND];
        pd0[..d].copy_from_slice(&y[d..2 * d]);
        let before = self.kinetic_energy(&pd0[..d]);
        // Stuck groups that hold every degree of freedom: the drive is at rest, exactly.
        if self.stuck_rank(mode).0 == d {
            y[d..2 * d].fill(0.0);
            y[2 * d] += before;
            return;
        }
        // the held groups, as the stuck groups of a mode (for their rank)
        let mut held = Mode {
            slip: [1; NG],
            ..*mode
        };
        let mut any = false;
        for g in 0..md.ng {
            let u = md.group_velocity(g, &pd0[..d]);
            let stuck = mode.slip[g] == 0 && mode.implied & (1 << g) == 0;
            if stuck || (at_zero[g] && sgn(mode.slip[g]) * u < 0.0) {
                held.slip[g] = 0;
                any |= u != 0.0;
            }
        }
        if !any {
            return;
        }
        let mut pd = pd0;
        for _ in 0..md.ng {
            if !self.impulse(&held, &pd0, &mut pd) {
                return; // dependent constraints: leave the velocities (nothing to remove)
            }
            // slipping groups the impulse pushed through zero are held at zero too
            let (rank, _) = self.stuck_rank(&held);
            let mut grew = false;
            for g in 0..md.ng {
                if held.slip[g] == 0 || mode.slip[g] == 0 {
                    continue;
                }
                if sgn(mode.slip[g]) * md.group_velocity(g, &pd[..d]) < 0.0 {
                    let mut with_g = held;
                    with_g.slip[g] = 0;
                    if self.stuck_rank(&with_g).0 > rank {
                        held = with_g;
                        grew = true;
                    }
                }
            }
            if !grew {
                break;
            }
        }
        y[d..2 * d].copy_from_slice(&pd[..d]);
        y[2 * d] += before - self.kinetic_energy(&pd[..d]);
    }

    /// The velocities `pd0` after the inelastic impulse of the groups stuck in `held`, into `pd`:
    /// ṗ' = ṗ − M̂⁻¹ Gᵀ λ with (G M̂⁻¹ Gᵀ) λ = G ṗ, G the rows ĝ_G of those groups, so that
    /// G ṗ' = 0 and ṗ' is the point of that subspace nearest to ṗ in the kinetic-energy metric.
    /// False (and `pd` unchanged) when the rows are dependent.
    fn impulse(&self, held: &Mode, pd0: &[f64; ND], pd: &mut [f64; ND]) -> bool {
        let md = &self.md;
        let d = md.d;
        let mut rows = [[0.0; ND]; NG];
        let mut nr = 0;
        for g in 0..md.ng {
            if held.slip[g] == 0 {
                rows[nr] = md.group_dir[g];
                nr += 1;
            }
        }
        // M̂⁻¹ ĝ of each row
        let mut minv_rows = [[0.0; ND]; NG];
        for a in 0..nr {
            for k in 0..d {
                minv_rows[a][k] = (0..d).map(|j| md.mhat_inv[k][j] * rows[a][j]).sum();
            }
        }
        let mut sys = System::new(nr);
        for a in 0..nr {
            for b in 0..nr {
                sys.a[a][b] = (0..d).map(|k| rows[a][k] * minv_rows[b][k]).sum();
            }
            sys.b[a] = (0..d).map(|k| rows[a][k] * pd0[k]).sum();
        }
        if sys.solve() == 0.0 {
            return false;
        }
        for k in 0..d {
            let corr: f64 = (0..nr).map(|a| minv_rows[a][k] * sys.b[a]).sum();
            pd[k] = pd0[k] - corr;
        }
        true
    }

    /// ½ ṗᵀ M̂ ṗ, the kinetic energy of the reduced velocities ṗ.
    fn kinetic_energy(&self, pd: &[f64]) -> f64 {
        let md = &self.md;
        let mut q = [0.0; NQ];
        let mut qd = [0.0; NQ];
        md.expand(&[0.0; ND][..md.d], pd, &mut q, &mut qd);
        0.5 * (0..md.n).map(|i| md.mass[i] * qd[i] * qd[i]).sum::<f64>()
    }
}

/// How a decision reads the state it is given (§7.3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// The velocity resolution of each friction group: a group stuck in the previous mode whose
    /// velocity is within ±`rest` is at rest (its velocity is the round-off of the stick's
    /// constraint, or a master's drift); beyond it the group moves, and slips that way.
    pub rest: [f64; NG],
    /// The event that fired was located to the event tolerance by the kernel's own integrator
    /// (Co-Simulation): the state is just past that one crossing, and a group whose breakaway
    /// fired must slip in its direction. Otherwise (Model Exchange) the state is the master's
    /// and may lie past several crossings at once.
    pub located: bool,
    /// 0, or [`Reading::SLIDING`] where the same group's slip has stopped again and again at
    /// one instant: its net force hovers at its capacity (a slip from rest would accelerate
    /// at a few 1e-12 of the breakaway functions' spread, and the forces that stiff threads
    /// vary reverse it within the event tolerance). The stick test then holds to that
    /// fraction of the spread: Filippov's sliding solution, the group at rest. At 0 the
    /// threshold is exact to round-off.
    pub sliding: f64,
}

impl Reading {
    /// A decision with no previous mode (the start): nothing to resolve.
    pub const START: Reading = Reading {
        rest: [0.0; NG],
        located: true,
        sliding: 0.0,
    };

    /// The equality of the stick test at a sliding instant, relative to the spread of the
    /// breakaway functions (see [`Reading::sliding`]).
    pub const SLIDING: f64 = 1e-9;
}

/// One decision at an accepted state: what it starts from and which groups have a choice.
struct Decision<'a> {
    kernel: &'a Kernel,
    t: f64,
    y: &'a [f64; NY],
    exc: &'a Excitation,
    /// The mode before the event (none at the start)
    prev: Option<&'a Mode>,
    /// The event that led here (none at the start)
    fired: Option<EventKind>,
    /// Group g is at zero velocity and so has a choice (stick, forward, backward)
    at_zero: [bool; NG],
    /// The slip sign of each group that has no choice (0 for the others)
    fixed: [i8; NG],
    /// The group whose Breakaway fired and its direction: it must slip so
    forced: Option<(usize, i8)>,
    /// ε_N of §7.4: below it, |N| counts as zero
    tiny_n: f64,
    /// The stick test's equality, relative to the spread of the breakaway functions
    /// (`Reading::sliding`)
    sliding: f64,
    /// The end stops' state of every candidate (§11.5)
    stop: i8,
}

impl<'a> Decision<'a> {
    /// The groups at zero velocity (§7.3): those that were stuck (and whose velocity is still
    /// within ±`rest` of the reading), whose SlipStop just fired, or whose velocity is exactly
    /// zero, closed under the span of their directions; and, with `overshoot`, those whose
    /// velocity has passed zero against their slip (a master's step over a slip stop beside
    /// the crossing it reports).
    #[allow(clippy::too_many_arguments)]
    fn new(
        kernel: &'a Kernel,
        t: f64,
        y: &'a [f64; NY],
        prev: Option<&'a Mode>,
        fired: Option<EventKind>,
        exc: &'a Excitation,
        reading: &Reading,
        overshoot: bool,
    ) -> Decision<'a> {
        let rest = &reading.rest;
        let md = &kernel.md;
        let d = md.d;
        let mut at_zero = [false; NG];
        let mut fixed = [0i8; NG];
        for g in 0..md.ng {
            let u = md.group_velocity(g, &y[d..2 * d]);
            let was_stuck = prev.is_some_and(|p| p.slip[g] == 0) && u.abs() <= rest[g];
            let stopped = matches!(fired, Some(EventKind::SlipStop(h)) if h == g)
                || (overshoot && prev.is_some_and(|p| sgn(p.slip[g]) * u < 0.0));
            if was_stuck || stopped || u == 0.0 {
                at_zero[g] = true;
            } else {
                fixed[g] = if u > 0.0 { 1 } else { -1 };
            }
        }
        // A group whose slip velocity is a combination of those at zero is at zero too (but
        // for round-off): with the threads stuck, the screw-support and nut-bearing velocities
        // of a compliant model are tied, and stop together. Deciding one of them on the sign
        // of its round-off residue would give kinematically inconsistent modes.
        loop {
            let mut zero_set = Mode {
                slip: [1; NG],
                flank: 0,
                side: 0,
                implied: 0,
                stop: 0,
            };
            for g in 0..md.ng {
                if at_zero[g] {
                    zero_set.slip[g] = 0;
                }
            }
            let (rank, _) = kernel.stuck_rank(&zero_set);
            let mut grew = false;
            for g in 0..md.ng {
                // (a master's state can have a group at zero only by its slip's sign while
                // another moves clearly: that one is not tied to zero)
                let moving = !reading.located && md.group_velocity(g, &y[d..2 * d]).abs() > rest[g];
                if !at_zero[g] && rank > 0 && !moving {
                    let mut with_g = zero_set;
                    with_g.slip[g] = 0;
                    if kernel.stuck_rank(&with_g).0 == rank {
                        at_zero[g] = true;
                        fixed[g] = 0;
                        grew = true;
                    }
                }
            }
            if !grew {
                break;
            }
        }
        // A stuck group whose own breakaway fired must not stay stuck (the crossing has
        // happened; staying would be a Zeno loop on round-off).
        let forced = match fired {
            Some(EventKind::Breakaway(g, dir)) => Some((g, dir)),
            _ => None,
        };
        // The end stops' sub-mode (§11.5) comes from the geometry and the event alone, before
        // any friction candidate: every candidate sees the stop's force.
        let (stop, f_stop) = md.stops.as_ref().map_or((0, 0.0), |stops| {
            let (x, xd) = md.axial(&y[..d], &y[d..2 * d]);
            let stop = stops.sub_mode(x, xd, prev, fired);
            (stop, stops.force(stop, x, xd).0)
        });
        let tiny_n = 1e-9 * (1.0 + exc.load(t).abs() + md.preload_force() + f_stop.abs());
        Decision {
            kernel,
            t,
            y,
            exc,
            prev,
            fired,
            at_zero,
            fixed,
            forced,
            tiny_n,
            sliding: reading.sliding,
            stop,
        }
    }

    /// The mode with the groups at zero stuck and the others slipping the way they move, the
    /// contact sub-mode of `contact` or of the geometry, with the groups at zero: the last resort
    /// of a compliant model's decision at a master's state (see `Kernel::decide_with`).
    fn at_rest(&self, contact: Option<(i8, i8)>) -> (Mode, [bool; NG]) {
        let k = self.kernel;
        let (side, flank) = contact.unwrap_or_else(|| self.contact());
        let mut m = Mode {
            slip: self.fixed,
            flank,
            side,
            implied: 0,
            stop: self.stop,
        };
        let (rank, nstuck) = k.stuck_rank(&m);
        if rank < nstuck {
            m.implied = 1 << k.md.group_of[k.md.thread];
        }
        (m, self.at_zero)
    }

    /// The contact sub-mode (side, flank) of the compliant laws (§7.2): it follows from the
    /// geometry and the event.
    fn contact(&self) -> (i8, i8) {
        let md = &self.kernel.md;
        let d = md.d;
        let mut q = [0.0; NQ];
        let mut qd = [0.0; NQ];
        md.expand(&self.y[..d], &self.y[d..2 * d], &mut q, &mut qd);
        let (delta, ddelta) = md.deflection(&q, &qd);
        md.law.sub_mode(delta, ddelta, self.prev, self.fired)
    }

    /// The flanks a candidate is tried with, and how many (§7.7): with a rigid pair both, but
    /// only +1 with the antibacklash half, and only the new one after a Flank event (N changed
    /// sign: the old flank is no longer a candidate, and if the new one is inconsistent too,
    /// there is no consistent N: Painlevé); a compliant contact has the `flank` of its
    /// sub-mode.
    fn flanks(&self, flank: i8) -> ([i8; 2], usize) {
        let md = &self.kernel.md;
        if !self.kernel.is_rigid() {
            return ([flank, flank], 1);
        }
        if md.preload.is_some() {
            ([PreloadedHalf::FLANK; 2], 1)
        } else if matches!(self.fired, Some(EventKind::Flank)) && self.prev.is_some() {
            let new_flank = -self.prev.map_or(1, |p| p.flank);
            ([new_flank, new_flank], 1)
        } else {
            ([1, -1], 2)
        }
    }

    /// The flank of the thread load at rest in candidate `cand` (the sign of N with the thread
    /// group's friction off, +1 at N = 0), or `preferred` with the antibacklash half (whose
    /// main flank is fixed) or where the flanks are given (after a Flank event).
    fn rest_flank(&self, cand: &Mode, preferred: i8) -> i8 {
        let k = self.kernel;
        let md = &k.md;
        if md.preload.is_some() || matches!(self.fired, Some(EventKind::Flank)) {
            return preferred;
        }
        let gt = md.group_of[md.thread];
        let n0 = k
            .solve_with(self.t, self.y, cand, self.exc, Some((gt, 0.0)))
            .normal;
        if n0 < 0.0 {
            -1
        } else {
            1
        }
    }

    /// The candidate of enumeration number `code` (§7.6): digit g in base 3 is the choice
    /// (0, +1, −1) of group g. `None` where the code gives a group without a choice anything
    /// but 0 (each such group is enumerated once, with its fixed sign), or the group whose
    /// breakaway fired anything but its direction.
    fn candidate(&self, code: usize, flank: i8, side: i8) -> Option<Mode> {
        let choices: &[i8] = &[0, 1, -1];
        let mut m = Mode {
            slip: [0; NG],
            flank,
            side,
            implied: 0,
            stop: self.stop,
        };
        let mut c = code;
        let mut ok = true;
        for g in 0..self.kernel.md.ng {
            let ch = choices[c % 3];
            c /= 3;
            if self.at_zero[g] {
                m.slip[g] = ch;
            } else if ch != 0 {
                ok = false; // enumerate a fixed group only once
            } else {
                m.slip[g] = self.fixed[g];
            }
            if let Some((fg, fd)) = self.forced {
                if g == fg && m.slip[g] != fd {
                    ok = false;
                }
            }
        }
        ok.then_some(m)
    }

    /// The decided mode (§7.6): the candidates by number of stuck groups, most first, each with
    /// its flanks; the first level with a consistent candidate decides.
    fn choose(&self, side: i8, flank: i8) -> Result<Mode, KernelError> {
        let k = self.kernel;
        let md = &k.md;
        let rigid = k.is_rigid();
        let gt = md.group_of[md.thread];
        let ng = md.ng;
        let (flanks, nflanks) = self.flanks(flank);
        let mut ranking = Ranking {
            best: None,
            tie: None,
        };
        let total = 3usize.pow(ng as u32);
        // The mode with the most stuck groups wins and ties are only among equals, so once a
        // level has a consistent mode the levels below cannot change the outcome and are not
        // tried (at a slip stop of the basic model, four slip candidates of five).
        for level in (0..=ng).rev() {
            if ranking.best.is_some() {
                break;
            }
            for code in 0..total {
                let Some(mut m) = self.candidate(code, flank, side) else {
                    continue;
                };
                let nstuck = m.slip[..ng].iter().filter(|&&s| s == 0).count();
                if nstuck != level {
                    continue;
                }
                // Stuck threads of a rigid pair: the stick N is not decided by the flank (§5.7).
                // The mode holds the flank that carries the load at rest (N with the threads'
                // friction off), which the breakaway trials try first (§5.5): with a heavy
                // carriage both flanks can give a consistent slip from rest, and the one the
                // drive is held on is the one it would leave.
                let once = rigid && m.slip[gt] == 0;
                let at_rest = if once {
                    self.rest_flank(&m, flanks[0])
                } else {
                    0
                };
                for &fl in flanks[..nflanks]
                    .iter()
                    .take(if once { 1 } else { nflanks })
                {
                    m.flank = if once { at_rest } else { fl };
                    let mut mm = m;
                    let Some(nabs) = self.consistent(&mut mm) else {
                        continue;
                    };
                    ranking.offer(self, nstuck, mm, nabs)?;
                }
            }
        }
        let Some((_, mode, _)) = ranking.best else {
            return Err(self.no_consistent_mode());
        };
        if let Some(other) = ranking.tie {
            self.ambiguity(&mode, &other)?;
        }
        Ok(mode)
    }

    /// Consistency of a candidate mode at the accepted state (§7.4). Sets the candidate's
    /// `implied` groups (an indeterminate stick, §7.8). Returns None when inconsistent, else |N|
    /// (for the flank tie-break).
    fn consistent(&self, mode: &mut Mode) -> Option<f64> {
        let (k, t, y, exc) = (self.kernel, self.t, self.y, self.exc);
        let md = &k.md;
        let d = md.d;
        let rigid = k.is_rigid();
        let gt = md.group_of[md.thread];
        let (rank, nstuck) = k.stuck_rank(mode);
        mode.implied = 0;
        if rank < nstuck {
            // statically indeterminate stick: only the fully constrained pattern is supported
            if rigid || rank != d || nstuck != md.ng {
                return None;
            }
            mode.implied = 1 << gt;
            let (margin, _) = k.indeterminate_margin(t, y, mode, exc);
            return if margin >= 0.0 { Some(0.0) } else { None };
        }
        let s = k.solve(t, y, mode, exc);
        if s.det == 0.0 {
            return None;
        }
        let tiny_n = self.tiny_n;
        if rigid {
            if md.preload.is_some() && mode.flank < 0 {
                return None;
            }
            if mode.slip[gt] != 0 {
                if sgn(mode.flank) * s.normal < -tiny_n {
                    return None;
                }
                if s.det / k.det0(t, y, mode, exc) <= 0.0 {
                    return None;
                }
            }
        }
        for g in 0..md.ng {
            if mode.slip[g] != 0 && nstuck > 0 {
                // A group whose motion the stuck groups already block cannot slip: its velocity
                // is held at zero with theirs (the projection below would zero it), and its
                // acceleration is zero but for round-off, whose sign means nothing. Such a stick
                // is the statically indeterminate candidate, with g implied.
                let mut with_g = *mode;
                with_g.slip[g] = 0;
                if k.stuck_rank(&with_g).0 == rank {
                    return None;
                }
            }
            if mode.slip[g] != 0 && self.at_zero[g] {
                let ud = sgn(mode.slip[g]) * md.group_velocity(g, &s.pdd);
                // The group whose breakaway was just located has u̇ = 0 to round-off there;
                // accept it down to round-off of the accelerations (the spread between the two
                // breakaway trials is their scale). So do the groups that leave a statically
                // indeterminate stick at its located end (§7.8): an ulp past the margin's zero
                // their slip from rest still starts with u̇ = 0 to round-off. Everywhere else
                // the sign must be strict.
                let located = self.forced == Some((g, mode.slip[g]))
                    || matches!(self.fired, Some(EventKind::Indeterminate));
                let slack = if located {
                    let (um, _) = k.trial(t, y, mode, g, -mode.slip[g], exc);
                    1e-9 * (ud.abs() + um.abs())
                } else {
                    0.0
                };
                if ud <= -slack || (slack == 0.0 && ud == 0.0) {
                    return None;
                }
            }
            if mode.slip[g] == 0 {
                // The stick holds at equality (§7.5); at a sliding instant (`Reading::sliding`)
                // equality is to a fraction of the breakaway functions' spread.
                let up = k.breakaway(t, y, mode, g, 1, exc);
                let um = k.breakaway(t, y, mode, g, -1, exc);
                let equal = self.sliding * (up.abs() + um.abs());
                if up > equal || um < -equal {
                    return None;
                }
            }
        }
        let nabs = if rigid && mode.slip[gt] == 0 {
            if md.preload.is_some() {
                // the main half must stay pressed while stuck: the admissible stuck N
                let n = k.stick_normal(t, y, mode, exc).0;
                if n <= 0.0 {
                    return None; // lift-off while stuck
                }
                n
            } else {
                // Stuck threads without preload: the flank of the mode is informative only (the
                // stuck N is reported by the outputs; leaving the stick tries both flanks), so
                // the κ search of `stick_normal` (a dozen solves, at every stick event) is not
                // needed here. N of this solve stands in for the tie-break.
                s.normal.abs()
            }
        } else {
            s.normal.abs()
        };
        Some(nabs)
    }

    /// The error when no candidate is consistent (§7.6, §7.11): lift-off with the antibacklash
    /// half, Painlevé for a rigid pair (reporting the flank whose effective inertia is the
    /// smaller), otherwise no consistent mode.
    fn no_consistent_mode(&self) -> KernelError {
        let (k, t, y, exc) = (self.kernel, self.t, self.y, self.exc);
        let md = &k.md;
        let gt = md.group_of[md.thread];
        if !k.is_rigid() {
            return KernelError::NoMode { t };
        }
        // a consistent slip assignment fails only through N: report what fails
        let mut m = Mode {
            slip: self.fixed,
            flank: 1,
            side: 0,
            implied: 0,
            stop: self.stop,
        };
        for g in 0..md.ng {
            if self.at_zero[g] {
                m.slip[g] = if let Some((fg, fd)) = self.forced {
                    if fg == g {
                        fd
                    } else {
                        0
                    }
                } else {
                    0
                };
            }
        }
        if m.slip[gt] == 0 {
            m.slip[gt] = self
                .prev
                .map_or(1, |p| if p.slip[gt] != 0 { p.slip[gt] } else { 1 });
        }
        if let Some(half) = &md.preload {
            // The main half would need N1 < 0 (it lifts off), unless it is pressed and the
            // slip on its flank has a non-positive effective inertia: a heavy carriage
            // (§5.4), the instability, not a lift-off.
            let mut main = m;
            main.flank = PreloadedHalf::FLANK;
            let mut held = m;
            held.slip[gt] = 0;
            let pressed = k.stick_normal(t, y, &held, exc).0 > 0.0;
            if !pressed || k.effective_inertia(t, y, &main, exc) > 0.0 {
                return half.lift_off(t, exc.load(t));
            }
            return k.painleve(t, y, &main, exc, "no consistent value");
        }
        // report the flank whose effective inertia is not positive
        let mut mm = m;
        mm.flank = -1;
        if k.effective_inertia(t, y, &mm, exc) < k.effective_inertia(t, y, &m, exc) {
            m = mm;
        }
        k.painleve(t, y, &m, exc, "no consistent value")
    }

    /// The tie of §7.6 between the decided `mode` and `other`, consistent at the same level: an
    /// error if they differ only in the direction of a single group.
    fn ambiguity(&self, mode: &Mode, other: &Mode) -> Result<(), KernelError> {
        for g in 0..self.kernel.md.ng {
            let mut a = *mode;
            a.slip[g] = other.slip[g];
            if a == *other && mode.slip[g] == -other.slip[g] && mode.slip[g] != 0 {
                return Err(KernelError::Ambiguous {
                    t: self.t,
                    group: g,
                });
            }
        }
        Ok(())
    }
}

/// The consistent candidates of a decision so far.
struct Ranking {
    /// The best: its number of stuck groups, the mode and its |N|
    best: Option<(usize, Mode, f64)>,
    /// The first other consistent candidate at the same level that is not a flank variant of
    /// the best
    tie: Option<Mode>,
}

impl Ranking {
    /// Ranks a consistent candidate with `nstuck` stuck groups and |N| = `nabs` (§7.6). Two
    /// candidates that differ only in the flank (§7.7) are the Painlevé case with two
    /// consistent values when both carry load; without load the previous flank is kept (the
    /// new one after a Flank event).
    fn offer(
        &mut self,
        dec: &Decision,
        nstuck: usize,
        mm: Mode,
        nabs: f64,
    ) -> Result<(), KernelError> {
        match &self.best {
            None => self.best = Some((nstuck, mm, nabs)),
            Some((bs, bm, bn)) => {
                if nstuck > *bs {
                    self.best = Some((nstuck, mm, nabs));
                    self.tie = None;
                } else if nstuck == *bs {
                    let tiny_n = dec.tiny_n;
                    if bm.slip == mm.slip && bm.flank != mm.flank {
                        // two consistent N: Painlevé, unless both are zero (no load)
                        if nabs > tiny_n && *bn > tiny_n {
                            return Err(dec.kernel.painleve(
                                dec.t,
                                dec.y,
                                &mm,
                                dec.exc,
                                "two consistent values",
                            ));
                        }
                        // N ≈ 0 on both flanks: keep the flank, unless its change is the
                        // event that brought us here (then the crossing has happened)
                        let keep = match (dec.prev, dec.fired) {
                            (Some(p), Some(EventKind::Flank)) => -p.flank,
                            (Some(p), _) => p.flank,
                            (None, _) => 1,
                        };
                        if mm.flank == keep {
                            self.best = Some((nstuck, mm, nabs));
                        }
                    } else if self.tie.is_none() {
                        self.tie = Some(mm);
                    }
                }
            }
        }
        Ok(())
    }
}
