//! The seven models of MODELS.md as data for the generic kernel: each is one table entry (`q`,
//! M, f, v_n, v_t, contact law, friction elements), filled from the parameter values. The
//! parameter rules are checked here too, with messages naming the variable, its value and the
//! rule.

use crate::table::{configuration, drive, vr, ModelKind};
use crate::values::Values;
use leadscrew_kernel::data::{
    ContactLaw, Element, ElementLaw, ElementRole, ModelData, PreloadedHalf, Tustin, NE, NQ,
};

/// Parameter rules shared by all models: (name, value reference, rule).
#[derive(Clone, Copy)]
enum Rule {
    Positive,
    NonNegative,
}

fn check(kind: ModelKind, v: &Values, name: &str, vref: u32, rule: Rule) -> Result<f64, String> {
    let _ = kind;
    let x = v.real[vref as usize];
    if !x.is_finite() {
        return Err(format!("parameter {name} = {x}: must be finite"));
    }
    match rule {
        Rule::Positive if x <= 0.0 => Err(format!("parameter {name} = {x}: must be > 0")),
        Rule::NonNegative if x < 0.0 => Err(format!("parameter {name} = {x}: must be >= 0")),
        _ => Ok(x),
    }
}

/// Validates `kind`'s parameters and builds its kernel data.
pub fn build(kind: ModelKind, v: &Values) -> Result<ModelData, String> {
    use Rule::*;
    let p = |name: &str, vref: u32, rule: Rule| check(kind, v, name, vref, rule);
    let r_m = p("r_m", vr::R_M, Positive)?;
    let lambda = p("lead_angle", vr::LEAD_ANGLE, Positive)?;
    if lambda >= std::f64::consts::FRAC_PI_2 {
        return Err(format!(
            "parameter lead_angle = {lambda}: must be in (0, pi/2)"
        ));
    }
    let inertia = p("I", vr::I, Positive)?;
    let mass = p("m", vr::M, Positive)?;
    let k = p("k", vr::K, NonNegative)?;
    let c = p("c", vr::C, NonNegative)?;
    let t0 = p("T0", vr::T0, NonNegative)?;
    let c_x = p("c_x", vr::C_X, NonNegative)?;
    let f0 = p("F0", vr::F0, NonNegative)?;
    let mu1 = p("mu_coulomb", vr::MU_COULOMB, NonNegative)?;
    let mu2 = p("mu_stribeck", vr::MU_STRIBECK, NonNegative)?;
    let mu3 = p("mu_viscous", vr::MU_VISCOUS, NonNegative)?;
    let v0 = p("v_stribeck", vr::V_STRIBECK, Positive)?;
    if mu2 > mu1 {
        return Err(format!(
            "parameter mu_stribeck = {mu2}: must be <= mu_coulomb = {mu1} (the friction coefficient at speed, mu_coulomb - mu_stribeck, must not be negative)"
        ));
    }
    let dr = v.int[vr::DRIVE as usize];
    if dr != drive::ANGLE && dr != drive::SPEED {
        return Err(format!(
            "parameter drive = {dr}: must be 1 (angle) or 2 (speed)"
        ));
    }
    let ms = v.int[vr::MAX_STEPS as usize];
    if ms < 1 {
        return Err(format!("parameter max_steps = {ms}: must be >= 1"));
    }
    if kind == ModelKind::Basic {
        let cf = v.int[vr::CONFIGURATION as usize];
        if !(configuration::STANDARD..=configuration::FIXED_SCREW).contains(&cf) {
            return Err(format!(
                "parameter configuration = {cf}: must be 1 (standard), 2 (inverted), 3 (fixed_nut) or 4 (fixed_screw)"
            ));
        }
    }
    for (name, vref) in [
        ("theta_in", vr::THETA_IN),
        ("omega_in", vr::OMEGA_IN),
        ("F_load", vr::F_LOAD),
    ] {
        let x = v.real[vref as usize];
        if !x.is_finite() {
            return Err(format!("input {name} = {x}: must be finite"));
        }
    }

    let (sl, cl) = lambda.sin_cos();
    let tl = lambda.tan();
    let lead_per_rad = r_m * tl;
    let tustin = Tustin {
        mu_rest: mu1,
        mu_drop: mu2,
        mu_visc: mu3,
        v0,
    };
    let e = |i: usize| {
        let mut g = [0.0; NQ];
        g[i] = 1.0;
        g
    };
    let unused = Element {
        g: [0.0; NQ],
        law: ElementLaw::Coulomb(0.0),
        role: ElementRole::Nut,
    };
    let mut elements = [unused; NE];

    // The basic model's vectors (Sect. 5.3); the 3-coordinate models extend them.
    let mut data = ModelData {
        n: 2,
        mass: [inertia, mass, 0.0],
        stiffness: [k, 0.0, 0.0],
        damping: [c, c_x, 0.0],
        k_coupling: k,
        v_n: [r_m * sl, -cl, 0.0],
        v_t: [r_m * cl, sl, 0.0],
        law: ContactLaw::Rigid {
            w: [lead_per_rad, -1.0, 0.0],
        },
        tustin,
        elements,
        ne: 3,
        preload: None,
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
    };
    let compliant_scale = 1e-6;
    let linear = |v: &Values| -> Result<ContactLaw, String> {
        Ok(ContactLaw::Linear {
            kc: check(kind, v, "k_c", vr::K_C, Positive)?,
            cc: check(kind, v, "c_c", vr::C_C, NonNegative)?,
        })
    };
    match kind {
        ModelKind::Basic => {}
        ModelKind::Antibacklash => {
            let kn = p("k_n", vr::K_N, NonNegative)?;
            let dn = p("delta_n", vr::DELTA_N, NonNegative)?;
            data.preload = PreloadedHalf::new(kn * dn, r_m, tl);
        }
        ModelKind::ThreadCompliance => {
            data.law = linear(v)?;
            data.scale[1] = compliant_scale;
        }
        ModelKind::Backlash => {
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
            data.scale[1] = compliant_scale;
        }
        ModelKind::SupportCompliance | ModelKind::ThreadSupportCompliance => {
            let m1 = p("m1", vr::M1, Positive)?;
            let k1 = p("k1", vr::K1, Positive)?;
            let c1 = p("c1", vr::C1, NonNegative)?;
            data.n = 3;
            data.mass[2] = m1;
            data.stiffness[2] = k1;
            data.damping[2] = c1;
            data.v_n[2] = cl;
            data.v_t[2] = -sl;
            data.scale[2] = compliant_scale;
            if kind == ModelKind::SupportCompliance {
                data.law = ContactLaw::Rigid {
                    w: [lead_per_rad, -1.0, 1.0],
                };
            } else {
                data.law = linear(v)?;
                data.scale[1] = compliant_scale;
            }
        }
        ModelKind::NutCompliance => {
            let i2 = p("I2", vr::I2, Positive)?;
            let k2 = p("k2", vr::K2, Positive)?;
            let c2 = p("c2", vr::C2, NonNegative)?;
            data.n = 3;
            data.mass[2] = i2;
            data.stiffness[2] = k2;
            data.damping[2] = c2;
            data.v_n[2] = -r_m * sl;
            data.v_t[2] = -r_m * cl;
            // an angle: the nut rotation that moves the flank by the deflection scale (1e-6 m
            // over r_m = 5 mm: 2e-4 rad), not 1e-6 rad, which would ask for its velocity at
            // 1e-13 rad/s (rtol 1e-10), the round-off floor of the coupling torque's noise
            data.scale[2] = compliant_scale / r_m;
            data.law = ContactLaw::Rigid {
                w: [lead_per_rad, -1.0, -lead_per_rad],
            };
        }
    }
    // Friction elements: threads (g = v_t), screw supports (g = e_θ, T0), nut bearing (g = e_x, F0).
    elements[0] = Element {
        g: data.v_t,
        law: ElementLaw::Thread,
        role: ElementRole::Thread,
    };
    elements[1] = Element {
        g: e(0),
        law: ElementLaw::Coulomb(t0),
        role: ElementRole::Support,
    };
    elements[2] = Element {
        g: e(1),
        law: ElementLaw::Coulomb(f0),
        role: ElementRole::Nut,
    };
    data.elements = elements;
    data.derive()
}
