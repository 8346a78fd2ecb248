//! The compliant contact laws (docs/physics.md §3.3).

use crate::data::ContactLaw;
use crate::{sgn, Kernel, Mode};

impl Kernel {
    /// Compliant contact force N and its elastic part at deflection δ, δ̇ in `mode`.
    #[inline(always)]
    pub(crate) fn contact_force(&self, delta: f64, ddelta: f64, mode: &Mode) -> (f64, f64) {
        match self.md.law {
            ContactLaw::Rigid { .. } => (0.0, 0.0),
            ContactLaw::Linear { kc, cc } => (kc * delta + cc * ddelta, kc * delta),
            ContactLaw::Backlash {
                kc,
                cc,
                half_gap,
                exponent,
                ..
            } => {
                if mode.side == 0 || mode.flank == 0 {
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
                (el + cc * ddelta * gn, el)
            }
        }
    }

    /// The sign factor h of the compliant contact force (N = g^n h): its zero is a flank change.
    #[inline]
    pub(crate) fn contact_factor(&self, delta: f64, ddelta: f64, side: i8) -> f64 {
        match self.md.law {
            ContactLaw::Rigid { .. } => 0.0,
            ContactLaw::Linear { kc, cc } => kc * delta + cc * ddelta,
            ContactLaw::Backlash {
                kc, cc, half_gap, ..
            } => kc * (delta - sgn(side) * half_gap) + cc * ddelta,
        }
    }
}
