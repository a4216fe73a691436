//! Counts heap allocations during solves with a counting global allocator. The allocator is
//! the whole test binary's, but its counts are per thread, and each test runs on a thread
//! of its own: the other tests running at the same time do not disturb them.
//!
//! The SQP itself must not allocate: a solve that evaluates the model and the KKT
//! residuals but solves no QP allocates nothing, and every other solve allocates exactly
//! `c` times per QP — what clarabel's interior-point solve allocates internally.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use crate::fixtures::{Holonomic, PathFollowing};
use nmpc_runtime::{
    BoundKind, ClarabelQp, Model, Ocp, QpSolver, RiccatiQp, SoftWeights, SolveStatus, Sqp, SqpMode,
    SqpSettings,
};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn holonomic<Q: QpSolver>(mode: SqpMode, max_iter: usize) -> Sqp<Holonomic, Q> {
    let lim = Holonomic::WHEEL_LIMIT;
    let pi = std::f64::consts::PI;
    let model = Holonomic::new(0.1, [1.0; 3], [0.05; 3], 0.127, 0.223, 0.205);
    let ocp = Ocp::new(model, 10)
        .unwrap()
        .state_bounds(&[-2.0, -2.0, -pi], &[2.0, 2.0, pi])
        .unwrap()
        .path_bounds(&[-lim; 4], &[lim; 4])
        .unwrap();
    let settings = SqpSettings {
        mode,
        max_iter,
        ..SqpSettings::default()
    };
    Sqp::with_qp_settings(ocp, settings, Default::default()).unwrap()
}

/// Runs `steps` closed-loop steps and returns (allocations, QP solves, SQP iterations).
fn closed_loop<M: Model + Clone, Q: QpSolver>(
    sqp: &mut Sqp<M, Q>,
    x0: &[f64],
    steps: usize,
) -> (usize, usize, usize) {
    let model = sqp.ocp().model().clone();
    let mut x = x0.to_vec();
    let mut next = x.clone();
    let mut u = vec![0.0; M::NU];
    let (mut qps, mut iterations) = (0, 0);
    let before = allocations();
    for _ in 0..steps {
        let sol = sqp.solve(&x).unwrap();
        assert!(sol.status.has_iterate(), "{:?}", sol.status);
        // Every QP of a solve is followed by a step, except when a QP fails.
        qps += sol.iterations;
        iterations += sol.iterations;
        u.copy_from_slice(sol.u(0));
        model.dynamics(&x, &u, &[], 0.0, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    (allocations() - before, qps, iterations)
}

#[test]
fn the_sqp_loop_does_not_allocate_beyond_clarabel() {
    let x0 = [1.0, -0.6, 1.5];

    // Evaluation only (max_iter = 0): no QP, no allocation at all.
    let mut eval_only: Sqp<_, ClarabelQp> = holonomic(SqpMode::Full, 0);
    eval_only.solve(&x0).unwrap();
    let before = allocations();
    for _ in 0..5 {
        let sol = eval_only.solve(&x0).unwrap();
        assert_eq!(sol.status, SolveStatus::MaxIterations);
    }
    assert_eq!(
        allocations() - before,
        0,
        "model evaluation, residuals and warm start allocate"
    );

    // Full SQP along a closed loop: allocations are a fixed number per QP (clarabel's).
    let mut sqp: Sqp<_, ClarabelQp> = holonomic(SqpMode::Full, 50);
    sqp.solve(&x0).unwrap();
    let (allocs, qps, iterations) = closed_loop(&mut sqp, &x0, 20);
    assert!(qps > 20);
    let per_qp = allocs / qps;
    assert_eq!(
        allocs,
        per_qp * qps,
        "allocations are not a multiple of the QP count"
    );
    println!(
        "holonomic N = 10, full SQP: {allocs} allocations in 20 solves ({iterations} iterations): \
         {per_qp} per QP, {:.1} per solve",
        allocs as f64 / 20.0
    );
    assert!(per_qp <= 4, "clarabel allocates {per_qp} times per QP");

    // Real-time iterations: one QP per solve.
    let mut rti: Sqp<_, ClarabelQp> = holonomic(SqpMode::RealTimeIteration, 50);
    rti.solve(&x0).unwrap();
    let (allocs, _, _) = closed_loop(&mut rti, &x0, 20);
    println!("holonomic N = 10, RTI: {allocs} allocations in 20 feedbacks");
    assert_eq!(allocs, 20 * per_qp);
}

#[test]
fn the_riccati_backend_does_not_allocate_at_all() {
    let x0 = [1.0, -0.6, 1.5];
    for mode in [SqpMode::Full, SqpMode::RealTimeIteration] {
        let mut sqp: Sqp<_, RiccatiQp> = holonomic(mode, 50);
        sqp.solve(&x0).unwrap();
        let (allocs, qps, _) = closed_loop(&mut sqp, &x0, 20);
        println!("holonomic N = 10, Riccati backend, {mode:?}: {allocs} allocations for {qps} QPs");
        assert_eq!(allocs, 0);
    }
}

#[test]
fn path_following_solves_allocate_only_in_clarabel() {
    let pf = PathFollowing::thesis();
    let ocp = Ocp::new(pf, 10)
        .unwrap()
        .control_bounds(&[-2.0, -2.0, -2.0, 0.0], &[2.0, 2.0, 2.0, 1.0])
        .unwrap()
        .state_bounds(
            &[-16.0, -11.0, f64::NEG_INFINITY, -15.0],
            &[2.0, 11.0, f64::INFINITY, 0.0],
        )
        .unwrap();
    let mut sqp = Sqp::new(ocp, SqpSettings::default()).unwrap();
    let x0 = [-12.0, 2.0, 0.0, -12.0];
    sqp.solve(&x0).unwrap();
    let (allocs, qps, _) = closed_loop(&mut sqp, &x0, 3);
    println!("path following N = 10: {allocs} allocations for {qps} QPs");
    assert_eq!(allocs % qps.max(1), 0);
    assert!(allocs / qps.max(1) <= 4);
}

#[test]
fn a_controller_step_does_not_allocate() {
    use nmpc_runtime::{Controller, ControllerConfig};
    let lim = Holonomic::WHEEL_LIMIT;
    let mut config = ControllerConfig::new(10, 0.1);
    config.bounds.path_lower = Some(vec![-lim; 4]);
    config.bounds.path_upper = Some(vec![lim; 4]);
    let model = Holonomic::new(0.1, [1.0; 3], [0.05; 3], 0.127, 0.223, 0.205);
    let mut controller = Controller::<_, RiccatiQp>::new(model.clone(), &config).unwrap();
    let (mut x, mut next, mut u) = ([1.0, -0.6, 1.5], [0.0; 3], [0.0; 3]);
    controller.step(&x, &[], &mut u).unwrap();
    let before = allocations();
    for n in 0..20 {
        // Bounds that change every step (as a time-varying limit would) allocate nothing.
        let lim = if n % 2 == 0 { lim } else { 0.8 * lim };
        controller
            .set_bounds(nmpc_runtime::BoundKind::Path, &[-lim; 4], &[lim; 4])
            .unwrap();
        // Steps with one parameter vector and with one per stage (none here: NP = 0).
        let report = if n % 3 == 0 {
            controller.step_with_stage_params(&x, &[], &mut u).unwrap()
        } else {
            controller.step(&x, &[], &mut u).unwrap()
        };
        assert!(report.status.has_iterate(), "{:?}", report.status);
        model.dynamics(&x, &u, &[], 0.0, &mut next);
        x = next;
    }
    assert_eq!(allocations() - before, 0);
}

#[test]
fn soft_constraints_do_not_allocate() {
    // The robot starts outside its soft corridor |x₁|, |x₂| ≤ 0.5: every solve has
    // violated soft sides, which are reported without allocating.
    let lim = Holonomic::WHEEL_LIMIT;
    let model = Holonomic::new(0.1, [1.0; 3], [0.05; 3], 0.127, 0.223, 0.205);
    for mode in [SqpMode::Full, SqpMode::RealTimeIteration] {
        let ocp = Ocp::new(model.clone(), 10)
            .unwrap()
            .state_bounds(&[-0.5, -0.5, f64::NEG_INFINITY], &[0.5, 0.5, f64::INFINITY])
            .unwrap()
            .path_bounds(&[-lim; 4], &[lim; 4])
            .unwrap()
            .soft(BoundKind::State, &SoftWeights::uniform(3, 50.0, 5.0))
            .unwrap()
            .soft(BoundKind::Path, &SoftWeights::uniform(4, 1e3, 0.0))
            .unwrap();
        let settings = SqpSettings {
            mode,
            ..SqpSettings::default()
        };
        let mut sqp: Sqp<_, RiccatiQp> =
            Sqp::with_qp_settings(ocp, settings, Default::default()).unwrap();
        let x0 = [1.0, -0.6, 1.5];
        assert!(!sqp.solve(&x0).unwrap().violations().is_empty());
        let (allocs, qps, _) = closed_loop(&mut sqp, &x0, 20);
        println!("holonomic N = 10, soft bounds, {mode:?}: {allocs} allocations for {qps} QPs");
        assert_eq!(allocs, 0);
    }
}
