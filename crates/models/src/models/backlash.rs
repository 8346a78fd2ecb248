//! Compliant threads with backlash (book 5.5.1), docs/physics.md §4.4: the model of §4.3 with
//! the backlash law (5.27) (§3.3): k_c > 0, c_c ≥ 0, δ_b ≥ 0, n ≥ 0 and the `clamp_pull` switch.

use super::{basic, friction_elements, COMPLIANT_SCALE};
use crate::defs::Model;
use crate::rules::{check, Rule, Shared};
use crate::table::{vr, ModelKind};
use crate::values::Values;
use leadscrew_kernel::data::{ContactLaw, ModelData};

pub(crate) static MODEL: Model = Model {
    kind: ModelKind::Backlash,
    coordinates: &[(vr::THETA, vr::OMEGA), (vr::X, vr::V)],
    data,
};

fn data(s: &Shared, v: &Values) -> Result<ModelData, String> {
    use Rule::*;
    let p = |name: &str, vref: u32, rule: Rule| check(v, name, vref, rule);
    let mut data = basic::base(s);
    let kc = p("k_c", vr::K_C, Positive)?;
    let cc = p("c_c", vr::C_C, NonNegative)?;
    let gap = p("backlash", vr::BACKLASH, NonNegative)?;
    let n = p("contact_exponent", vr::CONTACT_EXPONENT, NonNegative)?;
    data.law = ContactLaw::Backlash {
        kc,
        cc,
        half_gap: gap / 2.0,
        exponent: n,
        clamp: v.boolean[vr::CLAMP_PULL as usize],
    };
    data.scale[1] = COMPLIANT_SCALE;
    friction_elements(&mut data, s);
    Ok(data)
}
