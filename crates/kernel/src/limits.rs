//! The kernel's size limits, in one place.
//!
//! The kernel keeps every array on the stack with a fixed capacity, so that a step allocates
//! nothing. Each constant below bounds one kind of array, and its value is the largest that
//! the seven models of docs/physics.md §4 need (the table of §4.8). The relations between them
//! are checked when the crate is compiled (the `const` assertions at the end of this file), so
//! a change to one that breaks another does not compile.
//!
//! NY, NG and the integrator's `HINTS` also fix the layout of a serialized FMU state (the
//! instance writes NY state values, NG slip signs and HINTS restart hints): changing one of
//! them changes that format, whose version must then be raised.

use crate::data::{THETA, X};
use crate::EventKind;
use leadscrew_numerics::integrator::HINTS;

/// Largest number n of generalized coordinates q (docs/physics.md §3.1): 3, for the models
/// with an axially compliant screw (θ, x, x1; 5.6, 5.7) or a rotationally compliant nut
/// (θ, x, θ2; 5.8). The others have 2 (θ, x).
pub const NQ: usize = 3;

/// Largest number d of independent coordinates p (§3.5): d = n − 1 with a rigid pair, d = n for
/// the compliant laws, so 3 for 5.7. It must equal [`NQ`]: p = q for a compliant law.
pub const ND: usize = 3;

/// Largest number of friction elements (§3.4): the threads, the screw supports and the nut
/// bearing. Every model has all three.
pub const NE: usize = 3;

/// Largest number of friction groups (§3.6): at most one per element. The models with
/// compliant threads (5.5, 5.5.1, 5.7) have three. It also sizes a mode's slip signs, its
/// `implied` bit mask (a `u8`), the 3^NG slip candidates of a decision (§7.6) and the 2 NG
/// breakaway functions cached in a frozen mode (§5.6).
pub const NG: usize = 3;

/// Largest number of unknowns of one mode's linear system (§5.2): the d accelerations p̈, N for
/// a rigid pair (d + 1 = n then) and one reaction per imposed stuck group, so n + n_s ≤ NQ + NG.
/// The reduced mass matrix (d × d) and the projection of §7.10 (one row per stuck group) are
/// solved with the same capacity.
pub const MAXN: usize = ND + NG;

/// Largest number of rotor coordinates (docs/physics.md §3.9): the motor-side coupling angle θ_i
/// of the torque drive. It is a coordinate of the drive like those of q, but no contact and no
/// friction element acts on it and the coupling is a spring, so its row of the system of §5.2
/// has θ̈_i as its only unknown: it is integrated beside p, outside the mode's system, whose
/// capacities ([`ND`], [`MAXN`]) it leaves alone.
pub const NR: usize = 1;

/// Length of the integrator state (§3.5, §3.9, §8): p, ṗ, the dissipated energy, the input
/// work, and the rotor's angle and speed in torque drive.
pub const NY: usize = 2 * ND + 2 + 2 * NR;

/// Most event functions that one mode has (§6.2). Per friction group either its SlipStop (it
/// slips) or its two Breakaways (it is stuck); an indeterminate stick (§7.8) has one
/// Indeterminate instead of the Breakaways of its stuck groups, at most 1 + NG. The contact law
/// adds at most two: Flank or LiftOff, and Painlevé (rigid pair), Flank (linear law), the two
/// Contacts in the gap or Contact with Flank or Unclamp (backlash). The end stops add at most two
/// more (§11.5): the two StopContacts between the limits, or StopContact with StopClamp or
/// StopUnclamp against a stop.
pub const MODE_EVENTS: usize = if 2 * NG > 1 + NG { 2 * NG } else { 1 + NG }
    + crate::contact::MAX_EVENTS
    + crate::stops::MAX_EVENTS;

/// Capacity for the event functions of one mode: the length of the event arrays that the
/// integrator keeps per step (and carries from one communication step to the next). It is a
/// capacity, not a count: the largest mode uses [`MODE_EVENTS`] of them.
pub const NEV: usize = 16;

// q has θ and x; a rigid pair eliminates x (§3.5).
const _: () = assert!(THETA < NQ && X < NQ && THETA != X);
// p = q for a compliant law, and d ≤ n.
const _: () = assert!(ND == NQ);
// a group holds at least one element
const _: () = assert!(NG <= NE);
// `Mode::implied` has one bit per group
const _: () = assert!(NG <= u8::BITS as usize);
// the system of §5.2 has n + n_s rows
const _: () = assert!(MAXN == ND + NG && MAXN >= NQ + NG);
// p, ṗ, the two energies, then the rotor's angle and speed (`Kernel::rotor_index`)
const _: () = assert!(NY == 2 * ND + 2 + 2 * NR);
// every event function of the largest mode has its place
const _: () = assert!(MODE_EVENTS <= NEV);
// every kind of event has a restart hint in the integrator
const _: () = assert!(EventKind::SLOTS <= HINTS);
