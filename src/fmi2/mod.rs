//! The FMI 2.0 C ABI of Co-Simulation and Model Exchange: exported functions, the state machine,
//! callbacks and logging.
//! The only `unsafe` code of the crate lives here.
//!
//! - [`types`]: the C types of the FMI 2.0 headers;
//! - [`states`]: the state machine as one table (function → states where it may be called);
//! - [`component`]: what an `fmi2Component` points to, logging, and the one entry path of every
//!   call (panic guard, state check, status/state bookkeeping);
//! - [`exports`]: the 34 `#[no_mangle]` functions of Co-Simulation (and those both share);
//! - [`model_exchange`]: the 10 `#[no_mangle]` functions of Model Exchange.
//!
//! One shared library serves every model: the GUID given to `fmi2Instantiate` selects it.

#![allow(non_snake_case, non_camel_case_types, non_upper_case_globals)]
#![deny(unsafe_op_in_unsafe_fn)]

pub(crate) mod component;
#[cfg(feature = "bench-counters")]
pub(crate) mod counters;
pub(crate) mod exports;
pub(crate) mod model_exchange;
pub(crate) mod states;
pub(crate) mod types;

#[cfg(test)]
mod tests;
