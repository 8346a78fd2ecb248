//! The generic non-smooth solver of docs/physics.md (§3, §5–§8): for a model given as
//! [`data::ModelData`], the accelerations in a mode (which friction groups slip and in which
//! direction, which flank carries N), the event functions that tell when the mode stops being
//! valid, the decision of the new mode at an event (stick/breakaway rule, flank choice,
//! kinematic constraint instability), and the event loop of a communication step. It knows
//! nothing of FMI and nothing of a particular model.
//!
//! Every sign in the equations is held by the [`Mode`] (§2.4, §5.1): between events the
//! right-hand side is smooth and may be evaluated slightly beyond the mode's domain (as the trial
//! stages of an adaptive step do); consistency is tested only where a mode is decided.
//!
//! # Modules
//!
//! - [`data`]: the model as data (§3, §4): [`data::ModelData`], the Tustin law (§2), the friction
//!   elements and their groups, the contact law and [`data::PreloadedHalf`] (§4.2).
//! - [`limits`]: the size limits of every fixed-capacity array, checked at compile time.
//! - `mode`: [`Mode`] (§5.1), [`EventKind`] with its restart slots, [`ModeInfo`].
//! - `excitation`: [`Excitation`], θ_i(t), R(t) and the motor torque τ_m(t) within a
//!   communication step (§3.7).
//! - `contact`: one module per contact law (§3.3), `rigid`, `linear` and `backlash`, and the
//!   one dispatch on [`data::ContactLaw`].
//! - `preload`: what the antibacklash half contributes (§4.2).
//! - `stops`: the end stops of the nut's travel (§11.5), [`data::EndStops`].
//! - `solve`: the general solve of a mode (§5.2), [`Solution`].
//! - `slipping`: the all-slipping closed form (§5.3), [`SlipContact`].
//! - `rhs`: the integrator's right-hand side in a mode, with the rotor of the torque drive (§3.9).
//! - `trial`: the breakaway trials and functions (§5.5), [`FrozenTrial`] (§5.6).
//! - `painleve`: D₀, the effective inertia and the Painlevé error (§5.4).
//! - `stick`: the rank of the stuck groups, the stick normal force (§5.7) and the
//!   indeterminate stick (§7.8).
//! - `events`: the event functions of a mode (§6.2).
//! - `decide`: the mode decision (§7).
//! - `outputs`: [`Outputs`] (§5.8) and the stored energy (§8.2).
//! - `error`: [`KernelError`] (§7.11).
//! - [`simulation`]: [`simulation::Simulation`], the event loop of a communication step (§6.3),
//!   the frames its angles and times are counted in (§3.8), and its recorded state; and the
//!   same simulation answering a Model Exchange master one instant at a time (§6.5).

#![forbid(unsafe_code)]
// The numerics index several parallel fixed-size arrays in one loop (q, q̇, M, g_j, stages);
// iterator chains would hide which index runs over what.
#![allow(clippy::needless_range_loop)]

pub mod data;
pub mod simulation;

mod contact;
mod decide;
mod error;
mod events;
mod excitation;
pub mod limits;
mod mode;
mod outputs;
mod painleve;
mod preload;
mod rhs;
mod slipping;
mod solve;
mod stick;
mod stops;
mod trial;

pub use decide::Reading;
pub use error::KernelError;
pub use excitation::Excitation;
pub use limits::{MAXN, MODE_EVENTS, NEV, NR, NY};
pub use mode::{trial_slot, EventKind, Mode, ModeInfo};
pub use outputs::Outputs;
pub use slipping::SlipContact;
pub use solve::Solution;
pub use trial::FrozenTrial;

use data::ModelData;

/// A mode's linear system.
type System = leadscrew_numerics::linalg::System<MAXN>;

/// The kernel of one instance: the model data and nothing else (no scratch state), so that
/// every method takes `&self`.
#[derive(Clone, Debug, PartialEq)]
pub struct Kernel {
    /// The model
    pub md: ModelData,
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

    /// Number of integrator states: p, ṗ, the two energies, and the rotor's angle and speed in
    /// torque drive (docs/physics.md §3.9).
    pub fn ny(&self) -> usize {
        2 * self.md.d + 2 + if self.md.rotor.is_some() { 2 * NR } else { 0 }
    }

    /// Index of θ_i in the integrator state when the rotor is a coordinate (torque drive);
    /// θ̇_i follows it.
    #[inline(always)]
    pub fn rotor_index(&self) -> Option<usize> {
        self.md.rotor.map(|_| 2 * self.md.d + 2)
    }

    /// θ_i and θ̇_i at (t, y): the rotor's state in torque drive (§3.9), the excitation's
    /// prescribed angle and speed otherwise (§3.7).
    #[inline(always)]
    pub(crate) fn motor(&self, t: f64, y: &[f64; NY], exc: &Excitation) -> (f64, f64) {
        match self.rotor_index() {
            Some(r) => (y[r], y[r + 1]),
            None => exc.theta_i(t),
        }
    }

    pub(crate) fn is_rigid(&self) -> bool {
        self.md.law.is_rigid()
    }
}
