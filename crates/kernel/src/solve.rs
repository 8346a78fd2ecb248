//! The general solve of a mode (docs/physics.md §5.2): the accelerations, N and the reactions of
//! the stuck groups from one linear system, with one group optionally held at a fraction κ of its
//! breakaway capacities (the trials of §5.5 and the stick normal force of §5.7).

use crate::contact::rigid;
use crate::data::{ElementLaw, ND, NG, NQ, THETA, X};
use crate::{sgn, Excitation, Kernel, Mode, System, NY};

/// Everything the solve of one mode gives at one state.
#[derive(Clone, Copy, Debug, Default)]
pub struct Solution {
    /// Accelerations of the independent coordinates
    pub pdd: [f64; ND],
    /// N (rigid: the Lagrange multiplier; compliant: the contact law)
    pub normal: f64,
    /// Reactions of the stuck groups (along their reaction directions)
    pub react: [f64; NG],
    /// Determinant of the system (0: singular)
    pub det: f64,
    /// Thread friction force μ_s N while the threads slip (0 when stuck; see `Kernel::outputs`)
    pub f_thread: f64,
    /// Thread sliding velocity v_t · q̇
    pub v_s: f64,
    /// Friction coefficient used for the threads
    pub mu: f64,
    /// Dissipated power
    pub p_diss: f64,
    /// Input power τ θ̇_i + R ẋ
    pub p_in: f64,
    /// Normal force of the preloaded nut half (antibacklash)
    pub n2: f64,
}

impl Kernel {
    /// Solves the mode's linear system at state `y`, time `t`.
    #[inline]
    pub fn solve(&self, t: f64, y: &[f64; NY], mode: &Mode, exc: &Excitation) -> Solution {
        self.solve_with(t, y, mode, exc, None)
    }

    /// `solve`, with one group `(g, κ)` held neither stuck nor slipping: its elements push with
    /// κ ∈ [−1, 1] times their breakaway capacities (κ = ±1: the breakaway trials u̇₊ and u̇₋ of
    /// docs/physics.md §5.5; in between: a stick whose friction forces are the same fraction of
    /// their capacities, §5.7).
    pub fn solve_with(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        exc: &Excitation,
        frac: Option<(usize, f64)>,
    ) -> Solution {
        let md = &self.md;
        // Friction direction factor of each group: the held slip sign, or κ.
        let mut sig = [0.0; NG];
        for (g, sg) in sig.iter_mut().enumerate().take(md.ng) {
            *sg = sgn(mode.slip[g]);
        }
        let mut free = [false; NG];
        if let Some((g, kappa)) = frac {
            sig[g] = kappa;
            free[g] = true;
        }
        let (n, d) = (md.n, md.d);
        let mut q = [0.0; NQ];
        let mut qd = [0.0; NQ];
        md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
        let (th_i, om_i) = self.motor(t, y, exc);
        let load = exc.load(t);

        // Smooth applied forces f = b(t) − K q − C q̇.
        let mut f = [0.0; NQ];
        let mut p_diss = 0.0;
        for i in 0..n {
            f[i] = -md.stiffness[i] * q[i] - md.damping[i] * qd[i];
            p_diss += md.damping[i] * qd[i] * qd[i];
        }
        f[THETA] += md.k_coupling * th_i;
        f[X] += load;
        let tau = md.k_coupling * (th_i - q[THETA]);
        let p_in = tau * om_i + load * qd[X];
        // End stops (docs/physics.md §11.5): one more force on x, dissipating ẋ (F_el − F_s).
        if let Some(stops) = &md.stops {
            let (fs, el) = stops.force(mode.stop, q[X], qd[X]);
            f[X] += fs;
            p_diss += qd[X] * (el - fs);
        }

        // Thread sliding velocity and friction coefficient with the held sign.
        let v_s: f64 = (0..n).map(|i| md.v_t[i] * qd[i]).sum();
        let gt = md.group_of[md.thread];
        let s_t = md.alpha[md.thread].signum() * sig[gt];
        // with κ the group is at rest (v_s = 0): μ(0) whatever κ is
        let mu = if free[gt] {
            md.tustin.mu_rest
        } else {
            md.tustin.mu(s_t * v_s)
        };

        // Contact.
        let rigid = self.is_rigid();
        let mut normal = 0.0;
        if !rigid {
            let (delta, ddelta) = md.deflection(&q, &qd);
            let (nf, nel) = md.law.force(delta, ddelta, mode);
            normal = nf;
            for i in 0..n {
                f[i] += md.v_n[i] * nf;
            }
            p_diss += ddelta * (nf - nel);
        }

        // Slipping friction elements; a_n is the column of the unknown N (rigid contact).
        let mut a_n = [0.0; NQ];
        if rigid {
            a_n[..n].copy_from_slice(&md.v_n[..n]);
        }
        let mut f_thread = 0.0;
        for j in 0..md.ne {
            let e = &md.elements[j];
            let gi = md.group_of[j];
            if sig[gi] == 0.0 {
                continue;
            }
            let s_j = md.alpha[j].signum() * sig[gi];
            let u_j: f64 = (0..n).map(|i| e.g[i] * qd[i]).sum();
            match e.law {
                ElementLaw::Coulomb(cap) => {
                    for i in 0..n {
                        f[i] -= e.g[i] * cap * s_j;
                    }
                    p_diss += cap * s_j * u_j;
                }
                ElementLaw::Thread if rigid => {
                    // F_t = μ |N| s = μ flank N s: linear in the unknown N.
                    let coef = mu * sgn(mode.flank) * s_j;
                    for i in 0..n {
                        a_n[i] -= e.g[i] * coef;
                    }
                }
                ElementLaw::Thread => {
                    let ft = mu * sgn(mode.flank) * normal * s_j;
                    f_thread = ft;
                    for i in 0..n {
                        f[i] -= e.g[i] * ft;
                    }
                    p_diss += ft * u_j;
                }
            }
        }
        // Preloaded half of the antibacklash nut (5.4): generalized force (−r_m ξ2 P, +P).
        let mut n2 = 0.0;
        if let Some(half) = &md.preload {
            let ms = mu * s_t;
            n2 = half.normal(ms);
            let preload_f = half.force(ms);
            for i in 0..n {
                f[i] += preload_f[i];
                p_diss -= preload_f[i] * qd[i];
            }
        }

        // Unknowns: p̈ (d), N (rigid), one reaction per imposed stuck group.
        let (mut stuck, mut ns) = self.imposed(mode);
        if let Some((g, _)) = frac {
            if let Some(k) = stuck[..ns].iter().position(|&x| x == g) {
                stuck.copy_within(k + 1..ns, k);
                ns -= 1;
            }
        }
        if ns == 0 {
            // No stuck group: closed form. Rigid contact: w · q̈ = 0 with q̈ = B p̈ gives
            // N = −(w · M⁻¹ F)/A, A = w · M⁻¹ a_N (docs/physics.md §5.3, §5.4), and then
            // p̈ = (Bᵀ M B)⁻¹ Bᵀ (F + a_N N). "det" is A here: it is only ever compared with a
            // det0 from this same branch (the Painlevé function det/det0 = A/A(μ = 0)).
            let mut det = 1.0;
            if let Some(w) = md.law.constraint() {
                let (a, wf) = rigid::projections(w, &md.mass, &a_n[..n], &f[..n]);
                det = a;
                if a == 0.0 || !a.is_finite() {
                    return Solution {
                        det: 0.0,
                        v_s,
                        mu,
                        p_diss,
                        p_in,
                        n2,
                        ..Default::default()
                    };
                }
                normal = -wf / a;
                for i in 0..n {
                    f[i] += a_n[i] * normal;
                }
            }
            let mut bf = [0.0; ND];
            for k in 0..d {
                bf[k] = (0..n).map(|i| md.basis[k][i] * f[i]).sum();
            }
            let mut sol = Solution {
                det,
                v_s,
                mu,
                p_diss,
                p_in,
                n2,
                normal,
                ..Default::default()
            };
            for k in 0..d {
                sol.pdd[k] = (0..d).map(|j| md.mhat_inv[k][j] * bf[j]).sum();
            }
            if rigid && sig[gt] != 0.0 {
                f_thread = mu * sgn(mode.flank) * normal * s_t;
                let u_t: f64 = (0..n).map(|i| md.v_t[i] * qd[i]).sum();
                sol.p_diss += f_thread * u_t;
            }
            sol.f_thread = f_thread;
            return sol;
        }
        let r = usize::from(rigid);
        let mut sys = System::new(d + r + ns);
        for i in 0..n {
            sys.a[i][..d].copy_from_slice(&md.mb[i][..d]);
            if rigid {
                sys.a[i][d] = -a_n[i];
            }
            for (k, &g) in stuck[..ns].iter().enumerate() {
                sys.a[i][d + r + k] = md.group_reaction[g][i];
            }
            sys.b[i] = f[i];
        }
        for (k, &g) in stuck[..ns].iter().enumerate() {
            sys.a[n + k][..d].copy_from_slice(&md.group_dir[g][..d]);
        }
        let det = sys.solve();
        let mut sol = Solution {
            det,
            v_s,
            mu,
            p_diss,
            p_in,
            n2,
            ..Default::default()
        };
        if det == 0.0 {
            return sol;
        }
        sol.pdd[..d].copy_from_slice(&sys.b[..d]);
        if rigid {
            normal = sys.b[d];
            if sig[gt] != 0.0 {
                f_thread = mu * sgn(mode.flank) * normal * s_t;
                let u_t: f64 = (0..n).map(|i| md.v_t[i] * qd[i]).sum();
                sol.p_diss += f_thread * u_t;
            }
        }
        for (k, &g) in stuck[..ns].iter().enumerate() {
            sol.react[g] = sys.b[d + r + k];
        }
        sol.normal = normal;
        sol.f_thread = f_thread;
        sol
    }
}
