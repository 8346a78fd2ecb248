//! The end stops of the nut's travel (docs/physics.md §11.5): a compliant stop beyond x_min and
//! beyond x_max that pushes the nut back and never pulls. The stop's state is the mode's
//! `stop` (0 between the limits, s = ±1 pushing against the upper / lower stop, 2s beyond that
//! limit with the damper's pull clamped); [`EndStops`] holds what it contributes: its force on
//! x and the elastic part of it (the clamp's released energy is booked as dissipated, as the
//! clamped backlash contact's is, §8.5), its stored energy, its event functions and their
//! rates (§6.2), and its sub-mode in a decision (§7.2).

use crate::{sgn, EventKind, Mode};

/// Most event functions the end stops add to one mode: the two StopContacts between the limits,
/// or StopContact and StopClamp or StopUnclamp against a stop.
pub(crate) const MAX_EVENTS: usize = 2;

/// The two end stops, in the kernel's right-handed frame (a left-hand screw hands them over
/// mirrored, §11.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndStops {
    /// x_min, m
    pub lower: f64,
    /// x_max, m (> x_min)
    pub upper: f64,
    /// Stiffness k_s, N/m (> 0)
    pub k: f64,
    /// Damping c_s, N s/m (≥ 0)
    pub c: f64,
    /// The position, m, that the kernel counts x from: ℓ times the angle offset of
    /// `Simulation::rebase` (§3.8), 0 for a model just built. The stops do not move with the
    /// rigid motion of §3.8, so in the kernel's coordinates they sit at `lower − origin` and
    /// `upper − origin`.
    pub origin: f64,
}

impl EndStops {
    /// The limit x_s of `side` (+1: upper, −1: lower) in the kernel's coordinates.
    #[inline]
    fn limit(&self, side: i8) -> f64 {
        (if side > 0 { self.upper } else { self.lower }) - self.origin
    }

    /// F_raw = −k_s (x − x_s) − c_s ẋ on `side`: the stop's force without the clamp.
    #[inline]
    fn raw(&self, side: i8, x: f64, xd: f64) -> f64 {
        -self.k * (x - self.limit(side)) - self.c * xd
    }

    /// The stop's force on x in the mode's `stop` state, and its elastic part −k_s (x − x_s):
    /// both 0 between the limits; F_raw (the sign held by the mode, §2.4) while pushing; 0
    /// while clamped, the elastic part still that of the penetration (the callers book
    /// ẋ (F_el − F_s) as dissipated, which is c_s ẋ² while pushing and the released elastic
    /// energy while clamped).
    #[inline(always)]
    pub(crate) fn force(&self, stop: i8, x: f64, xd: f64) -> (f64, f64) {
        if stop == 0 {
            return (0.0, 0.0);
        }
        let el = -self.k * (x - self.limit(stop.signum()));
        if stop.abs() == 2 {
            (0.0, el)
        } else {
            (el - self.c * xd, el)
        }
    }

    /// The energy stored in the stop, ½ k_s (x − x_s)² while the nut is beyond a limit (pushing
    /// or clamped), else 0.
    #[inline]
    pub(crate) fn energy(&self, stop: i8, x: f64) -> f64 {
        if stop == 0 {
            return 0.0;
        }
        let d = x - self.limit(stop.signum());
        0.5 * self.k * d * d
    }

    /// Pushes the event functions of `stop`: between the limits contact with either stop;
    /// against a stop the return inside the limit and the clamp (pushing) or its end (clamped).
    pub(crate) fn events(stop: i8, push: &mut impl FnMut(EventKind)) {
        if stop == 0 {
            push(EventKind::StopContact(1));
            push(EventKind::StopContact(-1));
        } else {
            push(EventKind::StopContact(stop.signum()));
            push(if stop.abs() == 1 {
                EventKind::StopClamp
            } else {
                EventKind::StopUnclamp
            });
        }
    }

    /// The value of the stop event `kind` in state `stop` at x, ẋ (> 0 inside the mode's
    /// domain): between the limits s (x_s − x) (the nut reaches stop s); against stop s,
    /// s (x − x_s) (it is back inside), −s F_raw (the stop would pull: StopClamp) and s F_raw
    /// (it would push again: StopUnclamp). 1 for the other kinds.
    #[inline]
    pub(crate) fn event(&self, kind: EventKind, stop: i8, x: f64, xd: f64) -> f64 {
        let side = stop.signum();
        match kind {
            EventKind::StopContact(s) if stop == 0 => sgn(s) * (self.limit(s) - x),
            EventKind::StopContact(s) => sgn(s) * (x - self.limit(s)),
            EventKind::StopClamp => -sgn(side) * self.raw(side, x, xd),
            EventKind::StopUnclamp => sgn(side) * self.raw(side, x, xd),
            _ => 1.0,
        }
    }

    /// The time derivative of [`EndStops::event`] at the rates ẋ = `xd`, ẍ = `xdd` (every
    /// stop event is affine in x and ẋ); NaN for the other kinds.
    #[inline]
    pub(crate) fn event_rate(&self, kind: EventKind, stop: i8, xd: f64, xdd: f64) -> f64 {
        let side = sgn(stop.signum());
        let raw_rate = -self.k * xd - self.c * xdd;
        match kind {
            EventKind::StopContact(s) if stop == 0 => -sgn(s) * xd,
            EventKind::StopContact(s) => sgn(s) * xd,
            EventKind::StopClamp => -side * raw_rate,
            EventKind::StopUnclamp => side * raw_rate,
            _ => f64::NAN,
        }
    }

    /// The stop's sub-mode of a decision at x, ẋ after `fired` in `prev` (none at the start):
    /// entering a stop, it pushes if F_raw pushes there and is clamped otherwise (a grazing
    /// touch); leaving, 0; at a clamp or its end the other of the two; after any other event
    /// as before; at the start from the geometry.
    pub(crate) fn sub_mode(
        &self,
        x: f64,
        xd: f64,
        prev: Option<&Mode>,
        fired: Option<EventKind>,
    ) -> i8 {
        let against = |side: i8| {
            if sgn(side) * self.raw(side, x, xd) < 0.0 {
                side
            } else {
                2 * side
            }
        };
        match (fired, prev) {
            (Some(EventKind::StopContact(s)), Some(p)) if p.stop == 0 => against(s),
            (Some(EventKind::StopContact(_)), Some(_)) => 0,
            (Some(EventKind::StopClamp), Some(p)) => 2 * p.stop.signum(),
            (Some(EventKind::StopUnclamp), Some(p)) => p.stop.signum(),
            (_, Some(p)) => p.stop,
            _ if x > self.limit(1) => against(1),
            _ if x < self.limit(-1) => against(-1),
            _ => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::EndStops;
    use crate::EventKind;

    const STOPS: EndStops = EndStops {
        lower: -0.01,
        upper: 0.02,
        k: 1e6,
        c: 100.0,
        origin: 0.0,
    };

    /// The law of docs/physics.md §11.5: beyond x_max the stop pushes towards −x with
    /// −k_s (x − x_max) − c_s ẋ, beyond x_min towards +x; clamped it exerts nothing but keeps
    /// its elastic part and its energy ½ k_s d².
    #[test]
    fn force_and_energy() {
        let (x, xd) = (0.02 + 1e-4, 0.3);
        let (f, el) = STOPS.force(1, x, xd);
        assert!((el + 1e6 * 1e-4).abs() < 1e-9);
        assert!((f - (el - 100.0 * 0.3)).abs() < 1e-9);
        assert_eq!(STOPS.force(2, x, xd), (0.0, el));
        assert!((STOPS.energy(2, x) - 0.5 * 1e6 * 1e-8).abs() < 1e-15);
        let (f, _) = STOPS.force(-1, -0.01 - 2e-4, -0.1);
        assert!((f - (1e6 * 2e-4 + 100.0 * 0.1)).abs() < 1e-9);
        assert_eq!(STOPS.force(0, 0.5, 1.0), (0.0, 0.0));
        // the frame of §3.8: counted from an origin, the stops stay where they are
        let moved = EndStops {
            origin: 0.005,
            ..STOPS
        };
        assert_eq!(moved.force(1, x - 0.005, xd).0, STOPS.force(1, x, xd).0);
    }

    /// Every event function is > 0 inside its mode, and its rate is the derivative of its value
    /// (checked by a difference along x(t) = x0 + ẋ t + ½ ẍ t²).
    #[test]
    fn events_and_rates() {
        let (xd, xdd) = (0.2, -30.0);
        for (stop, x0) in [
            (0i8, 0.0),
            (1, 0.0201),
            (2, 0.0201),
            (-1, -0.0101),
            (-2, -0.0101),
        ] {
            let mut kinds = Vec::new();
            EndStops::events(stop, &mut |e| kinds.push(e));
            assert_eq!(kinds.len(), 2);
            for kind in kinds {
                let h = 1e-7;
                let at =
                    |t: f64| STOPS.event(kind, stop, x0 + xd * t + 0.5 * xdd * t * t, xd + xdd * t);
                let num = (at(h) - at(-h)) / (2.0 * h);
                let rate = STOPS.event_rate(kind, stop, xd, xdd);
                assert!(
                    (num - rate).abs() <= 1e-6 * (1.0 + rate.abs()),
                    "{kind:?} in {stop}: rate {rate} vs {num}"
                );
                if matches!(kind, EventKind::StopContact(_)) {
                    assert!(at(0.0) > 0.0, "{kind:?} in {stop} at x = {x0}");
                }
            }
        }
    }
}
