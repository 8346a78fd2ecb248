//! Closed forms the tests and the benchmark check the FMUs against, written once, with the
//! default parameters of the variable table (`crates/models/models.toml`). The derivations are
//! in docs/physics.md: the Tustin law §2.1 (and §2.4 for the sign held by the mode), the lead
//! angle factor ξ §1.3, check 1 (steady sliding, and the breakaway torque) §9, the normal force
//! (5.19) as corrected §4.1 and §10.1, the antibacklash preload §4.2.

use leadscrew_models::values::Values;
use leadscrew_models::{vr, ModelKind};

/// The thread friction law (5.1), docs/physics.md §2.1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tustin {
    /// μ̃1, the breakaway value μ(0)
    pub mu_coulomb: f64,
    /// μ̃2, the Stribeck drop
    pub mu_stribeck: f64,
    /// μ̃3, the viscous slope (s/m)
    pub mu_viscous: f64,
    /// v0, the Stribeck velocity (m/s)
    pub v_stribeck: f64,
}

impl Tustin {
    /// μ(v_s) = μ̃1 + μ̃2 (exp(−|v_s|/v0) − 1) + μ̃3 |v_s|  (5.1).
    #[inline]
    pub fn mu(&self, v_s: f64) -> f64 {
        self.mu_held(v_s.abs())
    }

    /// (5.1) with |v_s| replaced by `speed` = s_t v_s, the slip direction held by the mode
    /// (docs/physics.md §2.4): equal to [`Tustin::mu`] inside the mode's domain (speed ≥ 0) and
    /// continued smoothly outside it.
    #[inline]
    pub fn mu_held(&self, speed: f64) -> f64 {
        self.mu_coulomb
            + self.mu_stribeck * ((-speed / self.v_stribeck).exp() - 1.0)
            + self.mu_viscous * speed
    }
}

/// ξ = (μ_s − tan λ) / (1 + μ_s tan λ)  (5.11), docs/physics.md §1.3.
#[inline]
pub fn xi(mu_s: f64, tan_lambda: f64) -> f64 {
    (mu_s - tan_lambda) / (1.0 + mu_s * tan_lambda)
}

/// ξ2 = (μ s + tan λ) / (1 − μ s tan λ) of the preloaded nut half (Sect. 5.4),
/// docs/physics.md §1.3.
#[inline]
pub fn xi2(mu_s: f64, tan_lambda: f64) -> f64 {
    (mu_s + tan_lambda) / (1.0 - mu_s * tan_lambda)
}

/// The parameters of the basic model (5.3) that the closed forms need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Basic {
    /// r_m (m)
    pub r_m: f64,
    /// λ (rad)
    pub lambda: f64,
    /// I (kg m²)
    pub inertia: f64,
    /// m (kg)
    pub m: f64,
    /// k (N m/rad)
    pub k: f64,
    /// c (N m s/rad)
    pub c: f64,
    /// T0 (N m)
    pub t0: f64,
    /// c_x (N s/m)
    pub c_x: f64,
    /// F0 (N)
    pub f0: f64,
    /// The thread friction
    pub tustin: Tustin,
}

impl Basic {
    /// The start values of the variable table.
    pub fn defaults() -> Basic {
        let v = Values::start(ModelKind::Basic);
        let r = |vref: u32| v.real[vref as usize];
        Basic {
            r_m: r(vr::R_M),
            // λ = atan(|l| / (2π r_m)) (docs/physics.md §11.1)
            lambda: (r(vr::LEAD).abs() / (2.0 * std::f64::consts::PI * r(vr::R_M))).atan(),
            inertia: r(vr::I),
            m: r(vr::M),
            k: r(vr::K),
            c: r(vr::C),
            t0: r(vr::T0),
            c_x: r(vr::C_X),
            f0: r(vr::F0),
            tustin: Tustin {
                mu_coulomb: r(vr::MU_COULOMB),
                mu_stribeck: r(vr::MU_STRIBECK),
                mu_viscous: r(vr::MU_VISCOUS),
                v_stribeck: r(vr::V_STRIBECK),
            },
        }
    }

    /// tan λ.
    pub fn tan_lambda(&self) -> f64 {
        self.lambda.tan()
    }

    /// The lead per radian ℓ = r_m tan λ (docs/physics.md §1.1): x = ℓ θ for the rigid pair.
    pub fn lead(&self) -> f64 {
        self.r_m * self.tan_lambda()
    }

    /// The thread sliding velocity of the rigid pair at screw speed `omega`, v_s = r_m θ̇ / cos λ
    /// (5.2).
    pub fn slip_speed(&self, omega: f64) -> f64 {
        self.r_m * omega / self.lambda.cos()
    }

    /// Check 1 (docs/physics.md §9): the coupling torque k(θ_i − θ) of steady sliding at
    /// θ̇ = θ̇_i = `omega` ≠ 0 against the constant load `load` = R, with the normal force on the
    /// flank `sigma` = sgn N:
    /// (c − r_m² tan λ ξ c_x) ω + r_m ξ (R − F0 s) + T0 s, s = sgn ω, ξ at μ_s = μ(v_s) s σ.
    pub fn steady_torque_on(&self, omega: f64, load: f64, sigma: f64) -> f64 {
        let s = omega.signum();
        let mu_s = self.tustin.mu(self.slip_speed(omega)) * s * sigma;
        self.torque_at(omega, load, s, xi(mu_s, self.tan_lambda()))
    }

    /// (c − r_m² tan λ ξ c_x) ω + r_m ξ (R − F0 s) + T0 s.
    fn torque_at(&self, omega: f64, load: f64, s: f64, x: f64) -> f64 {
        let (r_m, tl) = (self.r_m, self.tan_lambda());
        (self.c - r_m * r_m * tl * x * self.c_x) * omega
            + r_m * x * (load - self.f0 * s)
            + self.t0 * s
    }

    /// The numerator of the normal force (5.19), as corrected (docs/physics.md §4.1, §10.1),
    /// at screw speed `omega` with the coupling twisted by `twist` = k(θ − θ_i):
    /// I (R − F0 s) − I c_x ℓ θ̇ + m ℓ (k(θ − θ_i) + c θ̇ + T0 s), s = sgn ω.
    pub fn normal_force_numerator(&self, omega: f64, load: f64, twist: f64) -> f64 {
        let s = omega.signum();
        let (i, r_m, tl) = (self.inertia, self.r_m, self.tan_lambda());
        (load - self.f0 * s) * i - i * self.c_x * r_m * tl * omega
            + self.m * r_m * tl * (twist + self.c * omega + self.t0 * s)
    }

    /// The normal force (5.19), as corrected (docs/physics.md §4.1, §10.1): the numerator over
    /// (cos λ + μ_s sin λ)(I − r_m² tan λ ξ m), on the flank `sigma`.
    pub fn normal_force(&self, omega: f64, load: f64, twist: f64, sigma: f64) -> f64 {
        let s = omega.signum();
        let mu_s = self.tustin.mu(self.slip_speed(omega)) * s * sigma;
        let x = xi(mu_s, self.tan_lambda());
        let (r_m, tl) = (self.r_m, self.tan_lambda());
        self.normal_force_numerator(omega, load, twist)
            / ((self.lambda.cos() + mu_s * self.lambda.sin())
                * (self.inertia - r_m * r_m * tl * x * self.m))
    }

    /// Check 1 on the flank of the consistent N (docs/physics.md §9): the first flank σ = +1,
    /// −1 whose steady torque makes the numerator of N have the sign σ (its denominator is
    /// positive away from the Painlevé condition). NaN if neither is.
    pub fn steady_torque(&self, omega: f64, load: f64) -> f64 {
        for sigma in [1.0, -1.0] {
            let tau = self.steady_torque_on(omega, load, sigma);
            if self.normal_force_numerator(omega, load, -tau) * sigma >= 0.0 {
                return tau;
            }
        }
        f64::NAN
    }

    /// The breakaway torque (docs/physics.md §9, check 1 with μ(0) = μ̃1 and ω → 0): the coupling
    /// torque at which the stuck drive starts to slip in direction `s` with N on the flank
    /// `sigma`, r_m ξ (R − F0 s) + T0 s with ξ at μ_s = μ̃1 s σ. A stuck drive holds while the
    /// coupling torque stays below it.
    pub fn breakaway_torque(&self, load: f64, s: f64, sigma: f64) -> f64 {
        let x = xi(self.tustin.mu_coulomb * s * sigma, self.tan_lambda());
        self.r_m * x * (load - self.f0 * s) + self.t0 * s
    }

    /// The antibacklash nut (5.4, docs/physics.md §4.2) at steady forward sliding at `omega`
    /// against `load` with the preload `preload` = P: its main half on the flank N1 > 0, check 1
    /// plus the preload torque r_m (ξ1 + ξ2) P. Returns (the torque without the preload, the
    /// preload torque).
    pub fn antibacklash_steady_torque(&self, omega: f64, load: f64, preload: f64) -> (f64, f64) {
        let tl = self.tan_lambda();
        let mu = self.tustin.mu(self.slip_speed(omega));
        let (x1, x2) = (xi(mu, tl), xi2(mu, tl));
        (
            self.torque_at(omega, load, 1.0, x1),
            self.r_m * (x1 + x2) * preload,
        )
    }
}

/// Whether the nut position x and speed v are states of `kind` (compliant threads), so that they
/// have start values a test can set.
pub fn nut_is_a_state(kind: ModelKind) -> bool {
    kind.variable(vr::V).is_some_and(|d| d.start.is_some())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table's start values are the defaults of docs/physics.md §1.1 (the closed forms of the
    /// tests used to write these numbers out).
    #[test]
    fn defaults_are_the_tables() {
        let b = Basic::defaults();
        assert_eq!((b.c, b.t0, b.c_x, b.f0), (1e-4, 0.005, 10.0, 2.0));
        assert_eq!(
            b.tustin,
            Tustin {
                mu_coulomb: 0.2,
                mu_stribeck: 0.08,
                mu_viscous: 0.002,
                v_stribeck: 0.005
            }
        );
        assert_eq!(b.r_m, 0.005);
        // 2 mm per turn on r_m = 5 mm
        assert_eq!(
            b.lambda,
            (0.002f64 / (2.0 * std::f64::consts::PI * 0.005)).atan()
        );
        assert_eq!((b.inertia, b.m, b.k), (2e-6, 5.0, 100.0));
        assert_eq!(b.tustin.mu(0.0), b.tustin.mu_coulomb);
        assert_eq!(b.tustin.mu(-0.01), b.tustin.mu(0.01));
        assert!(nut_is_a_state(ModelKind::Backlash) && !nut_is_a_state(ModelKind::Basic));
    }

    #[test]
    fn the_consistent_flank_of_a_resisting_load_is_negative() {
        let b = Basic::defaults();
        let tau = b.steady_torque(50.0, -50.0);
        assert_eq!(tau, b.steady_torque_on(50.0, -50.0, -1.0));
        assert!(b.normal_force(50.0, -50.0, -tau, -1.0) < 0.0);
        // at rest the breakaway torque is the limit of check 1
        let near = Basic {
            c: 0.0,
            tustin: Tustin {
                mu_stribeck: 0.0,
                mu_viscous: 0.0,
                ..b.tustin
            },
            ..b
        };
        let lim = near.steady_torque_on(1e-12, -50.0, -1.0);
        assert!((lim - b.breakaway_torque(-50.0, 1.0, -1.0)).abs() < 1e-12);
    }
}
