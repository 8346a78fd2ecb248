//! The seven models of docs/physics.md §4 as data for the generic kernel (§3): each is one
//! [`Model`] in its own file under `models/` (`q`, M, f, v_n, v_t, contact law, friction
//! elements, its parameter rules and its coordinates), filled from the parameter values. The
//! rules every model shares are in `rules.rs`. Messages of a broken rule name the variable, its
//! value and the rule.
//!
//! [`model`] is the one place that maps a [`ModelKind`] to its file, by an exhaustive `match`:
//! a model added to `models.toml` does not compile until it has one.
//!
//! [`calculated`] gives what every model derives from its parameters for the instance: the
//! calculated parameters (lead angle, efficiencies, self-locking; docs/physics.md §11.1, §11.3)
//! and what the instance applies at the model's boundary (the hand, §11.1, and the flank factor
//! of `N_flank`, §11.2).

use crate::models::{
    antibacklash, backlash, basic, nut_compliance, support_compliance, thread_compliance,
    thread_support_compliance,
};
use crate::rules::{self, Shared};
use crate::table::{vr, ModelKind};
use crate::values::Values;
use leadscrew_kernel::data::{ContactLaw, ModelData};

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
    let data = (model(kind).data)(&shared, v)?;
    // A rigid thread pair wedges where the friction angle and the lead angle add up to 90° or
    // more (μ̃1' tan λ ≥ 1 at the breakaway coefficient): on the flank whose friction points
    // along the lead, cos λ + μ_s sin λ ≤ 0 and no finite normal force moves the pair, so the
    // rigid model has no unique motion there (docs/physics.md §5.4). Compliant threads keep
    // the contact force bounded and run such a design.
    let mu = shared.tustin.mu_rest;
    if matches!(data.law, ContactLaw::Rigid { .. }) && mu * shared.tl >= 1.0 {
        return Err(format!(
            "the rigid threads wedge: mu' tan(lambda) = {:.6e} >= 1 with the breakaway coefficient mu' = mu_coulomb / cos(alpha_n) = {mu:.6e} (alpha_n from flank_angle) and tan(lambda) = |lead| / (2 pi r_m) = {:.6e}; the lead angle and the friction angle add up to 90 degrees or more, and turning the screw one way needs an unbounded thread force, which a rigid thread pair cannot represent (efficiency_forward <= 0). Lower mu_coulomb or flank_angle, or lower tan(lambda) by raising r_m or lowering |lead|; or simulate the design with compliant threads (LeadScrewThreadCompliance, LeadScrewThreadSupportCompliance)",
            mu * shared.tl,
            shared.tl
        ));
    }
    data.derive()
}

/// What the instance derives from the parameters besides the kernel data: the calculated
/// parameters and the boundary of a model (docs/physics.md §11.1–§11.3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calculated {
    /// λ = atan(|l| / (2π r_m)), rad (`lead_angle`)
    pub lead_angle: f64,
    /// η_f at μ' = (μ̃1 − μ̃2) / cos α_n (`efficiency_forward`)
    pub efficiency_forward: f64,
    /// η_b at the same μ' (`efficiency_backward`)
    pub efficiency_backward: f64,
    /// μ̃1 / cos α_n ≥ tan λ (`self_locking`)
    pub self_locking: bool,
    /// +1 right hand, −1 left hand: the factor of every axial input and output (§11.1)
    pub hand: f64,
    /// 1 / cos α_n: `N_flank` = N times this (§11.2)
    pub flank_factor: f64,
}

impl Calculated {
    /// The calculated parameters into the value arrays, at their value references.
    pub fn write(&self, v: &mut Values) {
        v.real[vr::LEAD_ANGLE as usize] = self.lead_angle;
        v.real[vr::EFFICIENCY_FORWARD as usize] = self.efficiency_forward;
        v.real[vr::EFFICIENCY_BACKWARD as usize] = self.efficiency_backward;
        v.boolean[vr::SELF_LOCKING as usize] = self.self_locking;
    }
}

/// The axial outputs, which a left-hand thread negates at the model's boundary along with the
/// load `F_load` (docs/physics.md §11.1): the nut's and the screw's axial positions and speeds
/// and the end stops' force. Every other variable is the same number for either hand.
pub const AXIAL: [u32; 5] = [vr::X, vr::V, vr::X1, vr::V1, vr::F_STOP];

/// The sign of the lead in `v`: −1 for a left-hand thread, +1 otherwise (also for values the
/// rules reject, which never reach a simulation).
pub fn hand(v: &Values) -> f64 {
    if v.real[vr::LEAD as usize] < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// Validates the shared parameters and derives the calculated ones (docs/physics.md §11.3):
/// with μ' = (μ̃1 − μ̃2) / cos α_n the Coulomb level at speed,
/// η_f = tan λ (1 − μ' tan λ) / (tan λ + μ') and η_b = (tan λ − μ') / (tan λ (1 + μ' tan λ));
/// self-locking when μ̃1 / cos α_n ≥ tan λ.
pub fn calculated(v: &Values) -> Result<Calculated, String> {
    let s = rules::shared(v)?;
    let tl = s.tl;
    let mu = s.tustin.mu_rest - s.tustin.mu_drop;
    Ok(Calculated {
        lead_angle: s.lambda,
        efficiency_forward: tl * (1.0 - mu * tl) / (tl + mu),
        efficiency_backward: (tl - mu) / (tl * (1.0 + mu * tl)),
        self_locking: s.tustin.mu_rest >= tl,
        hand: s.hand,
        flank_factor: s.flank_factor,
    })
}
