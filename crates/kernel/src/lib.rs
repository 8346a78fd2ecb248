//! The generic non-smooth solver of MODELS.md: for a model given as [`data::ModelData`], the
//! accelerations in a mode (which friction groups slip and in which direction, which flank
//! carries N), the event functions that tell when the mode stops being valid, and the decision
//! of the new mode at an event (stick/breakaway rule, flank choice, kinematic constraint
//! instability). It knows nothing of FMI and nothing of a particular model.
//!
//! Every sign in the equations is held by the [`Mode`]: between events the right-hand side is
//! smooth and may be evaluated slightly beyond the mode's domain (as the trial stages of an
//! adaptive step do); consistency is tested only where a mode is decided.

#![forbid(unsafe_code)]
// The numerics index several parallel fixed-size arrays in one loop (q, q̇, M, g_j, stages);
// iterator chains would hide which index runs over what.
#![allow(clippy::needless_range_loop)]

pub mod data;
pub mod simulation;

use data::{ContactLaw, ElementLaw, ModelData, ND, NG, NQ, THETA, X};

/// Largest number of unknowns of one mode's linear system: the accelerations of the
/// independent coordinates and the reactions of the stuck groups.
pub const MAXN: usize = ND + NG;

/// A mode's linear system.
type System = leadscrew_numerics::linalg::System<MAXN>;

/// Length of the integrator state: p, ṗ, dissipated energy, input work.
pub const NY: usize = 2 * ND + 2;
/// Largest number of event functions of one mode.
pub const NEV: usize = 16;

/// The discrete state between events.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Mode {
    /// Per friction group: +1 slipping forward, −1 backward, 0 stuck.
    pub slip: [i8; NG],
    /// Sign of N held by the mode: ±1; 0 only with compliant contact when N ≡ 0 (backlash gap,
    /// or a pulling force clamped to zero).
    pub flank: i8,
    /// Backlash: +1 / −1 in contact on the upper / lower flank (|δ| > δ_b/2), 0 in the gap.
    /// Unused (0) for the other laws.
    pub side: i8,
    /// Bit G set: group G is stuck but its constraint is implied by the other stuck groups
    /// (a statically indeterminate stick, handled by [`Kernel`]'s interval test).
    pub implied: u8,
}

/// What an event function watches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// A slipping group's velocity reaches zero.
    SlipStop(usize),
    /// A stuck group's breakaway acceleration in direction ±1 changes sign.
    Breakaway(usize, i8),
    /// N changes sign (the load moves to the other flank).
    Flank,
    /// The effective inertia (A of MODELS.md) vanishes: kinematic constraint instability.
    Painleve,
    /// The main half of the antibacklash nut lifts off (N1 → 0).
    LiftOff,
    /// Backlash contact begins or ends (|δ| − δ_b/2 crosses zero), on side +1 or −1.
    Contact(i8),
    /// A clamped (pulling) backlash contact force would push again.
    Unclamp,
    /// The statically indeterminate stick has no admissible friction forces any more.
    Indeterminate,
}

impl EventKind {
    /// Number of distinct [`EventKind::restart_slot`]s.
    pub const SLOTS: usize = 3 * NG + 7;

    /// A number per kind of event, group and direction (< [`EventKind::SLOTS`]): the integrator
    /// keeps the step size that suited the last restart after each (its restart hints), since
    /// the events of one kind tend to start the same motion again (each breakaway of a
    /// stick-slip cycle the same slip).
    pub fn restart_slot(self) -> usize {
        let g = |g: usize| g.min(NG - 1);
        match self {
            EventKind::SlipStop(i) => g(i),
            EventKind::Breakaway(i, dir) => NG + 2 * g(i) + usize::from(dir < 0),
            EventKind::Flank => 3 * NG,
            EventKind::Contact(side) => 3 * NG + 1 + usize::from(side < 0),
            EventKind::Unclamp => 3 * NG + 3,
            EventKind::Indeterminate => 3 * NG + 4,
            EventKind::Painleve => 3 * NG + 5,
            EventKind::LiftOff => 3 * NG + 6,
        }
    }
}

/// A mode with its event functions and the constants the right-hand side needs.
#[derive(Clone, Copy, Debug)]
pub struct ModeInfo {
    /// The mode
    pub mode: Mode,
    /// Event functions of the mode; each is > 0 inside the mode's domain
    pub events: [EventKind; NEV],
    /// Number of event functions
    pub nev: usize,
    /// Determinant of the mode's system with μ = 0 (normalises the Painlevé event function)
    pub det0: f64,
    /// The stuck groups hold every degree of freedom: the drive is at rest, p̈ = 0.
    pub frozen: bool,
    /// No group is stuck: the right-hand side takes the closed form (`Kernel::slipping`).
    pub slipping: bool,
    /// Σ −g_j F_j^max s_j over the slipping Coulomb elements (constant in the mode)
    pub f_coulomb: [f64; NQ],
    /// Sign of the thread slip velocity held by the mode (0: threads stuck)
    pub s_thread: f64,
    /// In a frozen mode: the breakaway function of group g in direction ±1 as an affine
    /// function of the excitation (see [`FrozenTrial`]), at slot [`trial_slot`]; unused otherwise
    pub trials: [FrozenTrial; 2 * NG],
}

/// Slot of the breakaway function of group `g` in direction `dir` in [`ModeInfo::trials`].
#[inline]
pub fn trial_slot(g: usize, dir: i8) -> usize {
    2 * g + usize::from(dir < 0)
}

/// What the all-slipping closed form gives besides the accelerations.
#[derive(Clone, Copy, Debug)]
pub struct SlipContact {
    /// N
    normal: f64,
    /// A = w · M⁻¹ a_N for rigid contact (the Painlevé determinant), 1 for compliant contact
    a: f64,
    /// Thread sliding velocity v_t · q̇
    v_s: f64,
    /// Thread friction coefficient μ(s v_s)
    mu: f64,
}

/// The breakaway function of a stuck group while the whole drive is at rest (a frozen mode),
/// as an affine function of θ_i and R. At rest the state is constant, and the trial systems
/// (κ = ±1) and their determinants depend on time only through the right-hand side f, which is
/// affine in θ_i and R; so are u̇± and the N of each trial. The coefficients are taken at mode
/// entry from three solves (unit steps in θ_i and R; the functions are affine, so the steps
/// are exact but for round-off), and an event evaluation is then a few multiplications instead
/// of two or three linear solves. The flank choice of `Kernel::trial` is replayed on the
/// affine N.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrozenTrial {
    /// θ_i and R of the base point
    base: [f64; 2],
    /// Per flank tried (0: the first, 1: the other): u̇ at the base, ∂/∂θ_i, ∂/∂R
    ud: [[f64; 3]; 2],
    /// The same for the trial's N
    normal: [[f64; 3]; 2],
    /// Determinant of each flank's trial system
    det: [f64; 2],
    /// Flank sign of each trial
    sign: [f64; 2],
    /// Number of flanks tried (1, or 2 for the thread group of a rigid pair without preload)
    flanks: usize,
    /// Determinant with κ = 0 (the normaliser of `Kernel::breakaway`)
    d0: f64,
}

impl FrozenTrial {
    /// The value `Kernel::breakaway` gives at excitation values θ_i = `th`, R = `load`.
    #[inline]
    pub fn eval(&self, th: f64, load: f64) -> f64 {
        let (dt, dr) = (th - self.base[0], load - self.base[1]);
        let at = |c: &[f64; 3]| c[0] + c[1] * dt + c[2] * dr;
        let k = if self.flanks == 1 || self.sign[0] * at(&self.normal[0]) >= 0.0 {
            0
        } else if self.sign[1] * at(&self.normal[1]) >= 0.0 {
            1
        } else {
            0 // neither flank consistent: as `trial`, the first
        };
        let ud = at(&self.ud[k]);
        if self.d0 == 0.0 || self.det[k] == 0.0 {
            ud
        } else {
            ud * self.det[k] / self.d0
        }
    }
}

/// Prescribed motor angle θ_i(t) = a0 + a1 τ + a2 τ² and load R(t) = r0 + r1 τ, τ = t − t0,
/// within one communication step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Excitation {
    /// Start of the step
    pub t0: f64,
    /// θ_i coefficients
    pub theta: [f64; 3],
    /// R coefficients
    pub load: [f64; 2],
}

impl Excitation {
    /// θ_i and θ̇_i at t.
    #[inline]
    pub fn theta_i(&self, t: f64) -> (f64, f64) {
        let tau = t - self.t0;
        (
            self.theta[0] + tau * (self.theta[1] + tau * self.theta[2]),
            self.theta[1] + 2.0 * tau * self.theta[2],
        )
    }

    /// R at t.
    #[inline]
    pub fn load(&self, t: f64) -> f64 {
        self.load[0] + (t - self.t0) * self.load[1]
    }
}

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

/// Why the kernel cannot go on.
#[derive(Clone, Debug, PartialEq)]
pub enum KernelError {
    /// No or two consistent N (MODELS.md, Painlevé).
    Painleve {
        /// Time
        t: f64,
        /// Flank sign in play
        flank: i8,
        /// Effective inertia I − r_m² tan λ ξ m (generalised), kg m²
        inertia: f64,
        /// What was found
        what: &'static str,
    },
    /// The antibacklash main half lost contact.
    LiftOff {
        /// Time
        t: f64,
        /// Load R
        load: f64,
        /// Preload P
        preload: f64,
    },
    /// Both slip directions are consistent for a group.
    Ambiguous {
        /// Time
        t: f64,
        /// Group
        group: usize,
    },
    /// No consistent mode at all (should not happen for valid parameters).
    NoMode {
        /// Time
        t: f64,
    },
}

impl std::fmt::Display for KernelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            KernelError::Painleve { t, flank, inertia, what } => write!(
                f,
                "kinematic constraint instability at t = {t:.15} s: {what} for the thread normal force (flank sign {flank:+}); effective inertia I - r_m^2 tan(lambda) xi m = {inertia:.6e} kg.m2 for that sign (rigid thread contact needs it > 0)"
            ),
            KernelError::LiftOff { t, load, preload } => write!(
                f,
                "antibacklash contact lost at t = {t:.15} s: the main nut half lifts off its flank (N1 -> 0) under the load F_load = {load} N against the preload P = {preload} N; the model (5.4) holds only while N1 > 0"
            ),
            KernelError::Ambiguous { t, group } => write!(
                f,
                "ambiguous friction mode at t = {t:.15} s: friction group {group} could break away in both directions"
            ),
            KernelError::NoMode { t } => {
                write!(f, "no consistent friction mode at t = {t:.15} s")
            }
        }
    }
}

/// The kernel of one instance: the model data plus scratch nothing (it is `Copy`-cheap to call).
#[derive(Clone, Debug, PartialEq)]
pub struct Kernel {
    /// The model
    pub md: ModelData,
}

/// Everything an FMU reports at a state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outputs {
    /// q
    pub q: [f64; NQ],
    /// q̇
    pub qd: [f64; NQ],
    /// N (physical: during stick the admissible value described in `Kernel::outputs`)
    pub normal: f64,
    /// Thread friction force
    pub f_thread: f64,
    /// Thread sliding velocity
    pub v_s: f64,
    /// Coupling torque k (θ_i − θ)
    pub tau: f64,
    /// Stored energy
    pub e_stored: f64,
    /// Thread deflection (compliant)
    pub delta: f64,
    /// Preloaded half's normal force (antibacklash)
    pub n2: f64,
    /// Whether a flank is in contact
    pub in_contact: bool,
}

#[inline]
fn sgn(x: i8) -> f64 {
    f64::from(x)
}

impl Kernel {
    /// A kernel for this model.
    pub fn new(md: ModelData) -> Kernel {
        Kernel { md }
    }

    /// Number of integrator states.
    pub fn ny(&self) -> usize {
        2 * self.md.d + 2
    }

    fn is_rigid(&self) -> bool {
        matches!(self.md.law, ContactLaw::Rigid { .. })
    }

    /// The stuck groups whose constraint is imposed, in order.
    fn imposed(&self, mode: &Mode) -> ([usize; NG], usize) {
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

    /// Compliant contact force N and its elastic part at deflection δ, δ̇ in `mode`.
    #[inline(always)]
    fn contact_force(&self, delta: f64, ddelta: f64, mode: &Mode) -> (f64, f64) {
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
    fn contact_factor(&self, delta: f64, ddelta: f64, side: i8) -> f64 {
        match self.md.law {
            ContactLaw::Rigid { .. } => 0.0,
            ContactLaw::Linear { kc, cc } => kc * delta + cc * ddelta,
            ContactLaw::Backlash {
                kc, cc, half_gap, ..
            } => kc * (delta - sgn(side) * half_gap) + cc * ddelta,
        }
    }

    /// Solves the mode's linear system at state `y`, time `t`.
    #[inline]
    pub fn solve(&self, t: f64, y: &[f64; NY], mode: &Mode, exc: &Excitation) -> Solution {
        self.solve_with(t, y, mode, exc, None)
    }

    /// `solve`, with one group `(g, κ)` held neither stuck nor slipping: its elements push with
    /// κ ∈ [−1, 1] times their breakaway capacities (κ = ±1: the breakaway trials of MODELS.md,
    /// u̇₊ and u̇₋; in between: a stick whose friction forces are the same fraction of their
    /// capacities).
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
        let (th_i, om_i) = exc.theta_i(t);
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
            let (nf, nel) = self.contact_force(delta, ddelta, mode);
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
        let mut preload_f = [0.0; NQ];
        if md.preload > 0.0 {
            let ms = mu * s_t;
            let xi2 = (ms + md.tan_l) / (1.0 - ms * md.tan_l);
            let cl = 1.0 / (1.0 + md.tan_l * md.tan_l).sqrt();
            n2 = md.preload / (cl - ms * md.tan_l * cl);
            preload_f[THETA] = -md.r_m * xi2 * md.preload;
            preload_f[X] = md.preload;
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
            // N = −(w · M⁻¹ F)/A, A = w · M⁻¹ a_N (MODELS.md, Painlevé), and then
            // p̈ = (Bᵀ M B)⁻¹ Bᵀ (F + a_N N). "det" is A here: it is only ever compared with a
            // det0 from this same branch (the Painlevé function det/det0 = A/A(μ = 0)).
            let mut det = 1.0;
            if let ContactLaw::Rigid { w } = md.law {
                let mut a = 0.0;
                let mut wf = 0.0;
                for i in 0..n {
                    let wi = w[i] / md.mass[i];
                    a += wi * a_n[i];
                    wf += wi * f[i];
                }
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
        // is kept short, and compiled once per shape (n, d) of the models (`slipping::<N, D>`),
        // so that its loops have fixed lengths.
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

    /// The closed form of the slipping right-hand side without the accelerations: N, the Painlevé
    /// determinant A, v_s and μ of an all-slipping mode (the event functions Flank, LiftOff and
    /// Painlevé read them at every step, the outputs at every communication point), or `None`
    /// for a shape that has no fast path.
    #[inline]
    fn slipping_contact(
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
    fn slipping_shaped(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        dy: Option<&mut [f64; NY]>,
    ) -> Option<SlipContact> {
        Some(match (self.md.n, self.md.d) {
            (2, 1) => self.slipping::<2, 1>(t, y, info, exc, dy),
            (2, 2) => self.slipping::<2, 2>(t, y, info, exc, dy),
            (3, 2) => self.slipping::<3, 2>(t, y, info, exc, dy),
            (3, 3) => self.slipping::<3, 3>(t, y, info, exc, dy),
            _ => return None,
        })
    }

    /// The all-slipping closed form for a model with `N` coordinates and `D` independent ones
    /// (`N == md.n`, `D == md.d`, checked by the callers' dispatch). Writes ẏ into `dy` when
    /// given, and returns the normal force N and, for rigid contact, A = w · M⁻¹ a_N
    /// (MODELS.md, Painlevé; 1 for compliant contact), as `solve_with` reports them, with v_s
    /// and μ.
    #[inline(always)]
    fn slipping<const N: usize, const D: usize>(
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
        let (th_i, om_i) = exc.theta_i(t);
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
        let s_t = info.s_thread;
        let mu = md.tustin.mu(s_t * v_s);
        // thread friction F_t = μ flank N s_t along −v_t
        let coef = mu * sgn(info.mode.flank) * s_t;
        let (normal, a) = match md.law {
            ContactLaw::Rigid { w } => {
                if md.preload > 0.0 {
                    let ms = mu * s_t;
                    let xi2 = (ms + md.tan_l) / (1.0 - ms * md.tan_l);
                    let ft = -md.r_m * xi2 * md.preload;
                    f[THETA] += ft;
                    f[X] += md.preload;
                    p_diss -= ft * qd[THETA] + md.preload * qd[X];
                }
                let mut a = 0.0;
                let mut wf = 0.0;
                let mut a_n = [0.0; N];
                for i in 0..N {
                    a_n[i] = md.v_n[i] - md.v_t[i] * coef;
                    let wi = w[i] / md.mass[i];
                    a += wi * a_n[i];
                    wf += wi * f[i];
                }
                let normal = -wf / a;
                if dy.is_none() {
                    return SlipContact { normal, a, v_s, mu };
                }
                for i in 0..N {
                    f[i] += a_n[i] * normal;
                }
                p_diss += coef * normal * v_s;
                (normal, a)
            }
            _ => {
                let mut delta = 0.0;
                let mut ddelta = 0.0;
                for i in 0..N {
                    delta -= md.v_n[i] * q[i];
                    ddelta -= md.v_n[i] * qd[i];
                }
                let (nf, nel) = self.contact_force(delta, ddelta, &info.mode);
                let ft = coef * nf;
                for i in 0..N {
                    f[i] += md.v_n[i] * nf - md.v_t[i] * ft;
                }
                p_diss += ddelta * (nf - nel) + ft * v_s;
                (nf, 1.0)
            }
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

    /// Acceleration of group `g` if it slipped in direction `dir` from rest, the other groups as
    /// in `mode` (MODELS.md u̇₊ / u̇₋), with the N of that trial.
    ///
    /// When `g` holds the threads of a rigid pair, the trial takes the flank of N that is
    /// consistent for it (MODELS.md: N is found by trying both signs); at N = 0 both give the
    /// same solution, so the trial acceleration is continuous across the switch. The
    /// antibacklash nut has only its main flank.
    pub fn trial(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        g: usize,
        dir: i8,
        exc: &Excitation,
    ) -> (f64, Solution) {
        let md = &self.md;
        let mut m = *mode;
        m.implied = 0;
        let s = match self.trial_flanks(mode, g) {
            Some((flanks, n)) => {
                m.flank = flanks[0];
                let sp = self.solve_with(t, y, &m, exc, Some((g, f64::from(dir))));
                if sgn(flanks[0]) * sp.normal >= 0.0 || n == 1 {
                    sp
                } else {
                    m.flank = flanks[1];
                    let sm = self.solve_with(t, y, &m, exc, Some((g, f64::from(dir))));
                    if sgn(flanks[1]) * sm.normal >= 0.0 {
                        sm
                    } else {
                        sp // neither flank consistent: the Painlevé regime, decided elsewhere
                    }
                }
            }
            None => self.solve_with(t, y, &m, exc, Some((g, f64::from(dir)))),
        };
        (md.group_velocity(g, &s.pdd), s)
    }

    /// The flanks a breakaway trial of group `g` tries, in order, and how many: for the thread
    /// group of a rigid pair the mode's flank first (it is the consistent one almost always),
    /// the other only without preload (the antibacklash nut has only its main flank); `None`
    /// where the trial keeps the mode's flank.
    fn trial_flanks(&self, mode: &Mode, g: usize) -> Option<([i8; 2], usize)> {
        let md = &self.md;
        if !(self.is_rigid() && g == md.group_of[md.thread]) {
            return None;
        }
        let first = if md.preload > 0.0 || mode.flank >= 0 {
            1
        } else {
            -1
        };
        Some(([first, -first], if md.preload > 0.0 { 1 } else { 2 }))
    }

    /// The affine form of `breakaway` for a frozen mode (see [`FrozenTrial`]), based at the
    /// excitation values of time t.
    fn frozen_trial(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        g: usize,
        dir: i8,
        exc: &Excitation,
    ) -> FrozenTrial {
        let md = &self.md;
        let (th0, _) = exc.theta_i(t);
        let r0 = exc.load(t);
        let at = |th: f64, r: f64| Excitation {
            t0: t,
            theta: [th, 0.0, 0.0],
            load: [r, 0.0],
        };
        let points = [at(th0, r0), at(th0 + 1.0, r0), at(th0, r0 + 1.0)];
        let mut base = *mode;
        base.implied = 0;
        let (flanks, n) = self.trial_flanks(mode, g).unwrap_or(([mode.flank; 2], 1));
        let mut ft = FrozenTrial {
            base: [th0, r0],
            flanks: n,
            sign: [sgn(flanks[0]), sgn(flanks[1])],
            ..Default::default()
        };
        for k in 0..n {
            let mut m = base;
            m.flank = flanks[k];
            let mut u = [0.0; 3];
            let mut nf = [0.0; 3];
            for (p, e) in points.iter().enumerate() {
                let s = self.solve_with(t, y, &m, e, Some((g, f64::from(dir))));
                u[p] = md.group_velocity(g, &s.pdd);
                nf[p] = s.normal;
                if p == 0 {
                    ft.det[k] = s.det;
                }
            }
            ft.ud[k] = [u[0], u[1] - u[0], u[2] - u[0]];
            ft.normal[k] = [nf[0], nf[1] - nf[0], nf[2] - nf[0]];
        }
        ft.d0 = self.solve_with(t, y, &base, &points[0], Some((g, 0.0))).det;
        ft
    }

    /// The breakaway function of stuck group `g` in direction `dir`: the trial acceleration u̇±
    /// times det(κ = ±1)/det(κ = 0), i.e. the Cramer numerator of u̇±: the net force that would
    /// set the group slipping, normalised. It has the sign of u̇± wherever the effective inertia
    /// is positive, and unlike u̇± it has no pole where that inertia vanishes: a drive that
    /// could only slip with a negative effective inertia (Painlevé) stays stuck until this force
    /// says it must break away, and is reported then.
    pub fn breakaway(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        g: usize,
        dir: i8,
        exc: &Excitation,
    ) -> f64 {
        let (ud, s) = self.trial(t, y, mode, g, dir, exc);
        let mut m = *mode;
        m.implied = 0;
        let d0 = self.solve_with(t, y, &m, exc, Some((g, 0.0))).det;
        if d0 == 0.0 || s.det == 0.0 {
            return ud;
        }
        ud * s.det / d0
    }

    /// det0: the mode's system with the thread friction coefficient set to zero, so that the
    /// Painlevé function det/det0 is A/A(μ = 0) (dimensionless, 1 without friction); 1 where
    /// the threads do not slip on a rigid pair.
    fn det0(&self, t: f64, y: &[f64; NY], mode: &Mode, exc: &Excitation) -> f64 {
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

    /// The event functions of a mode, and the determinant normaliser.
    pub fn mode_info(&self, t: f64, y: &[f64; NY], mode: Mode, exc: &Excitation) -> ModeInfo {
        let mut ev = [EventKind::Flank; NEV];
        let mut k = 0;
        let mut push = |e: EventKind| {
            if k < NEV {
                ev[k] = e;
                k += 1;
            }
        };
        let md = &self.md;
        let gt = md.group_of[md.thread];
        if mode.implied != 0 {
            push(EventKind::Indeterminate);
        }
        for g in 0..md.ng {
            if mode.slip[g] != 0 {
                push(EventKind::SlipStop(g));
            } else if mode.implied == 0 {
                push(EventKind::Breakaway(g, 1));
                push(EventKind::Breakaway(g, -1));
            }
        }
        match md.law {
            ContactLaw::Rigid { .. } => {
                if mode.slip[gt] != 0 {
                    push(if md.preload > 0.0 {
                        EventKind::LiftOff
                    } else {
                        EventKind::Flank
                    });
                    push(EventKind::Painleve);
                } else if md.preload > 0.0 {
                    push(EventKind::LiftOff);
                }
            }
            ContactLaw::Linear { .. } => push(EventKind::Flank),
            ContactLaw::Backlash { .. } => {
                if mode.side == 0 {
                    push(EventKind::Contact(1));
                    push(EventKind::Contact(-1));
                } else {
                    push(EventKind::Contact(mode.side));
                    if mode.flank != 0 {
                        push(EventKind::Flank);
                    } else {
                        push(EventKind::Unclamp);
                    }
                }
            }
        }
        let det0 = self.det0(t, y, &mode, exc);
        let md = &self.md;
        let frozen = self.stuck_rank(&mode).0 == md.d;
        let slipping = (0..md.ng).all(|g| mode.slip[g] != 0);
        let mut f_coulomb = [0.0; NQ];
        for j in 0..md.ne {
            let e = &md.elements[j];
            let sg = mode.slip[md.group_of[j]];
            if let (ElementLaw::Coulomb(cap), true) = (e.law, sg != 0) {
                let s_j = md.alpha[j].signum() * sgn(sg);
                for i in 0..md.n {
                    f_coulomb[i] -= e.g[i] * cap * s_j;
                }
            }
        }
        let s_thread = md.alpha[md.thread].signum() * sgn(mode.slip[md.group_of[md.thread]]);
        let mut trials = [FrozenTrial::default(); 2 * NG];
        if frozen {
            for e in &ev[..k] {
                if let EventKind::Breakaway(g, dir) = *e {
                    trials[trial_slot(g, dir)] = self.frozen_trial(t, y, &mode, g, dir, exc);
                }
            }
        }
        ModeInfo {
            mode,
            events: ev,
            nev: k,
            det0,
            frozen,
            slipping,
            f_coulomb,
            s_thread,
            trials,
        }
    }

    /// Values of the mode's event functions at (t, y); each is > 0 inside the mode's domain.
    pub fn events(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        out: &mut [f64; NEV],
    ) {
        self.events_with(t, y, info, exc, out, None);
    }

    /// [`Kernel::events`], given the contact quantities that [`Kernel::rhs_contact`] returned at
    /// this very state, if known (the integrator evaluates the event functions right after
    /// f(t1, y1), so N and A need not be computed twice).
    pub fn events_with(
        &self,
        t: f64,
        y: &[f64; NY],
        info: &ModeInfo,
        exc: &Excitation,
        out: &mut [f64; NEV],
        known: Option<SlipContact>,
    ) {
        let md = &self.md;
        let d = md.d;
        let mode = &info.mode;
        // N and det of the mode's own solve, computed once and only if asked for; an
        // all-slipping rigid mode has them in closed form (as its right-hand side does).
        let mut main: Option<(f64, f64)> = known.map(|c| (c.normal, c.a));
        let mut get_main = |k: &Kernel| -> (f64, f64) {
            *main.get_or_insert_with(|| {
                let fast = if info.slipping {
                    k.slipping_contact(t, y, info, exc)
                } else {
                    None
                };
                fast.map_or_else(
                    || {
                        let s = k.solve(t, y, mode, exc);
                        (s.normal, s.det)
                    },
                    |c| (c.normal, c.a),
                )
            })
        };
        // The thread deflection and its rate, read by the compliant laws' events only (not at
        // all where the linear law's N, its flank function, comes with `known`).
        let (delta, ddelta) = match md.law {
            ContactLaw::Rigid { .. } => (0.0, 0.0),
            ContactLaw::Linear { .. } if known.is_some() => (0.0, 0.0),
            _ => {
                let mut q = [0.0; NQ];
                let mut qd = [0.0; NQ];
                md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
                md.deflection(&q, &qd)
            }
        };
        for (i, e) in info.events[..info.nev].iter().enumerate() {
            out[i] = match *e {
                EventKind::SlipStop(g) => sgn(mode.slip[g]) * md.group_velocity(g, &y[d..2 * d]),
                EventKind::Breakaway(g, dir) => {
                    -sgn(dir)
                        * if info.frozen {
                            info.trials[trial_slot(g, dir)].eval(exc.theta_i(t).0, exc.load(t))
                        } else {
                            self.breakaway(t, y, mode, g, dir, exc)
                        }
                }
                EventKind::Flank => match (md.law, known) {
                    (ContactLaw::Rigid { .. }, _) => sgn(mode.flank) * get_main(self).0,
                    // kc δ + cc δ̇, as the closed form computed it (the same sums)
                    (ContactLaw::Linear { .. }, Some(c)) => sgn(mode.flank) * c.normal,
                    _ => sgn(mode.flank) * self.contact_factor(delta, ddelta, mode.side),
                },
                EventKind::LiftOff => {
                    let gt = md.group_of[md.thread];
                    if mode.slip[gt] != 0 {
                        get_main(self).0
                    } else {
                        self.stick_normal(t, y, mode, exc).0
                    }
                }
                EventKind::Painleve => get_main(self).1 / info.det0,
                EventKind::Contact(side) => match md.law {
                    ContactLaw::Backlash { half_gap, .. } => {
                        if mode.side == 0 {
                            // in the gap: |δ| < δ_b/2 on that side
                            half_gap - sgn(side) * delta
                        } else {
                            sgn(side) * delta - half_gap
                        }
                    }
                    _ => 1.0,
                },
                EventKind::Unclamp => {
                    -sgn(mode.side) * self.contact_factor(delta, ddelta, mode.side)
                }
                EventKind::Indeterminate => self.indeterminate_margin(t, y, mode, exc).0,
            };
        }
    }

    /// N, thread friction and N2 during a stick of the thread group with rigid contact. The
    /// stuck forces are statically indeterminate; the value reported is the one where every
    /// element of the group is at the same fraction κ of its breakaway capacity, κ found by
    /// Illinois on the group acceleration u̇(κ) (u̇(−1) ≥ 0 ≥ u̇(+1) while stuck). It satisfies
    /// the equations of motion and every friction capacity.
    fn stick_normal(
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
        if s0.normal < 0.0 && md.preload == 0.0 {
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
        }
        (best.normal, best.f_thread, best.n2)
    }

    /// The statically indeterminate stick of compliant models (all groups stuck, one more group
    /// than degrees of freedom): the reactions λ = λ0 + t z satisfy the force balance for every
    /// t; the stick holds while some t keeps every |λ_j| within its capacity. Returns the width
    /// of that admissible interval (negative: empty) and the thread reaction at its midpoint.
    fn indeterminate_margin(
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
        let (th_i, _) = exc.theta_i(t);
        let mut f = [0.0; NQ];
        for i in 0..md.n {
            f[i] = -md.stiffness[i] * q[i] - md.damping[i] * qd[i];
        }
        f[THETA] += md.k_coupling * th_i;
        f[X] += exc.load(t);
        let (delta, ddelta) = md.deflection(&q, &qd);
        let (nf, _) = self.contact_force(delta, ddelta, mode);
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
        for j in 0..3 {
            let el = (0..md.ne).find(|&e| md.group_of[e] == j);
            let cap = match el.map(|e| md.elements[e].law) {
                Some(ElementLaw::Coulomb(c)) => c,
                Some(ElementLaw::Thread) => md.tustin.mu_rest * nf.abs(),
                None => 0.0,
            };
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
        let jt = md.group_of[md.thread];
        (margin, l0[jt] + tm * z[jt])
    }

    /// The outputs at (t, y) in `mode`.
    pub fn outputs(&self, t: f64, y: &[f64; NY], mode: &Mode, exc: &Excitation) -> Outputs {
        self.outputs_in(t, y, mode, None, exc)
    }

    /// `outputs`, given the mode's [`ModeInfo`] when there is one: an all-slipping mode then
    /// takes N from the closed form of its right-hand side instead of the general solve.
    pub fn outputs_in(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        info: Option<&ModeInfo>,
        exc: &Excitation,
    ) -> Outputs {
        let md = &self.md;
        let d = md.d;
        let mut o = Outputs::default();
        md.expand(&y[..d], &y[d..2 * d], &mut o.q, &mut o.qd);
        let fast = match info {
            Some(info) if info.slipping && info.mode == *mode => {
                self.slipping_contact(t, y, info, exc)
            }
            _ => None,
        };
        let gt = md.group_of[md.thread];
        let mut react_thread = 0.0;
        if let (Some(c), Some(info)) = (fast, info) {
            // as `solve_with` reports them for a mode without stuck groups
            o.v_s = c.v_s;
            o.normal = c.normal;
            o.f_thread = c.mu * sgn(mode.flank) * c.normal * info.s_thread;
            if md.preload > 0.0 {
                let ms = c.mu * info.s_thread;
                let cl = 1.0 / (1.0 + md.tan_l * md.tan_l).sqrt();
                o.n2 = md.preload / (cl - ms * md.tan_l * cl);
            }
        } else {
            let s = self.solve(t, y, mode, exc);
            o.v_s = s.v_s;
            o.normal = s.normal;
            o.f_thread = s.f_thread;
            o.n2 = s.n2;
            react_thread = s.react[gt];
        }
        if mode.slip[gt] == 0 {
            if self.is_rigid() {
                let (n, ft, n2) = self.stick_normal(t, y, mode, exc);
                o.normal = n;
                o.f_thread = ft;
                o.n2 = n2;
            } else if mode.implied != 0 {
                o.f_thread = self.indeterminate_margin(t, y, mode, exc).1;
            } else {
                o.f_thread = react_thread;
            }
        }
        let (th_i, _) = exc.theta_i(t);
        o.tau = md.k_coupling * (th_i - o.q[THETA]);
        let (delta, _) = md.deflection(&o.q, &o.qd);
        o.delta = delta;
        o.in_contact = match md.law {
            ContactLaw::Backlash { .. } => mode.side != 0,
            _ => true,
        };
        let mut e = 0.5 * o.tau * o.tau / md.k_coupling.max(f64::MIN_POSITIVE);
        if md.k_coupling == 0.0 {
            e = 0.0;
        }
        for i in 0..md.n {
            e += 0.5 * md.mass[i] * o.qd[i] * o.qd[i] + 0.5 * md.stiffness[i] * o.q[i] * o.q[i];
        }
        // the coupling is in stiffness[THETA] too: count it once, as ½ k (θ_i − θ)²
        e -= 0.5 * md.stiffness[THETA] * o.q[THETA] * o.q[THETA];
        e += match md.law {
            ContactLaw::Rigid { .. } => 0.0,
            ContactLaw::Linear { kc, .. } => 0.5 * kc * delta * delta,
            ContactLaw::Backlash {
                kc,
                half_gap,
                exponent,
                ..
            } => {
                let g = delta.abs() - half_gap;
                if g > 0.0 {
                    kc * g.powf(exponent + 2.0) / (exponent + 2.0)
                } else {
                    0.0
                }
            }
        };
        o.e_stored = e;
        o
    }

    /// Whether the stuck groups of `mode` have dependent constraints (then `implied` is needed).
    fn stuck_rank(&self, mode: &Mode) -> (usize, usize) {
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

    /// Consistency of a candidate mode at an accepted state (MODELS.md "Stick and breakaway",
    /// "Kinematic constraint instability"). `at_zero[g]`: group g is at zero slip velocity.
    /// Returns None when inconsistent, else |N| (for the flank tie-break).
    fn consistent(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &mut Mode,
        at_zero: &[bool; NG],
        forced: Option<(usize, i8)>,
        exc: &Excitation,
    ) -> Option<f64> {
        let md = &self.md;
        let d = md.d;
        let rigid = self.is_rigid();
        let gt = md.group_of[md.thread];
        let (rank, nstuck) = self.stuck_rank(mode);
        mode.implied = 0;
        if rank < nstuck {
            // statically indeterminate stick: only the fully constrained pattern is supported
            if rigid || rank != d || nstuck != md.ng {
                return None;
            }
            mode.implied = 1 << gt;
            let (margin, _) = self.indeterminate_margin(t, y, mode, exc);
            return if margin >= 0.0 { Some(0.0) } else { None };
        }
        let s = self.solve(t, y, mode, exc);
        if s.det == 0.0 {
            return None;
        }
        let tiny_n = 1e-9 * (1.0 + exc.load(t).abs() + md.preload);
        if rigid {
            if md.preload > 0.0 && mode.flank < 0 {
                return None;
            }
            if mode.slip[gt] != 0 {
                if sgn(mode.flank) * s.normal < -tiny_n {
                    return None;
                }
                if s.det / self.det0(t, y, mode, exc) <= 0.0 {
                    return None;
                }
            }
        }
        for g in 0..md.ng {
            if mode.slip[g] != 0 && nstuck > 0 {
                // A group whose motion the stuck groups already block cannot slip: its velocity
                // is held at zero with theirs (the projection below would zero it), and its
                // acceleration is zero but for round-off, whose sign means nothing. Such a stick
                // is the statically indeterminate candidate, with g implied.
                let mut with_g = *mode;
                with_g.slip[g] = 0;
                if self.stuck_rank(&with_g).0 == rank {
                    return None;
                }
            }
            if mode.slip[g] != 0 && at_zero[g] {
                let ud = sgn(mode.slip[g]) * md.group_velocity(g, &s.pdd);
                // The group whose breakaway was just located has u̇ = 0 to round-off there;
                // accept it down to round-off of the accelerations (the spread between the two
                // breakaway trials is their scale). Everywhere else the sign must be strict.
                let slack = if forced == Some((g, mode.slip[g])) {
                    let (um, _) = self.trial(t, y, mode, g, -mode.slip[g], exc);
                    1e-9 * (ud.abs() + um.abs())
                } else {
                    0.0
                };
                if ud <= -slack || (slack == 0.0 && ud == 0.0) {
                    return None;
                }
            }
            if mode.slip[g] == 0 {
                let up = self.breakaway(t, y, mode, g, 1, exc);
                let um = self.breakaway(t, y, mode, g, -1, exc);
                if up > 0.0 || um < 0.0 {
                    return None;
                }
            }
        }
        let nabs = if rigid && mode.slip[gt] == 0 {
            if md.preload > 0.0 {
                // the main half must stay pressed while stuck: the admissible stuck N
                let n = self.stick_normal(t, y, mode, exc).0;
                if n <= 0.0 {
                    return None; // lift-off while stuck
                }
                n
            } else {
                // Stuck threads without preload: the flank of the mode is informative only (the
                // stuck N is reported by the outputs; leaving the stick tries both flanks), so
                // the κ search of `stick_normal` (a dozen solves, at every stick event) is not
                // needed here. N of this solve stands in for the tie-break.
                s.normal.abs()
            }
        } else {
            s.normal.abs()
        };
        Some(nabs)
    }

    /// Decides the mode at an accepted state: at the start, or after `fired` crossed zero.
    /// Velocities of stuck groups are projected to exactly zero in `y`.
    pub fn decide(
        &self,
        t: f64,
        y: &mut [f64; NY],
        prev: Option<&Mode>,
        fired: Option<EventKind>,
        exc: &Excitation,
    ) -> Result<Mode, KernelError> {
        let first = self.decide_with(t, y, prev, fired, exc, None)?;
        // A compliant contact that starts exactly unloaded (δ = δ̇ = 0, as from rest at t = 0)
        // has no flank yet: take the one the deflection moves to, δ̈ in the first decision.
        if prev.is_none() && !self.is_rigid() {
            let md = &self.md;
            let d = md.d;
            let mut q = [0.0; NQ];
            let mut qd = [0.0; NQ];
            md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
            let (delta, ddelta) = md.deflection(&q, &qd);
            let half_gap = match md.law {
                ContactLaw::Backlash { half_gap, .. } => half_gap,
                _ => 0.0,
            };
            if delta == 0.0 && ddelta == 0.0 && half_gap == 0.0 {
                let s = self.solve(t, y, &first, exc);
                let mut qdd = [0.0; NQ];
                let mut zero = [0.0; NQ];
                md.expand(&s.pdd, &[0.0; ND], &mut qdd, &mut zero);
                let (dd, _) = md.deflection(&qdd, &zero);
                if dd != 0.0 {
                    let sign = if dd > 0.0 { 1 } else { -1 };
                    let side = if matches!(md.law, ContactLaw::Backlash { .. }) {
                        sign
                    } else {
                        0
                    };
                    return self.decide_with(t, y, prev, fired, exc, Some((side, sign)));
                }
            }
        }
        Ok(first)
    }

    fn decide_with(
        &self,
        t: f64,
        y: &mut [f64; NY],
        prev: Option<&Mode>,
        fired: Option<EventKind>,
        exc: &Excitation,
        contact: Option<(i8, i8)>,
    ) -> Result<Mode, KernelError> {
        let md = &self.md;
        let d = md.d;
        let rigid = self.is_rigid();
        let gt = md.group_of[md.thread];
        let mut q = [0.0; NQ];
        let mut qd = [0.0; NQ];
        md.expand(&y[..d], &y[d..2 * d], &mut q, &mut qd);
        let (delta, ddelta) = md.deflection(&q, &qd);

        // Contact sub-mode of compliant laws: it follows from the geometry and the event.
        let (mut side, mut flank) = (0i8, 1i8);
        match md.law {
            ContactLaw::Rigid { .. } => {}
            ContactLaw::Linear { .. } => {
                let h = self.contact_factor(delta, ddelta, 0);
                flank = match (fired, prev) {
                    (Some(EventKind::Flank), Some(p)) => -p.flank,
                    _ if h > 0.0 => 1,
                    _ if h < 0.0 => -1,
                    (_, Some(p)) if p.flank != 0 => p.flank,
                    _ => 1,
                };
            }
            ContactLaw::Backlash {
                half_gap, clamp, ..
            } => {
                side = match (fired, prev) {
                    (Some(EventKind::Contact(s)), Some(p)) => {
                        if p.side == 0 {
                            s
                        } else if half_gap > 0.0 {
                            0
                        } else {
                            -p.side
                        }
                    }
                    (_, Some(p)) => p.side,
                    _ if delta > half_gap => 1,
                    _ if delta < -half_gap => -1,
                    _ => 0,
                };
                if side == 0 {
                    flank = 0;
                } else {
                    let h = self.contact_factor(delta, ddelta, side);
                    flank = match (fired, prev) {
                        (Some(EventKind::Flank), Some(p)) if p.side == side && p.flank != 0 => {
                            -p.flank
                        }
                        (Some(EventKind::Unclamp), _) => side,
                        _ if h > 0.0 => 1,
                        _ if h < 0.0 => -1,
                        _ => side,
                    };
                    if clamp && sgn(flank) * sgn(side) < 0.0 {
                        flank = 0;
                    }
                }
            }
        }

        if let Some((sd, fl)) = contact {
            side = sd;
            flank = fl;
        }

        // Which groups are at zero velocity and so have a choice.
        let mut at_zero = [false; NG];
        let mut fixed = [0i8; NG];
        for g in 0..md.ng {
            let u = md.group_velocity(g, &y[d..2 * d]);
            let was_stuck = prev.is_some_and(|p| p.slip[g] == 0);
            let stopped = matches!(fired, Some(EventKind::SlipStop(h)) if h == g);
            if was_stuck || stopped || u == 0.0 {
                at_zero[g] = true;
            } else {
                fixed[g] = if u > 0.0 { 1 } else { -1 };
            }
        }
        // A group whose slip velocity is a combination of those at zero is at zero too (but
        // for round-off): with the threads stuck, the screw-support and nut-bearing velocities
        // of a compliant model are tied, and stop together. Deciding one of them on the sign
        // of its round-off residue gave kinematically inconsistent modes.
        loop {
            let mut zero_set = Mode {
                slip: [1; NG],
                flank: 0,
                side: 0,
                implied: 0,
            };
            for g in 0..md.ng {
                if at_zero[g] {
                    zero_set.slip[g] = 0;
                }
            }
            let (rank, _) = self.stuck_rank(&zero_set);
            let mut grew = false;
            for g in 0..md.ng {
                if !at_zero[g] && rank > 0 {
                    let mut with_g = zero_set;
                    with_g.slip[g] = 0;
                    if self.stuck_rank(&with_g).0 == rank {
                        at_zero[g] = true;
                        fixed[g] = 0;
                        grew = true;
                    }
                }
            }
            if !grew {
                break;
            }
        }
        // A stuck group whose own breakaway fired must not stay stuck (the crossing has
        // happened; staying would be a Zeno loop on round-off).
        let forced = match fired {
            Some(EventKind::Breakaway(g, dir)) => Some((g, dir)),
            _ => None,
        };

        let choices: &[i8] = &[0, 1, -1];
        // With rigid contact N changed sign at a flank event: the old flank is no longer a
        // candidate (if the new one is inconsistent too, there is no consistent N: Painlevé).
        let new_flank = [-prev.map_or(1, |p| p.flank)];
        let flanks: &[i8] = if rigid {
            if md.preload > 0.0 {
                &[1]
            } else if matches!(fired, Some(EventKind::Flank)) && prev.is_some() {
                &new_flank
            } else {
                &[1, -1]
            }
        } else {
            std::slice::from_ref(&flank)
        };
        let ng = md.ng;
        let mut best: Option<(usize, Mode, f64)> = None;
        let mut tie: Option<Mode> = None;
        let total = 3usize.pow(ng as u32);
        // The candidates by number of stuck groups, most first: the mode with the most stuck
        // groups wins and ties are only among equals, so once a level has a consistent mode the
        // levels below cannot change the outcome and are not tried (at a slip stop of the basic
        // model, four slip candidates of five).
        for level in (0..=ng).rev() {
            if best.is_some() {
                break;
            }
            for code in 0..total {
                let mut m = Mode {
                    slip: [0; NG],
                    flank,
                    side,
                    implied: 0,
                };
                let mut c = code;
                let mut ok = true;
                for g in 0..ng {
                    let ch = choices[c % 3];
                    c /= 3;
                    if at_zero[g] {
                        m.slip[g] = ch;
                    } else if ch != 0 {
                        ok = false; // enumerate a fixed group only once
                    } else {
                        m.slip[g] = fixed[g];
                    }
                    if let Some((fg, fd)) = forced {
                        if g == fg && m.slip[g] != fd {
                            ok = false;
                        }
                    }
                }
                if !ok {
                    continue;
                }
                let nstuck = m.slip[..ng].iter().filter(|&&s| s == 0).count();
                if nstuck != level {
                    continue;
                }
                let once = rigid && m.slip[gt] == 0;
                for &fl in flanks.iter().take(if once { 1 } else { flanks.len() }) {
                    m.flank = fl;
                    let mut mm = m;
                    let Some(nabs) = self.consistent(t, y, &mut mm, &at_zero, forced, exc) else {
                        continue;
                    };
                    match &best {
                        None => best = Some((nstuck, mm, nabs)),
                        Some((bs, bm, bn)) => {
                            if nstuck > *bs {
                                best = Some((nstuck, mm, nabs));
                                tie = None;
                            } else if nstuck == *bs {
                                let tiny_n = 1e-9 * (1.0 + exc.load(t).abs() + md.preload);
                                if bm.slip == mm.slip && bm.flank != mm.flank {
                                    // two consistent N: Painlevé, unless both are zero (no load)
                                    if nabs > tiny_n && *bn > tiny_n {
                                        return Err(self.painleve(
                                            t,
                                            y,
                                            &mm,
                                            exc,
                                            "two consistent values",
                                        ));
                                    }
                                    // N ≈ 0 on both flanks: keep the flank, unless its change is the
                                    // event that brought us here (then the crossing has happened)
                                    let keep = match (prev, fired) {
                                        (Some(p), Some(EventKind::Flank)) => -p.flank,
                                        (Some(p), _) => p.flank,
                                        (None, _) => 1,
                                    };
                                    if mm.flank == keep {
                                        best = Some((nstuck, mm, nabs));
                                    }
                                } else if tie.is_none() {
                                    tie = Some(mm);
                                }
                            }
                        }
                    }
                }
            }
        }
        let Some((_, mode, _)) = best else {
            if rigid {
                // a consistent slip assignment fails only through N: report what fails
                let mut m = Mode {
                    slip: fixed,
                    flank: 1,
                    side: 0,
                    implied: 0,
                };
                for g in 0..ng {
                    if at_zero[g] {
                        m.slip[g] = if let Some((fg, fd)) = forced {
                            if fg == g {
                                fd
                            } else {
                                0
                            }
                        } else {
                            0
                        };
                    }
                }
                if m.slip[gt] == 0 {
                    m.slip[gt] = prev.map_or(1, |p| if p.slip[gt] != 0 { p.slip[gt] } else { 1 });
                }
                if md.preload > 0.0 {
                    // the main half would need N1 < 0: it lifts off
                    return Err(KernelError::LiftOff {
                        t,
                        load: exc.load(t),
                        preload: md.preload,
                    });
                }
                // report the flank whose effective inertia is not positive
                let mut mm = m;
                mm.flank = -1;
                if self.effective_inertia(t, y, &mm, exc) < self.effective_inertia(t, y, &m, exc) {
                    m = mm;
                }
                return Err(self.painleve(t, y, &m, exc, "no consistent value"));
            }
            return Err(KernelError::NoMode { t });
        };
        if let Some(other) = tie {
            for g in 0..ng {
                let mut a = mode;
                a.slip[g] = other.slip[g];
                if a == other && mode.slip[g] == -other.slip[g] && mode.slip[g] != 0 {
                    return Err(KernelError::Ambiguous { t, group: g });
                }
            }
        }
        // Project the velocities of groups that stick, or slip from rest against their sign,
        // to exactly zero (they are zero to the root finder's accuracy already).
        let mut rows = [[0.0; ND]; NG];
        let mut nr = 0;
        for g in 0..ng {
            let u = md.group_velocity(g, &y[d..2 * d]);
            let zero = (mode.slip[g] == 0 && mode.implied & (1 << g) == 0)
                || (at_zero[g] && sgn(mode.slip[g]) * u < 0.0);
            if zero && u != 0.0 {
                rows[nr] = md.group_dir[g];
                nr += 1;
            }
        }
        if nr > 0 {
            let mut sys = System::new(nr);
            for a in 0..nr {
                for b in 0..nr {
                    sys.a[a][b] = (0..d).map(|k| rows[a][k] * rows[b][k]).sum();
                }
                sys.b[a] = (0..d).map(|k| rows[a][k] * y[d + k]).sum();
            }
            if sys.solve() != 0.0 {
                for k in 0..d {
                    let corr: f64 = (0..nr).map(|a| rows[a][k] * sys.b[a]).sum();
                    y[d + k] -= corr;
                }
            }
        }
        // Stuck groups that hold every degree of freedom: the drive is at rest, exactly.
        if self.stuck_rank(&mode).0 == d {
            for v in &mut y[d..2 * d] {
                *v = 0.0;
            }
        }
        Ok(mode)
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
            what,
        }
    }

    /// I − r_m² tan λ ξ m of (5.18), generalised: A · I m / (cos λ + μ_s sin λ) with
    /// A = w · M⁻¹ (v_n − μ_s v_t) (MODELS.md, Painlevé).
    pub fn effective_inertia(&self, t: f64, y: &[f64; NY], mode: &Mode, exc: &Excitation) -> f64 {
        let md = &self.md;
        let ContactLaw::Rigid { w } = md.law else {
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
