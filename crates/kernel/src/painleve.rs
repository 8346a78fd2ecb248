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

    /// The Painlevé error with the effective inertia of `mode`'s flank sign, the share of it
    /// that the carriage's mass takes and the mass at which it vanishes (the design's threshold
    /// for this flank), and, where other friction groups are stuck in `mode`, the ratio D/D₀
    /// of the constrained motion (its effective inertia relative to the frictionless one,
    /// §5.4), which is what the decision found non-positive there.
    pub fn painleve(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        exc: &Excitation,
        what: &'static str,
    ) -> KernelError {
        let md = &self.md;
        let gt = md.group_of[md.thread];
        let (i0, i1) = self.inertia_parts(t, y, mode, exc, None);
        // the design's threshold: at the breakaway coefficient, the largest μ of the law
        // below its viscous rise (the Stribeck drop only lowers it)
        let (r0, r1) = self.inertia_parts(t, y, mode, exc, Some(md.tustin.mu_rest));
        let m = md.mass[X];
        let constrained = (0..md.ng).any(|g| g != gt && mode.slip[g] == 0);
        let ratio = if constrained {
            self.solve(t, y, mode, exc).det / self.det0(t, y, mode, exc)
        } else {
            f64::NAN
        };
        KernelError::Painleve {
            t,
            flank: mode.flank,
            inertia: i0 + m * i1,
            reflected: -m * i1,
            threshold: if r1 < 0.0 && r0 > 0.0 {
                -r0 / r1
            } else {
                f64::NAN
            },
            mass: m,
            ratio,
            third_mass: if md.n > 2 { md.mass_names[2] } else { "" },
            what,
        }
    }

    /// I − r_m² tan λ ξ m of (5.18), generalised: A · I m / (cos λ + μ_s sin λ) with
    /// A = w · M⁻¹ (v_n − μ_s v_t) (docs/physics.md §5.4).
    pub fn effective_inertia(&self, t: f64, y: &[f64; NY], mode: &Mode, exc: &Excitation) -> f64 {
        let (i0, i1) = self.inertia_parts(t, y, mode, exc, None);
        i0 + self.md.mass[X] * i1
    }

    /// The effective inertia of §5.4 as an affine function of the carriage's mass m, for the
    /// flank and μ of `mode`: I_eff = i0 + m i1. A = w · M⁻¹ a_N has the term w_x a_x / m and the
    /// others, so I_eff = (I / (cos λ + μ_s sin λ)) (w_x a_x + m Σ_{i≠x} w_i a_i / M_i): i0 is
    /// the screw side's inertia (I for 5.3), and −m i1 what the carriage reflected through the
    /// lead takes away from it (m r_m² tan λ ξ for 5.3); with the thread coefficient of the
    /// mode at this state, or `mu` where given. NaNs without a rigid pair.
    fn inertia_parts(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        exc: &Excitation,
        mu: Option<f64>,
    ) -> (f64, f64) {
        let md = &self.md;
        let Some(w) = md.law.constraint() else {
            return (f64::NAN, f64::NAN);
        };
        let mu = mu.unwrap_or_else(|| self.solve(t, y, mode, exc).mu);
        let gt = md.group_of[md.thread];
        let s_t = md.alpha[md.thread].signum() * sgn(mode.slip[gt]);
        let mu_s = mu * s_t * sgn(mode.flank);
        let cl = 1.0 / (1.0 + md.tan_l * md.tan_l).sqrt();
        let sl = md.tan_l * cl;
        let f = md.mass[THETA] / (cl + mu_s * sl);
        let a = |i: usize| w[i] * (md.v_n[i] - mu_s * md.v_t[i]);
        let rest: f64 = (0..md.n)
            .filter(|&i| i != X)
            .map(|i| a(i) / md.mass[i])
            .sum();
        (f * a(X), f * rest)
    }
}
