//! The FMI 2.0 Co-Simulation C ABI: exported functions, the state machine, callbacks and logging.
//! The only `unsafe` code of the crate lives here.
