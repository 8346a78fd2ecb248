//! The event functions of a mode (docs/physics.md §6.2, §11.5): their values at a state, each > 0
//! inside the mode's domain, and their rates where they have a closed form.

use crate::data::NQ;
use crate::{sgn, trial_slot, EventKind, Excitation, Kernel, Mode, ModeInfo, SlipContact, NEV, NY};

impl Kernel {
    /// The event functions of `mode` (§6.2), in the order of their values in
    /// [`Kernel::events`]: the indeterminate stick's, then per friction group its SlipStop or its
    /// two Breakaways, then those of the contact law.
    pub(crate) fn mode_events(&self, mode: &Mode) -> ([EventKind; NEV], usize) {
        let mut ev = [EventKind::Flank; NEV];
        let mut k = 0;
        let mut push = |e: EventKind| {
            if k < NEV {
                ev[k] = e;
                k += 1;
            }
        };
        let md = &self.md;
        let gt = md.group_of[md.thread];
        if mode.implied != 0 {
            push(EventKind::Indeterminate);
        }
        for g in 0..md.ng {
            if mode.slip[g] != 0 {
                if !self.stops_with_lower(mode, g) {
                    push(EventKind::SlipStop(g));
                }
            } else if mode.implied == 0 {
                push(EventKind::Breakaway(g, 1));
                push(EventKind::Breakaway(g, -1));
            }
        }
        md.law
            .events(mode, mode.slip[gt] != 0, md.preload.as_ref(), &mut push);
        if md.stops.is_some() {
            crate::stops::EndStops::events(mode.stop, &mut push);
        }
        (ev, k)
    }

    /// Whether slipping group `g`'s velocity is tied to that of a lower slipping group by the
    /// groups stuck in `mode` (its direction lies in the span of theirs and that group's): the
    /// two stop at the same instant (the screw supports and the nut bearing of a compliant model
    /// while the threads stick, §3.6), and only the lower one's SlipStop is watched, so that
    /// which of the two fires does not hang on round-off.
    fn stops_with_lower(&self, mode: &Mode, g: usize) -> bool {
        let (base, _) = self.stuck_rank(mode);
        (0..g).any(|h| {
            if mode.slip[h] == 0 {
                return false;
            }
            let mut with_h = *mode;
            with_h.slip[h] = 0;
            let (rank_h, _) = self.stuck_rank(&with_h);
            let mut with_both = with_h;
            with_both.slip[g] = 0;
            rank_h > base && self.stuck_rank(&with_both).0 == rank_h
        })
    }

    /// Values of the mode's event functions at (t, y); each is > 0 inside the mode's domain.
    pub fn events(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        out: &mut [f64; NEV],
    ) {
        self.events_with(t, y, info, exc, out, None);
    }

    /// [`Kernel::events`], given the contact quantities that [`Kernel::rhs_contact`] returned at
    /// this very state, if known (the integrator evaluates the event functions right after
    /// f(t1, y1), so N and A need not be computed twice).
    pub fn events_with(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        out: &mut [f64; NEV],
        known: Option<SlipContact>,
    ) {
        let md = &self.md;
        let d = md.d;
        let mode = &info.mode;
        // N and det of the mode's own solve, computed once and only if asked for; an
        // all-slipping rigid mode has them in closed form (as its right-hand side does).
        let mut main: Option<(f64, f64, f64)> = known.map(|c| (c.normal, c.a, c.mu));
        let mut get_main = |k: &Kernel| -> (f64, f64, f64) {
            *main.get_or_insert_with(|| {
                let fast = if info.slipping {
                    k.slipping_contact(t, y, info, exc)
                } else {
                    None
                };
                fast.map_or_else(
                    || {
                        let s = k.solve(t, y, mode, exc);
                        (s.normal, s.det, s.mu)
                    },
                    |c| (c.normal, c.a, c.mu),
                )
            })
        };
        // The thread deflection and its rate, read by the compliant laws' events only (not at
        // all where the linear law's N, its flank function, comes with `known`).
        let rigid = md.law.is_rigid();
        // kc δ + cc δ̇, as the closed form computed it (the same sums)
        let h_known = known
            .filter(|_| md.law.factor_is_normal())
            .map(|c| c.normal);
        let (delta, ddelta) = if rigid || h_known.is_some() {
            (0.0, 0.0)
        } else {
            let mut q = [0.0; NQ];
            let mut qd = [0.0; NQ];
            md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
            md.deflection(&q, &qd)
        };
        // the nut's position and speed, read by the end stops' events only
        let (x, xd) = if md.stops.is_some() {
            md.axial(&y[..d], &y[d..2 * d])
        } else {
            (0.0, 0.0)
        };
        for (i, e) in info.events[..info.nev].iter().enumerate() {
            out[i] = match *e {
                EventKind::SlipStop(g) => sgn(mode.slip[g]) * md.group_velocity(g, &y[d..2 * d]),
                EventKind::Breakaway(g, dir) => {
                    -sgn(dir)
                        * if info.frozen {
                            info.trials[trial_slot(g, dir)]
                                .eval(self.motor(t, y, exc).0, exc.load(t))
                        } else {
                            self.breakaway(t, y, mode, g, dir, exc)
                        }
                }
                EventKind::Flank => match h_known {
                    _ if rigid => sgn(mode.flank) * get_main(self).0,
                    Some(h) => sgn(mode.flank) * h,
                    None => md.law.flank_event(mode, delta, ddelta),
                },
                EventKind::LiftOff => {
                    let gt = md.group_of[md.thread];
                    if mode.slip[gt] != 0 {
                        // while slipping also the preloaded half's own margin, which the
                        // viscous rise of μ can close (§4.2): the lower of the two
                        let (n, _, mu) = get_main(self);
                        md.preload
                            .as_ref()
                            .map_or(n, |half| n.min(half.wedge_margin(mu * info.s_thread)))
                    } else {
                        self.stick_normal(t, y, mode, exc).0
                    }
                }
                EventKind::Painleve => get_main(self).1 / info.det0,
                EventKind::Contact(side) => md.law.contact_event(mode, side, delta),
                EventKind::Unclamp => md.law.unclamp_event(mode, delta, ddelta),
                EventKind::Indeterminate => self.indeterminate_margin(t, y, mode, exc).0,
                EventKind::StopContact(_) | EventKind::StopClamp | EventKind::StopUnclamp => md
                    .stops
                    .as_ref()
                    .map_or(1.0, |stops| stops.event(*e, mode.stop, x, xd)),
            };
        }
    }

    /// The time derivatives of the mode's event functions at (t, y), given `dy` = f(t, y), where
    /// they have a closed form (docs/physics.md §6.3); NaN where not. They let the integrator see
    /// a pair of crossings inside one step (a slip excursion shorter than the step):
    /// - SlipStop: the group velocity is linear in ṗ, so its rate is the same combination of p̈;
    /// - Breakaway of a frozen mode: affine in θ_i and R (§5.6), so its rate is exact from θ̇_i
    ///   and Ṙ;
    /// - Flank, Unclamp and Contact of a compliant law: affine in δ and δ̇ (§3.3), with δ̈ = v_n ·
    ///   q̈ (the compliant models have q = p);
    /// - the end stops' events: affine in x and ẋ (§11.5), with ẍ from q̈ = B p̈.
    ///
    /// Unknown (NaN): the breakaway of a group stuck while others slip, the rigid pair's flank,
    /// the antibacklash lift-off, the Painlevé function and the end of an indeterminate stick.
    pub fn event_slopes(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        dy: &[f64; NY],
        out: &mut [f64; NEV],
    ) {
        let md = &self.md;
        let d = md.d;
        let mode = &info.mode;
        // δ̇ and δ̈ of a compliant law (q = p there)
        let rates = || {
            let mut qd = [0.0; NQ];
            let mut qdd = [0.0; NQ];
            qd[..d].copy_from_slice(&y[d..2 * d]);
            qdd[..d].copy_from_slice(&dy[d..2 * d]);
            md.deflection(&qd, &qdd)
        };
        for (i, e) in info.events[..info.nev].iter().enumerate() {
            out[i] = match *e {
                EventKind::SlipStop(g) => sgn(mode.slip[g]) * md.group_velocity(g, &dy[d..2 * d]),
                EventKind::Breakaway(g, dir) if info.frozen => {
                    let (th, om) = self.motor(t, y, exc);
                    -sgn(dir)
                        * info.trials[trial_slot(g, dir)].eval_slope(
                            th,
                            exc.load(t),
                            om,
                            exc.load[1],
                        )
                }
                EventKind::Flank if !md.law.is_rigid() && md.d == md.n => {
                    let (dd, ddd) = rates();
                    sgn(mode.flank) * md.law.factor_rate(dd, ddd)
                }
                EventKind::Unclamp if md.d == md.n => {
                    let (dd, ddd) = rates();
                    -sgn(mode.side) * md.law.factor_rate(dd, ddd)
                }
                EventKind::Contact(side) if md.d == md.n => {
                    md.law.contact_event_rate(mode, side, rates().0)
                }
                EventKind::StopContact(_) | EventKind::StopClamp | EventKind::StopUnclamp => {
                    md.stops.as_ref().map_or(f64::NAN, |stops| {
                        let (xd, xdd) = md.axial(&y[d..2 * d], &dy[d..2 * d]);
                        stops.event_rate(*e, mode.stop, xd, xdd)
                    })
                }
                _ => f64::NAN,
            };
        }
    }
}
