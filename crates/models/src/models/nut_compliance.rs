//! The rotationally compliant nut (book 5.8), docs/physics.md §4.7: q = (θ, x, θ2), the nut's
//! inertia I2 on a mounting k2, c2, and the rigid pair x = ℓ (θ − θ2) (5.42), (5.50).

use super::{basic, friction_elements, COMPLIANT_SCALE};
use crate::defs::Model;
use crate::rules::{check, Rule, Shared};
use crate::table::{vr, ModelKind};
use crate::values::Values;
use leadscrew_kernel::data::{ContactLaw, ModelData};

pub(crate) static MODEL: Model = Model {
    kind: ModelKind::NutCompliance,
    coordinates: &[
        (vr::THETA, vr::OMEGA),
        (vr::X, vr::V),
        (vr::THETA2, vr::OMEGA2),
    ],
    data,
};

fn data(s: &Shared, v: &Values) -> Result<ModelData, String> {
    use Rule::*;
    let p = |name: &str, vref: u32, rule: Rule| check(v, name, vref, rule);
    let Shared {
        r_m,
        sl,
        cl,
        lead_per_rad,
        ..
    } = *s;
    let mut data = basic::base(s);
    let i2 = p("I2", vr::I2, Inertia)?;
    let k2 = p("k2", vr::K2, Positive)?;
    let c2 = p("c2", vr::C2, NonNegative)?;
    data.n = 3;
    data.mass[2] = i2;
    data.mass_names[2] = "I2";
    data.stiffness[2] = k2;
    data.damping[2] = c2;
    data.v_n[2] = -r_m * sl;
    data.v_t[2] = -r_m * cl;
    // an angle: the nut rotation that moves the flank by the deflection scale (1e-6 m
    // over r_m = 5 mm: 2e-4 rad), not 1e-6 rad, which would ask for its velocity at
    // 1e-13 rad/s (rtol 1e-10), the round-off floor of the coupling torque's noise
    data.scale[2] = COMPLIANT_SCALE / r_m;
    data.law = ContactLaw::Rigid {
        w: [lead_per_rad, -1.0, -lead_per_rad],
    };
    friction_elements(&mut data, s);
    Ok(data)
}
