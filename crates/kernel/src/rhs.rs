//! The right-hand side of the integrator in a mode: ẏ = (ṗ, p̈, P_diss, P_in) (docs/physics.md
//! §3.5, §8), from the frozen mode's rest, the all-slipping closed form (§5.3) or the general
//! solve (§5.2), and in torque drive the rotor's (θ̇_i, θ̈_i) with its share of the powers (§3.9).

use crate::data::{Rotor, NQ, THETA};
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
        let contact = self.rhs_screw(t, y, info, exc, dy);
        if let Some(rotor) = &self.md.rotor {
            self.rhs_rotor(t, y, rotor, exc, dy);
        }
        contact
    }

    /// The rotor of the torque drive (docs/physics.md §3.9): θ̇_i, θ̈_i = (τ_m − τ − c_m θ̇_i)/J_m
    /// with τ = k(θ_i − θ), and its share of the powers. The screw side has booked the
    /// coupling's power τ θ̇_i as input; the rotor adds (τ_m − τ) θ̇_i, so that the input power is
    /// τ_m θ̇_i + R ẋ, and its damping c_m θ̇_i² as dissipated.
    #[inline(always)]
    fn rhs_rotor(
        &self,
        t: f64,
        y: &[f64; NY],
        rotor: &Rotor,
        exc: &Excitation,
        dy: &mut [f64; NY],
    ) {
        let md = &self.md;
        let d = md.d;
        let r = 2 * d + 2;
        let (th_i, om_i) = (y[r], y[r + 1]);
        let theta: f64 = (0..d).map(|k| md.basis[k][THETA] * y[k]).sum();
        let tau = md.k_coupling * (th_i - theta);
        let tau_m = exc.torque(t);
        dy[r] = om_i;
        dy[r + 1] = (tau_m - tau - rotor.damping * om_i) / rotor.inertia;
        dy[2 * d] += rotor.damping * om_i * om_i;
        dy[2 * d + 1] += (tau_m - tau) * om_i;
    }

    /// The screw side of [`Kernel::rhs_contact`]: p, ṗ and the two energies.
    #[inline(always)]
    fn rhs_screw(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        dy: &mut [f64; NY],
    ) -> Option<SlipContact> {
        let d = self.md.d;
        if info.frozen {
            // at rest: nothing accelerates, nothing dissipates, and the input power is the
            // coupling torque times θ̇_i (the nut does not move: R ẋ = 0). The positions change
            // at the velocities, as every mode has it: those are exactly zero since the mode's
            // entry (§7.10) in the FMU's own integration, and a Model Exchange master that sets
            // others sees them as the derivatives it declared (and an event, §6.5).
            let (th_i, om_i) = self.motor(t, y, exc);
            let mut q = [0.0; NQ];
            let mut qd = [0.0; NQ];
            self.md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
            dy[..d].copy_from_slice(&y[d..2 * d]);
            dy[d..2 * d + 1].fill(0.0);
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
