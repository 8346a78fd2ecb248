//! leadscrew-fmu: the lead screw drive models of Vahid-Araghi and Golnaraghi (*Friction-Induced
//! Vibration in Lead Screw Drives*, Ch. 5) as FMI 2.0 and FMI 3.0 FMUs (Co-Simulation and Model
//! Exchange).
//!
//! This crate is the FMU itself: the exported C ABIs and the FMI state machines (`fmi2` and
//! `fmi3`, one library exporting both, the only `unsafe` code of the workspace) and one simulation instance in safe Rust ([`instance`]:
//! variables, set-up, `doStep`, FMU state and its serialization). The layers below it are their
//! own crates:
//! - `leadscrew-models`: the variable table (`crates/models/models.toml`), the value storage and
//!   the models as data;
//! - `leadscrew-kernel`: the generic non-smooth solver and the event loop of a step;
//! - `leadscrew-numerics`: the integrators, the root finder and the small dense solves.

#[cfg(feature = "bench-counters")]
mod alloc_count;
pub mod instance;

mod fmi2;
mod fmi3;
