//! Compliant threads (book 5.5), docs/physics.md §4.3: the basic model's q, M, f, v_n, v_t with
//! the linear contact law N = k_c δ + c_c δ̇ (5.24) instead of the rigid pair, so that x is a
//! degree of freedom of its own.

use super::{basic, friction_elements, COMPLIANT_SCALE};
use crate::defs::Model;
use crate::rules::{check, Rule, Shared};
use crate::table::{vr, ModelKind};
use crate::values::Values;
use leadscrew_kernel::data::{ContactLaw, ModelData};

pub(crate) static MODEL: Model = Model {
    kind: ModelKind::ThreadCompliance,
    coordinates: &[(vr::THETA, vr::OMEGA), (vr::X, vr::V)],
    data,
};

fn data(s: &Shared, v: &Values) -> Result<ModelData, String> {
    let mut data = basic::base(s);
    data.law = linear(v)?;
    data.scale[1] = COMPLIANT_SCALE;
    friction_elements(&mut data, s);
    Ok(data)
}

/// The linear contact law (5.24) (§3.3), k_c > 0, c_c ≥ 0; the compliant threads of 5.7 have it
/// too.
pub(super) fn linear(v: &Values) -> Result<ContactLaw, String> {
    Ok(ContactLaw::Linear {
        kc: check(v, "k_c", vr::K_C, Rule::Positive)?,
        cc: check(v, "c_c", vr::C_C, Rule::NonNegative)?,
    })
}
