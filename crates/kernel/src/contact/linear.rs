//! The linear compliant law (docs/physics.md §3.3, (5.24)): N = k_c δ + c_c δ̇ for either sign of
//! δ. Both flanks are always engaged, and the sign of N (here h = N) says which one carries the
//! load. It stores ½ k_c δ² (§8.2); its one event is the flank change (§6.2).

use crate::{EventKind, Mode};

/// Most event functions of the linear law in one mode: Flank.
pub(crate) const MAX_EVENTS: usize = 1;

/// N and its elastic part k_c δ.
#[inline(always)]
pub(crate) fn force(kc: f64, cc: f64, delta: f64, ddelta: f64) -> (f64, f64) {
    (kc * delta + cc * ddelta, kc * delta)
}

/// The sign factor h, which is N itself.
#[inline]
pub(crate) fn factor(kc: f64, cc: f64, delta: f64, ddelta: f64) -> f64 {
    kc * delta + cc * ddelta
}

/// The stored energy ½ k_c δ².
#[inline]
pub(crate) fn energy(kc: f64, delta: f64) -> f64 {
    0.5 * kc * delta * delta
}

/// Pushes the event of the linear law: the flank change.
pub(crate) fn events(push: &mut impl FnMut(EventKind)) {
    push(EventKind::Flank);
}

/// The flank of a decision (§7.2) from h: the other one after a Flank event, otherwise sgn h,
/// and at h = 0 the previous flank (+1 at the start).
pub(crate) fn flank(h: f64, prev: Option<&Mode>, fired: Option<EventKind>) -> i8 {
    match (fired, prev) {
        (Some(EventKind::Flank), Some(p)) => -p.flank,
        _ if h > 0.0 => 1,
        _ if h < 0.0 => -1,
        (_, Some(p)) if p.flank != 0 => p.flank,
        _ => 1,
    }
}
