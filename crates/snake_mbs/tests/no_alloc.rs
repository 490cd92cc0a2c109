//! `SnakeMbs::step` must not allocate (STYLE: allocate in `new()`, never in `step()`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use snake_mbs::{AddedMass, Integrator, LinkGeometry, LinkLoads, SnakeMbs};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only allocations made on the measuring thread count: the test harness's own threads
    // (output capture, timers) may allocate at any time.
    static MEASURING: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if MEASURING.with(|m| m.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_allocates_nothing() {
    for (n, method, correction) in [
        (8, Integrator::Rk4, false),
        (20, Integrator::SemiImplicitEuler, false),
        (10, Integrator::Rk4, true),
    ] {
        let added = AddedMass::new(0.1, 1e-5, correction).unwrap();
        let mut s = SnakeMbs::new(n, LinkGeometry::table_ii(), added)
            .unwrap()
            .with_integrator(method);
        let fx = vec![0.01; n];
        let fy = vec![-0.01; n];
        let tq = vec![1e-4; n];
        let u = vec![1e-3; n - 1];
        let loads = LinkLoads {
            fx: &fx,
            fy: &fy,
            torque: &tq,
        };
        s.step(1e-3, loads, &u, 2).unwrap(); // warm-up
        let before = ALLOCS.load(Ordering::SeqCst);
        MEASURING.with(|m| m.set(true));
        for _ in 0..50 {
            s.step(1e-3, loads, &u, 2).unwrap();
        }
        MEASURING.with(|m| m.set(false));
        let allocs = ALLOCS.load(Ordering::SeqCst) - before;
        assert_eq!(
            allocs, 0,
            "n = {n}, {method:?}: {allocs} allocations in 50 steps"
        );
    }
}
