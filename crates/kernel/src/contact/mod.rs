//! The thread contact laws (docs/physics.md §3.3), one module each: [`rigid`], [`linear`] and
//! [`backlash`]. Each holds what its law contributes: the normal force N and its elastic part
//! (a rigid pair has none: its N is the multiplier of the constraint), the sign factor h whose
//! zero is a flank change, the event functions of §6.2, the stored energy of §8.2 and the
//! contact sub-mode of a decision (§7.2). The rest of the kernel reaches them through the
//! methods of [`ContactLaw`] below, the one place that matches on the law.

pub(crate) mod backlash;
pub(crate) mod linear;
pub(crate) mod rigid;

use crate::data::{PreloadedHalf, ND, NQ};
use crate::{EventKind, Mode};

/// The thread contact law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactLaw {
    /// Kinematic pair w · q = 0; N is a Lagrange multiplier.
    Rigid {
        /// Constraint vector w
        w: [f64; NQ],
    },
    /// N = k_c δ + c_c δ̇ (5.24).
    Linear {
        /// k_c
        kc: f64,
        /// c_c
        cc: f64,
    },
    /// The backlash law (5.27).
    Backlash {
        /// k_c, N/m (the gap g of (5.27) counted in metres)
        kc: f64,
        /// c_c, N s/m (likewise)
        cc: f64,
        /// δ_b / 2
        half_gap: f64,
        /// n
        exponent: f64,
        /// clamp a pulling contact force to zero
        clamp: bool,
    },
}

/// Most event functions that a contact law adds to a mode.
pub(crate) const MAX_EVENTS: usize = max(
    rigid::MAX_EVENTS,
    max(linear::MAX_EVENTS, backlash::MAX_EVENTS),
);

const fn max(a: usize, b: usize) -> usize {
    if a > b {
        a
    } else {
        b
    }
}

impl ContactLaw {
    /// Whether the threads form a kinematic pair.
    #[inline]
    pub(crate) fn is_rigid(&self) -> bool {
        matches!(self, ContactLaw::Rigid { .. })
    }

    /// The constraint vector w of a rigid pair; `None` for the compliant laws.
    #[inline]
    pub(crate) fn constraint(&self) -> Option<&[f64; NQ]> {
        match self {
            ContactLaw::Rigid { w } => Some(w),
            _ => None,
        }
    }

    /// The independent coordinates of a model with `n` coordinates (§3.5): their number d and
    /// the columns of B in q = B p.
    pub(crate) fn basis(&self, n: usize) -> Result<(usize, [[f64; NQ]; ND]), String> {
        match self {
            ContactLaw::Rigid { w } => rigid::basis(w, n),
            _ => {
                // p = q: B is the identity
                let mut basis = [[0.0; NQ]; ND];
                for i in 0..n {
                    basis[i][i] = 1.0;
                }
                Ok((n, basis))
            }
        }
    }

    /// Compliant contact force N and its elastic part at deflection δ, δ̇ in `mode`; (0, 0) for a
    /// rigid pair, whose N is not a function of the state.
    #[inline(always)]
    pub(crate) fn force(&self, delta: f64, ddelta: f64, mode: &Mode) -> (f64, f64) {
        match *self {
            ContactLaw::Rigid { .. } => (0.0, 0.0),
            ContactLaw::Linear { kc, cc } => linear::force(kc, cc, delta, ddelta),
            ContactLaw::Backlash {
                kc,
                cc,
                half_gap,
                exponent,
                ..
            } => backlash::force(kc, cc, half_gap, exponent, delta, ddelta, mode),
        }
    }

    /// The sign factor h of the compliant contact force (N = g^n h) on `side`: its zero is a
    /// flank change.
    #[inline]
    pub(crate) fn factor(&self, delta: f64, ddelta: f64, side: i8) -> f64 {
        match *self {
            ContactLaw::Rigid { .. } => 0.0,
            ContactLaw::Linear { kc, cc } => linear::factor(kc, cc, delta, ddelta),
            ContactLaw::Backlash {
                kc, cc, half_gap, ..
            } => backlash::factor(kc, cc, half_gap, delta, ddelta, side),
        }
    }

    /// The rate of the sign factor h when δ and δ̇ change at the rates δ̇ = `ddelta` and δ̈ =
    /// `dddelta` (h is affine in δ and δ̇); NaN for the rigid pair, whose flank function is a
    /// Lagrange multiplier with no such closed form.
    #[inline]
    pub(crate) fn factor_rate(&self, ddelta: f64, dddelta: f64) -> f64 {
        match *self {
            ContactLaw::Rigid { .. } => f64::NAN,
            ContactLaw::Linear { kc, cc } | ContactLaw::Backlash { kc, cc, .. } => {
                kc * ddelta + cc * dddelta
            }
        }
    }

    /// The rate of the event function Contact(`side`) in `mode` at deflection rate `ddelta`.
    #[inline]
    pub(crate) fn contact_event_rate(&self, mode: &Mode, side: i8, ddelta: f64) -> f64 {
        match *self {
            ContactLaw::Backlash { .. } if mode.side == 0 => -crate::sgn(side) * ddelta,
            ContactLaw::Backlash { .. } => crate::sgn(side) * ddelta,
            _ => 0.0,
        }
    }

    /// Whether h is N itself (the linear law), so that a computed N serves as the flank function.
    #[inline]
    pub(crate) fn factor_is_normal(&self) -> bool {
        matches!(self, ContactLaw::Linear { .. })
    }

    /// Half the play between the flanks, δ_b/2; 0 for the laws without play.
    #[inline]
    pub(crate) fn half_gap(&self) -> f64 {
        match *self {
            ContactLaw::Backlash { half_gap, .. } => half_gap,
            _ => 0.0,
        }
    }

    /// Whether the law has a side in contact (backlash: the mode's `side`).
    #[inline]
    pub(crate) fn has_sides(&self) -> bool {
        matches!(self, ContactLaw::Backlash { .. })
    }

    /// Whether a flank carries load in `mode` (the output `in_contact`).
    #[inline]
    pub(crate) fn in_contact(&self, mode: &Mode) -> bool {
        match self {
            ContactLaw::Backlash { .. } => backlash::in_contact(mode),
            _ => true,
        }
    }

    /// The energy stored in the contact at deflection δ (V_c of §8.2).
    #[inline]
    pub(crate) fn energy(&self, delta: f64) -> f64 {
        match *self {
            ContactLaw::Rigid { .. } => 0.0,
            ContactLaw::Linear { kc, .. } => linear::energy(kc, delta),
            ContactLaw::Backlash {
                kc,
                half_gap,
                exponent,
                ..
            } => backlash::energy(kc, half_gap, exponent, delta),
        }
    }

    /// Pushes the event functions that the contact adds to `mode` (§6.2). `threads_slip`: the
    /// thread group slips; `preload`: the antibacklash half, if present.
    pub(crate) fn events(
        &self,
        mode: &Mode,
        threads_slip: bool,
        preload: Option<&PreloadedHalf>,
        push: &mut impl FnMut(EventKind),
    ) {
        match self {
            ContactLaw::Rigid { .. } => rigid::events(threads_slip, preload, push),
            ContactLaw::Linear { .. } => linear::events(push),
            ContactLaw::Backlash { .. } => backlash::events(mode, push),
        }
    }

    /// The flank event function of a compliant contact (§6.2): σ h, > 0 while h keeps the sign
    /// of the mode's flank.
    #[inline]
    pub(crate) fn flank_event(&self, mode: &Mode, delta: f64, ddelta: f64) -> f64 {
        crate::sgn(mode.flank) * self.factor(delta, ddelta, mode.side)
    }

    /// The event function Contact(`side`) in `mode` (§6.2): contact begins on `side` (in the
    /// gap) or ends (in contact); 1 for the laws without play, which never have it.
    #[inline]
    pub(crate) fn contact_event(&self, mode: &Mode, side: i8, delta: f64) -> f64 {
        match *self {
            ContactLaw::Backlash { half_gap, .. } => {
                backlash::contact_event(half_gap, mode.side, side, delta)
            }
            _ => 1.0,
        }
    }

    /// The event function Unclamp in `mode` (§6.2): −s h, > 0 while a clamped pull would still
    /// pull.
    #[inline]
    pub(crate) fn unclamp_event(&self, mode: &Mode, delta: f64, ddelta: f64) -> f64 {
        backlash::unclamp_event(mode.side, self.factor(delta, ddelta, mode.side))
    }

    /// The contact sub-mode (side, flank) that a decision starts from (§7.2), at deflection δ, δ̇,
    /// after `fired` in `prev` (none at the start). A rigid pair has no side, and its flank is
    /// chosen among the candidates of the decision (§7.7).
    pub(crate) fn sub_mode(
        &self,
        delta: f64,
        ddelta: f64,
        prev: Option<&Mode>,
        fired: Option<EventKind>,
    ) -> (i8, i8) {
        match *self {
            ContactLaw::Rigid { .. } => (0, 1),
            ContactLaw::Linear { .. } => {
                (0, linear::flank(self.factor(delta, ddelta, 0), prev, fired))
            }
            ContactLaw::Backlash {
                half_gap, clamp, ..
            } => backlash::sub_mode(
                half_gap,
                clamp,
                delta,
                |side| self.factor(delta, ddelta, side),
                prev,
                fired,
            ),
        }
    }
}
