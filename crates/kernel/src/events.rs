//! The event functions of a mode (docs/physics.md §6.2): their values at a state, each > 0 inside
//! the mode's domain.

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
                push(EventKind::SlipStop(g));
            } else if mode.implied == 0 {
                push(EventKind::Breakaway(g, 1));
                push(EventKind::Breakaway(g, -1));
            }
        }
        md.law
            .events(mode, mode.slip[gt] != 0, md.preload.as_ref(), &mut push);
        (ev, k)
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
        let mut main: Option<(f64, f64)> = known.map(|c| (c.normal, c.a));
        let mut get_main = |k: &Kernel| -> (f64, f64) {
            *main.get_or_insert_with(|| {
                let fast = if info.slipping {
                    k.slipping_contact(t, y, info, exc)
                } else {
                    None
                };
                fast.map_or_else(
                    || {
                        let s = k.solve(t, y, mode, exc);
                        (s.normal, s.det)
                    },
                    |c| (c.normal, c.a),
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
        for (i, e) in info.events[..info.nev].iter().enumerate() {
            out[i] = match *e {
                EventKind::SlipStop(g) => sgn(mode.slip[g]) * md.group_velocity(g, &y[d..2 * d]),
                EventKind::Breakaway(g, dir) => {
                    -sgn(dir)
                        * if info.frozen {
                            info.trials[trial_slot(g, dir)].eval(exc.theta_i(t).0, exc.load(t))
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
                        get_main(self).0
                    } else {
                        self.stick_normal(t, y, mode, exc).0
                    }
                }
                EventKind::Painleve => get_main(self).1 / info.det0,
                EventKind::Contact(side) => md.law.contact_event(mode, side, delta),
                EventKind::Unclamp => md.law.unclamp_event(mode, delta, ddelta),
                EventKind::Indeterminate => self.indeterminate_margin(t, y, mode, exc).0,
            };
        }
    }
}
