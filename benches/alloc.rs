//! Heap use per solve (issue 7: "zero in the SQP loop outside clarabel"), measured with a
//! counting global allocator; prints a table, asserts nothing.
//!
//! For every recorded thesis loop (`benches/support`) and QP backend: the allocations and
//! bytes of building the solver (`Sqp::with_qp_settings`, which sizes every workspace) and
//! the heap it holds afterwards; then, over one pass of warm-started solves along the loop,
//! the allocations and bytes per solve (mean and largest) and the peak heap above the
//! solver's own during a solve; and the allocations of one clarabel QP solve alone, which
//! says how many of a solve's allocations are clarabel's (SQP iterations × per QP).
//!
//! ```sh
//! cargo bench --bench alloc            # ~1 min
//! cargo bench --bench alloc -- ch5     # scenarios whose name contains "ch5"
//! ```
#![warn(missing_docs)]

mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

use nmpc::{ClarabelQp, Model, QpSolver, RiccatiQp, SqpMode};
use support::bench::{first_qp_backend, selected};
use support::Replay;

/// The system allocator, counting calls and live bytes.
struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static BYTES: AtomicUsize = AtomicUsize::new(0);
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grow(size: usize) {
    ALLOCATIONS.fetch_add(1, Relaxed);
    BYTES.fetch_add(size, Relaxed);
    let live = LIVE.fetch_add(size, Relaxed) + size;
    PEAK.fetch_max(live, Relaxed);
}

// SAFETY: every call is forwarded to `System` unchanged; the counters have no effect on
// the memory handed out.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grow(layout.size());
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        grow(layout.size());
        System.alloc_zeroed(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Relaxed);
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // A reallocation counts as one allocation of the new size.
        LIVE.fetch_sub(layout.size(), Relaxed);
        grow(new_size);
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Counters at one instant.
#[derive(Clone, Copy)]
struct Snapshot {
    allocations: usize,
    bytes: usize,
    live: usize,
}

fn snapshot() -> Snapshot {
    Snapshot {
        allocations: ALLOCATIONS.load(Relaxed),
        bytes: BYTES.load(Relaxed),
        live: LIVE.load(Relaxed),
    }
}

/// Resets the peak to the live heap and returns it.
fn reset_peak() -> usize {
    let live = LIVE.load(Relaxed);
    PEAK.store(live, Relaxed);
    live
}

fn row<M: Model + Clone, Q: QpSolver>(r: &Replay<M>, label: &str, qp: Q::Settings) {
    let before = snapshot();
    let base = reset_peak();
    let mut sqp = r.solver::<Q>(qp.clone(), SqpMode::Full);
    let after = snapshot();
    let setup_peak = PEAK.load(Relaxed) - base;
    let held = after.live - before.live;
    // One pass to settle any lazily sized buffer, then the measured pass.
    for n in 0..r.len() {
        r.solve(&mut sqp, n);
    }
    let (mut sum_allocs, mut max_allocs, mut sum_bytes, mut max_bytes, mut peak) =
        (0usize, 0usize, 0usize, 0usize, 0usize);
    let mut iterations = 0usize;
    for n in 0..r.len() {
        r.set_params(&mut sqp, n);
        if n == 0 {
            sqp.reset();
        }
        let s0 = snapshot();
        let live0 = reset_peak();
        let its = sqp.solve(&r.states[n]).expect("recorded state").iterations;
        let s1 = snapshot();
        peak = peak.max(PEAK.load(Relaxed) - live0);
        let (a, b) = (s1.allocations - s0.allocations, s1.bytes - s0.bytes);
        sum_allocs += a;
        max_allocs = max_allocs.max(a);
        sum_bytes += b;
        max_bytes = max_bytes.max(b);
        iterations += its;
    }
    let solves = r.len().max(1) as f64;
    // The backend alone on the first QP of the solve after mid-loop.
    let (mut backend, mut out) = first_qp_backend::<M, Q>(r, &mut sqp, r.len() / 2, &qp);
    backend.solve(None, &mut out);
    let s0 = snapshot();
    backend.solve(None, &mut out);
    let qp_allocs = snapshot().allocations - s0.allocations;
    println!(
        "| {} | {label} | {} / {:.1} KiB / {:.1} KiB | {:.2} | {:.2} / {} | {:.0} / {} | {} B | {} |",
        r.name,
        after.allocations - before.allocations,
        (after.bytes - before.bytes) as f64 / 1024.0,
        held.max(setup_peak) as f64 / 1024.0,
        iterations as f64 / solves,
        sum_allocs as f64 / solves,
        max_allocs,
        sum_bytes as f64 / solves,
        max_bytes,
        peak,
        qp_allocs,
    );
}

fn scenario<M: Model + Clone>(name: &str, make: impl FnOnce() -> Replay<M>) {
    if !selected(name) {
        return;
    }
    let r = make();
    if let Some(s) = r.riccati.clone() {
        row::<M, RiccatiQp>(&r, "riccati", s);
    }
    if let Some(s) = r.clarabel.clone() {
        row::<M, ClarabelQp>(&r, "clarabel", s);
    }
}

fn main() {
    println!(
        "| scenario | backend | set-up: allocations / bytes / peak | SQP its/solve | \
         allocations per solve: mean / max | bytes per solve: mean / max | peak heap in a solve | \
         allocations per QP alone |"
    );
    println!("|---|---|---|---:|---:|---:|---:|---:|");
    scenario("ch3_holonomic_n2", support::holonomic_n2);
    scenario("ch4_reduced_n25", support::acceleration_reduced_n25);
    scenario("ch4_robot6_n25", support::acceleration_robot_n25);
    scenario("ch4_robot6_free_n25", support::acceleration_robot_free_n25);
    scenario("ch5_sinusoid_n28", support::path_following_sinusoid_n28);
    scenario("ch5_square_n35", support::path_following_square_n35);
    scenario("ch6_newton_euler_n20", support::arm_newton_euler_n20);
    scenario("ch6_lagrangian_n20", support::arm_lagrangian_n20);
}
