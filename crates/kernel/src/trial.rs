//! Breakaway trials (docs/physics.md §5.5): the acceleration u̇± of a group at zero velocity if it
//! started to slip, the breakaway function b± that is its Cramer numerator, and [`FrozenTrial`],
//! the affine form of b± in a frozen mode (§5.6).

use crate::data::PreloadedHalf;
use crate::{sgn, Excitation, Kernel, Mode, Solution, NY};

/// The breakaway function of a stuck group while the whole drive is at rest (a frozen mode),
/// as an affine function of θ_i and R (θ_i prescribed, or the rotor's angle in torque drive,
/// which may turn while the screw is at rest). At rest the state is constant, and the trial systems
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
    /// N with the group's friction off (κ = 0) at the base point: its sign is the flank taken
    /// where neither trial's N is consistent (the flank that carries the load at rest; N at
    /// κ = 0 changes sign only where the load through the stick reverses, far from the Painlevé
    /// regime where the choice matters)
    normal0: f64,
    /// Determinant with κ = 0 (the normaliser of `Kernel::breakaway`)
    d0: f64,
}

impl FrozenTrial {
    /// The value `Kernel::breakaway` gives at excitation values θ_i = `th`, R = `load`.
    #[inline]
    pub fn eval(&self, th: f64, load: f64) -> f64 {
        let (k, dt, dr) = self.flank_at(th, load);
        let c = &self.ud[k];
        self.scaled(k, c[0] + c[1] * dt + c[2] * dr)
    }

    /// The time derivative of [`FrozenTrial::eval`] when θ_i and R change at the rates `dth`
    /// and `dload`: the function is affine in them on each flank, so this is exact (on the
    /// flank the value chooses).
    #[inline]
    pub fn eval_slope(&self, th: f64, load: f64, dth: f64, dload: f64) -> f64 {
        let (k, _, _) = self.flank_at(th, load);
        self.scaled(k, self.ud[k][1] * dth + self.ud[k][2] * dload)
    }

    /// The flank tried at θ_i = `th`, R = `load` (the choice of `Kernel::trial`, replayed on the
    /// affine N), with the excitation's distance from the base point.
    #[inline]
    fn flank_at(&self, th: f64, load: f64) -> (usize, f64, f64) {
        let (dt, dr) = (th - self.base[0], load - self.base[1]);
        let at = |c: &[f64; 3]| c[0] + c[1] * dt + c[2] * dr;
        let k = if self.flanks == 1 || self.sign[0] * at(&self.normal[0]) >= 0.0 {
            0
        } else if self.sign[1] * at(&self.normal[1]) >= 0.0 {
            1
        } else if self.sign[0] * self.normal0 >= 0.0 {
            0 // neither flank consistent: as `trial`, the flank of N at κ = 0
        } else {
            1
        };
        (k, dt, dr)
    }

    /// u̇ on flank `k` as `Kernel::breakaway` normalises it, by det / d0.
    #[inline]
    fn scaled(&self, k: usize, ud: f64) -> f64 {
        if self.d0 == 0.0 || self.det[k] == 0.0 {
            ud
        } else {
            ud * self.det[k] / self.d0
        }
    }
}

impl Kernel {
    /// Acceleration of group `g` if it slipped in direction `dir` from rest, the other groups as
    /// in `mode` (u̇₊ / u̇₋ of docs/physics.md §5.5), with the N of that trial.
    ///
    /// When `g` holds the threads of a rigid pair, the trial takes the flank of N that is
    /// consistent for it (docs/physics.md §3.3, §5.5: N is found by trying both signs); at N = 0
    /// both give the same solution, so the trial acceleration is continuous across the switch.
    /// The antibacklash nut has only its main flank.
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
                        // Neither flank consistent: the breakaway would start on a branch of
                        // non-positive effective inertia (Painlevé, decided elsewhere). The
                        // breakaway function is that of the flank that carries the load at
                        // rest, the sign of N with the group's friction off (§5.5): a heavy
                        // carriage held stuck on that flank stays stuck until the net force
                        // there says it must move.
                        let s0 = self.solve_with(t, y, &m, exc, Some((g, 0.0)));
                        if sgn(flanks[1]) * s0.normal > 0.0 {
                            sm
                        } else {
                            sp
                        }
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
        Some(if md.preload.is_some() {
            ([PreloadedHalf::FLANK, -PreloadedHalf::FLANK], 1)
        } else {
            let first = if mode.flank >= 0 { 1 } else { -1 };
            ([first, -first], 2)
        })
    }

    /// The affine form of `breakaway` for a frozen mode (see [`FrozenTrial`]), based at the
    /// excitation values of time t.
    pub(crate) fn frozen_trial(
        &self,
        t: f64,
        y: &[f64; NY],
        mode: &Mode,
        g: usize,
        dir: i8,
        exc: &Excitation,
    ) -> FrozenTrial {
        let md = &self.md;
        let (th0, _) = self.motor(t, y, exc);
        let r0 = exc.load(t);
        // θ_i is the excitation's, or the rotor's state in torque drive (§3.9)
        let at = |th: f64, r: f64| {
            let mut ya = *y;
            if let Some(ri) = self.rotor_index() {
                ya[ri] = th;
            }
            let e = Excitation {
                t0: t,
                theta: [th, 0.0, 0.0],
                load: [r, 0.0],
                torque: [0.0; 2],
            };
            (ya, e)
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
            for (p, (yp, e)) in points.iter().enumerate() {
                let s = self.solve_with(t, yp, &m, e, Some((g, f64::from(dir))));
                u[p] = md.group_velocity(g, &s.pdd);
                nf[p] = s.normal;
                if p == 0 {
                    ft.det[k] = s.det;
                }
            }
            ft.ud[k] = [u[0], u[1] - u[0], u[2] - u[0]];
            ft.normal[k] = [nf[0], nf[1] - nf[0], nf[2] - nf[0]];
        }
        let s0 = self.solve_with(t, y, &base, &points[0].1, Some((g, 0.0)));
        ft.d0 = s0.det;
        ft.normal0 = s0.normal;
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
}
