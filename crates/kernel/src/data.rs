//! The generic description of a lead screw model that the kernel solves (docs/physics.md §3):
//! coordinates q, diagonal M, f = b(t) − K q − C q̇, contact directions v_n and v_t, the contact
//! law, the friction elements with their groups, the antibacklash half (§4.2) and the end stops
//! (§11.5).
//!
//! A model (crates/models/src/defs.rs, §4) only fills one [`ModelData`]; everything derived from
//! it (independent coordinates of a rigid pair, friction groups) is computed here, generically.

pub use crate::contact::ContactLaw;
pub use crate::limits::{ND, NE, NG, NQ};
pub use crate::preload::PreloadedHalf;
pub use crate::stops::EndStops;

/// Index of θ (screw rotation) in q; the coupling acts on it.
pub const THETA: usize = 0;
/// Index of x (nut position) in q; the load acts on it.
pub const X: usize = 1;

/// The Tustin friction law (5.1) of the threads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tustin {
    /// μ̃1: value at rest (breakaway)
    pub mu_rest: f64,
    /// μ̃2: Stribeck drop
    pub mu_drop: f64,
    /// μ̃3: viscous slope, s/m
    pub mu_visc: f64,
    /// v0: Stribeck velocity, m/s
    pub v0: f64,
}

/// How far beyond the mode's domain, in Stribeck velocities, the Tustin law keeps its
/// exponential (docs/physics.md §2.4): past it, e^x continues along its tangent.
pub const STRIBECK_CONTINUATION: f64 = 10.0;

impl Tustin {
    /// μ at sliding speed `speed` = s · v_s, with s the sign held by the mode (so that the law
    /// extends smoothly a little beyond the mode's domain, docs/physics.md §2.4, §5.1).
    ///
    /// Beyond the domain (`speed` < 0) the exponential of the Stribeck term grows; past
    /// [`STRIBECK_CONTINUATION`] Stribeck velocities it continues along its tangent there
    /// (C¹), so that μ stays finite for every finite speed: a Model Exchange master may hand
    /// the mode a state far past its slip stop (a fixed step over it), where e^x would
    /// overflow at 709 v0.
    #[inline(always)]
    pub fn mu(&self, speed: f64) -> f64 {
        let x = -speed / self.v0;
        // Past 54 ln 2 ≈ 37.43 Stribeck velocities, e^x < 2^-54 is below half an ulp of 1, so
        // e^x − 1 rounds to exactly −1: skipping exp changes no bit of μ and saves its cost at
        // every stage of fast sliding.
        let stribeck = if x < -37.5 {
            -1.0
        } else if x > STRIBECK_CONTINUATION {
            STRIBECK_CONTINUATION.exp() * (1.0 + (x - STRIBECK_CONTINUATION)) - 1.0
        } else {
            x.exp() - 1.0
        };
        self.mu_rest + self.mu_drop * stribeck + self.mu_visc * speed
    }
}

/// What limits the force of a friction element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ElementLaw {
    /// The threads: capacity μ(v_s) |N|.
    Thread,
    /// A Coulomb element with constant capacity (T0 of the supports, F0 of the nut bearing).
    Coulomb(f64),
}

/// What a friction element is, for the outputs `mode_support` and `mode_nut`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ElementRole {
    /// Thread friction
    Thread,
    /// Screw supports (T0)
    Support,
    /// Nut bearing (F0)
    Nut,
}

/// A friction element j: slip velocity u_j = g_j · q̇, force F_j entering as −g_j F_j.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Element {
    /// g_j
    pub g: [f64; NQ],
    /// Force law
    pub law: ElementLaw,
    /// What it is
    pub role: ElementRole,
}

/// The motor's rotor of the torque drive (docs/physics.md §3.9): J_m θ̈_i = τ_m − k(θ_i − θ) −
/// c_m θ̇_i, integrated beside the mode's coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotor {
    /// J_m, kg m²
    pub inertia: f64,
    /// c_m, N m s/rad
    pub damping: f64,
}

/// One model as the kernel sees it, with everything derived from it.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelData {
    /// Number of generalized coordinates
    pub n: usize,
    /// Diagonal of M
    pub mass: [f64; NQ],
    /// The parameters behind the diagonal of M, as a master sets them (I, m, then m1 or I2):
    /// the messages name them
    pub mass_names: [&'static str; NQ],
    /// Diagonal of K in f = b(t) − K q − C q̇ (k on θ, k1 on x1, k2 on θ2)
    pub stiffness: [f64; NQ],
    /// Diagonal of C (c on θ, c_x on x, c1 on x1, c2 on θ2)
    pub damping: [f64; NQ],
    /// Coupling stiffness k: b_θ = k θ_i
    pub k_coupling: f64,
    /// The motor's rotor, in torque drive: θ_i is then a state (§3.9), not the excitation's
    pub rotor: Option<Rotor>,
    /// v_n
    pub v_n: [f64; NQ],
    /// v_t
    pub v_t: [f64; NQ],
    /// Contact law
    pub law: ContactLaw,
    /// Friction law of the threads
    pub tustin: Tustin,
    /// Friction elements (first `ne`)
    pub elements: [Element; NE],
    /// Number of friction elements
    pub ne: usize,
    /// The preloaded second half of the antibacklash nut (5.4), if the model has one
    pub preload: Option<PreloadedHalf>,
    /// The end stops of the nut's travel (docs/physics.md §11.5), if they are on
    pub stops: Option<EndStops>,
    /// r_m
    pub r_m: f64,
    /// tan λ
    pub tan_l: f64,
    /// Scale of each coordinate for the integrator's absolute tolerance (rad or m)
    pub scale: [f64; NQ],

    // ---- derived by `derive`
    /// Number of independent coordinates p
    pub d: usize,
    /// q = B p: column k of B is `basis[k]`
    pub basis: [[f64; NQ]; ND],
    /// M B, row i, column k
    pub mb: [[f64; ND]; NQ],
    /// Number of friction groups
    pub ng: usize,
    /// Group of each element
    pub group_of: [usize; NE],
    /// u_j = alpha_j u_G
    pub alpha: [f64; NE],
    /// Reduced slip direction of each group: u_G = ĝ_G · ṗ
    pub group_dir: [[f64; ND]; NG],
    /// Full-space direction of a stuck group's reaction (its first element's g)
    pub group_reaction: [[f64; NQ]; NG],
    /// Index of the thread element
    pub thread: usize,
    /// (Bᵀ M B)⁻¹, the inverse reduced mass matrix (for the closed-form solve without stuck
    /// groups)
    pub mhat_inv: [[f64; ND]; ND],
}

fn dot(a: &[f64; NQ], b: &[f64; NQ], n: usize) -> f64 {
    (0..n).map(|i| a[i] * b[i]).sum()
}

impl ModelData {
    /// Computes the independent coordinates and the friction groups. Errors name what is
    /// degenerate (these come from parameters that validation lets through only by mistake).
    pub fn derive(mut self) -> Result<ModelData, String> {
        let n = self.n;
        // Independent coordinates: with a rigid pair, x is eliminated through w · q = 0;
        // otherwise p = q.
        if let Some(half) = &self.preload {
            if !self.law.is_rigid() {
                return Err("a preloaded nut half needs rigid thread contact".into());
            }
            if half.r_m != self.r_m || half.tan_l != self.tan_l {
                return Err("the preloaded nut half has other threads than the model".into());
            }
        }
        let (d, basis) = self.law.basis(n)?;
        self.d = d;
        self.basis = basis;
        self.mb = [[0.0; ND]; NQ];
        for i in 0..n {
            for k in 0..d {
                self.mb[i][k] = self.mass[i] * self.basis[k][i];
            }
        }
        // (Bᵀ M B)⁻¹ by solving for the columns of the identity
        let mut mhat = [[0.0; ND]; ND];
        for a in 0..d {
            for b in 0..d {
                mhat[a][b] = (0..n).map(|i| self.basis[a][i] * self.mb[i][b]).sum();
            }
        }
        self.mhat_inv = [[0.0; ND]; ND];
        for col in 0..d {
            let mut sys = crate::System::new(d);
            for a in 0..d {
                sys.a[a][..d].copy_from_slice(&mhat[a][..d]);
            }
            sys.b[col] = 1.0;
            if sys.solve() == 0.0 {
                return Err("singular reduced mass matrix".into());
            }
            for a in 0..d {
                self.mhat_inv[a][col] = sys.b[a];
            }
        }
        // Friction groups: elements whose reduced directions B^T g_j are parallel slip together
        // (docs/physics.md §3.6). The grouping follows from g_j and w only.
        let reduced = |g: &[f64; NQ]| -> [f64; ND] {
            let mut r = [0.0; ND];
            for (k, rk) in r.iter_mut().enumerate().take(d) {
                *rk = dot(g, &self.basis[k], n);
            }
            r
        };
        self.ng = 0;
        self.thread = usize::MAX;
        for j in 0..self.ne {
            if self.elements[j].law == ElementLaw::Thread {
                self.thread = j;
            }
            let gj = reduced(&self.elements[j].g);
            let nj: f64 = gj.iter().map(|x| x * x).sum::<f64>().sqrt();
            if nj == 0.0 {
                return Err(format!("friction element {j} cannot slip"));
            }
            let mut found = None;
            for gi in 0..self.ng {
                let gd = &self.group_dir[gi];
                let ngd: f64 = gd.iter().map(|x| x * x).sum::<f64>().sqrt();
                let c: f64 = (0..d).map(|k| gd[k] * gj[k]).sum::<f64>() / (ngd * nj);
                if (c.abs() - 1.0).abs() < 1e-12 {
                    found = Some((gi, c.signum() * nj / ngd));
                    break;
                }
            }
            match found {
                Some((gi, a)) => {
                    self.group_of[j] = gi;
                    self.alpha[j] = a;
                }
                None => {
                    let gi = self.ng;
                    self.ng += 1;
                    self.group_dir[gi] = gj;
                    self.group_reaction[gi] = self.elements[j].g;
                    self.group_of[j] = gi;
                    self.alpha[j] = 1.0;
                }
            }
        }
        if self.thread == usize::MAX {
            return Err("no thread friction element".into());
        }
        Ok(self)
    }

    /// q and q̇ from the independent coordinates.
    #[inline]
    pub fn expand(&self, p: &[f64], pd: &[f64], q: &mut [f64; NQ], qd: &mut [f64; NQ]) {
        for i in 0..self.n {
            let mut a = 0.0;
            let mut b = 0.0;
            for k in 0..self.d {
                a += self.basis[k][i] * p[k];
                b += self.basis[k][i] * pd[k];
            }
            q[i] = a;
            qd[i] = b;
        }
    }

    /// Slip velocity of group `gi` at independent velocities ṗ.
    #[inline]
    pub fn group_velocity(&self, gi: usize, pd: &[f64]) -> f64 {
        (0..self.d).map(|k| self.group_dir[gi][k] * pd[k]).sum()
    }

    /// The group of the element with this role, if the model has one.
    pub fn group_with_role(&self, role: ElementRole) -> Option<usize> {
        (0..self.ne)
            .find(|&j| self.elements[j].role == role)
            .map(|j| self.group_of[j])
    }

    /// The preload P of the antibacklash half, 0 without one.
    #[inline]
    pub fn preload_force(&self) -> f64 {
        self.preload.map_or(0.0, |half| half.preload)
    }

    /// The nut position x and its rate from the independent coordinates and velocities (x = q_X
    /// of q = B p).
    #[inline]
    pub fn axial(&self, p: &[f64], pd: &[f64]) -> (f64, f64) {
        let mut x = 0.0;
        let mut xd = 0.0;
        for k in 0..self.d {
            x += self.basis[k][X] * p[k];
            xd += self.basis[k][X] * pd[k];
        }
        (x, xd)
    }

    /// Thread deflection δ = −v_n · q and its rate.
    #[inline]
    pub fn deflection(&self, q: &[f64; NQ], qd: &[f64; NQ]) -> (f64, f64) {
        (-dot(&self.v_n, q, self.n), -dot(&self.v_n, qd, self.n))
    }
}

#[cfg(test)]
mod tests {
    use super::Tustin;

    /// The shortcut past 37.5 Stribeck velocities gives μ bit for bit as the full formula does.
    #[test]
    fn tustin_shortcut_is_bit_identical() {
        let law = Tustin {
            mu_rest: 0.2,
            mu_drop: 0.08,
            mu_visc: 0.002,
            v0: 0.005,
        };
        let full =
            |v: f64| law.mu_rest + law.mu_drop * ((-v / law.v0).exp() - 1.0) + law.mu_visc * v;
        let mut v = 0.9 * 37.5 * law.v0;
        while v < 1e3 {
            assert_eq!(law.mu(v).to_bits(), full(v).to_bits(), "speed {v}");
            v *= 1.0001;
        }
        // and on the other side of the threshold the exponential is still used
        assert!(law.mu(30.0 * law.v0) != law.mu_rest - law.mu_drop + law.mu_visc * 30.0 * law.v0);
    }
}
