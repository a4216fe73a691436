//! One pass of warm-started solves along a recorded thesis loop, for profilers.
//!
//! ```sh
//! cargo build --release --example profile
//! valgrind --tool=callgrind --toggle-collect='*profile_loop*' \
//!     target/release/examples/profile ch5_sinusoid_n28 riccati
//! callgrind_annotate --inclusive=yes callgrind.out.<pid> | head -60
//! ```
//!
//! A third argument `rti` profiles one real-time iteration (preparation + feedback) per
//! recorded state instead of a full solve.
//!
//! `benches/profile.sh` runs this for every scenario and sums the inclusive instruction
//! counts into the parts of a solve (kernels, QP assembly, QP solve, globalisation, rest).
//! Only `profile_loop` is collected: the loop's recording at set-up is not.
#![warn(missing_docs)]

#[path = "support/mod.rs"]
mod support;

use std::hint::black_box;

use nmpc::{ClarabelQp, Model, QpSolver, RiccatiQp, SqpMode};
use support::Replay;

/// Solves every recorded state once, in order (solve 0 cold, the others warm-started),
/// by full SQP or, in [`SqpMode::RealTimeIteration`], by one real-time iteration each.
#[inline(never)]
fn profile_loop<M: Model + Clone, Q: QpSolver>(
    r: &Replay<M>,
    sqp: &mut nmpc::Sqp<M, Q>,
    mode: SqpMode,
) -> (f64, u64) {
    let (mut total, mut qp_iterations) = (0.0, 0);
    for n in 0..r.len() {
        let sol = match mode {
            SqpMode::RealTimeIteration => r.rti(sqp, n),
            _ => r.solve(sqp, n),
        };
        total += sol.objective;
        qp_iterations += u64::from(sol.qp_iterations);
    }
    (total, qp_iterations)
}

fn run<M: Model + Clone>(r: Replay<M>, backend: &str, mode: SqpMode) {
    let (total, qp_iterations) = match backend {
        "riccati" => {
            let mut sqp = r.solver::<RiccatiQp>(r.riccati.clone().expect("riccati"), mode);
            profile_loop(&r, &mut sqp, mode)
        }
        "clarabel" => {
            let mut sqp = r.solver::<ClarabelQp>(r.clarabel.clone().expect("clarabel"), mode);
            profile_loop(&r, &mut sqp, mode)
        }
        other => panic!("unknown backend {other} (riccati or clarabel)"),
    };
    println!(
        "{}: {} solves, Σ V_N = {}, {:.2} QP iterations per solve",
        r.name,
        r.len(),
        black_box(total),
        qp_iterations as f64 / r.len() as f64
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (name, backend, mode) = match args.as_slice() {
        [n, b] => (n.as_str(), b.as_str(), SqpMode::Full),
        [n, b, m] if m == "rti" => (n.as_str(), b.as_str(), SqpMode::RealTimeIteration),
        _ => {
            eprintln!("usage: profile SCENARIO riccati|clarabel [rti]");
            std::process::exit(2);
        }
    };
    match name {
        "ch3_holonomic_n2" => run(support::holonomic_n2(), backend, mode),
        "ch4_reduced_n25" => run(support::acceleration_reduced_n25(), backend, mode),
        "ch4_robot6_n25" => run(support::acceleration_robot_n25(), backend, mode),
        "ch4_robot6_free_n25" => run(support::acceleration_robot_free_n25(), backend, mode),
        "ch5_sinusoid_n28" => run(support::path_following_sinusoid_n28(), backend, mode),
        "ch5_square_n35" => run(support::path_following_square_n35(), backend, mode),
        "ch6_newton_euler_n20" => run(support::arm_newton_euler_n20(), backend, mode),
        "ch6_lagrangian_n20" => run(support::arm_lagrangian_n20(), backend, mode),
        other => {
            eprintln!("unknown scenario {other}");
            std::process::exit(2);
        }
    }
}
