//! Why the kernel cannot go on (docs/physics.md §7.11): the errors that end a simulation.

/// Why the kernel cannot go on.
#[derive(Clone, Debug, PartialEq)]
pub enum KernelError {
    /// No or two consistent N: the kinematic constraint instability (docs/physics.md §5.4,
    /// §7.7).
    Painleve {
        /// Time
        t: f64,
        /// Flank sign in play
        flank: i8,
        /// Effective inertia I − r_m² tan λ ξ m (generalised), kg m²
        inertia: f64,
        /// The part of the screw side's inertia that the carriage's mass, reflected through the
        /// lead, takes away (m r_m² tan λ ξ for 5.3), kg m²
        reflected: f64,
        /// The carriage mass at which the effective inertia of this flank vanishes with the
        /// breakaway coefficient μ̃1 (the design's threshold, the largest μ of the law but for
        /// its viscous rise), kg; NaN where the mass does not lower it
        threshold: f64,
        /// The carriage mass m, kg
        mass: f64,
        /// D/D₀ of the mode in play where other friction groups are stuck in it (NaN
        /// otherwise): the effective inertia of that constrained motion relative to the
        /// frictionless one, which the decision found non-positive
        ratio: f64,
        /// The third coordinate's mass parameter that the generalised effective inertia also
        /// depends on ("m1", "I2"), or "" for a two-coordinate model
        third_mass: &'static str,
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
    /// The antibacklash nut's preloaded half wedges: cos λ − μ s sin λ reaches 0 (§4.2).
    Wedge {
        /// Time
        t: f64,
        /// μ s of the threads at that instant (the coefficient of the sliding speed)
        mu: f64,
        /// tan λ
        tan_l: f64,
    },
    /// Both slip directions are consistent for a group.
    Ambiguous {
        /// Time
        t: f64,
        /// Group
        group: usize,
    },
    /// No consistent mode at all: compliant threads only (a rigid pair reports Painlevé or
    /// lift-off), where it should not happen for a state on a trajectory of the drive.
    NoMode {
        /// Time
        t: f64,
    },
}

impl std::fmt::Display for KernelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            KernelError::Painleve {
                t,
                flank,
                inertia,
                reflected,
                threshold,
                mass,
                ratio,
                third_mass,
                what,
            } => {
                let generalised = if third_mass.is_empty() {
                    String::new()
                } else {
                    format!(" (generalised to this model's inertias I, m and {third_mass})")
                };
                write!(
                    f,
                    "kinematic constraint instability at t = {t:.15} s: {what} for the thread normal force (flank sign {flank:+}); effective inertia I - r_m^2 tan(lambda) xi m = {inertia:.6e} kg.m2 for that sign{generalised} (rigid thread contact needs it > 0)"
                )?;
                if ratio.is_finite() {
                    write!(f, "; with the other friction groups as they are held, the motion's effective inertia is {ratio:.3e} of its frictionless value (it must be > 0)")?;
                }
                if threshold.is_finite() {
                    write!(f, ". The carriage (m = {mass} kg), reflected through the lead, takes {reflected:.4e} kg.m2 of the screw side's inertia here; with the breakaway friction mu_coulomb this design moves on this flank only with m below {threshold:.4} kg")?;
                }
                write!(
                    f,
                    ". The rigid threads lock up: lower the mass m, raise the screw inertia I, lower the friction coefficient mu_coulomb, or raise the lead (tan(lambda) = |lead| / (2 pi r_m); with tan(lambda) above the thread friction coefficient, xi < 0 and the instability cannot occur); or simulate the drive with compliant threads (LeadScrewThreadCompliance, LeadScrewThreadSupportCompliance), whose contact force stays bounded (beyond the threshold its motion then depends on the contact stiffness k_c)"
                )
            }
            KernelError::LiftOff { t, load, preload } => write!(
                f,
                "antibacklash contact lost at t = {t:.15} s: the main nut half lifts off its flank (N1 -> 0) under the load F_load = {load} N against the preload P = k_n delta_n = {preload} N; the model (5.4) holds only while N1 > 0. Raise the preload (the parameter delta_n or k_n) above the load the drive sees, or use LeadScrewBacklash to simulate the nut with play"
            ),
            KernelError::Wedge { t, mu, tan_l } => write!(
                f,
                "the preloaded nut half wedges at t = {t:.15} s: the thread friction coefficient has risen with the sliding speed to mu' = {mu:.6} (mu_viscous), where mu' tan(lambda) = {:.6} reaches 1, so the half's normal force N2 = P / (cos(lambda) - mu' sin(lambda)) has no bounded value; the model (5.4) needs mu' tan(lambda) < 1: lower mu_viscous or the speed, or lower |lead| or raise r_m",
                mu * tan_l
            ),
            KernelError::Ambiguous { t, group } => write!(
                f,
                "ambiguous friction mode at t = {t:.15} s: friction group {group} could break away in both directions (the rigid drive has no unique motion there): raise the screw inertia I or lower the friction coefficients, or use a model with compliant threads"
            ),
            KernelError::NoMode { t } => {
                write!(f, "no consistent friction mode at t = {t:.15} s: no stick or slip of the friction groups agrees with the accelerations at this state, although compliant threads have one at every state the drive can reach; the state is far off the drive's trajectory (a master's step over several switches at once): take smaller steps or a tighter tolerance")
            }
        }
    }
}
