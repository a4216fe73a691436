//! The growth-bound estimator against closed forms: linear-quadratic problems, whose V_k
//! and ℓ* are quadratic forms from the Riccati recursion, and a saturated scalar problem
//! whose V_2 is known in closed form.

use nmpc_certify::discrete::alpha_f64;
use nmpc_certify::estimate::{check_closed_loops, estimate, EstimatorSettings, Sampling, StateBox};
use nmpc_certify::{CertificateError, WithoutTerminalCost};
use nmpc_runtime::{Model, Ocp, RiccatiQp, RiccatiSettings, SolveStatus, SqpSettings, TimeDomain};

/// `x⁺ = A x + B u`, `ℓ = xᵀ diag(q) x + r u²` on two states and one control, without
/// terminal cost. With `nx1` set only the first state is used (A, B, q restricted).
#[derive(Clone, Copy, Debug)]
struct Linear {
    a: [[f64; 2]; 2],
    b: [f64; 2],
    q: [f64; 2],
    r: f64,
    /// The stage cost is NaN where |x_1| exceeds this (to make solves fail).
    poison: f64,
}

impl Model for Linear {
    const NAME: &'static str = "linear";
    const NX: usize = 2;
    const NU: usize = 1;
    const NP: usize = 0;
    const NG: usize = 0;
    const NGT: usize = 0;
    const TIME_DOMAIN: TimeDomain = TimeDomain::Discrete;

    fn dynamics(&self, x: &[f64], u: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
        for (o, (a, b)) in out.iter_mut().zip(self.a.iter().zip(&self.b)) {
            *o = a[0] * x[0] + a[1] * x[1] + b * u[0];
        }
    }
    fn dynamics_jacobian(&self, _: &[f64], _: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
        out.copy_from_slice(&[
            self.a[0][0],
            self.a[1][0],
            self.a[0][1],
            self.a[1][1],
            self.b[0],
            self.b[1],
        ]);
    }
    fn stage_cost(&self, x: &[f64], u: &[f64], _: &[f64], _: f64) -> f64 {
        if x[0].abs() > self.poison {
            return f64::NAN;
        }
        self.q[0] * x[0] * x[0] + self.q[1] * x[1] * x[1] + self.r * u[0] * u[0]
    }
    fn stage_cost_gradient(&self, x: &[f64], u: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
        out.copy_from_slice(&[
            2.0 * self.q[0] * x[0],
            2.0 * self.q[1] * x[1],
            2.0 * self.r * u[0],
        ]);
    }
    #[allow(clippy::too_many_arguments)]
    fn lagrangian_hessian(
        &self,
        _: &[f64],
        _: &[f64],
        _: &[f64],
        _: f64,
        s: f64,
        _: &[f64],
        _: &[f64],
        out: &mut [f64],
    ) {
        out.fill(0.0);
        out[0] = 2.0 * s * self.q[0];
        out[4] = 2.0 * s * self.q[1];
        out[8] = 2.0 * s * self.r;
    }
}

/// The scalar system x⁺ = x + u, ℓ = x² + u² (the second state is a decoupled, costless
/// copy held at 0 by the box).
fn scalar() -> Linear {
    Linear {
        a: [[1.0, 0.0], [0.0, 0.0]],
        b: [1.0, 0.0],
        q: [1.0, 0.0],
        r: 1.0,
        poison: f64::INFINITY,
    }
}

/// An unstable, coupled system with a direction-dependent ratio V_k/ℓ*.
fn coupled() -> Linear {
    Linear {
        a: [[1.1, 0.4], [0.0, 0.9]],
        b: [0.0, 1.0],
        q: [1.0, 0.3],
        r: 0.5,
        poison: f64::INFINITY,
    }
}

type M2 = [[f64; 2]; 2];

fn mul(a: &M2, b: &M2) -> M2 {
    let mut c = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
        }
    }
    c
}

fn transpose(a: &M2) -> M2 {
    [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
}

/// The Riccati recursion of the unconstrained problem: V_k(x) = xᵀP_k x with P_1 = Q and
/// P_{k+1} = Q + AᵀP_kA − AᵀP_kB (r + BᵀP_kB)⁻¹ BᵀP_kA. Returns γ_k = sup_x V_k/ℓ* = the
/// largest eigenvalue of Q^{−1/2} P_k Q^{−1/2} for k = 1..=kmax.
fn riccati_gammas(m: &Linear, kmax: usize) -> Vec<f64> {
    let q: M2 = [[m.q[0], 0.0], [0.0, m.q[1]]];
    let mut p = q;
    let mut out = Vec::new();
    for _ in 0..kmax {
        let (s0, s1) = (m.q[0].sqrt(), m.q[1].sqrt());
        let n = [
            [p[0][0] / (s0 * s0), p[0][1] / (s0 * s1)],
            [p[1][0] / (s1 * s0), p[1][1] / (s1 * s1)],
        ];
        let tr = n[0][0] + n[1][1];
        let det = n[0][0] * n[1][1] - n[0][1] * n[1][0];
        out.push(0.5 * tr + (0.25 * tr * tr - det).max(0.0).sqrt());
        let at_p_a = mul(&mul(&transpose(&m.a), &p), &m.a);
        let pb = [
            p[0][0] * m.b[0] + p[0][1] * m.b[1],
            p[1][0] * m.b[0] + p[1][1] * m.b[1],
        ];
        let at_pb = [
            m.a[0][0] * pb[0] + m.a[1][0] * pb[1],
            m.a[0][1] * pb[0] + m.a[1][1] * pb[1],
        ];
        let denom = m.r + m.b[0] * pb[0] + m.b[1] * pb[1];
        let mut next = q;
        for i in 0..2 {
            for j in 0..2 {
                next[i][j] += at_p_a[i][j] - at_pb[i] * at_pb[j] / denom;
            }
        }
        p = next;
    }
    out
}

fn tight() -> SqpSettings {
    SqpSettings {
        tol_stationarity: 1e-10,
        tol_primal: 1e-11,
        tol_complementarity: 1e-10,
        ..SqpSettings::default()
    }
}

fn settings(kmax: usize, samples: usize) -> EstimatorSettings {
    EstimatorSettings {
        max_horizon: kmax,
        sampling: Sampling::Halton { samples },
        sqp: tight(),
        ..EstimatorSettings::default()
    }
}

#[test]
fn unconstrained_lq_estimate_matches_the_riccati_growth_bounds() {
    let m = coupled();
    let set = StateBox::new(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
    let kmax = 6;
    let no_ascent = EstimatorSettings {
        ascent_starts: 0,
        ..settings(kmax, 200)
    };
    let sampled = estimate::<_, RiccatiQp>(
        |k| Ocp::new(m, k),
        &set,
        &no_ascent,
        RiccatiSettings::default(),
    )
    .unwrap();
    let ascended = estimate::<_, RiccatiQp>(
        |k| Ocp::new(m, k),
        &set,
        &settings(kmax, 200),
        Default::default(),
    )
    .unwrap();
    let exact = riccati_gammas(&m, kmax);
    assert_eq!(sampled.failed_solves(), 0);
    for k in 1..=kmax {
        let (g, s, a) = (exact[k - 1], sampled.gamma[k - 1], ascended.gamma[k - 1]);
        // Every sampled ratio is a value of V_k/ℓ*, so at most the supremum.
        for i in 0..sampled.sample_count() {
            if let Some(r) = sampled.ratio(i, k) {
                assert!(
                    r <= g * (1.0 + 1e-7),
                    "k = {k}: sample ratio {r} > γ_{k} = {g}"
                );
            }
        }
        assert!(s <= g * (1.0 + 1e-7) && s > 0.98 * g, "k = {k}: {s} vs {g}");
        // Ascent along −λ_0 finds the worst direction to solver accuracy.
        assert!((a - g).abs() <= 1e-6 * g, "k = {k}: ascent {a} vs {g}");
        assert!(a >= s - 1e-12);
    }
    // α_N from the estimate equals α_N of the exact sequence (monotone already).
    for e in &ascended.alpha {
        let exact_alpha = alpha_f64(&exact, e.horizon).unwrap();
        assert!(
            (e.approx - exact_alpha).abs() < 1e-4,
            "N = {}: {} vs {exact_alpha}",
            e.horizon,
            e.approx
        );
    }
    // The convergence table ends with every sample, and its γ̂ never decreases with more
    // samples.
    let last = ascended.convergence.last().unwrap();
    assert_eq!(last.samples, 200);
    for w in ascended.convergence.windows(2) {
        for k in 0..kmax {
            assert!(w[1].gamma[k] >= w[0].gamma[k]);
        }
    }
}

/// x⁺ = x + u, ℓ = x² + u², |u| ≤ ū: V_2(x) = x² + min_{|u|≤ū} u² + (x + u)² (the last
/// control is 0), so V_2/ℓ* = 3/2 for |x| ≤ 2ū and 1 + (ū² + (|x| − ū)²)/x² beyond,
/// increasing in |x|: the supremum over |x| ≤ x̄ is at the boundary.
fn saturated_gamma_2(ubar: f64, xbar: f64) -> f64 {
    if xbar <= 2.0 * ubar {
        1.5
    } else {
        1.0 + (ubar * ubar + (xbar - ubar) * (xbar - ubar)) / (xbar * xbar)
    }
}

#[test]
fn local_ascent_reaches_the_boundary_supremum_of_a_saturated_problem() {
    let (ubar, xbar) = (0.3, 2.0);
    let m = scalar();
    let set = StateBox::new(vec![-xbar, 0.0], vec![xbar, 0.0]).unwrap();
    let problem = |k| Ocp::new(m, k)?.control_bounds(&[-ubar], &[ubar]);
    let s = EstimatorSettings {
        ascent_evaluations: 40,
        ..settings(2, 50)
    };
    let est = estimate::<_, RiccatiQp>(problem, &set, &s, Default::default()).unwrap();
    let g2 = saturated_gamma_2(ubar, xbar);
    let sampled = est.horizons[1].sampled_sup;
    assert!(
        sampled < g2 - 1e-4,
        "the samples miss the boundary: {sampled} vs {g2}"
    );
    assert!(sampled <= g2);
    assert!((est.gamma[1] - g2).abs() < 1e-7, "{} vs {g2}", est.gamma[1]);
    let x = est.horizons[1].ascent_argmax.as_ref().unwrap();
    assert!((x[0].abs() - xbar).abs() < 1e-9, "ascent ended at {x:?}");
    // V_1 = ℓ* (u = 0 is optimal for horizon 1): γ̂_1 = 1.
    assert!((est.gamma[0] - 1.0).abs() < 1e-9);
}

#[test]
fn infeasible_samples_are_counted_and_never_used() {
    // x⁺ = x + u with |u| ≤ 0.1 and x_1 ∈ [−1, 1]: V_k is infeasible for |x| > 1.1,
    // while ℓ* (no state bounds) is defined everywhere.
    let m = scalar();
    let set = StateBox::new(vec![-2.0, 0.0], vec![2.0, 0.0]).unwrap();
    let problem = |k| {
        Ocp::new(m, k)?
            .control_bounds(&[-0.1], &[0.1])?
            .state_bounds(&[-1.0, -1.0], &[1.0, 1.0])
    };
    let s = EstimatorSettings {
        ascent_starts: 0,
        ..settings(3, 100)
    };
    let est = estimate::<_, RiccatiQp>(problem, &set, &s, Default::default()).unwrap();
    let outside = |margin: f64| {
        (0..est.sample_count())
            .filter(|&i| est.sample(i)[0].abs() > 1.1 + margin)
            .count()
    };
    let failed = est.horizons[0].failed_samples();
    assert!(
        failed >= outside(0.01) && failed <= outside(-0.01),
        "{failed}"
    );
    assert!(failed > 20);
    assert_eq!(est.state_cost_failures, 0);
    for i in 0..est.sample_count() {
        if est.sample(i)[0].abs() > 1.11 {
            assert!(est.ratio(i, 1).is_none(), "an infeasible sample was used");
        }
    }
    let statuses: Vec<SolveStatus> = est.horizons[0].failed.iter().map(|f| f.0).collect();
    assert!(!statuses.contains(&SolveStatus::Solved));
    assert_eq!(
        est.failed_solves(),
        est.horizons
            .iter()
            .map(|h| h.failed_samples())
            .sum::<usize>()
    );
}

#[test]
fn failed_state_cost_solves_are_counted_and_leave_the_sample_out() {
    // ℓ is NaN for |x| > 1.5: ℓ* and every V_k fail there (a non-finite model).
    let m = Linear {
        poison: 1.5,
        ..scalar()
    };
    let set = StateBox::new(vec![-2.0, 0.0], vec![2.0, 0.0]).unwrap();
    let s = EstimatorSettings {
        ascent_starts: 0,
        ..settings(2, 64)
    };
    let est = estimate::<_, RiccatiQp>(|k| Ocp::new(m, k), &set, &s, Default::default()).unwrap();
    let outside = (0..est.sample_count())
        .filter(|&i| est.sample(i)[0].abs() > 1.5)
        .count();
    assert!(outside > 0);
    assert_eq!(est.state_cost_failures, outside);
    for i in 0..est.sample_count() {
        let bad = est.sample(i)[0].abs() > 1.5;
        assert_eq!(est.state_cost[i].is_nan(), bad, "sample {i}");
        // x = 0 (the first Halton point) has ℓ* = 0 and is left out as well.
        let zero = est.sample(i)[0] == 0.0;
        assert_eq!(est.ratio(i, 1).is_none(), bad || zero, "sample {i}");
    }
    assert_eq!(est.zero_state_cost, 1);
    assert_eq!(est.horizons[0].failed_samples(), outside);
    // Away from the poison the problem is x⁺ = x + u, ℓ = x² + u²: γ_2 = 3/2.
    assert!((est.gamma[1] - 1.5).abs() < 1e-6);
}

#[test]
fn a_horizon_called_stabilising_decreases_v_n_along_closed_loops() {
    // Unconstrained, the Riccati growth bounds give α_4 < 0 < α_5: N̂ = 5. The control
    // bound can only raise V_k (ℓ* is unchanged, u = 0 is admissible), so N̂ ≥ 5.
    let m = Linear {
        a: [[1.0, 0.2], [0.0, 0.9]],
        b: [0.0, 1.0],
        q: [1.0, 1.0],
        r: 0.1,
        poison: f64::INFINITY,
    };
    let exact = riccati_gammas(&m, 8);
    assert!(alpha_f64(&exact, 4).unwrap() < 0.0 && alpha_f64(&exact, 5).unwrap() > 0.0);
    let set = StateBox::new(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
    let problem = |k| Ocp::new(m, k)?.control_bounds(&[-2.0], &[2.0]);
    let est =
        estimate::<_, RiccatiQp>(problem, &set, &settings(8, 100), Default::default()).unwrap();
    let n = est.horizon().expect("a stabilising horizon up to 8");
    assert!(n >= 5, "{n}");
    let alpha = est.alpha[n - 2].approx;
    assert!(alpha > 0.0);
    let check = check_closed_loops::<_, RiccatiQp>(
        problem,
        n,
        &est.samples[..40],
        30,
        1e-10,
        alpha,
        tight(),
        Default::default(),
    )
    .unwrap();
    assert_eq!(check.loops, 20);
    assert_eq!(check.failed_solves, 0);
    assert!(check.holds(), "{check:?}");
    assert!(check.min_empirical_alpha >= alpha - 1e-6);
}

#[test]
fn bad_input_is_an_error() {
    let m = coupled();
    let good = StateBox::new(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
    let run = |set: &StateBox, s: &EstimatorSettings| {
        estimate::<_, RiccatiQp>(|k| Ocp::new(m, k), set, s, Default::default())
    };
    let one_dim = StateBox::new(vec![-1.0], vec![1.0]).unwrap();
    assert!(matches!(
        run(&one_dim, &settings(2, 10)),
        Err(CertificateError::InvalidParameter { .. })
    ));
    assert!(StateBox::new(vec![1.0, 0.0], vec![-1.0, 0.0]).is_err());
    assert!(StateBox::new(vec![f64::NEG_INFINITY, 0.0], vec![1.0, 0.0]).is_err());
    assert!(StateBox::new(vec![], vec![]).is_err());
    assert!(run(&good, &settings(0, 10)).is_err());
    assert!(run(&good, &settings(2, 0)).is_err());
    let grid = EstimatorSettings {
        sampling: Sampling::Grid { per_dimension: 1 },
        ..settings(2, 10)
    };
    assert!(run(&good, &grid).is_err());
    let nan = EstimatorSettings {
        min_state_cost: f64::NAN,
        ..settings(2, 10)
    };
    assert!(run(&good, &nan).is_err());
    // A builder that ignores the horizon is refused, not silently used.
    let wrong = estimate::<_, RiccatiQp>(
        |_| Ocp::new(m, 3),
        &good,
        &settings(2, 10),
        Default::default(),
    );
    assert!(matches!(wrong, Err(CertificateError::Problem { .. })));
}

#[test]
fn grid_sampling_includes_the_corners() {
    let set = StateBox::new(vec![-1.0, 0.0], vec![1.0, 2.0]).unwrap();
    let pts = set.samples(&Sampling::Grid { per_dimension: 3 }).unwrap();
    assert_eq!(pts.len(), 18);
    assert_eq!(&pts[..2], &[-1.0, 0.0]);
    assert_eq!(&pts[16..], &[1.0, 2.0]);
    let halton = set.samples(&Sampling::Halton { samples: 4 }).unwrap();
    // Bases 2 and 3 from index 1: (1/2, 1/3), (1/4, 2/3), (3/4, 1/9), (1/8, 4/9).
    let expect = [
        0.5,
        1.0 / 3.0,
        0.25,
        2.0 / 3.0,
        0.75,
        1.0 / 9.0,
        0.125,
        4.0 / 9.0,
    ];
    for (i, e) in expect.iter().enumerate() {
        let (lo, w) = if i % 2 == 0 { (-1.0, 2.0) } else { (0.0, 2.0) };
        assert!((halton[i] - (lo + w * e)).abs() < 1e-15);
    }
}

/// [`Linear`] with the terminal cost F(x) = 5‖x‖².
#[derive(Clone, Copy, Debug)]
struct WithTerminal(Linear);

impl Model for WithTerminal {
    const NAME: &'static str = "linear_with_terminal_cost";
    const NX: usize = 2;
    const NU: usize = 1;
    const NP: usize = 0;
    const NG: usize = 0;
    const NGT: usize = 0;
    const TIME_DOMAIN: TimeDomain = TimeDomain::Discrete;
    const HAS_TERMINAL_COST: bool = true;

    fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]) {
        self.0.dynamics(x, u, p, dt, out);
    }
    fn dynamics_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]) {
        self.0.dynamics_jacobian(x, u, p, dt, out);
    }
    fn stage_cost(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64) -> f64 {
        self.0.stage_cost(x, u, p, dt)
    }
    fn stage_cost_gradient(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]) {
        self.0.stage_cost_gradient(x, u, p, dt, out);
    }
    #[allow(clippy::too_many_arguments)]
    fn lagrangian_hessian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        dt: f64,
        s: f64,
        mu: &[f64],
        nu: &[f64],
        out: &mut [f64],
    ) {
        self.0.lagrangian_hessian(x, u, p, dt, s, mu, nu, out);
    }
    fn terminal_cost(&self, x: &[f64], _: &[f64]) -> f64 {
        5.0 * (x[0] * x[0] + x[1] * x[1])
    }
    fn terminal_cost_gradient(&self, x: &[f64], _: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&[10.0 * x[0], 10.0 * x[1]]);
    }
    fn terminal_lagrangian_hessian(
        &self,
        _: &[f64],
        _: &[f64],
        s: f64,
        _: &[f64],
        out: &mut [f64],
    ) {
        out.copy_from_slice(&[10.0 * s, 0.0, 0.0, 10.0 * s]);
    }
}

#[test]
fn a_terminal_cost_is_refused_and_can_be_dropped() {
    let set = StateBox::new(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
    let s = EstimatorSettings {
        ascent_starts: 0,
        ..settings(4, 30)
    };
    let with = WithTerminal(coupled());
    let refused = estimate::<_, RiccatiQp>(|k| Ocp::new(with, k), &set, &s, Default::default());
    assert!(matches!(
        refused,
        Err(CertificateError::InvalidParameter { name: "model", .. })
    ));
    // Without F the problem is `coupled()` itself: the same γ̂ as the model that never had
    // one, and the terminal parts of the wrapper vanish.
    let dropped = WithoutTerminalCost(with);
    let est =
        estimate::<_, RiccatiQp>(|k| Ocp::new(dropped, k), &set, &s, Default::default()).unwrap();
    let plain =
        estimate::<_, RiccatiQp>(|k| Ocp::new(coupled(), k), &set, &s, Default::default()).unwrap();
    for (a, b) in est.gamma.iter().zip(&plain.gamma) {
        assert!((a - b).abs() <= 1e-9 * b, "{a} vs {b}");
    }
    let x = [0.7, -0.3];
    assert_eq!(dropped.terminal_cost(&x, &[]), 0.0);
    let mut g = [1.0; 2];
    dropped.terminal_cost_gradient(&x, &[], &mut g);
    assert_eq!(g, [0.0; 2]);
    let mut h = [1.0; 4];
    dropped.terminal_lagrangian_hessian(&x, &[], 1.0, &[], &mut h);
    assert_eq!(h, [0.0; 4]);
    // With F the horizon-k value is larger (V_k + F(x_k) > V_k away from 0).
    let mut sqp = nmpc_runtime::Sqp::<_, RiccatiQp>::with_qp_settings(
        Ocp::new(with, 3).unwrap(),
        tight(),
        RiccatiSettings::default(),
    )
    .unwrap();
    let mut free = nmpc_runtime::Sqp::<_, RiccatiQp>::with_qp_settings(
        Ocp::new(dropped, 3).unwrap(),
        tight(),
        RiccatiSettings::default(),
    )
    .unwrap();
    let (a, b) = (
        sqp.solve(&x).unwrap().objective,
        free.solve(&x).unwrap().objective,
    );
    assert!(a > b + 1e-3, "{a} vs {b}");
}
