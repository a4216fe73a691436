//! The growth-bound estimator (`nmpc_certify::estimate`) on two models of the problem zoo
//! that are not in the thesis, both without their terminal costs
//! ([`WithoutTerminalCost`]): the CSTR of Chen & Allgöwer around its unstable steady state
//! and the hanging chain of three masses around its rest position.
//!
//! - Near rest the chain's estimate must agree with the growth bounds of its
//!   linearisation: V_k(x) → ½xᵀP_kx and ℓ*(x) → ½xᵀP_1x with P_k from the Riccati
//!   recursion of the linearised dynamics and the Hessian of the (integrated) stage cost
//!   at rest, so γ_k → λ_max(P_1⁻¹P_k). The oracle uses the model's derivatives and a
//!   Riccati recursion here, not the SQP. (The CSTR has no such limit: its cost is centred
//!   at the paper's rounded operating point (0.5, 350, 300), a steady state only to
//!   1.7·10⁻⁵ mol/l and 1.7·10⁻³ K, so ℓ* nearly vanishes there while V_k does not, and
//!   V_k/ℓ* grows the closer the box is drawn around it: on boxes of 1 % and 0.1 % of the
//!   cost's scales the sampled sup of V_3/ℓ* is 4.34 and 6.05, against 4.25 for the
//!   linearisation at the true steady state.)
//! - On an operating box: every solve that failed is counted and left out (solved + failed
//!   = samples for every horizon, and exactly the failed values are missing), and the
//!   shortest horizon the estimate calls stabilising decreases V_N along closed loops from
//!   the sampled states, satisfying (2.37) with the estimated α_N.

use nalgebra::{DMatrix, SymmetricEigen};
use nmpc::{Bounds, ControllerConfig, Model, Ocp, OcpError, RiccatiQp, SqpSettings};
use nmpc_certify::estimate::{
    check_closed_loops, estimate, estimate_config, EstimatorSettings, GrowthEstimate, Sampling,
    StateBox,
};
use nmpc_certify::WithoutTerminalCost;
use nmpc_models::zoo::chain::{self, chain3};
use nmpc_models::zoo::cstr::{self, cstr as cstr_model};

type Cstr = WithoutTerminalCost<cstr_model::Model>;
type Chain = WithoutTerminalCost<chain3::Model>;

/// Tolerances well below the defaults: near the equilibrium V_k and ℓ* are small, and the
/// oracle comparison is relative.
fn tight() -> SqpSettings {
    SqpSettings {
        tol_stationarity: 1e-10,
        tol_primal: 1e-10,
        tol_complementarity: 1e-10,
        ..SqpSettings::default()
    }
}

/// The chain's OCP of the zoo (0.2 s intervals, |u_i| ≤ 1 m/s, no wall) without its
/// terminal cost, with the rest position of its end at `chain::REFERENCE_END` as the
/// reference.
fn chain_ocp(k: usize, reference: &[f64]) -> Result<Ocp<Chain>, OcpError> {
    Ocp::new(WithoutTerminalCost(chain3::Model), k)?
        .dt(chain::DT)?
        .control_bounds(&[-chain::SPEED_LIMIT; 3], &[chain::SPEED_LIMIT; 3])?
        .params(reference)
}

fn chain_reference() -> Vec<f64> {
    chain::rest_state(3, chain::REFERENCE_END).unwrap()
}

/// The box `centre ± radius` (per coordinate).
fn around(centre: &[f64], radius: &[f64]) -> StateBox {
    StateBox::new(
        centre.iter().zip(radius).map(|(c, r)| c - r).collect(),
        centre.iter().zip(radius).map(|(c, r)| c + r).collect(),
    )
    .unwrap()
}

/// γ_1..γ_K of the linear-quadratic approximation at the equilibrium (x*, u*):
/// A, B = ∂f/∂x, ∂f/∂u and H = ∇²ℓ = [[Q, S], [Sᵀ, R]] at (x*, u*), P_0 = 0,
/// P_{k+1} = Q + AᵀP_kA − (S + AᵀP_kB)(R + BᵀP_kB)⁻¹(Sᵀ + BᵀP_kA), and
/// γ_k = λ_max(L⁻¹P_kL⁻ᵀ) with P_1 = LLᵀ.
fn linearised_gammas<M: Model>(
    model: &M,
    x: &[f64],
    u: &[f64],
    p: &[f64],
    dt: f64,
    kmax: usize,
) -> Vec<f64> {
    let (nx, nu) = (M::NX, M::NU);
    let n = nx + nu;
    let mut jac = vec![0.0; nx * n];
    model.dynamics_jacobian(x, u, p, dt, &mut jac);
    let jac = DMatrix::from_column_slice(nx, n, &jac);
    let mut hess = vec![0.0; n * n];
    let (mu, nu_g) = (vec![0.0; nx], vec![0.0; M::NG]);
    model.lagrangian_hessian(x, u, p, dt, 1.0, &mu, &nu_g, &mut hess);
    let h = DMatrix::from_column_slice(n, n, &hess);
    let (a, b) = (jac.columns(0, nx), jac.columns(nx, nu));
    let (q, s, r) = (
        h.view((0, 0), (nx, nx)),
        h.view((0, nx), (nx, nu)),
        h.view((nx, nx), (nu, nu)),
    );
    let mut p_k = DMatrix::<f64>::zeros(nx, nx);
    let mut ps = Vec::new();
    for _ in 0..kmax {
        let g = s + a.transpose() * &p_k * b;
        let m = r + b.transpose() * &p_k * b;
        let next = q + a.transpose() * &p_k * a - &g * m.try_inverse().unwrap() * g.transpose();
        p_k = 0.5 * (&next + next.transpose());
        ps.push(p_k.clone());
    }
    let l = ps[0]
        .clone()
        .cholesky()
        .expect("ℓ* is positive definite at the equilibrium");
    let l_inv = l.l().try_inverse().unwrap();
    ps.iter()
        .map(|p| {
            let m = &l_inv * p * l_inv.transpose();
            SymmetricEigen::new(0.5 * (&m + m.transpose()))
                .eigenvalues
                .max()
        })
        .collect()
}

fn settings(kmax: usize, samples: usize, sqp: SqpSettings) -> EstimatorSettings {
    EstimatorSettings {
        max_horizon: kmax,
        sampling: Sampling::Halton { samples },
        sqp,
        ..EstimatorSettings::default()
    }
}

/// γ̂_k against the linearisation's γ_k: no sampled ratio and no γ̂_k above it beyond the
/// nonlinearity of the small box (`above`, relative), and γ̂_k at most `below` under it.
fn assert_matches_linearisation(e: &GrowthEstimate, lq: &[f64], above: f64, below: f64) {
    assert_eq!(e.failed_solves(), 0);
    for (k, (g, l)) in e.gamma.iter().zip(lq).enumerate() {
        for s in 0..e.sample_count() {
            let r = e.ratio(s, k + 1).expect("every sample solved");
            assert!(
                r <= l * (1.0 + above),
                "k = {}: sample ratio {r} > {l}",
                k + 1
            );
        }
        assert!(
            *g <= l * (1.0 + above) && *g >= l * (1.0 - below),
            "γ̂_{} = {g}, linearisation {l}",
            k + 1
        );
    }
}

/// Solved + failed = samples at every horizon, the values of exactly the failed samples
/// are missing, and no ratio of a failed sample exists (a failed solve is never used).
fn assert_failures_counted(e: &GrowthEstimate) {
    let s = e.sample_count();
    for h in &e.horizons {
        assert_eq!(h.solved + h.failed_samples(), s, "k = {}", h.horizon);
        let missing = (0..s)
            .filter(|&i| e.values[i * e.max_horizon + h.horizon - 1].is_nan())
            .count();
        assert_eq!(missing, h.failed_samples(), "k = {}", h.horizon);
        for i in 0..s {
            if e.values[i * e.max_horizon + h.horizon - 1].is_nan() {
                assert!(e.ratio(i, h.horizon).is_none());
            } else if let Some(r) = e.ratio(i, h.horizon) {
                assert!(r <= e.gamma[h.horizon - 1], "k = {}", h.horizon);
            }
        }
    }
}

#[test]
fn chain_growth_bounds_near_rest_are_those_of_the_linearisation() {
    let reference = chain_reference();
    let kmax = 8;
    let lq = linearised_gammas(
        &WithoutTerminalCost(chain3::Model),
        &reference,
        &[0.0; 3],
        &reference,
        chain::DT,
        kmax,
    );
    let set = around(&reference, &[1e-3; 9]);
    let family = |k: usize| chain_ocp(k, &reference);
    let e = estimate::<_, RiccatiQp>(
        family,
        &set,
        &settings(kmax, 100, tight()),
        Default::default(),
    )
    .unwrap();
    // Nothing above the supremum (the box's nonlinearity is far below 1e-3). From below,
    // ascent ends 1-3 % short (measured 2.6 % at k = 3): it moves along the faces of the
    // box, while the supremum of this nearly homogeneous ratio lies on a ray through the
    // rest state; the sampled sup alone is 45 % short (9 dimensions, 100 samples).
    assert_matches_linearisation(&e, &lq, 1e-3, 0.05);
    for (h, l) in e.horizons.iter().zip(&lq).skip(1) {
        assert!(h.sampled_sup < 0.7 * l && h.ascent_sup > 0.95 * l, "{h:?}");
    }
}

/// The closed loops from the first `loops` samples at the estimated shortest horizon.
fn assert_stabilising<M: Model + Clone>(
    e: &GrowthEstimate,
    problem: impl Fn(usize) -> Result<Ocp<M>, OcpError>,
    loops: usize,
) {
    let n = e.horizon().expect("a stabilising horizon up to K");
    let alpha = e.alpha[n - 2].approx;
    assert!(alpha > 0.0);
    let check = check_closed_loops::<M, RiccatiQp>(
        problem,
        n,
        &e.samples[..loops * M::NX],
        200,
        1e-9,
        alpha,
        SqpSettings::default(),
        Default::default(),
    )
    .unwrap();
    assert_eq!(check.loops, loops);
    assert_eq!(check.failed_solves, 0, "{check:?}");
    assert_eq!(check.decreasing, loops, "V_N decreases along every loop");
    assert_eq!(check.satisfied, loops, "(2.37) with the estimated α_N");
    assert!(check.steps > loops);
}

#[test]
fn cstr_estimate_on_its_operating_box_as_certify_model_runs_it() {
    // `nmpc certify model --drop-terminal-cost` with X = [0.4, 0.6] × [345, 355]: the
    // configuration's state bounds are both the sampled set and the OCP's state
    // constraints x_1..x_N ∈ X.
    let mut config = ControllerConfig::new(10, cstr::DT);
    config.bounds = Bounds {
        state_lower: Some(vec![0.4, 345.0]),
        state_upper: Some(vec![0.6, 355.0]),
        control_lower: Some(vec![cstr::COOLANT[0]]),
        control_upper: Some(vec![cstr::COOLANT[1]]),
        ..Bounds::default()
    };
    let model = WithoutTerminalCost(cstr_model::Model);
    let set = StateBox::from_config::<Cstr>(&config).unwrap();
    let e = estimate_config::<_, RiccatiQp>(
        model,
        &config,
        &set,
        &settings(16, 200, SqpSettings::default()),
        Default::default(),
    )
    .unwrap();
    // Whatever fails is counted and left out. With more samples a few corners of X cannot
    // keep x_1 in X (`Infeasible`); these 200 all solve, at every horizon. (Until the
    // Riccati backend stopped its steps at the minimum of μ along the direction, 25, 11
    // and 1 of them ended in `QpFailure` at k = 3, 4, 5: hot, diluted states whose
    // trajectories meet T ≤ 355 K, on whose first QP Mehrotra's method cycled; see
    // `qp_backends`.)
    assert_eq!(e.failed_solves(), 0, "{:?}", e.horizons);
    assert_failures_counted(&e);
    let problem = |k: usize| {
        ControllerConfig {
            horizon: k,
            ..config.clone()
        }
        .ocp(model)
    };
    assert_stabilising(&e, problem, 8);
}

#[test]
fn chain_estimate_on_a_box_around_rest() {
    // Positions ±2 cm and velocities ±5 cm/s around the rest state; no state constraints
    // (the zoo's OCP without its wall).
    let reference = chain_reference();
    let radius: Vec<f64> = (0..9).map(|i| if i < 6 { 0.02 } else { 0.05 }).collect();
    let set = around(&reference, &radius);
    let family = |k: usize| chain_ocp(k, &reference);
    let e = estimate::<_, RiccatiQp>(
        family,
        &set,
        &settings(10, 200, SqpSettings::default()),
        Default::default(),
    )
    .unwrap();
    assert_failures_counted(&e);
    assert_stabilising(&e, family, 8);
}
