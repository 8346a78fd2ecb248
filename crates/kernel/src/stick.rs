//! What the stuck groups constrain: which of them are imposed, the rank of their constraints,
//! the normal force during a stick of a rigid pair (docs/physics.md §5.7), and the statically
//! indeterminate stick with its interval test (§7.8).

use crate::data::{ElementLaw, ND, NG, NQ, THETA, X};
use crate::{Excitation, Kernel, Mode, Solution, NY};

impl Kernel {
    /// The stuck groups whose constraint is imposed, in order.
    pub(crate) fn imposed(&self, mode: &Mode) -> ([usize; NG], usize) {
        let mut s = [0usize; NG];
        let mut ns = 0;
        for g in 0..self.md.ng {
            if mode.slip[g] == 0 && mode.implied & (1 << g) == 0 {
                s[ns] = g;
                ns += 1;
            }
        }
        (s, ns)
    }

    /// Whether the stuck groups of `mode` have dependent constraints (then `implied` is needed).
    pub(crate) fn stuck_rank(&self, mode: &Mode) -> (usize, usize) {
        let md = &self.md;
        let mut rows = [[0.0; ND]; NG];
        let mut nr = 0;
        for g in 0..md.ng {
            if mode.slip[g] == 0 {
                rows[nr] = md.group_dir[g];
                nr += 1;
            }
        }
        // rank by elimination with a relative threshold
        let mut rank = 0;
        let mut used = [false; NG];
        let scale = rows[..nr]
            .iter()
            .flat_map(|r| r.iter())
            .fold(0.0f64, |a, b| a.max(b.abs()));
        for col in 0..md.d {
            let mut piv = None;
            let mut best = 1e-12 * scale;
            for (r, row) in rows[..nr].iter().enumerate() {
                if !used[r] && row[col].abs() > best {
                    best = row[col].abs();
                    piv = Some(r);
                }
            }
            if let Some(p) = piv {
                used[p] = true;
                rank += 1;
                let pr = rows[p];
                for (r, row) in rows[..nr].iter_mut().enumerate() {
                    if r != p {
                        let f = row[col] / pr[col];
                        for c in 0..md.d {
                            row[c] -= f * pr[c];
                        }
                    }
                }
            }
        }
        (rank, nr)
    }

    /// N, thread friction and N2 during a stick of the thread group with rigid contact. The
    /// stuck forces are statically indeterminate; the value reported is the one where every
    /// element of the group is at the same fraction κ of its breakaway capacity, κ found by
    /// Illinois on the group acceleration u̇(κ) (u̇(−1) ≥ 0 ≥ u̇(+1) while stuck). It satisfies
    /// the equations of motion and every friction capacity.
    pub(crate) fn stick_normal(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        exc: &Excitation,
    ) -> (f64, f64, f64) {
        let md = &self.md;
        let gt = md.group_of[md.thread];
        let mut m = *mode;
        m.implied = 0;
        // the flank: that of N with the group's friction switched off
        m.flank = 1;
        let s0 = self.solve_with(t, y, &m, exc, Some((gt, 0.0)));
        if s0.normal < 0.0 && md.preload.is_none() {
            m.flank = -1;
        }
        let ud = |kappa: f64| -> (f64, Solution) {
            let s = self.solve_with(t, y, &m, exc, Some((gt, kappa)));
            (md.group_velocity(gt, &s.pdd), s)
        };
        let (fa, sa) = ud(-1.0);
        let (fb, sb) = ud(1.0);
        let mut best = if fa.abs() < fb.abs() { sa } else { sb };
        if fa >= 0.0 && fb <= 0.0 {
            let f = |c: f64| {
                let (fc, sc) = ud(c);
                best = sc;
                fc
            };
            leadscrew_numerics::integrator::illinois(f, (-1.0, fa), (1.0, fb), 1e-13, 60);
        } else {
            // A heavy carriage (§5.4): where the effective inertia of a trial is negative, its
            // u̇ has the sign of the net force reversed. The breakaway function u̇ D(κ)/D(0),
            // the Cramer numerator (§5.5), has no such pole and keeps the bracket of a stick
            // (≥ 0 at κ = −1, ≤ 0 at +1); its root is where the net force balances.
            let d0 = s0.det;
            let b = |(u, s): (f64, Solution)| {
                if d0 == 0.0 || s.det == 0.0 {
                    (u, s)
                } else {
                    (u * s.det / d0, s)
                }
            };
            let (ba, _) = b((fa, sa));
            let (bb, _) = b((fb, sb));
            if ba >= 0.0 && bb <= 0.0 {
                let f = |c: f64| {
                    let (bc, sc) = b(ud(c));
                    best = sc;
                    bc
                };
                leadscrew_numerics::integrator::illinois(f, (-1.0, ba), (1.0, bb), 1e-13, 60);
            }
        }
        (best.normal, best.f_thread, best.n2)
    }

    /// The statically indeterminate stick of compliant models (all groups stuck, one more group
    /// than degrees of freedom): the reactions λ = λ0 + t z satisfy the force balance for every
    /// t; the stick holds while some t keeps every |λ_j| within its capacity. Returns the width
    /// of that admissible interval (negative: empty) and the thread reaction at its midpoint.
    /// A group without capacity (the threads while their normal force is zero: the load is on
    /// the nut's own friction) pins t to its zero reaction; the margin is then the least slack
    /// of the other groups there, which ends the stick when they can no longer hold, instead of
    /// an interval of width zero that is "at its end" for as long as N stays zero (a margin
    /// that is identically 0 fires wherever round-off first makes it negative, at the end of
    /// whatever integrator step, docs/physics.md §7.8).
    pub(crate) fn indeterminate_margin(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        exc: &Excitation,
    ) -> (f64, f64) {
        let md = &self.md;
        let d = md.d;
        // Applied forces with all groups held (no friction element slipping).
        let mut q = [0.0; NQ];
        let mut qd = [0.0; NQ];
        md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
        let (th_i, _) = self.motor(t, y, exc);
        let mut f = [0.0; NQ];
        for i in 0..md.n {
            f[i] = -md.stiffness[i] * q[i] - md.damping[i] * qd[i];
        }
        f[THETA] += md.k_coupling * th_i;
        f[X] += exc.load(t);
        if let Some(stops) = &md.stops {
            f[X] += stops.force(mode.stop, q[X], qd[X]).0;
        }
        let (delta, ddelta) = md.deflection(&q, &qd);
        let (nf, _) = md.law.force(delta, ddelta, mode);
        for i in 0..md.n {
            f[i] += md.v_n[i] * nf;
        }
        // Only the pattern of our models: d = 2, three single-element groups, p̈ = 0:
        // Σ_j g_j λ_j = f with g_j in R².
        if d != 2 || md.ng != 3 {
            return (-1.0, 0.0);
        }
        let g = |j: usize| md.group_reaction[j];
        let det2 = |a: [f64; NQ], b: [f64; NQ]| a[0] * b[1] - a[1] * b[0];
        let z = [det2(g(1), g(2)), -det2(g(0), g(2)), det2(g(0), g(1))];
        // particular solution with λ_k = 0 for the k of largest |z_k|
        let kz = (0..3)
            .max_by(|&a, &b| z[a].abs().total_cmp(&z[b].abs()))
            .unwrap_or(0);
        let (a, b) = match kz {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let dd = det2(g(a), g(b));
        let mut l0 = [0.0; 3];
        l0[a] = (f[0] * g(b)[1] - f[1] * g(b)[0]) / dd;
        l0[b] = (g(a)[0] * f[1] - g(a)[1] * f[0]) / dd;
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        let mut fixed_margin = f64::INFINITY;
        let zn = z.iter().map(|x| x * x).sum::<f64>().sqrt();
        let caps: [f64; 3] = std::array::from_fn(|j| {
            let el = (0..md.ne).find(|&e| md.group_of[e] == j);
            match el.map(|e| md.elements[e].law) {
                Some(ElementLaw::Coulomb(c)) => c,
                Some(ElementLaw::Thread) => md.tustin.mu_rest * nf.abs(),
                None => 0.0,
            }
        });
        let jt = md.group_of[md.thread];
        // a group without capacity whose reaction depends on t pins t
        if let Some(jp) = (0..3).find(|&j| caps[j] == 0.0 && z[j].abs() > 1e-14 * zn) {
            let tp = -l0[jp] / z[jp];
            let slack = (0..3)
                .filter(|&j| j != jp)
                .map(|j| caps[j] - (l0[j] + tp * z[j]).abs())
                .fold(f64::INFINITY, f64::min);
            return (slack, l0[jt] + tp * z[jt]);
        }
        for j in 0..3 {
            let cap = caps[j];
            if z[j].abs() <= 1e-14 * zn {
                fixed_margin = fixed_margin.min(cap - l0[j].abs());
            } else {
                let t1 = (-cap - l0[j]) / z[j];
                let t2 = (cap - l0[j]) / z[j];
                lo = lo.max(t1.min(t2));
                hi = hi.min(t1.max(t2));
            }
        }
        let width = (hi - lo) * zn;
        let margin = width.min(fixed_margin);
        let tm = 0.5 * (lo + hi);
        (margin, l0[jt] + tm * z[jt])
    }
}
