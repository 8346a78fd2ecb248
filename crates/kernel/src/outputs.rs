//! What an FMU reports at a state (docs/physics.md §5.8) and the stored energy (§8.2, with the
//! end stops' of §11.5).

use crate::data::{NQ, THETA, X};
use crate::{sgn, Excitation, Kernel, Mode, ModeInfo, NY};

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
    /// θ_i and θ̇_i: the rotor's state in torque drive, the prescribed motor side otherwise
    pub motor: [f64; 2],
    /// Stored energy
    pub e_stored: f64,
    /// Thread deflection (compliant)
    pub delta: f64,
    /// Preloaded half's normal force (antibacklash)
    pub n2: f64,
    /// Whether a flank is in contact
    pub in_contact: bool,
    /// Force of the end stops on the nut along +x (docs/physics.md §11.5)
    pub f_stop: f64,
}

impl Kernel {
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
            if let Some(half) = &md.preload {
                o.n2 = half.normal(c.mu * info.s_thread);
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
        let (th_i, om_i) = self.motor(t, y, exc);
        o.motor = [th_i, om_i];
        o.tau = md.k_coupling * (th_i - o.q[THETA]);
        let (delta, _) = md.deflection(&o.q, &o.qd);
        o.delta = delta;
        o.in_contact = md.law.in_contact(mode);
        let mut e = 0.5 * o.tau * o.tau / md.k_coupling.max(f64::MIN_POSITIVE);
        if md.k_coupling == 0.0 {
            e = 0.0;
        }
        for i in 0..md.n {
            e += 0.5 * md.mass[i] * o.qd[i] * o.qd[i] + 0.5 * md.stiffness[i] * o.q[i] * o.q[i];
        }
        // the coupling is in stiffness[THETA] too: count it once, as ½ k (θ_i − θ)²
        e -= 0.5 * md.stiffness[THETA] * o.q[THETA] * o.q[THETA];
        e += md.law.energy(delta);
        if let Some(rotor) = &md.rotor {
            e += 0.5 * rotor.inertia * om_i * om_i;
        }
        if let Some(half) = &md.preload {
            e += half.stored_energy();
        }
        if let Some(stops) = &md.stops {
            o.f_stop = stops.force(mode.stop, o.q[X], o.qd[X]).0;
            e += stops.energy(mode.stop, o.q[X]);
        }
        o.e_stored = e;
        o
    }
}
