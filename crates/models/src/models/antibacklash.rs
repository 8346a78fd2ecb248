//! The preloaded antibacklash nut (book 5.4), docs/physics.md §4.2: the basic model (§4.1) plus
//! the massless second nut half, preloaded by P = k_n δ_n against the opposite flank.

use super::{basic, friction_elements};
use crate::defs::Model;
use crate::rules::{check, Rule, Shared};
use crate::table::{vr, ModelKind};
use crate::values::Values;
use leadscrew_kernel::data::{ModelData, PreloadedHalf};

pub(crate) static MODEL: Model = Model {
    kind: ModelKind::Antibacklash,
    coordinates: &[(vr::THETA, vr::OMEGA), (vr::X, vr::V)],
    data,
};

fn data(s: &Shared, v: &Values) -> Result<ModelData, String> {
    use Rule::*;
    let p = |name: &str, vref: u32, rule: Rule| check(v, name, vref, rule);
    let mut data = basic::base(s);
    let kn = p("k_n", vr::K_N, NonNegative)?;
    let dn = p("delta_n", vr::DELTA_N, NonNegative)?;
    data.preload = PreloadedHalf::new(kn * dn, s.r_m, s.tl);
    friction_elements(&mut data, s);
    Ok(data)
}
