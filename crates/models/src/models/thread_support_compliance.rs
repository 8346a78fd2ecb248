//! Compliant threads and compliant supports (book 5.7), docs/physics.md §4.6: the axial supports
//! of 5.6 (§4.5) with the linear contact law (5.24) of 5.5 (§4.3) instead of the rigid pair.

use super::{basic, friction_elements, support_compliance, thread_compliance, COMPLIANT_SCALE};
use crate::defs::Model;
use crate::rules::Shared;
use crate::table::{vr, ModelKind};
use crate::values::Values;
use leadscrew_kernel::data::ModelData;

pub(crate) static MODEL: Model = Model {
    kind: ModelKind::ThreadSupportCompliance,
    coordinates: &[(vr::THETA, vr::OMEGA), (vr::X, vr::V), (vr::X1, vr::V1)],
    data,
};

fn data(s: &Shared, v: &Values) -> Result<ModelData, String> {
    let mut data = basic::base(s);
    support_compliance::axial_supports(&mut data, s, v)?;
    data.law = thread_compliance::linear(v)?;
    data.scale[1] = COMPLIANT_SCALE;
    friction_elements(&mut data, s);
    Ok(data)
}
