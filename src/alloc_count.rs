//! A counting global allocator, compiled only with the cargo feature `bench-counters` (off by
//! default, so the packaged FMUs use the plain system allocator).
//!
//! Every allocation, zeroed allocation and reallocation made by this library's code is counted,
//! per thread and in total, and then handed to [`System`]. The benchmark reads the counters
//! through `leadscrew_heap_allocations` (see `fmi2::counters`) before and after a run of
//! `fmi2DoStep` calls: the difference is the number of heap allocations inside `fmi2DoStep`.
//! Only this shared library's allocations are seen: the master's own allocator is its own.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

thread_local! {
    /// Allocations made on this thread (const-initialised: touching it never allocates, and it
    /// has no destructor to register).
    static THREAD_ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// Allocations made on every thread.
static TOTAL_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

/// The system allocator, counting.
pub struct Counting;

#[inline]
fn count() {
    // `try_with`: during thread teardown the slot may be gone; such allocations go uncounted
    // per thread but still count in the total.
    let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
    TOTAL_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
}

// SAFETY: every call is forwarded unchanged to `System`, which upholds the `GlobalAlloc`
// contract; counting touches no allocator state.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract is `System.alloc`'s.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Heap allocations (including reallocations) made so far on the calling thread.
pub fn thread_allocations() -> u64 {
    THREAD_ALLOCATIONS.try_with(Cell::get).unwrap_or(0)
}

/// Heap allocations made so far on every thread.
pub fn total_allocations() -> u64 {
    TOTAL_ALLOCATIONS.load(Ordering::Relaxed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_this_threads_allocations() {
        let before = thread_allocations();
        let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(8));
        drop(v);
        assert_eq!(thread_allocations() - before, 1);
        assert!(total_allocations() >= 1);
    }
}
