//! Model definitions: the variable table (generated from `modelDescription/models.toml`) and,
//! per model of MODELS.md, its data for the generic kernel (coordinates, M, f, v_n, v_t, contact
//! law, friction elements). No numerics live here.

pub mod defs;
pub mod table;

pub use table::{vr, ModelKind};
