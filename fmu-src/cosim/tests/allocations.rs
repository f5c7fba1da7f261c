#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! What a communication step allocates on the master's side, counted by this test binary's
//! global allocator (the FMUs' own allocations, through their C library, are not counted).

mod common;

use common::{probe, probe3};
use cosim::master::{self, Loaded, Options, Ordering};
use cosim::ssp::{Component, Connection, System};
use std::alloc::{GlobalAlloc, Layout, System as Heap};
use std::cell::Cell;

/// The system allocator, counting the allocations each thread makes.
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is passed on to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        // SAFETY: as the caller's.
        unsafe { Heap.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as the caller's.
        unsafe { Heap.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        // SAFETY: as the caller's.
        unsafe { Heap.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;


/// The allocations of a run of `steps` steps (rows at the start and the end only) of `a -> b`
/// joined by `links` (output, input), both instances of `fmu`.
fn allocations(fmu: &std::path::Path, links: &[(&str, &str)], ordering: Ordering, steps: u32) -> u64 {
    let comp = |name: &str| Component { name: name.into(), source: "resources/P.fmu".into(), parameters: vec![] };
    let sys = System {
        name: "pair".into(),
        components: vec![comp("a"), comp("b")],
        connections: links.iter().map(|(o, i)| Connection::new("a", o, "b", i)).collect(),
        start_time: 0.0,
        stop_time: None,
        ..System::default()
    };
    let loaded = Loaded::open(&vec![fmu.to_path_buf(); 2]).unwrap();
    let opts = Options { start: 0.0, stop: 0.1 * f64::from(steps), step: 0.1, ordering, output_every: u64::from(steps), record: vec![format!("b.{}", links[0].1)], extrapolate: false };
    let before = ALLOCATIONS.with(Cell::get);
    master::run_quiet(&sys, &loaded, &opts, &mut master::NoRecording).unwrap();
    ALLOCATIONS.with(Cell::get) - before
}

/// A step allocates nothing, with every type the plans set in one call (FMI 3.0's Booleans
/// were copied into a vector of C bools at each fmi3SetBoolean), in FMI 2.0 and 3.0, with
/// Gauss-Seidel and Jacobi.
#[test]
fn a_step_allocates_nothing() {
    let fmi2 = [("y", "x"), ("i_out", "i_in"), ("b_out", "b_in")];
    let fmi3 = [("f64_out", "f64_in"), ("i32_out", "i32_in"), ("b_out", "b_in")];
    for (fmu, links) in [(probe(), &fmi2), (probe3(), &fmi3)] {
        for ordering in [Ordering::GaussSeidel, Ordering::Jacobi] {
            // (the first run in the process also makes what is made once: the FMU, the handlers)
            allocations(&fmu, links, ordering, 1);
            let per_step = (allocations(&fmu, links, ordering, 20) as f64 - allocations(&fmu, links, ordering, 10) as f64) / 10.0;
            assert_eq!(per_step, 0.0, "{} {ordering:?}", fmu.display());
        }
    }
}
