//! The kinematic constraint instability of a rigid pair (docs/physics.md §5.4): the normaliser
//! D₀ of the Painlevé function D/D₀, the effective inertia and the error that reports it.

use crate::data::{self, THETA, X};
use crate::{sgn, Excitation, Kernel, KernelError, Mode, NY};

impl Kernel {
    /// det0: the mode's system with the thread friction coefficient set to zero, so that the
    /// Painlevé function det/det0 is A/A(μ = 0) (dimensionless, 1 without friction); 1 where
    /// the threads do not slip on a rigid pair.
    pub(crate) fn det0(&self, t: f64, y: &[f64; NY], mode: &Mode, exc: &Excitation) -> f64 {
        let md = &self.md;
        if !(self.is_rigid() && mode.slip[md.group_of[md.thread]] != 0) {
            return 1.0;
        }
        let mut k0 = self.clone();
        k0.md.tustin = data::Tustin {
            mu_rest: 0.0,
            mu_drop: 0.0,
            mu_visc: 0.0,
            v0: 1.0,
        };
        let det0 = k0.solve(t, y, mode, exc).det;
        if det0 == 0.0 {
            1.0
        } else {
            det0
        }
    }

    /// The Painlevé error with the effective inertia of `mode`'s flank sign.
    pub fn painleve(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        exc: &Excitation,
        what: &'static str,
    ) -> KernelError {
        KernelError::Painleve {
            t,
            flank: mode.flank,
            inertia: self.effective_inertia(t, y, mode, exc),
            third_mass: if self.md.n > 2 {
                self.md.mass_names[2]
            } else {
                ""
            },
            what,
        }
    }

    /// I − r_m² tan λ ξ m of (5.18), generalised: A · I m / (cos λ + μ_s sin λ) with
    /// A = w · M⁻¹ (v_n − μ_s v_t) (docs/physics.md §5.4).
    pub fn effective_inertia(&self, t: f64, y: &[f64; NY], mode: &Mode, exc: &Excitation) -> f64 {
        let md = &self.md;
        let Some(w) = md.law.constraint() else {
            return f64::NAN;
        };
        let s = self.solve(t, y, mode, exc);
        let gt = md.group_of[md.thread];
        let s_t = md.alpha[md.thread].signum() * sgn(mode.slip[gt]);
        let mu_s = s.mu * s_t * sgn(mode.flank);
        let mut a = 0.0;
        for i in 0..md.n {
            a += w[i] * (md.v_n[i] - mu_s * md.v_t[i]) / md.mass[i];
        }
        let cl = 1.0 / (1.0 + md.tan_l * md.tan_l).sqrt();
        let sl = md.tan_l * cl;
        a * md.mass[THETA] * md.mass[X] / (cl + mu_s * sl)
    }
}
