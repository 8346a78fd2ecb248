//! One file per model, each with the model's data for the generic kernel (docs/physics.md §3:
//! q, M, f, v_n, v_t, contact law, friction elements), its own parameter rules, and its
//! coordinates as output value references: a [`Model`](crate::defs::Model) named `MODEL`, which
//! `defs::model` picks by an exhaustive `match`. The rules every model shares are in
//! `crate::rules`.
//!
//! Every model starts from the basic model's vectors ([`basic::base`], §4.1) and changes what it
//! has of its own; the 3-coordinate models put their third body at index 2.

use crate::rules::Shared;
use leadscrew_kernel::data::{Element, ElementLaw, ElementRole, ModelData, NQ};

pub(crate) mod antibacklash;
pub(crate) mod backlash;
pub(crate) mod basic;
pub(crate) mod nut_compliance;
pub(crate) mod support_compliance;
pub(crate) mod thread_compliance;
pub(crate) mod thread_support_compliance;

/// The integrator's scale of a compliant coordinate (m): a thread deflection or an axial
/// support displacement.
const COMPLIANT_SCALE: f64 = 1e-6;

/// The unit vector e_i of q.
fn e(i: usize) -> [f64; NQ] {
    let mut g = [0.0; NQ];
    g[i] = 1.0;
    g
}

/// The friction elements every model has (§3.4): threads (g = v_t), screw supports (g = e_θ,
/// T0), nut bearing (g = e_x, F0). Set after v_t is final.
fn friction_elements(data: &mut ModelData, s: &Shared) {
    data.elements[0] = Element {
        g: data.v_t,
        law: ElementLaw::Thread,
        role: ElementRole::Thread,
    };
    data.elements[1] = Element {
        g: e(0),
        law: ElementLaw::Coulomb(s.t0),
        role: ElementRole::Support,
    };
    data.elements[2] = Element {
        g: e(1),
        law: ElementLaw::Coulomb(s.f0),
        role: ElementRole::Nut,
    };
}
