//! Axially compliant screw supports (book 5.6), docs/physics.md §4.5: q = (θ, x, x1), the screw's
//! axial mass m1 on supports k1, c1, and the rigid pair x − x1 = ℓ θ (5.29), (5.37).

use super::{basic, friction_elements, COMPLIANT_SCALE};
use crate::defs::Model;
use crate::rules::{check, Rule, Shared};
use crate::table::{vr, ModelKind};
use crate::values::Values;
use leadscrew_kernel::data::{ContactLaw, ModelData};

pub(crate) static MODEL: Model = Model {
    kind: ModelKind::SupportCompliance,
    coordinates: &[(vr::THETA, vr::OMEGA), (vr::X, vr::V), (vr::X1, vr::V1)],
    data,
};

fn data(s: &Shared, v: &Values) -> Result<ModelData, String> {
    let lead_per_rad = s.lead_per_rad;
    let mut data = basic::base(s);
    axial_supports(&mut data, s, v)?;
    data.law = ContactLaw::Rigid {
        w: [lead_per_rad, -1.0, 1.0],
    };
    friction_elements(&mut data, s);
    Ok(data)
}

/// The third coordinate x1, the axial motion of the screw (m1, k1 > 0, c1 ≥ 0), with its entries
/// of M, f, v_n (5.35) and v_t (5.36); the compliant supports of 5.7 (§4.6) have it too.
pub(super) fn axial_supports(data: &mut ModelData, s: &Shared, v: &Values) -> Result<(), String> {
    use Rule::*;
    let p = |name: &str, vref: u32, rule: Rule| check(v, name, vref, rule);
    let Shared { sl, cl, .. } = *s;
    let m1 = p("m1", vr::M1, Inertia)?;
    let k1 = p("k1", vr::K1, Positive)?;
    let c1 = p("c1", vr::C1, NonNegative)?;
    data.n = 3;
    data.mass[2] = m1;
    data.mass_names[2] = "m1";
    data.stiffness[2] = k1;
    data.damping[2] = c1;
    data.v_n[2] = cl;
    data.v_t[2] = -sl;
    data.scale[2] = COMPLIANT_SCALE;
    Ok(())
}
