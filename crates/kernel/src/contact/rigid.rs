//! The rigid pair (docs/physics.md §3.3): the threads form the kinematic pair w · q = 0, and N
//! is its Lagrange multiplier. Its contribution: the independent coordinates q = B p (§3.5), the
//! closed form of N (§5.3), and the events Flank (or LiftOff with the antibacklash half) and
//! Painlevé while the threads slip (§6.2). It stores no energy and has no side; its flank is
//! held by the mode and chosen in a decision (§7.7).

use crate::data::{PreloadedHalf, ND, NQ, X};
use crate::EventKind;

/// Most event functions of a rigid pair in one mode: Flank or LiftOff, and Painlevé.
pub(crate) const MAX_EVENTS: usize = 2;

/// q = B p: x (index X) is eliminated through w · q = 0, x = −Σ_{i≠X} w_i q_i / w_X, and the
/// other n − 1 coordinates are p.
pub(crate) fn basis(w: &[f64; NQ], n: usize) -> Result<(usize, [[f64; NQ]; ND]), String> {
    if w[X] == 0.0 {
        return Err("the kinematic constraint does not involve x".into());
    }
    let mut basis = [[0.0; NQ]; ND];
    let mut k = 0;
    for i in 0..n {
        if i == X {
            continue;
        }
        basis[k][i] = 1.0;
        basis[k][X] = -w[i] / w[X];
        k += 1;
    }
    Ok((n - 1, basis))
}

/// The two projections of the closed form (§5.3): w · q̈ = 0 with q̈ = M⁻¹(F + a_N N) gives
/// N = −(w · M⁻¹ F)/A with A = w · M⁻¹ a_N. Returns (A, w · M⁻¹ F), summed over the first
/// `a_n.len()` coordinates.
#[inline(always)]
pub(crate) fn projections(w: &[f64; NQ], mass: &[f64; NQ], a_n: &[f64], f: &[f64]) -> (f64, f64) {
    let mut a = 0.0;
    let mut wf = 0.0;
    for i in 0..a_n.len() {
        let wi = w[i] / mass[i];
        a += wi * a_n[i];
        wf += wi * f[i];
    }
    (a, wf)
}

/// Pushes the events of a rigid pair: while the threads slip, the flank of N (LiftOff of the
/// main half instead when the antibacklash half is present, whose flank is fixed) and the
/// Painlevé function; while they stick, LiftOff only, with the antibacklash half.
pub(crate) fn events(
    threads_slip: bool,
    preload: Option<&PreloadedHalf>,
    push: &mut impl FnMut(EventKind),
) {
    if threads_slip {
        push(if preload.is_some() {
            PreloadedHalf::EVENT
        } else {
            EventKind::Flank
        });
        push(EventKind::Painleve);
    } else if preload.is_some() {
        push(PreloadedHalf::EVENT);
    }
}
