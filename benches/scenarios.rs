//! Solve times of every thesis scenario (issue 7) and every zoo problem (issue 13), with
//! criterion.
//!
//! Per scenario (see `support` for the recorded closed loops) and QP backend:
//! - `<scenario>/<backend>/full_sqp`: one full warm-started SQP solve, the solves taken in
//!   the order of the recorded loop (solve `n` warm-started from solve `n − 1`, solve 0
//!   cold, then around again);
//! - `<scenario>/<backend>/rti`: one real-time iteration (preparation + feedback) at the
//!   recorded states, in order;
//! - `<scenario>/<backend>/qp_solve`: the backend alone on the first QP of a warm-started
//!   solve from the middle of the loop, as the solver prepared it
//!   (`support::bench::first_qp_backend`);
//!
//! and per scenario (model):
//! - `<scenario>/kernel/{stage_values, stage_derivatives, terminal_values,
//!   terminal_derivatives}`: the generated kernels at a stage of that solution.
//!
//! Before the benchmarks of a scenario, its loop is re-solved once per backend and the
//! statistics are printed: for the full SQP the cold start (solve 0: SQP iterations and CPU
//! time), SQP and mean QP iterations, the median, 90 % and worst CPU time per solve along
//! the loop, the time split model / QP assembly / QP solve / globalisation, and how far the
//! objectives are from the recorded loop's; for the real-time iteration the median and
//! worst CPU time per step and the mean QP iterations. A real-time controller is sized by
//! its worst solve, which criterion's statistics (over batches of solves) do not show.
//!
//! Targets (issue 7) are reported, never asserted: holonomic N = 2 full solve < 20 µs; path
//! following N = 28 full SQP < 1 ms, one RTI < 200 µs; arm N = 20 < 1 ms.
//!
//! ```sh
//! NMPC_BENCH_CLOCK=cpu cargo bench --bench scenarios            # everything (~15 min)
//! NMPC_BENCH_CLOCK=cpu cargo bench --bench scenarios -- ch5     # names containing "ch5"
//! python3 benches/medians.py                                    # table of the medians
//! ```
//! `NMPC_BENCH_CLOCK=cpu` times by the thread's CPU clock instead of wall time.
#![warn(missing_docs)]

mod support;

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use nmpc_models::zoo::{self, chain};
use support::bench::scenario;

fn ch3(c: &mut Criterion) {
    scenario(c, "ch3_holonomic_n2", support::holonomic_n2);
}

fn ch4(c: &mut Criterion) {
    scenario(c, "ch4_reduced_n25", support::acceleration_reduced_n25);
    scenario(c, "ch4_robot6_n25", support::acceleration_robot_n25);
    scenario(
        c,
        "ch4_robot6_free_n25",
        support::acceleration_robot_free_n25,
    );
}

fn ch5(c: &mut Criterion) {
    scenario(c, "ch5_sinusoid_n28", support::path_following_sinusoid_n28);
    scenario(c, "ch5_square_n35", support::path_following_square_n35);
}

fn ch6(c: &mut Criterion) {
    scenario(c, "ch6_newton_euler_n20", support::arm_newton_euler_n20);
    scenario(c, "ch6_lagrangian_n20", support::arm_lagrangian_n20);
}

/// The zoo's closed loops at the default settings (`support::zoo`): cart-pole swing-up,
/// CSTR, unicycle among obstacles, quadrotor, and the chains of 3 … 8 masses without the
/// wall.
fn zoo(c: &mut Criterion) {
    scenario(c, "cart_pole_n40", || {
        support::zoo(zoo::cart_pole::problem().expect("zoo set-up"))
    });
    scenario(c, "cstr_n15", || {
        support::zoo(zoo::cstr::problem().expect("zoo set-up"))
    });
    scenario(c, "unicycle_obstacles_n40", || {
        support::zoo(zoo::unicycle::problem().expect("zoo set-up"))
    });
    scenario(c, "quadrotor_n30", || {
        support::zoo(zoo::quadrotor::problem().expect("zoo set-up"))
    });
    macro_rules! chain {
        ($model:expr, $m:expr) => {
            scenario(c, concat!("chain", $m, "_n40"), || {
                support::zoo(chain::problem($model, $m, chain::Wall::None).expect("zoo set-up"))
            })
        };
    }
    chain!(chain::chain3::Model, 3);
    chain!(chain::chain4::Model, 4);
    chain!(chain::chain5::Model, 5);
    chain!(chain::chain6::Model, 6);
    chain!(chain::chain7::Model, 7);
    chain!(chain::chain8::Model, 8);
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(30);
    targets = ch3, ch4, ch5, ch6, zoo
}
criterion_main!(benches);
