//! The preloaded second half of the antibacklash nut (docs/physics.md §4.2), an element of its
//! own: what it adds to the rigid pair of the main half.

use crate::data::{NQ, THETA, X};
use crate::{EventKind, KernelError};

/// The second half of the antibacklash nut (5.4): massless, joined to the main half by a spring
/// with preload P = k_n δ_n, and pressed by it against the opposite flank. The main half is the
/// rigid pair of the basic model, and its normal force N = N1 must stay positive: the mode's
/// flank is always [`PreloadedHalf::FLANK`].
///
/// It contributes, with μ s the thread coefficient of the mode times the thread slip direction
/// (0 while stuck, μ̃1 κ in a breakaway trial):
/// - the generalized forces −r_m ξ2 P on θ and +P on x ([`PreloadedHalf::force`]);
/// - its normal force N2 = P / (cos λ − μ s sin λ) ([`PreloadedHalf::normal`]);
/// - the event LiftOff (N1 → 0, or, while the threads slip, its own wedge margin
///   P (1 − μ s tan λ) → 0, [`PreloadedHalf::wedge_margin`]), which ends the simulation
///   ([`PreloadedHalf::lift_off`], [`PreloadedHalf::wedge`]);
/// - no stored energy that changes ([`PreloadedHalf::stored_energy`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreloadedHalf {
    /// P = k_n δ_n, N (> 0)
    pub preload: f64,
    /// r_m, as in the model
    pub r_m: f64,
    /// tan λ, as in the model
    pub tan_l: f64,
}

impl PreloadedHalf {
    /// The flank of the main half: N1 > 0.
    pub const FLANK: i8 = 1;

    /// The event its presence gives a rigid pair in place of Flank: the main half lifts off.
    pub const EVENT: EventKind = EventKind::LiftOff;

    /// The second half with preload P on threads of mean radius r_m and lead angle λ; `None`
    /// for P = 0, which has no second half (the basic model).
    pub fn new(preload: f64, r_m: f64, tan_l: f64) -> Option<PreloadedHalf> {
        (preload > 0.0).then_some(PreloadedHalf {
            preload,
            r_m,
            tan_l,
        })
    }

    /// ξ2 = (μ s + tan λ) / (1 − μ s tan λ) at `ms` = μ s (docs/physics.md §1.3).
    #[inline]
    fn xi2(&self, ms: f64) -> f64 {
        (ms + self.tan_l) / (1.0 - ms * self.tan_l)
    }

    /// Its generalized force on θ, −r_m ξ2 P, at `ms` = μ s.
    #[inline]
    pub fn torque(&self, ms: f64) -> f64 {
        -self.r_m * self.xi2(ms) * self.preload
    }

    /// Its generalized force in q at `ms` = μ s: −r_m ξ2 P on θ, +P on x.
    #[inline]
    pub fn force(&self, ms: f64) -> [f64; NQ] {
        let mut f = [0.0; NQ];
        f[THETA] = self.torque(ms);
        f[X] = self.preload;
        f
    }

    /// Its normal force N2 = P / (cos λ − μ s sin λ) at `ms` = μ s, from its axial balance
    /// (5.22).
    #[inline]
    pub fn normal(&self, ms: f64) -> f64 {
        let cl = 1.0 / (1.0 + self.tan_l * self.tan_l).sqrt();
        self.preload / (cl - ms * self.tan_l * cl)
    }

    /// How far the half is from wedging at `ms` = μ s, in the units of N: P (1 − μ s tan λ),
    /// the sign of the denominator cos λ − μ s sin λ of N2 scaled by the preload. It must stay
    /// > 0: at 0, N2 has no bounded value (docs/physics.md §4.2).
    #[inline]
    pub fn wedge_margin(&self, ms: f64) -> f64 {
        self.preload * (1.0 - ms * self.tan_l)
    }

    /// The error when the half wedges at time t with the thread coefficient μ s = `ms`.
    pub fn wedge(&self, t: f64, ms: f64) -> KernelError {
        KernelError::Wedge {
            t,
            mu: ms,
            tan_l: self.tan_l,
        }
    }

    /// The energy it stores: none that changes. The spring keeps its length (the second half
    /// follows the first), so its energy is constant and not counted in E_stored (§8.2).
    #[inline]
    pub fn stored_energy(&self) -> f64 {
        0.0
    }

    /// The error when the main half lifts off its flank (N1 → 0) at time t under the load R
    /// (§4.2, §7.11): the model holds only while N1 > 0.
    pub fn lift_off(&self, t: f64, load: f64) -> KernelError {
        KernelError::LiftOff {
            t,
            load,
            preload: self.preload,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::PreloadedHalf;

    /// Without friction (μ s = 0) the second half carries N2 = P / cos λ and adds the torque
    /// −r_m tan λ P (ξ2 = tan λ, docs/physics.md §4.2); P = 0 is no second half.
    #[test]
    fn frictionless_half() {
        let (p, r_m, lambda) = (1000.0, 0.005, 0.06358f64);
        let half = PreloadedHalf::new(p, r_m, lambda.tan()).expect("P > 0");
        assert!((half.normal(0.0) - p / lambda.cos()).abs() <= 1e-12 * p);
        assert!((half.torque(0.0) + r_m * lambda.tan() * p).abs() <= 1e-15 * p);
        assert_eq!(half.force(0.0)[1], p);
        assert_eq!(half.stored_energy(), 0.0);
        assert!(PreloadedHalf::new(0.0, r_m, lambda.tan()).is_none());
    }
}
