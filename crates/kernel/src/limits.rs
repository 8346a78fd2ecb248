//! The kernel's size limits.

/// Largest number of generalized coordinates.
pub const NQ: usize = 3;
/// Largest number of independent coordinates.
pub const ND: usize = 3;
/// Largest number of friction elements.
pub const NE: usize = 3;
/// Largest number of friction groups.
pub const NG: usize = 3;

/// Largest number of unknowns of one mode's linear system: the accelerations of the
/// independent coordinates and the reactions of the stuck groups.
pub const MAXN: usize = ND + NG;

/// Length of the integrator state: p, ṗ, dissipated energy, input work.
pub const NY: usize = 2 * ND + 2;
/// Largest number of event functions of one mode.
pub const NEV: usize = 16;
