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
mod trial;

pub use error::KernelError;
pub use excitation::Excitation;
pub use limits::{MAXN, MODE_EVENTS, NEV, NY};
pub use mode::{trial_slot, EventKind, Mode, ModeInfo};
pub use outputs::Outputs;
pub use slipping::SlipContact;
pub use solve::Solution;
pub use trial::FrozenTrial;

use data::ModelData;

/// A mode's linear system.
type System = leadscrew_numerics::linalg::System<MAXN>;

/// The kernel of one instance: the model data plus scratch nothing (it is `Copy`-cheap to call).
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

    /// Number of integrator states.
    pub fn ny(&self) -> usize {
        2 * self.md.d + 2
    }

    pub(crate) fn is_rigid(&self) -> bool {
        self.md.law.is_rigid()
    }
}
