//! leadscrew-fmu: the lead screw drive models of Vahid-Araghi and Golnaraghi (*Friction-Induced
//! Vibration in Lead Screw Drives*, Ch. 5) as FMI 2.0 Co-Simulation FMUs.
//!
//! Layers, from the outside in:
//! - `fmi2`: the exported C ABI and the FMI state machine (the only `unsafe` code);
//! - [`instance`]: one simulation instance in safe Rust (variables, `doStep`, FMU state);
//! - [`model`]: the models as data (variable table, coordinates, mass matrix, forces, contact);
//! - [`kernel`]: the generic non-smooth solver (modes, accelerations, events, mode decisions);
//! - [`integrator`]: Dormand–Prince 8(5,3) and 5(4) with dense output and the bracketing root
//!   finder.
//!
//! [`model_description`] renders `modelDescription.xml` from the table, for the packaging step.

// The numerics index several parallel fixed-size arrays in one loop (q, q̇, M, g_j, stages);
// iterator chains would hide which index runs over what.
#![allow(clippy::needless_range_loop)]

#[cfg(feature = "bench-counters")]
mod alloc_count;
pub mod instance;
pub mod model;
pub mod model_description;

mod fmi2;
pub mod integrator;
pub mod kernel;
pub mod simulation;
