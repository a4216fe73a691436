//! How the solve time grows with the horizon (issue 7): the chapter 5 sinusoid
//! (4 states, 4 controls, per-stage path polynomials) at N ∈ {2, 10, 28, 50, 100}, with
//! both QP backends: the general sparse interior-point solver (clarabel) and the
//! stage-structured Riccati interior-point backend.
//!
//! Per N and backend: `scaling/n<N>/<backend>/{full_sqp, rti, qp_solve}` as in
//! `benches/scenarios.rs`. Each loop is recorded for at most 120 steps (the full sinusoid
//! takes about 190 at N = 28); below N̂ = 29 the controller is not certified, but it
//! follows the path at every horizon measured here.
//!
//! ```sh
//! NMPC_BENCH_CLOCK=cpu cargo bench --bench scaling            # ~3 min
//! NMPC_BENCH_CLOCK=cpu cargo bench --bench scaling -- n100    # one horizon
//! ```
#![warn(missing_docs)]

mod support;

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use nmpc::{ClarabelQp, RiccatiQp};
use support::bench::{backend, selected};

/// The horizons of issue 7.
const HORIZONS: [usize; 5] = [2, 10, 28, 50, 100];

/// Closed-loop steps recorded per horizon.
const STEPS: usize = 120;

fn scaling(c: &mut Criterion) {
    for n in HORIZONS {
        let name = format!("scaling/n{n}");
        if !selected(&name) {
            continue;
        }
        let mut r = support::path_following_sinusoid(n, STEPS);
        r.name = name;
        println!(
            "\n# {} — {}: {} recorded solves, recorded SQP its/solve {:.2}",
            r.name,
            r.description,
            r.len(),
            r.iterations.iter().sum::<usize>() as f64 / r.len().max(1) as f64
        );
        backend::<_, RiccatiQp>(c, &r, "riccati", r.riccati.clone().unwrap());
        backend::<_, ClarabelQp>(c, &r, "clarabel", r.clarabel.clone().unwrap());
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20);
    targets = scaling
}
criterion_main!(benches);
