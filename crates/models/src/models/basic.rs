//! The basic model (book 5.3) and its four configurations, docs/physics.md §4.1: q = (θ, x),
//! M = diag(I, m), the rigid pair x = ℓ θ (2.3). Its vectors are the start of every other model
//! ([`base`]).

use super::friction_elements;
use crate::defs::Model;
use crate::rules::Shared;
use crate::table::{configuration, vr, ModelKind};
use crate::values::Values;
use leadscrew_kernel::data::{ContactLaw, Element, ElementLaw, ElementRole, ModelData, NE, NQ};

pub(crate) static MODEL: Model = Model {
    kind: ModelKind::Basic,
    coordinates: &[(vr::THETA, vr::OMEGA), (vr::X, vr::V)],
    data,
};

fn data(s: &Shared, v: &Values) -> Result<ModelData, String> {
    // The configuration only says what I and m stand for; it does not change the data.
    let cf = v.int[vr::CONFIGURATION as usize];
    if !(configuration::STANDARD..=configuration::FIXED_SCREW).contains(&cf) {
        return Err(format!(
            "parameter configuration = {cf}: must be 1 (standard), 2 (inverted), 3 (fixed_nut) or 4 (fixed_screw)"
        ));
    }
    let mut data = base(s);
    friction_elements(&mut data, s);
    Ok(data)
}

/// The basic model's vectors (Sect. 5.3); the other models change or extend them. The friction
/// elements are still unset (`super::friction_elements` sets them once v_t is final).
pub(super) fn base(s: &Shared) -> ModelData {
    let Shared {
        r_m,
        inertia,
        mass,
        k,
        c,
        c_x,
        tustin,
        sl,
        cl,
        tl,
        lead_per_rad,
        rotor,
        stops,
        ..
    } = *s;
    let unused = Element {
        g: [0.0; NQ],
        law: ElementLaw::Coulomb(0.0),
        role: ElementRole::Nut,
    };
    let elements = [unused; NE];
    ModelData {
        n: 2,
        mass: [inertia, mass, 0.0],
        mass_names: ["I", "m", ""],
        stiffness: [k, 0.0, 0.0],
        damping: [c, c_x, 0.0],
        k_coupling: k,
        rotor,
        v_n: [r_m * sl, -cl, 0.0],
        v_t: [r_m * cl, sl, 0.0],
        law: ContactLaw::Rigid {
            w: [lead_per_rad, -1.0, 0.0],
        },
        tustin,
        elements,
        ne: 3,
        preload: None,
        stops,
        r_m,
        tan_l: tl,
        scale: [1e-3, 1e-3 * lead_per_rad, 1e-3],
        d: 0,
        basis: Default::default(),
        mb: Default::default(),
        ng: 0,
        group_of: [0; NE],
        alpha: [0.0; NE],
        group_dir: Default::default(),
        group_reaction: Default::default(),
        thread: 0,
        mhat_inv: Default::default(),
    }
}
