//! Benchmark counters through the C ABI (cargo feature `bench-counters`, off by default; the
//! packaged FMUs do not export these symbols). `benches/fmu_bench.rs` loads the feature build
//! like a master and reads them next to its own wall-clock timings.
//!
//! - `leadscrew_counters(c, out, n)`: writes up to `n` of the [`NCOUNTERS`] values for the
//!   instance `c`: right-hand-side evaluations, accepted steps, rejected steps, event-function
//!   evaluations (integrator counters since initialization), events located since the start, and
//!   this thread's heap allocations in the library so far; returns how many were written (0: `c`
//!   is not a component, or `out` is NULL).
//! - `leadscrew_heap_allocations()`: the calling thread's heap allocations in the library so far
//!   (the difference around calls of `fmi2DoStep` is the number made inside them).
//! - `leadscrew_heap_allocations_total()`: the same over every thread.

use super::component::Component;
use super::types::fmi2Component;

/// Number of values `leadscrew_counters` writes: rhs, steps, rejected, event_evals, events,
/// heap_allocations (in that order).
const NCOUNTERS: usize = 6;

/// `leadscrew_counters`: see the module doc.
///
/// # Safety
/// `c` is NULL or a live component of this library used by no other thread meanwhile (as for
/// every FMI function); `out` is NULL or points to `n` writable `u64`.
#[no_mangle]
pub unsafe extern "C" fn leadscrew_counters(c: fmi2Component, out: *mut u64, n: usize) -> usize {
    // SAFETY: forwarded contract.
    let Some(comp) = (unsafe { Component::from_ptr(c) }) else {
        return 0;
    };
    if out.is_null() || !out.is_aligned() {
        return 0;
    }
    let (stats, events) = comp
        .instance
        .simulation()
        .map_or((Default::default(), 0), |s| (s.stats(), s.events()));
    let values: [u64; NCOUNTERS] = [
        stats.rhs,
        stats.steps,
        stats.rejected,
        stats.event_evals,
        events,
        crate::alloc_count::thread_allocations(),
    ];
    let k = n.min(values.len());
    for (i, v) in values.iter().take(k).enumerate() {
        // SAFETY: `out` is non-NULL, aligned and has `n` ≥ k elements (contract).
        unsafe { out.add(i).write(*v) };
    }
    k
}

/// `leadscrew_heap_allocations`: see the module doc.
#[no_mangle]
pub extern "C" fn leadscrew_heap_allocations() -> u64 {
    crate::alloc_count::thread_allocations()
}

/// `leadscrew_heap_allocations_total`: see the module doc.
#[no_mangle]
pub extern "C" fn leadscrew_heap_allocations_total() -> u64 {
    crate::alloc_count::total_allocations()
}
