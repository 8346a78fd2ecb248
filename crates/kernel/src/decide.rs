//! The mode decision at an accepted state (docs/physics.md §7): the contact sub-mode, the groups
//! at zero velocity, the candidates and their consistency, the flank choice, and the projection
//! of the velocities.

use crate::data::{ND, NG, NQ};
use crate::{sgn, EventKind, Excitation, Kernel, KernelError, Mode, System, NY};

impl Kernel {
    /// Consistency of a candidate mode at an accepted state (MODELS.md "Stick and breakaway",
    /// "Kinematic constraint instability"). `at_zero[g]`: group g is at zero slip velocity.
    /// Returns None when inconsistent, else |N| (for the flank tie-break).
    fn consistent(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &mut Mode,
        at_zero: &[bool; NG],
        forced: Option<(usize, i8)>,
        exc: &Excitation,
    ) -> Option<f64> {
        let md = &self.md;
        let d = md.d;
        let rigid = self.is_rigid();
        let gt = md.group_of[md.thread];
        let (rank, nstuck) = self.stuck_rank(mode);
        mode.implied = 0;
        if rank < nstuck {
            // statically indeterminate stick: only the fully constrained pattern is supported
            if rigid || rank != d || nstuck != md.ng {
                return None;
            }
            mode.implied = 1 << gt;
            let (margin, _) = self.indeterminate_margin(t, y, mode, exc);
            return if margin >= 0.0 { Some(0.0) } else { None };
        }
        let s = self.solve(t, y, mode, exc);
        if s.det == 0.0 {
            return None;
        }
        let tiny_n = 1e-9 * (1.0 + exc.load(t).abs() + md.preload);
        if rigid {
            if md.preload > 0.0 && mode.flank < 0 {
                return None;
            }
            if mode.slip[gt] != 0 {
                if sgn(mode.flank) * s.normal < -tiny_n {
                    return None;
                }
                if s.det / self.det0(t, y, mode, exc) <= 0.0 {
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
                if self.stuck_rank(&with_g).0 == rank {
                    return None;
                }
            }
            if mode.slip[g] != 0 && at_zero[g] {
                let ud = sgn(mode.slip[g]) * md.group_velocity(g, &s.pdd);
                // The group whose breakaway was just located has u̇ = 0 to round-off there;
                // accept it down to round-off of the accelerations (the spread between the two
                // breakaway trials is their scale). Everywhere else the sign must be strict.
                let slack = if forced == Some((g, mode.slip[g])) {
                    let (um, _) = self.trial(t, y, mode, g, -mode.slip[g], exc);
                    1e-9 * (ud.abs() + um.abs())
                } else {
                    0.0
                };
                if ud <= -slack || (slack == 0.0 && ud == 0.0) {
                    return None;
                }
            }
            if mode.slip[g] == 0 {
                let up = self.breakaway(t, y, mode, g, 1, exc);
                let um = self.breakaway(t, y, mode, g, -1, exc);
                if up > 0.0 || um < 0.0 {
                    return None;
                }
            }
        }
        let nabs = if rigid && mode.slip[gt] == 0 {
            if md.preload > 0.0 {
                // the main half must stay pressed while stuck: the admissible stuck N
                let n = self.stick_normal(t, y, mode, exc).0;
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

    /// Decides the mode at an accepted state: at the start, or after `fired` crossed zero.
    /// Velocities of stuck groups are projected to exactly zero in `y`.
    pub fn decide(
        &self,
        t: f64,
        y: &mut [f64; NY],
        prev: Option<&Mode>,
        fired: Option<EventKind>,
        exc: &Excitation,
    ) -> Result<Mode, KernelError> {
        let first = self.decide_with(t, y, prev, fired, exc, None)?;
        // A compliant contact that starts exactly unloaded (δ = δ̇ = 0, as from rest at t = 0)
        // has no flank yet: take the one the deflection moves to, δ̈ in the first decision.
        if prev.is_none() && !self.is_rigid() {
            let md = &self.md;
            let d = md.d;
            let mut q = [0.0; NQ];
            let mut qd = [0.0; NQ];
            md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
            let (delta, ddelta) = md.deflection(&q, &qd);
            if delta == 0.0 && ddelta == 0.0 && md.law.half_gap() == 0.0 {
                let s = self.solve(t, y, &first, exc);
                let mut qdd = [0.0; NQ];
                let mut zero = [0.0; NQ];
                md.expand(&s.pdd, &[0.0; ND], &mut qdd, &mut zero);
                let (dd, _) = md.deflection(&qdd, &zero);
                if dd != 0.0 {
                    let sign = if dd > 0.0 { 1 } else { -1 };
                    let side = if md.law.has_sides() { sign } else { 0 };
                    return self.decide_with(t, y, prev, fired, exc, Some((side, sign)));
                }
            }
        }
        Ok(first)
    }

    fn decide_with(
        &self,
        t: f64,
        y: &mut [f64; NY],
        prev: Option<&Mode>,
        fired: Option<EventKind>,
        exc: &Excitation,
        contact: Option<(i8, i8)>,
    ) -> Result<Mode, KernelError> {
        let md = &self.md;
        let d = md.d;
        let rigid = self.is_rigid();
        let gt = md.group_of[md.thread];
        let mut q = [0.0; NQ];
        let mut qd = [0.0; NQ];
        md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
        let (delta, ddelta) = md.deflection(&q, &qd);

        // Contact sub-mode of compliant laws: it follows from the geometry and the event.
        let (mut side, mut flank) = md.law.sub_mode(delta, ddelta, prev, fired);

        if let Some((sd, fl)) = contact {
            side = sd;
            flank = fl;
        }

        // Which groups are at zero velocity and so have a choice.
        let mut at_zero = [false; NG];
        let mut fixed = [0i8; NG];
        for g in 0..md.ng {
            let u = md.group_velocity(g, &y[d..2 * d]);
            let was_stuck = prev.is_some_and(|p| p.slip[g] == 0);
            let stopped = matches!(fired, Some(EventKind::SlipStop(h)) if h == g);
            if was_stuck || stopped || u == 0.0 {
                at_zero[g] = true;
            } else {
                fixed[g] = if u > 0.0 { 1 } else { -1 };
            }
        }
        // A group whose slip velocity is a combination of those at zero is at zero too (but
        // for round-off): with the threads stuck, the screw-support and nut-bearing velocities
        // of a compliant model are tied, and stop together. Deciding one of them on the sign
        // of its round-off residue gave kinematically inconsistent modes.
        loop {
            let mut zero_set = Mode {
                slip: [1; NG],
                flank: 0,
                side: 0,
                implied: 0,
            };
            for g in 0..md.ng {
                if at_zero[g] {
                    zero_set.slip[g] = 0;
                }
            }
            let (rank, _) = self.stuck_rank(&zero_set);
            let mut grew = false;
            for g in 0..md.ng {
                if !at_zero[g] && rank > 0 {
                    let mut with_g = zero_set;
                    with_g.slip[g] = 0;
                    if self.stuck_rank(&with_g).0 == rank {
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

        let choices: &[i8] = &[0, 1, -1];
        // With rigid contact N changed sign at a flank event: the old flank is no longer a
        // candidate (if the new one is inconsistent too, there is no consistent N: Painlevé).
        let new_flank = [-prev.map_or(1, |p| p.flank)];
        let flanks: &[i8] = if rigid {
            if md.preload > 0.0 {
                &[1]
            } else if matches!(fired, Some(EventKind::Flank)) && prev.is_some() {
                &new_flank
            } else {
                &[1, -1]
            }
        } else {
            std::slice::from_ref(&flank)
        };
        let ng = md.ng;
        let mut best: Option<(usize, Mode, f64)> = None;
        let mut tie: Option<Mode> = None;
        let total = 3usize.pow(ng as u32);
        // The candidates by number of stuck groups, most first: the mode with the most stuck
        // groups wins and ties are only among equals, so once a level has a consistent mode the
        // levels below cannot change the outcome and are not tried (at a slip stop of the basic
        // model, four slip candidates of five).
        for level in (0..=ng).rev() {
            if best.is_some() {
                break;
            }
            for code in 0..total {
                let mut m = Mode {
                    slip: [0; NG],
                    flank,
                    side,
                    implied: 0,
                };
                let mut c = code;
                let mut ok = true;
                for g in 0..ng {
                    let ch = choices[c % 3];
                    c /= 3;
                    if at_zero[g] {
                        m.slip[g] = ch;
                    } else if ch != 0 {
                        ok = false; // enumerate a fixed group only once
                    } else {
                        m.slip[g] = fixed[g];
                    }
                    if let Some((fg, fd)) = forced {
                        if g == fg && m.slip[g] != fd {
                            ok = false;
                        }
                    }
                }
                if !ok {
                    continue;
                }
                let nstuck = m.slip[..ng].iter().filter(|&&s| s == 0).count();
                if nstuck != level {
                    continue;
                }
                let once = rigid && m.slip[gt] == 0;
                for &fl in flanks.iter().take(if once { 1 } else { flanks.len() }) {
                    m.flank = fl;
                    let mut mm = m;
                    let Some(nabs) = self.consistent(t, y, &mut mm, &at_zero, forced, exc) else {
                        continue;
                    };
                    match &best {
                        None => best = Some((nstuck, mm, nabs)),
                        Some((bs, bm, bn)) => {
                            if nstuck > *bs {
                                best = Some((nstuck, mm, nabs));
                                tie = None;
                            } else if nstuck == *bs {
                                let tiny_n = 1e-9 * (1.0 + exc.load(t).abs() + md.preload);
                                if bm.slip == mm.slip && bm.flank != mm.flank {
                                    // two consistent N: Painlevé, unless both are zero (no load)
                                    if nabs > tiny_n && *bn > tiny_n {
                                        return Err(self.painleve(
                                            t,
                                            y,
                                            &mm,
                                            exc,
                                            "two consistent values",
                                        ));
                                    }
                                    // N ≈ 0 on both flanks: keep the flank, unless its change is the
                                    // event that brought us here (then the crossing has happened)
                                    let keep = match (prev, fired) {
                                        (Some(p), Some(EventKind::Flank)) => -p.flank,
                                        (Some(p), _) => p.flank,
                                        (None, _) => 1,
                                    };
                                    if mm.flank == keep {
                                        best = Some((nstuck, mm, nabs));
                                    }
                                } else if tie.is_none() {
                                    tie = Some(mm);
                                }
                            }
                        }
                    }
                }
            }
        }
        let Some((_, mode, _)) = best else {
            if rigid {
                // a consistent slip assignment fails only through N: report what fails
                let mut m = Mode {
                    slip: fixed,
                    flank: 1,
                    side: 0,
                    implied: 0,
                };
                for g in 0..ng {
                    if at_zero[g] {
                        m.slip[g] = if let Some((fg, fd)) = forced {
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
                    m.slip[gt] = prev.map_or(1, |p| if p.slip[gt] != 0 { p.slip[gt] } else { 1 });
                }
                if md.preload > 0.0 {
                    // the main half would need N1 < 0: it lifts off
                    return Err(KernelError::LiftOff {
                        t,
                        load: exc.load(t),
                        preload: md.preload,
                    });
                }
                // report the flank whose effective inertia is not positive
                let mut mm = m;
                mm.flank = -1;
                if self.effective_inertia(t, y, &mm, exc) < self.effective_inertia(t, y, &m, exc) {
                    m = mm;
                }
                return Err(self.painleve(t, y, &m, exc, "no consistent value"));
            }
            return Err(KernelError::NoMode { t });
        };
        if let Some(other) = tie {
            for g in 0..ng {
                let mut a = mode;
                a.slip[g] = other.slip[g];
                if a == other && mode.slip[g] == -other.slip[g] && mode.slip[g] != 0 {
                    return Err(KernelError::Ambiguous { t, group: g });
                }
            }
        }
        // Project the velocities of groups that stick, or slip from rest against their sign,
        // to exactly zero (they are zero to the root finder's accuracy already).
        let mut rows = [[0.0; ND]; NG];
        let mut nr = 0;
        for g in 0..ng {
            let u = md.group_velocity(g, &y[d..2 * d]);
            let zero = (mode.slip[g] == 0 && mode.implied & (1 << g) == 0)
                || (at_zero[g] && sgn(mode.slip[g]) * u < 0.0);
            if zero && u != 0.0 {
                rows[nr] = md.group_dir[g];
                nr += 1;
            }
        }
        if nr > 0 {
            let mut sys = System::new(nr);
            for a in 0..nr {
                for b in 0..nr {
                    sys.a[a][b] = (0..d).map(|k| rows[a][k] * rows[b][k]).sum();
                }
                sys.b[a] = (0..d).map(|k| rows[a][k] * y[d + k]).sum();
            }
            if sys.solve() != 0.0 {
                for k in 0..d {
                    let corr: f64 = (0..nr).map(|a| rows[a][k] * sys.b[a]).sum();
                    y[d + k] -= corr;
                }
            }
        }
        // Stuck groups that hold every degree of freedom: the drive is at rest, exactly.
        if self.stuck_rank(&mode).0 == d {
            for v in &mut y[d..2 * d] {
                *v = 0.0;
            }
        }
        Ok(mode)
    }
}
