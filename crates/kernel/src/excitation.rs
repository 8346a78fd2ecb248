//! The excitation within one communication step (docs/physics.md §3.7): the prescribed motor
//! angle θ_i(t), the load R(t) and the motor torque τ_m(t) of the torque drive (§3.9) as
//! polynomials in the time since the step's start.

/// Prescribed motor angle θ_i(t) = a0 + a1 τ + a2 τ², load R(t) = r0 + r1 τ and motor torque
/// τ_m(t) = m0 + m1 τ, τ = t − t0, within one communication step. The torque acts only on a
/// model with a rotor (torque drive), the angle only on one without.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Excitation {
    /// Start of the step
    pub t0: f64,
    /// θ_i coefficients
    pub theta: [f64; 3],
    /// R coefficients
    pub load: [f64; 2],
    /// τ_m coefficients
    pub torque: [f64; 2],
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

    /// τ_m at t.
    #[inline]
    pub fn torque(&self, t: f64) -> f64 {
        self.torque[0] + (t - self.t0) * self.torque[1]
    }
}
