//! The FMI 3.0 C ABI of Co-Simulation and Model Exchange, exported by the same library as FMI
//! 2.0's (`crate::fmi2`): the state machine, callbacks, logging and the exported functions.
//!
//! - [`types`]: the C types of the FMI 3.0 headers;
//! - [`states`]: the state machine as one table (function → states where it may be called);
//! - [`component`]: what an `fmi3Instance` points to, logging, and the one entry path of every
//!   call (panic guard, state check, status/state bookkeeping);
//! - [`exports`]: the functions both interfaces share, and those that do not apply;
//! - [`cosimulation`]: `fmi3DoStep` (event mode, early return, intermediate update),
//!   `fmi3EnterStepMode`, `fmi3GetOutputDerivatives`;
//! - [`model_exchange`]: the functions of Model Exchange.
//!
//! The instantiation token given to `fmi3Instantiate*` selects the model.

#![allow(non_snake_case, non_camel_case_types, non_upper_case_globals)]
#![deny(unsafe_op_in_unsafe_fn)]

pub(crate) mod component;
pub(crate) mod cosimulation;
pub(crate) mod exports;
pub(crate) mod model_exchange;
pub(crate) mod states;
pub(crate) mod types;

#[cfg(test)]
mod tests;
