//! The all-slipping closed form (docs/physics.md §5.3): the right-hand side of a mode without
//! stuck groups, compiled once per shape (n, d) of the models, and the contact quantities
//! (N, A, v_s, μ) that the event functions and the outputs read from it.

use crate::contact::rigid;
use crate::data::{THETA, X};
use crate::{sgn, Excitation, Kernel, ModeInfo, NY};

/// What the all-slipping closed form gives besides the accelerations.
#[derive(Clone, Copy, Debug)]
pub struct SlipContact {
    /// N
    pub(crate) normal: f64,
    /// A = w · M⁻¹ a_N for rigid contact (the Painlevé determinant), 1 for compliant contact
    pub(crate) a: f64,
    /// Thread sliding velocity v_t · q̇
    pub(crate) v_s: f64,
    /// Thread friction coefficient μ(s v_s)
    pub(crate) mu: f64,
}

impl Kernel {
    /// The closed form of the slipping right-hand side without the accelerations: N, the Painlevé
    /// determinant A, v_s and μ of an all-slipping mode (the event functions Flank, LiftOff and
    /// Painlevé read them at every step, the outputs at every communication point), or `None`
    /// for a shape that has no fast path.
    #[inline]
    pub(crate) fn slipping_contact(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
    ) -> Option<SlipContact> {
        self.slipping_shaped(t, y, info, exc, None)
    }

    /// [`Kernel::slipping`] for the shape (n, d) of this model, `None` for a shape without an
    /// instance (no model has one).
    #[inline(always)]
    pub(crate) fn slipping_shaped(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        dy: Option<&mut [f64; NY]>,
    ) -> Option<SlipContact> {
        // Compiled apart with and without end stops (§11.5): without them the closed form is the
        // code it was before they existed (the branch on them alone cost the loops their
        // vectorisation: 2 % more instructions in the stiff benchmark).
        Some(match (self.md.n, self.md.d, self.md.stops.is_some()) {
            (2, 1, false) => self.slipping::<2, 1, false>(t, y, info, exc, dy),
            (2, 2, false) => self.slipping::<2, 2, false>(t, y, info, exc, dy),
            (3, 2, false) => self.slipping::<3, 2, false>(t, y, info, exc, dy),
            (3, 3, false) => self.slipping::<3, 3, false>(t, y, info, exc, dy),
            (2, 1, true) => self.slipping::<2, 1, true>(t, y, info, exc, dy),
            (2, 2, true) => self.slipping::<2, 2, true>(t, y, info, exc, dy),
            (3, 2, true) => self.slipping::<3, 2, true>(t, y, info, exc, dy),
            (3, 3, true) => self.slipping::<3, 3, true>(t, y, info, exc, dy),
            _ => return None,
        })
    }

    /// The all-slipping closed form for a model with `N` coordinates and `D` independent ones
    /// (`N == md.n`, `D == md.d`, checked by the callers' dispatch), with end stops when `STOPS`
    /// (= `md.stops.is_some()`). Writes ẏ into `dy` when given, and returns the normal force N
    /// and, for rigid contact, A = w · M⁻¹ a_N (docs/physics.md §5.3, §5.4; 1 for compliant
    /// contact), as `solve_with` reports them, with v_s and μ.
    #[inline(always)]
    fn slipping<const N: usize, const D: usize, const STOPS: bool>(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        dy: Option<&mut [f64; NY]>,
    ) -> SlipContact {
        let md = &self.md;
        let mut q = [0.0; N];
        let mut qd = [0.0; N];
        // Without a rigid constraint (N == D, known at compile time) the coordinates are the
        // independent ones: B is the identity and Bᵀ M B = M diagonal (`ModelData::derive`), so
        // the two products with B and the one with its inverse mass matrix reduce to copies and
        // a scaling (the same numbers: the skipped terms are products with exact zeros).
        if N == D {
            q.copy_from_slice(&y[..N]);
            qd.copy_from_slice(&y[D..D + N]);
        } else {
            for i in 0..N {
                for k in 0..D {
                    q[i] += md.basis[k][i] * y[k];
                    qd[i] += md.basis[k][i] * y[D + k];
                }
            }
        }
        let (th_i, om_i) = self.motor(t, y, exc);
        let load = exc.load(t);
        let mut f = [0.0; N];
        let mut p_diss = 0.0;
        let mut v_s = 0.0;
        for i in 0..N {
            f[i] = info.f_coulomb[i] - (md.stiffness[i] * q[i] + md.damping[i] * qd[i]);
            p_diss += (md.damping[i] * qd[i] - info.f_coulomb[i]) * qd[i];
            v_s += md.v_t[i] * qd[i];
        }
        f[THETA] += md.k_coupling * th_i;
        f[X] += load;
        let p_in = md.k_coupling * (th_i - q[THETA]) * om_i + load * qd[X];
        if STOPS {
            if let Some(stops) = &md.stops {
                let (fs, el) = stops.force(info.mode.stop, q[X], qd[X]);
                f[X] += fs;
                p_diss += qd[X] * (el - fs);
            }
        }
        let s_t = info.s_thread;
        let mu = md.tustin.mu(s_t * v_s);
        // thread friction F_t = μ flank N s_t along −v_t
        let coef = mu * sgn(info.mode.flank) * s_t;
        let (normal, a) = if let Some(w) = md.law.constraint() {
            if let Some(half) = &md.preload {
                let ft = half.torque(mu * s_t);
                f[THETA] += ft;
                f[X] += half.preload;
                p_diss -= ft * qd[THETA] + half.preload * qd[X];
            }
            let mut a_n = [0.0; N];
            for i in 0..N {
                a_n[i] = md.v_n[i] - md.v_t[i] * coef;
            }
            let (a, wf) = rigid::projections(w, &md.mass, &a_n, &f);
            let normal = -wf / a;
            if dy.is_none() {
                return SlipContact { normal, a, v_s, mu };
            }
            for i in 0..N {
                f[i] += a_n[i] * normal;
            }
            p_diss += coef * normal * v_s;
            (normal, a)
        } else {
            let mut delta = 0.0;
            let mut ddelta = 0.0;
            for i in 0..N {
                delta -= md.v_n[i] * q[i];
                ddelta -= md.v_n[i] * qd[i];
            }
            let (nf, nel) = md.law.force(delta, ddelta, &info.mode);
            let ft = coef * nf;
            for i in 0..N {
                f[i] += md.v_n[i] * nf - md.v_t[i] * ft;
            }
            p_diss += ddelta * (nf - nel) + ft * v_s;
            (nf, 1.0)
        };
        let contact = SlipContact { normal, a, v_s, mu };
        let Some(dy) = dy else {
            return contact;
        };
        dy[..D].copy_from_slice(&y[D..2 * D]);
        if N == D {
            for k in 0..D {
                dy[D + k] = md.mhat_inv[k][k] * f[k];
            }
        } else {
            let mut bf = [0.0; D];
            for k in 0..D {
                for i in 0..N {
                    bf[k] += md.basis[k][i] * f[i];
                }
            }
            for k in 0..D {
                let mut acc = 0.0;
                for j in 0..D {
                    acc += md.mhat_inv[k][j] * bf[j];
                }
                dy[D + k] = acc;
            }
        }
        dy[2 * D] = p_diss;
        dy[2 * D + 1] = p_in;
        contact
    }
}
