//! The per-iteration cost of soft constraints in the Riccati backend: one QP of
//! `N = 20` stages, `NX = 6`, `NU = 3` (the size of the clarabel timing in DESIGN.md), with
//! box bounds on every state and control, solved with the state bounds hard and with the
//! same bounds soft (ℓ1 weight 10³, quadratic 1: above every multiplier, so both have the
//! same solution), and a third QP whose initial state lies outside the state set (only the
//! soft QP has a solution). The QPs have the same size; the soft one carries one more
//! slack and multiplier pair per state side.
//!
//! Prints the interior-point iterations of each QP and times the solves; the time per
//! iteration is the solve time divided by the iterations. Run:
//! `cargo bench -p nmpc-runtime --bench soft_qp` (criterion), or for instruction counts
//! `valgrind --tool=callgrind target/release/deps/soft_qp-* --count hard` (and `soft`,
//! `outside`): 200 solves of that QP, without criterion.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, Criterion};
use nmpc_runtime::layout::OcpDims;
use nmpc_runtime::qp::{QpData, QpSolution, QpSolver, QpStatus, QpStructure};
use nmpc_runtime::{RiccatiQp, RiccatiSettings};

const N: usize = 20;
const NX: usize = 6;
const NU: usize = 3;

/// Owned values of the QP.
struct Qp {
    structure: QpStructure,
    hessian: Vec<f64>,
    gradient: Vec<f64>,
    jacobian: Vec<f64>,
    residual: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    soft: [Vec<f64>; 4],
    empty: Vec<f64>,
}

impl Qp {
    /// The QP from `x0` (the step's `r_0`, the iterate being zero), state bounds soft or
    /// hard.
    fn new(x0: [f64; NX], soft: bool) -> Self {
        let d = OcpDims {
            horizon: N,
            nx: NX,
            nu: NU,
            np: 0,
            ng: 0,
            ngt: 0,
        };
        let nz = NX + NU;
        let n = d.n_variables();
        // A chain of lightly unstable oscillators, each actuated.
        let mut ab = vec![0.0; NX * nz];
        for i in 0..NX {
            ab[i + i * NX] = 1.02;
            if i + 1 < NX {
                ab[i + (i + 1) * NX] = 0.1;
                ab[(i + 1) + i * NX] = -0.05;
            }
            ab[i + (NX + i % NU) * NX] = 0.1;
        }
        let jacobian: Vec<f64> = (0..N).flat_map(|_| ab.clone()).collect();
        let mut block = vec![0.0; nz * nz];
        for i in 0..nz {
            block[i + i * nz] = if i < NX { 1.0 } else { 0.1 };
        }
        let mut hessian: Vec<f64> = (0..N).flat_map(|_| block.clone()).collect();
        hessian.extend((0..NX * NX).map(|e| if e % (NX + 1) == 0 { 5.0 } else { 0.0 }));
        let mut residual = vec![0.0; d.n_equalities()];
        residual[..NX].copy_from_slice(&x0);
        let (mut lower, mut upper) = (vec![f64::NEG_INFINITY; n], vec![f64::INFINITY; n]);
        for k in 0..=N {
            if k > 0 {
                for i in d.x(k) {
                    (lower[i], upper[i]) = (-1.0, 1.0);
                }
            }
            if k < N {
                for i in d.u(k) {
                    (lower[i], upper[i]) = (-2.0, 2.0);
                }
            }
        }
        let rows = d.n_rows();
        let is_state = |r: usize| r < n && r % nz < NX && r >= NX;
        let soft_flags: Vec<bool> = (0..rows).map(|r| soft && is_state(r)).collect();
        let weight = |w: f64| -> Vec<f64> {
            (0..rows)
                .map(|r| if soft_flags[r] { w } else { f64::INFINITY })
                .collect()
        };
        let finite = |v: &[f64]| v.iter().map(|b| b.is_finite()).collect::<Vec<_>>();
        let dense = |rows: usize, cols: usize, sym: bool| -> Vec<(usize, usize)> {
            (0..cols)
                .flat_map(|c| (0..rows).map(move |r| (r, c)))
                .filter(|&(r, c)| !sym || r <= c)
                .collect()
        };
        let structure = QpStructure {
            dims: d,
            stage_hessian: dense(nz, nz, true),
            terminal_hessian: dense(NX, NX, true),
            dynamics_jacobian: dense(NX, nz, false),
            path_jacobian: Vec::new(),
            terminal_jacobian: Vec::new(),
            lower_finite: finite(&lower),
            upper_finite: finite(&upper),
            path_lower_finite: Vec::new(),
            path_upper_finite: Vec::new(),
            terminal_lower_finite: Vec::new(),
            terminal_upper_finite: Vec::new(),
            soft_lower: soft_flags.clone(),
            soft_upper: soft_flags.clone(),
        };
        Self {
            structure,
            hessian,
            gradient: vec![0.0; n],
            jacobian,
            residual,
            lower,
            upper,
            soft: [weight(1e3), weight(1e3), weight(1.0), weight(1.0)],
            empty: Vec::new(),
        }
    }

    fn data(&self) -> QpData<'_> {
        QpData {
            hessian: &self.hessian,
            gradient: &self.gradient,
            dynamics_jacobian: &self.jacobian,
            residual: &self.residual,
            lower: &self.lower,
            upper: &self.upper,
            path_jacobian: &self.empty,
            path_lower: &self.empty,
            path_upper: &self.empty,
            terminal_jacobian: &self.empty,
            terminal_lower: &self.empty,
            terminal_upper: &self.empty,
            soft_l1_lower: &self.soft[0],
            soft_l1_upper: &self.soft[1],
            soft_l2_lower: &self.soft[2],
            soft_l2_upper: &self.soft[3],
        }
    }
}

/// The three cases: `(name, initial state, soft)`.
fn cases() -> [(&'static str, [f64; NX], bool); 3] {
    let inside = [0.98, -0.95, 0.5, -0.4, 0.7, 0.3];
    let outside = [1.6, -1.5, 0.7, -0.6, 1.4, 0.5];
    [
        ("hard", inside, false),
        ("soft", inside, true),
        ("outside", outside, true),
    ]
}

/// A backend loaded with the QP (cold starts: no warm start is offered).
fn backend(qp: &Qp) -> (RiccatiQp, QpSolution) {
    let b = RiccatiQp::new(&qp.structure, &qp.data(), &RiccatiSettings::default()).unwrap();
    (b, QpSolution::new(&qp.structure.dims))
}

fn report() {
    let mut steps = Vec::new();
    for (name, x0, soft) in cases() {
        let qp = Qp::new(x0, soft);
        let (mut b, mut out) = backend(&qp);
        let status = b.solve(None, &mut out);
        assert_eq!(status, QpStatus::Solved, "{name}");
        // State sides at (hard) or at or beyond (soft) their bound at the solution.
        let nz = NX + NU;
        let active = (NX..out.step.len())
            .filter(|&i| i % nz < NX && out.step[i].abs() >= 1.0 - 1e-6)
            .count();
        println!(
            "{name}: {status:?} in {} interior-point iterations; {active} states at or \
             beyond their bounds",
            out.iterations
        );
        let largest = out.bounds.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut c =
            nmpc_runtime::ClarabelQp::new(&qp.structure, &qp.data(), &Default::default()).unwrap();
        let mut oracle = QpSolution::new(&qp.structure.dims);
        let cs = c.solve(None, &mut oracle);
        let diff = out
            .step
            .iter()
            .zip(&oracle.step)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        println!("  largest bound multiplier {largest:.3e}; clarabel {cs:?}, max |Δw| difference {diff:.1e}");
        steps.push(out.step.clone());
    }
    let diff = steps[0]
        .iter()
        .zip(&steps[1])
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    // The backend's tolerances are on the complementarity `μ` (and relative residuals):
    // a weakly active side (small `λ`) keeps a slack of about `μ/λ`, so steps agree with
    // each other and with clarabel to about 10⁻⁴ here, not to 10⁻⁹.
    println!("hard vs soft (exact penalty): max |Δw| difference {diff:.1e}");
}

fn bench(c: &mut Criterion) {
    report();
    let mut group = c.benchmark_group("riccati_soft_qp");
    for (name, x0, soft) in cases() {
        let qp = Qp::new(x0, soft);
        let (mut b, mut out) = backend(&qp);
        group.bench_function(name, |bench| {
            bench.iter(|| black_box(b.solve(None, &mut out)));
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(30);
    targets = bench
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--count") {
        let name = args.get(i + 1).map(String::as_str).unwrap_or("hard");
        let (_, x0, soft) = cases().into_iter().find(|c| c.0 == name).unwrap();
        let qp = Qp::new(x0, soft);
        let (mut b, mut out) = backend(&qp);
        let mut iterations = 0;
        let mut status = QpStatus::Failed;
        for _ in 0..200 {
            status = b.solve(None, &mut out);
            iterations += out.iterations;
        }
        println!("{name}: 200 solves ({status:?}), {iterations} interior-point iterations");
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
