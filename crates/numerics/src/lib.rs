//! The numerics of leadscrew-fmu, with nothing of lead screws or FMI in them: the adaptive
//! Dormand–Prince integrators with dense output that stop at the first sign change of a set of
//! event functions ([`integrator`]), the Illinois root finder that locates it
//! ([`integrator::illinois`]), and Gaussian elimination of small systems on the stack
//! ([`linalg`]).
//!
//! Everything is sized at compile time by the caller (`NY` states, `NEV` event functions, `CAP`
//! unknowns), so that no call touches the heap.

#![forbid(unsafe_code)]
// The numerics index several parallel fixed-size arrays in one loop (y, the stages, the
// interpolant's rows); iterator chains would hide which index runs over what.
#![allow(clippy::needless_range_loop)]

pub mod integrator;
pub mod linalg;
