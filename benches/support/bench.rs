//! The criterion benchmarks shared by `scenarios` and `scaling`: per backend the full SQP
//! along the recorded loop, one real-time iteration, and the QP alone; per model the
//! generated kernels (see `benches/scenarios.rs` for what each measures).

use std::hint::black_box;
use std::time::Duration;

use criterion::Criterion;
use nmpc::qp::QpSolution;
use nmpc::{
    ClarabelQp, Model, QpSolver, RiccatiQp, Sqp, SqpMode, StageDerivatives, TerminalDerivatives,
};

use super::{thread_cpu_time, Clock, LoopStats, Replay};

/// Whether the scenario's set-up should run: any filter argument of `cargo bench -- …`
/// that is a prefix-free substring of the scenario name, or none at all.
pub fn selected(name: &str) -> bool {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    filters.is_empty()
        || filters
            .iter()
            .any(|f| name.contains(f.as_str()) || f.contains(name))
}

/// The full-SQP and RTI benchmarks and the QP-alone benchmark of one backend.
pub fn backend<M: Model + Clone, Q: QpSolver>(
    c: &mut Criterion,
    r: &Replay<M>,
    label: &str,
    qp: Q::Settings,
) {
    let mut sqp = r.solver::<Q>(qp.clone(), SqpMode::Full);
    let stats = r.check(&mut sqp);
    println!("{} / {label} full SQP: {}", r.name, stats.summary());
    let mut n = 0;
    c.bench_function(&format!("{}/{label}/full_sqp", r.name), |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                r.set_params(&mut sqp, n);
                if n == 0 {
                    sqp.reset();
                }
                let clock = Clock::start();
                let sol = sqp.solve(black_box(&r.states[n])).unwrap();
                total += clock.elapsed();
                black_box(sol.u(0)[0]);
                n = (n + 1) % r.len();
            }
            total
        })
    });

    let mut rti = r.solver::<Q>(qp.clone(), SqpMode::RealTimeIteration);
    let mut stats = LoopStats::default();
    for n in 0..r.len() {
        let start = thread_cpu_time();
        let sol = r.rti(&mut rti, n);
        stats.cpu.push(thread_cpu_time().saturating_sub(start));
        stats.solves += 1;
        stats.total += sol.timing.total;
        stats.iterations += sol.iterations;
        stats.qp_iterations += u64::from(sol.qp_iterations);
    }
    println!(
        "{} / {label} RTI: {} steps, QP its/step {:.1}; CPU µs per step (prepare + feedback): \
         median {:.1}, max {:.1} (step 0, after a reset: {:.1})",
        r.name,
        stats.solves,
        stats.qp_iterations as f64 / stats.solves.max(1) as f64,
        stats.cpu_quantile(0.5),
        stats.cpu_quantile(1.0),
        stats
            .cpu
            .first()
            .map_or(f64::NAN, |d| d.as_secs_f64() * 1e6),
    );
    let mut n = 0;
    c.bench_function(&format!("{}/{label}/rti", r.name), |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                if n == 0 {
                    rti.reset();
                }
                r.set_params(&mut rti, n);
                let clock = Clock::start();
                let _ = rti.prepare();
                let sol = rti.feedback(black_box(&r.states[n])).unwrap();
                total += clock.elapsed();
                black_box(sol.u(0)[0]);
                n = (n + 1) % r.len();
            }
            total
        })
    });

    let m = r.len() / 2;
    let (mut backend, mut out) = first_qp_backend::<M, Q>(r, &mut sqp, m, &qp);
    let status = backend.solve(None, &mut out);
    println!(
        "{} / {label} QP alone (first QP of solve {}): {status:?}, {} iterations",
        r.name,
        m + 1,
        out.iterations
    );
    c.bench_function(&format!("{}/{label}/qp_solve", r.name), |b| {
        b.iter_custom(|iters| {
            let clock = Clock::start();
            for _ in 0..iters {
                black_box(backend.solve(None, &mut out));
            }
            clock.elapsed()
        })
    });
}

/// A new backend `Q` (built by [`QpSolver::new`], with settings `qp`) holding the first QP
/// of the warm-started full solve `m + 1` of the loop, and solution storage for it.
///
/// `sqp` (in [`SqpMode::Full`]) re-solves the loop up to solve `m`, then prepares solve
/// `m + 1` with its parameters ([`nmpc::Sqp::prepare`]: the shifted iterate, linearised,
/// convexified as a full solve does): the prepared QP ([`nmpc::Sqp::prepared_qp`]) is the
/// first QP that solve `m + 1` would load if `x(m + 1)` were the predicted `x_0` (then
/// `r_0 = 0`). The prediction differs from the loop's `x(m + 1)` only by solve `m`'s
/// tolerances, and where the loop's plant integrates more finely than the model (chapter
/// 4), by the model's discretisation error over one interval.
pub fn first_qp_backend<M: Model + Clone, Q: QpSolver>(
    r: &Replay<M>,
    sqp: &mut Sqp<M, Q>,
    m: usize,
    qp: &Q::Settings,
) -> (Q, QpSolution) {
    for k in 0..=m {
        r.solve(sqp, k);
    }
    r.set_params(sqp, m + 1);
    if let Err(status) = sqp.prepare() {
        panic!("{}: preparing solve {}: {status:?}", r.name, m + 1);
    }
    let prepared = sqp.prepared_qp().expect("a successful preparation");
    let backend = Q::new(prepared.structure, &prepared.data, qp).expect("QP set-up");
    (backend, QpSolution::new(&prepared.structure.dims))
}

/// The kernel benchmarks of a scenario's model, at stage N/2 of the solution of the solve
/// in the middle of the loop (multipliers from that solution).
pub fn kernels<M: Model + Clone>(c: &mut Criterion, r: &Replay<M>) {
    let mut sqp = r.solver::<ClarabelQp>(r.clarabel.clone().unwrap_or_default(), SqpMode::Full);
    let m = r.len() / 2;
    for k in 0..=m {
        r.solve(&mut sqp, k);
    }
    let sol = sqp.last_solution().expect("solved");
    let ocp = sqp.ocp();
    let d = ocp.dims();
    let (model, dt) = (ocp.model().clone(), ocp.interval());
    let k = d.horizon / 2;
    let (x, u) = (sol.x(k).to_vec(), sol.u(k).to_vec());
    let p = ocp.stage_params_of(k).to_vec();
    let p_n = ocp.stage_params_of(d.horizon).to_vec();
    let x_n = sol.x(d.horizon).to_vec();
    let mu: Vec<f64> = sol.multipliers.dynamics(k).iter().map(|l| -l).collect();
    let nu = sol.multipliers.path(k).to_vec();
    let nu_t = sol.multipliers.terminal().to_vec();
    let (nx, nz, ng, ngt) = (d.nx, d.nz(), d.ng, d.ngt);
    let mut f = vec![0.0; nx];
    let mut g = vec![0.0; ng];
    let mut jac = vec![0.0; nx * nz];
    let mut grad = vec![0.0; nz];
    let mut gjac = vec![0.0; ng * nz];
    let mut hess = vec![0.0; nz * nz];
    let mut gt = vec![0.0; ngt];
    let mut tgrad = vec![0.0; nx];
    let mut tjac = vec![0.0; ngt * nx];
    let mut thess = vec![0.0; nx * nx];
    let name = &r.name;
    c.bench_function(&format!("{name}/kernel/stage_values"), |b| {
        b.iter(|| black_box(model.stage_values(black_box(&x), &u, &p, dt, &mut f, &mut g)))
    });
    c.bench_function(&format!("{name}/kernel/stage_derivatives"), |b| {
        b.iter(|| {
            black_box(model.stage_derivatives(
                black_box(&x),
                &u,
                &p,
                dt,
                1.0,
                &mu,
                &nu,
                StageDerivatives {
                    dynamics: &mut f,
                    dynamics_jacobian: &mut jac,
                    cost_gradient: &mut grad,
                    constraints: &mut g,
                    constraints_jacobian: &mut gjac,
                    lagrangian_hessian: &mut hess,
                },
            ))
        })
    });
    c.bench_function(&format!("{name}/kernel/terminal_values"), |b| {
        b.iter(|| {
            model.terminal_constraints(black_box(&x_n), &p_n, &mut gt);
            black_box(model.terminal_cost(black_box(&x_n), &p_n))
        })
    });
    c.bench_function(&format!("{name}/kernel/terminal_derivatives"), |b| {
        b.iter(|| {
            black_box(model.terminal_derivatives(
                black_box(&x_n),
                &p_n,
                1.0,
                &nu_t,
                TerminalDerivatives {
                    cost_gradient: &mut tgrad,
                    constraints: &mut gt,
                    constraints_jacobian: &mut tjac,
                    lagrangian_hessian: &mut thess,
                },
            ))
        })
    });
}

/// Every benchmark of one scenario.
pub fn scenario<M: Model + Clone>(c: &mut Criterion, name: &str, make: impl FnOnce() -> Replay<M>) {
    if !selected(name) {
        return;
    }
    let r = make();
    println!(
        "\n# {} — {}: {} recorded solves (backend {}), recorded SQP its/solve {:.2}",
        r.name,
        r.description,
        r.len(),
        r.recorded_with,
        r.iterations.iter().sum::<usize>() as f64 / r.len().max(1) as f64
    );
    if let Some(s) = r.riccati.clone() {
        backend::<M, RiccatiQp>(c, &r, "riccati", s);
    }
    if let Some(s) = r.clarabel.clone() {
        backend::<M, ClarabelQp>(c, &r, "clarabel", s);
    }
    kernels(c, &r);
}
