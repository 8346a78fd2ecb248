//! The models as data: the variable table generated from `models.toml` (the one source of truth
//! for names, value references, types, causality, defaults, units and descriptions), the value
//! storage of an instance ([`values::Values`]), and per model its data for the generic kernel
//! (coordinates, M, f, v_n, v_t, contact law, friction elements) with its parameter rules and its
//! coordinates as output value references ([`defs`]: one file per model in `src/models/`, the
//! shared rules in `src/rules.rs`), and the continuous states of each model for Model Exchange
//! ([`model_exchange`]). No numerics live here.

#![forbid(unsafe_code)]

pub mod defs;
pub mod model_exchange;
mod models;
mod rules;
pub mod table;
pub mod values;

pub use rules::MAX_INERTIA;
pub use table::{vr, ModelKind};
