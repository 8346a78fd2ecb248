//! The parameter rules every model shares (docs/physics.md §4: r_m, v0 > 0; 0 < I, m ≤ 1e6;
//! lead ≠ 0 with 0 < λ < π/2 and 0 ≤ flank angle < π/2 (§11.1, §11.2); k, c, T0, c_x, F0, μ̃1,
//! μ̃2, μ̃3 ≥ 0; μ̃2 ≤ μ̃1 (§2.1); 0 < I, m ≤ 1e6; 0 < J_m ≤ 1e6, c_m ≥ 0 (§3.9); with end stops
//! x_min < x_max, k_s > 0, c_s ≥ 0 (§11.5)), the check of one parameter that the models' own
//! rules use too, and what every model derives from them: the lead angle, the hand, the thread
//! friction with the flank factor, the rotor, the end stops. Every message names the variable,
//! its value and the rule.

use crate::table::{drive, vr};
use crate::values::Values;
use leadscrew_kernel::data::{EndStops, Rotor, Tustin};

/// The rule a Real parameter must obey (besides being finite).
#[derive(Clone, Copy)]
pub(crate) enum Rule {
    Positive,
    NonNegative,
    /// Any finite value
    Finite,
    /// Any finite value but 0
    NonZero,
    /// A mass (kg) or a moment of inertia (kg m²): > 0 and at most [`MAX_INERTIA`].
    Inertia,
}

/// The largest mass (kg) or moment of inertia (kg m²) accepted: a thousand tonnes, beyond any
/// lead screw drive. The error control keeps velocities to an absolute accuracy set by the
/// coordinates' scales, not by the masses, so the kinetic energy ½ m v² of a far heavier body
/// carries the velocity's error times m: at m = 1e30 kg the stored energy was off by 1e8 J
/// against 0.1 J of work. Up to this bound the energy balance holds to the tolerance.
pub const MAX_INERTIA: f64 = 1e6;

/// The value of the Real parameter `name` (value reference `vref`) if it is finite and obeys
/// `rule`.
pub(crate) fn check(v: &Values, name: &str, vref: u32, rule: Rule) -> Result<f64, String> {
    let x = v.real[vref as usize];
    if !x.is_finite() {
        return Err(format!("parameter {name} = {x}: must be finite"));
    }
    match rule {
        Rule::Positive if x <= 0.0 => Err(format!("parameter {name} = {x}: must be > 0")),
        Rule::NonNegative if x < 0.0 => Err(format!("parameter {name} = {x}: must be >= 0")),
        Rule::NonZero if x == 0.0 => Err(format!("parameter {name} = {x}: must not be 0")),
        Rule::Inertia if x <= 0.0 => Err(format!("parameter {name} = {x}: must be > 0")),
        Rule::Inertia if x > MAX_INERTIA => Err(format!(
            "parameter {name} = {x:e}: must be at most {MAX_INERTIA:e} (a mass in kg or an inertia in kg m²), beyond which the energy outputs lose their accuracy; a body this heavy is better modelled as fixed"
        )),
        // A subnormal number has lost digits (and its products with the model's other numbers
        // underflow to zero): I = 1e-310 passed "> 0" and gave N = 0 under a 50 N load.
        _ if x != 0.0 && !x.is_normal() => Err(format!(
            "parameter {name} = {x:e}: is below the smallest normal double ({:e}), where the numbers lose their digits; use 0 or a value of at least that size (in the variable's SI unit)",
            f64::MIN_POSITIVE
        )),
        _ => Ok(x),
    }
}

/// The parameters every model has, validated, and what every model derives from them.
#[derive(Clone, Copy)]
pub(crate) struct Shared {
    pub r_m: f64,
    pub inertia: f64,
    pub mass: f64,
    pub k: f64,
    pub c: f64,
    pub t0: f64,
    pub c_x: f64,
    pub f0: f64,
    /// The thread friction law (§2.1) with its coefficients scaled by the flank factor: μ'
    /// (§11.2)
    pub tustin: Tustin,
    /// λ = atan(|l| / (2π r_m)) (§11.1)
    pub lambda: f64,
    /// +1 for a right-hand thread, −1 for a left-hand one: the sign of the lead (§11.1)
    pub hand: f64,
    /// 1 / cos α_n = √(1 + tan²α cos²λ), the thread form's friction factor (§11.2)
    pub flank_factor: f64,
    /// sin λ
    pub sl: f64,
    /// cos λ
    pub cl: f64,
    /// tan λ
    pub tl: f64,
    /// ℓ = r_m tan λ, the lead per radian
    pub lead_per_rad: f64,
    /// The motor's rotor, in torque drive (§3.9)
    pub rotor: Option<Rotor>,
    /// The end stops in the kernel's right-handed frame (mirrored for a left hand), if on
    pub stops: Option<EndStops>,
}

/// Checks the shared rules (the parameters, `drive`, `max_steps` and that the inputs are finite)
/// in the order of the table, and derives the shared quantities.
pub(crate) fn shared(v: &Values) -> Result<Shared, String> {
    use Rule::*;
    let p = |name: &str, vref: u32, rule: Rule| check(v, name, vref, rule);
    let r_m = p("r_m", vr::R_M, Positive)?;
    let lead = p("lead", vr::LEAD, NonZero)?;
    // λ = atan(|l| / (2π r_m)) (§11.1): in (0, π/2) unless the ratio under- or overflows
    let lambda = (lead.abs() / (2.0 * std::f64::consts::PI * r_m)).atan();
    if !(lambda.is_normal() && lambda < std::f64::consts::FRAC_PI_2) {
        return Err(format!(
            "parameters lead = {lead:e} m and r_m = {r_m:e} m: the lead angle atan(|lead| / (2 pi r_m)) = {lambda:e} rad must lie in (0, pi/2) as a normal double; use a lead and a mean radius of comparable size"
        ));
    }
    let alpha = p("flank_angle", vr::FLANK_ANGLE, NonNegative)?;
    if alpha >= std::f64::consts::FRAC_PI_2 {
        return Err(format!(
            "parameter flank_angle = {alpha}: must be < pi/2 (the thread's half-angle in the axial section, in rad: 0 for a square thread, 0.2618 for a metric trapezoidal one)"
        ));
    }
    let inertia = p("I", vr::I, Inertia)?;
    let mass = p("m", vr::M, Inertia)?;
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
    if !(drive::ANGLE..=drive::TORQUE).contains(&dr) {
        return Err(format!(
            "parameter drive = {dr}: must be 1 (angle), 2 (speed) or 3 (torque)"
        ));
    }
    let ms = v.int[vr::MAX_STEPS as usize];
    if ms < 1 {
        return Err(format!("parameter max_steps = {ms}: must be >= 1"));
    }
    // checked in every drive, so that a parameter set does not become invalid by its drive
    let rotor = Rotor {
        inertia: p("J_motor", vr::J_MOTOR, Inertia)?,
        damping: p("c_motor", vr::C_MOTOR, NonNegative)?,
    };
    let hand = if lead < 0.0 { -1.0 } else { 1.0 };
    let stops = if v.boolean[vr::END_STOPS as usize] {
        let x_min = p("x_min", vr::X_MIN, Finite)?;
        let x_max = p("x_max", vr::X_MAX, Finite)?;
        if x_min >= x_max {
            return Err(format!(
                "parameters x_min = {x_min} m and x_max = {x_max} m: with end_stops = true, x_min must be < x_max (the nut travels between them)"
            ));
        }
        let k_stop = p("k_stop", vr::K_STOP, Positive)?;
        let c_stop = p("c_stop", vr::C_STOP, NonNegative)?;
        // a left hand runs as the mirrored right hand: its stops at −x_max and −x_min
        let (lower, upper) = if hand < 0.0 {
            (-x_max, -x_min)
        } else {
            (x_min, x_max)
        };
        Some(EndStops {
            lower,
            upper,
            k: k_stop,
            c: c_stop,
            origin: 0.0,
        })
    } else {
        None
    };
    for (name, vref) in [
        ("theta_in", vr::THETA_IN),
        ("omega_in", vr::OMEGA_IN),
        ("F_load", vr::F_LOAD),
        ("tau_motor", vr::TAU_MOTOR),
    ] {
        let x = v.real[vref as usize];
        if !x.is_finite() {
            return Err(format!("input {name} = {x}: must be finite"));
        }
    }

    let (sl, cl) = lambda.sin_cos();
    let tl = lambda.tan();
    let lead_per_rad = r_m * tl;
    // μ' = μ / cos α_n with tan α_n = tan α cos λ (§11.2); exactly 1 for the square thread
    let tan_an = alpha.tan() * cl;
    let flank_factor = (1.0 + tan_an * tan_an).sqrt();
    let tustin = Tustin {
        mu_rest: mu1 * flank_factor,
        mu_drop: mu2 * flank_factor,
        mu_visc: mu3 * flank_factor,
        v0,
    };
    Ok(Shared {
        r_m,
        inertia,
        mass,
        k,
        c,
        t0,
        c_x,
        f0,
        tustin,
        lambda,
        hand,
        flank_factor,
        sl,
        cl,
        tl,
        lead_per_rad,
        rotor: (dr == drive::TORQUE).then_some(rotor),
        stops,
    })
}
