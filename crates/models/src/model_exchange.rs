//! The continuous states of a model for Model Exchange, in the order of the state vector, each
//! with the variable that is its derivative: the independent coordinates p and their velocities
//! ṗ (the kernel's order, docs/physics.md §3.5), the dissipated energy and the input work (§8),
//! and the motor side of the coupling, θ_i and θ̇_i (the rotor's angle and speed in torque drive,
//! §3.9). The instance hands the master the kernel's integrator state in this order, and the
//! packaging declares it (`<Derivatives>`, the `derivative` attributes).

use crate::defs;
use crate::table::{vr, Initial, ModelKind};

/// One continuous state: the value references of the state and of its derivative.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct State {
    /// The state variable
    pub state: u32,
    /// The variable that is its time derivative
    pub derivative: u32,
}

/// The acceleration variable of a coordinate, by the value reference of its position.
fn acceleration(position: u32) -> Option<u32> {
    match position {
        vr::THETA => Some(vr::ALPHA),
        vr::X => Some(vr::A),
        vr::X1 => Some(vr::A1),
        vr::THETA2 => Some(vr::ALPHA2),
        _ => None,
    }
}

/// Whether a coordinate is a state of `kind`: an independent coordinate, whose position has a
/// start value (x of a rigid thread contact follows from θ and is calculated).
fn independent(kind: ModelKind, position: u32) -> bool {
    kind.variable(position)
        .is_some_and(|d| d.initial == Some(Initial::Exact))
}

/// The continuous states of `kind` in the order of the state vector: p, ṗ, E_dissipated,
/// W_input, θ_i, θ̇_i.
pub fn states(kind: ModelKind) -> Vec<State> {
    let coords: Vec<(u32, u32)> = defs::coordinates(kind)
        .iter()
        .copied()
        .filter(|&(pos, _)| independent(kind, pos))
        .collect();
    let mut out: Vec<State> = coords
        .iter()
        .map(|&(pos, vel)| State {
            state: pos,
            derivative: vel,
        })
        .collect();
    for &(pos, vel) in &coords {
        if let Some(acc) = acceleration(pos) {
            out.push(State {
                state: vel,
                derivative: acc,
            });
        }
    }
    out.push(State {
        state: vr::E_DISSIPATED,
        derivative: vr::P_DISSIPATED,
    });
    out.push(State {
        state: vr::W_INPUT,
        derivative: vr::P_INPUT,
    });
    out.push(State {
        state: vr::THETA_I,
        derivative: vr::OMEGA_I,
    });
    out.push(State {
        state: vr::OMEGA_I,
        derivative: vr::ALPHA_I,
    });
    out
}

/// Whether continuous state `state` of the state vector is an axial quantity (x, ẋ, x1, ẋ1),
/// which a left-hand thread negates at the model's boundary (docs/physics.md §11.1): the
/// kernel's states are right-handed.
pub fn axial(state: &State) -> bool {
    crate::defs::AXIAL.contains(&state.state)
}

/// The number of event indicators of every model: the most event functions one mode has
/// (the kernel's `MODE_EVENTS`); a mode with fewer pads the rest with a constant.
pub const EVENT_INDICATORS: usize = leadscrew_kernel::MODE_EVENTS;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_state_and_derivative_is_a_variable_of_the_model() {
        for &k in ModelKind::ALL {
            let s = states(k);
            for st in &s {
                assert!(k.variable(st.state).is_some(), "{k:?} {}", st.state);
                assert!(
                    k.variable(st.derivative).is_some(),
                    "{k:?} {}",
                    st.derivative
                );
            }
            // θ, ω, the two energies and the motor side's angle and speed, plus x, v for
            // compliant threads and the third body's pair
            let n = defs::coordinates(k).len();
            let d = if independent(k, vr::X) { n } else { n - 1 };
            assert_eq!(s.len(), 2 * d + 4, "{k:?}");
        }
    }
}
