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
                    "kinematic constraint instability at t = {t:.15} s: {what} for the thread normal force (flank sign {flank:+}); effective inertia I - r_m^2 tan(lambda) xi m = {inertia:.6e} kg.m2 for that sign{generalised} (rigid thread contact needs it > 0). The rigid threads lock up: raise the screw inertia I, lower the mass m or the friction coefficient mu_coulomb, or raise the lead (tan(lambda) = |lead| / (2 pi r_m); with tan(lambda) above the thread friction coefficient, xi < 0 and the instability cannot occur); or use a model with compliant threads (LeadScrewThreadCompliance, LeadScrewThreadSupportCompliance), where the contact force stays bounded"
                )
            }
            KernelError::LiftOff { t, load, preload } => write!(
                f,
                "antibacklash contact lost at t = {t:.15} s: the main nut half lifts off its flank (N1 -> 0) under the load F_load = {load} N against the preload P = k_n delta_n = {preload} N; the model (5.4) holds only while N1 > 0. Raise the preload (the parameter delta_n or k_n) above the load the drive sees, or use LeadScrewBacklash to simulate the nut with play"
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
