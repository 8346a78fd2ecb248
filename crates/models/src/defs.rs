//! The seven models of docs/physics.md §4 as data for the generic kernel (§3): each is one
//! [`Model`] in its own file under `models/` (`q`, M, f, v_n, v_t, contact law, friction
//! elements, its parameter rules and its coordinates), filled from the parameter values. The
//! rules every model shares are in `rules.rs`. Messages of a broken rule name the variable, its
//! value and the rule.
//!
//! [`model`] is the one place that maps a [`ModelKind`] to its file, by an exhaustive `match`:
//! a model added to `models.toml` does not compile until it has one.

use crate::models::{
    antibacklash, backlash, basic, nut_compliance, support_compliance, thread_compliance,
    thread_support_compliance,
};
use crate::rules::{self, Shared};
use crate::table::ModelKind;
use crate::values::Values;
use leadscrew_kernel::data::ModelData;

/// One model, as the instance and the tests ask for it.
pub struct Model {
    /// Which model
    pub kind: ModelKind,
    /// The generalized coordinates q in the kernel's order (θ first, x second: the kernel's
    /// `THETA` and `X`, then the model's third body, if any), each as the value references of
    /// the outputs of its position and its velocity.
    pub coordinates: &'static [(u32, u32)],
    /// Checks the model's own parameter rules and fills its data from the values (before
    /// `ModelData::derive`).
    pub(crate) data: fn(&Shared, &Values) -> Result<ModelData, String>,
}

/// The model of `kind`.
pub fn model(kind: ModelKind) -> &'static Model {
    match kind {
        ModelKind::Basic => &basic::MODEL,
        ModelKind::Antibacklash => &antibacklash::MODEL,
        ModelKind::ThreadCompliance => &thread_compliance::MODEL,
        ModelKind::Backlash => &backlash::MODEL,
        ModelKind::SupportCompliance => &support_compliance::MODEL,
        ModelKind::ThreadSupportCompliance => &thread_support_compliance::MODEL,
        ModelKind::NutCompliance => &nut_compliance::MODEL,
    }
}

/// The coordinates of `kind`'s q as (position, velocity) output value references, in order.
pub fn coordinates(kind: ModelKind) -> &'static [(u32, u32)] {
    model(kind).coordinates
}

/// Validates `kind`'s parameters (the shared rules first, then the model's own) and builds its
/// kernel data.
pub fn build(kind: ModelKind, v: &Values) -> Result<ModelData, String> {
    let shared = rules::shared(v)?;
    (model(kind).data)(&shared, v)?.derive()
}
