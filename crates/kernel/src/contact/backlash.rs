//! The backlash law (docs/physics.md §3.3, (5.27)): the flanks have a play δ_b, and with the
//! penetration g = |δ| − δ_b/2 > 0 on side s = sgn δ, N = gⁿ h with h = k_c(δ − s δ_b/2) + c_c δ̇;
//! between the flanks N = 0. The side in contact is held by the mode (`Mode::side`), and a
//! pulling N is clamped to zero (flank 0) with `clamp_pull`. It stores k_c g^(n+2)/(n+2)
//! (§8.2); its events are the contact beginning or ending and, in contact, the flank change or
//! the end of a clamp (§6.2).

use crate::{sgn, EventKind, Mode};

/// Most event functions of the backlash law in one mode: the two Contacts in the gap, or Contact
/// and Flank or Unclamp in contact.
pub(crate) const MAX_EVENTS: usize = 2;

/// N and its elastic part in `mode`: both 0 between the flanks; N = 0 while a pull is clamped,
/// its elastic part still that of the overlap (for the energy booked, see the clamp below).
#[inline(always)]
pub(crate) fn force(
    kc: f64,
    cc: f64,
    half_gap: f64,
    exponent: f64,
    delta: f64,
    ddelta: f64,
    mode: &Mode,
) -> (f64, f64) {
    if mode.side == 0 {
        return (0.0, 0.0);
    }
    let s = sgn(mode.side);
    // g = |δ| − δ_b/2 with the side held by the mode: s δ − δ_b/2.
    let g = s * delta - half_gap;
    let gn = if exponent == 0.0 {
        1.0
    } else {
        g.max(0.0).powf(exponent)
    };
    let el = kc * (delta - s * half_gap) * gn;
    if mode.flank == 0 {
        // A clamped pull (docs/physics.md §8.5): no force on the bodies, but the flanks still
        // overlap and the stored k_c g^(n+2)/(n+2) changes at el δ̇. With no work exchanged, all
        // of it is the damper's: the callers book δ̇ (N − el) = −el δ̇ as dissipated.
        return (0.0, el);
    }
    (el + cc * ddelta * gn, el)
}

/// The sign factor h = k_c(δ − s δ_b/2) + c_c δ̇ on `side` s.
#[inline]
pub(crate) fn factor(kc: f64, cc: f64, half_gap: f64, delta: f64, ddelta: f64, side: i8) -> f64 {
    kc * (delta - sgn(side) * half_gap) + cc * ddelta
}

/// The stored energy k_c g^(n+2)/(n+2) while the flanks overlap (g > 0), else 0.
#[inline]
pub(crate) fn energy(kc: f64, half_gap: f64, exponent: f64, delta: f64) -> f64 {
    let g = delta.abs() - half_gap;
    if g > 0.0 {
        kc * g.powf(exponent + 2.0) / (exponent + 2.0)
    } else {
        0.0
    }
}

/// Whether a flank is in contact in `mode`.
#[inline]
pub(crate) fn in_contact(mode: &Mode) -> bool {
    mode.side != 0
}

/// Pushes the events of `mode`: in the gap, contact beginning on either side; in contact on
/// side s, its end, and the flank change (or, while a pull is clamped, its end).
pub(crate) fn events(mode: &Mode, push: &mut impl FnMut(EventKind)) {
    if mode.side == 0 {
        push(EventKind::Contact(1));
        push(EventKind::Contact(-1));
    } else {
        push(EventKind::Contact(mode.side));
        if mode.flank != 0 {
            push(EventKind::Flank);
        } else {
            push(EventKind::Unclamp);
        }
    }
}

/// The event function Contact(`side`): in the gap (`held` = 0), δ_b/2 − side δ, which falls
/// through 0 when contact begins on that side; in contact, side δ − δ_b/2, which falls through
/// 0 when it ends.
#[inline]
pub(crate) fn contact_event(half_gap: f64, held: i8, side: i8, delta: f64) -> f64 {
    if held == 0 {
        // in the gap: |δ| < δ_b/2 on that side
        half_gap - sgn(side) * delta
    } else {
        sgn(side) * delta - half_gap
    }
}

/// The event function Unclamp on side s with the sign factor h: −s h, which falls through 0
/// when the clamped force would push again.
#[inline]
pub(crate) fn unclamp_event(side: i8, h: f64) -> f64 {
    -sgn(side) * h
}

/// The contact sub-mode (side, flank) of a decision (§7.2); `h(side)` is the sign factor on a
/// side.
pub(crate) fn sub_mode(
    half_gap: f64,
    clamp: bool,
    delta: f64,
    h: impl Fn(i8) -> f64,
    prev: Option<&Mode>,
    fired: Option<EventKind>,
) -> (i8, i8) {
    let side = match (fired, prev) {
        (Some(EventKind::Contact(s)), Some(p)) => {
            if p.side == 0 {
                s
            } else if half_gap > 0.0 {
                0
            } else {
                -p.side
            }
        }
        (_, Some(p)) => p.side,
        _ if delta > half_gap => 1,
        _ if delta < -half_gap => -1,
        _ => 0,
    };
    if side == 0 {
        return (0, 0);
    }
    let h = h(side);
    let mut flank = match (fired, prev) {
        (Some(EventKind::Flank), Some(p)) if p.side == side && p.flank != 0 => -p.flank,
        (Some(EventKind::Unclamp), _) => side,
        _ if h > 0.0 => 1,
        _ if h < 0.0 => -1,
        _ => side,
    };
    if clamp && sgn(flank) * sgn(side) < 0.0 {
        flank = 0;
    }
    (side, flank)
}
