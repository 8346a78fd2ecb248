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
    // The preloaded half presses the opposite flank with N2 = P / (cos λ − μ s sin λ)
    // (docs/physics.md §4.2): at the forward breakaway (μ s = μ̃1') the denominator must stay
    // positive, or the half wedges and no positive N2 exists.
    let mu = s.tustin.mu_rest;
    if data.preload.is_some() && mu * s.tl >= 1.0 {
        return Err(format!(
            "the preloaded nut half wedges: cos(lambda) - mu' sin(lambda) = {:.6e} <= 0 at the breakaway coefficient mu' = mu_coulomb / cos(alpha_n) = {mu} (tan(lambda) = {:.6e} from lead and r_m, alpha_n from flank_angle), so its normal force N2 = P / (cos(lambda) - mu' sin(lambda)) has no positive value; the model (5.4) needs mu' tan(lambda) < 1: lower mu_coulomb or flank_angle, or lower |lead| or raise r_m",
            s.cl - mu * s.sl,
            s.tl
        ));
    }
    friction_elements(&mut data, s);
    Ok(data)
}
