//! The right-hand side of the integrator in a mode: ẏ = (ṗ, p̈, P_diss, P_in) (docs/physics.md
//! §3.5, §8), from the frozen mode's rest, the all-slipping closed form (§5.3) or the general
//! solve (§5.2).

use crate::data::{NQ, THETA};
use crate::{Excitation, Kernel, ModeInfo, SlipContact, NY};

impl Kernel {
    /// Derivative of the integrator state in `mode`.
    #[inline]
    pub fn rhs(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        dy: &mut [f64; NY],
    ) {
        self.rhs_contact(t, y, info, exc, dy);
    }

    /// [`Kernel::rhs`], returning the contact quantities of the all-slipping closed form when
    /// that computed ẏ (for [`Kernel::events_with`] at the same state).
    #[inline(always)]
    pub fn rhs_contact(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        dy: &mut [f64; NY],
    ) -> Option<SlipContact> {
        let d = self.md.d;
        if info.frozen {
            // at rest (velocities exactly zero): nothing moves, nothing dissipates, and the
            // input power is the coupling torque times θ̇_i (the nut does not move: R ẋ = 0)
            let (th_i, om_i) = exc.theta_i(t);
            let mut q = [0.0; NQ];
            let mut qd = [0.0; NQ];
            self.md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
            dy[..2 * d + 1].fill(0.0);
            dy[2 * d + 1] = self.md.k_coupling * (th_i - q[THETA]) * om_i;
            return None;
        }
        // Every group slipping: the same equations as `solve_with` (and a unit test holds the two
        // together), without its generality: the Coulomb forces come precomputed with the mode,
        // and N has its closed form. This is the path of nearly every integrator stage, so it
        // is kept short, and compiled once per shape (n, d) of the models and with or without
        // end stops (`slipping::<N, D, STOPS>`), so that its loops have fixed lengths.
        if info.slipping {
            let contact = self.slipping_shaped(t, y, info, exc, Some(&mut *dy));
            if contact.is_some() {
                return contact;
            }
        }
        let s = self.solve(t, y, &info.mode, exc);
        dy[..d].copy_from_slice(&y[d..2 * d]);
        dy[d..2 * d].copy_from_slice(&s.pdd[..d]);
        dy[2 * d] = s.p_diss;
        dy[2 * d + 1] = s.p_in;
        None
    }
}
