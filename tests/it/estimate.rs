//! The growth-bound estimator (`nmpc_certify::estimate`) on the thesis' systems, against
//! the chapters' proofs where they exist and against closed loops where they do not:
//! - ch. 3 with weights satisfying (3.6): every sampled V_k/ℓ* lies below the analytic γ_k
//!   of (3.12) at the certified maneuver length;
//! - ch. 3 with the thesis' own weights (which violate (3.6)): the estimate still finds
//!   N = 2 stabilising, above the Table 3.1 ratios, and V_2 decreases along closed loops
//!   from sampled states with the estimated α_2;
//! - ch. 6 (no proof in the thesis): the estimated shortest horizon of the regulating arm,
//!   against closed loops at that horizon.

use std::f64::consts::PI;

use nmpc::{RiccatiQp, SqpSettings};
use nmpc_certify::estimate::{
    check_closed_loops, estimate, EstimatorSettings, GrowthEstimate, Sampling, StateBox,
};
use nmpc_certify::exact::to_f64;
use nmpc_models::arm::{ArmSettings, Formulation, Objective};
use nmpc_models::path_following::certificate::ReferencePath;
use nmpc_models::point_stabilization::certificate::{
    MecanumRobot, PointStabilization, PointStabilizationCertificate, PositionBox,
};
use nmpc_models::point_stabilization::{table_3_1, Setup, Weights};

fn holonomic_box() -> StateBox {
    StateBox::new(vec![-2.0, -2.0, -PI], vec![2.0, 2.0, PI]).unwrap()
}

fn holonomic_estimate(setup: Setup, samples: usize, kmax: usize) -> GrowthEstimate {
    let settings = EstimatorSettings {
        max_horizon: kmax,
        sampling: Sampling::Halton { samples },
        ..EstimatorSettings::default()
    };
    let problem = |k| {
        Setup {
            horizon: k,
            ..setup
        }
        .ocp()
    };
    estimate::<_, RiccatiQp>(problem, &holonomic_box(), &settings, Default::default()).unwrap()
}

/// The certified growth sequence of Theorem 3.1 for λ = 0.05, τ = 0.025 and the
/// Summit-XL-Steel on X: γ_k of (3.12) at the admissible k_m with the largest α_2.
fn analytic_gamma(kmax: usize) -> Vec<f64> {
    let params = PointStabilization::from_decimals("0.05", "0.025").unwrap();
    let bounds = PositionBox {
        x1_bar: 2.0,
        x2_bar: 2.0,
    };
    let cert = PointStabilizationCertificate::compute(
        &params,
        Some((&MecanumRobot::SUMMIT_XL_STEEL, &bounds)),
    )
    .unwrap();
    (1..=kmax as u64)
        .map(|k| to_f64(&params.gamma_closed_form(cert.best_k_m, k).unwrap()))
        .collect()
}

#[test]
fn holonomic_estimate_with_assumption_3_6_lies_below_the_analytic_growth_bound() {
    let setup = Setup {
        weights: Weights::assumption_3_6(1.0, 2.0, 0.05),
        ..Setup::thesis()
    };
    assert!(setup.weights.check_assumption_3_6(0.05).unwrap().holds);
    let kmax = 6;
    let est = holonomic_estimate(setup, 150, kmax);
    let gamma = analytic_gamma(kmax);
    assert_eq!(est.failed_solves(), 0);
    for k in 1..=kmax {
        for s in 0..est.sample_count() {
            if let Some(r) = est.ratio(s, k) {
                assert!(
                    r <= gamma[k - 1] + 1e-9,
                    "k = {k}, sample {s}: {r} > {}",
                    gamma[k - 1]
                );
            }
        }
        // Ascent too stays below the proof (the proof holds on all of X).
        assert!(est.gamma[k - 1] <= gamma[k - 1] + 1e-9);
        println!(
            "k = {k}: estimate {:.6}, analytic {:.6} (gap {:.2e})",
            est.gamma[k - 1],
            gamma[k - 1],
            gamma[k - 1] - est.gamma[k - 1]
        );
    }
    // The proof certifies N = 2; the estimate, being smaller, does too, with a larger α.
    assert_eq!(est.horizon(), Some(2));
    let proven_alpha_2 = 1.0 - (gamma[1] - 1.0).powi(2);
    assert!(est.alpha[0].approx >= proven_alpha_2);
}

#[test]
fn holonomic_thesis_weights_violate_3_6_but_the_estimate_finds_n2_stabilising() {
    let setup = Setup::thesis();
    assert!(!setup.weights.check_assumption_3_6(0.05).unwrap().holds);
    let est = holonomic_estimate(setup, 150, 3);
    assert_eq!(est.failed_solves(), 0);
    // The Table 3.1 ratios are values of V_2/ℓ* at states of X: the supremum is above them.
    let table = table_3_1::<RiccatiQp>(&setup).unwrap();
    let worst_table = table.iter().copied().fold(0.0, f64::max);
    assert!(
        est.gamma[1] >= worst_table - 1e-6,
        "{} < {worst_table}",
        est.gamma[1]
    );
    assert!(est.gamma[1] < 2.0);
    assert_eq!(est.horizon(), Some(2));
    let alpha = est.alpha[0].approx;
    assert!((alpha - (1.0 - (est.gamma[1] - 1.0).powi(2))).abs() < 1e-12);
    // V_2 along closed loops from sampled states decreases at least by α̂_2 ℓ per step.
    let problem = |k| {
        Setup {
            horizon: k,
            ..setup
        }
        .ocp()
    };
    let check = check_closed_loops::<_, RiccatiQp>(
        problem,
        2,
        &est.samples[..3 * 12],
        150,
        1e-8,
        alpha,
        SqpSettings::default(),
        Default::default(),
    )
    .unwrap();
    assert_eq!(check.failed_solves, 0);
    assert!(check.holds(), "{check:?}");
    println!(
        "thesis weights: γ̂_2 = {:.6} (Table 3.1 max {worst_table:.6}), α̂_2 = {alpha:.5}, \
         closed-loop min α̂ = {:.5}",
        est.gamma[1], check.min_empirical_alpha
    );
}

fn arm(horizon: usize) -> Result<nmpc::Ocp<nmpc_models::arm::lagrangian::Model>, String> {
    let settings = ArmSettings {
        horizon,
        ..ArmSettings::new(Formulation::Lagrangian, Objective::Regulation, [0.0; 3])
    };
    let mut ocp = settings.lagrangian_ocp().map_err(|e| e.0)?;
    ocp.set_params(&settings.stage_params(0, 0))
        .map_err(|e| e.to_string())?;
    Ok(ocp)
}

#[test]
fn arm_estimated_horizon_gives_decreasing_value_functions() {
    // The regulating arm (φ ≡ 0): ℓ = Q‖x(q) − x*‖² + R‖q̇‖², so ℓ* = ℓ(x, ·). Initial
    // states at rest with joint angles in [−π/2, π/2]³ (the coordinates of q̇ are fixed).
    let set = StateBox::new(
        vec![-PI / 2.0, -PI / 2.0, -PI / 2.0, 0.0, 0.0, 0.0],
        vec![PI / 2.0, PI / 2.0, PI / 2.0, 0.0, 0.0, 0.0],
    )
    .unwrap();
    let kmax = 12;
    let settings = EstimatorSettings {
        max_horizon: kmax,
        sampling: Sampling::Halton { samples: 30 },
        ascent_starts: 1,
        ascent_evaluations: 8,
        sqp: nmpc_models::arm::run::solver_settings(),
        ..EstimatorSettings::default()
    };
    let est = estimate::<_, RiccatiQp>(arm, &set, &settings, Default::default()).unwrap();
    for (k, h) in est.horizons.iter().enumerate() {
        println!(
            "k = {:>2}: γ̂ = {:>8.4}, failed {}, cold better {}",
            k + 1,
            est.gamma[k],
            h.failed_samples(),
            h.cold_better
        );
    }
    println!(
        "α: {:?}",
        est.alpha.iter().map(|a| a.approx).collect::<Vec<_>>()
    );
    println!("N̂ = {:?}", est.horizon());
    // Failed solves are counted per horizon, and each failure left its ratio out.
    for (k, h) in est.horizons.iter().enumerate() {
        assert_eq!(h.solved + h.failed_samples(), est.sample_count());
        let used = (0..est.sample_count()).filter(|&s| est.ratio(s, k + 1).is_some());
        assert!(used.count() <= h.solved);
    }
    let n = est.horizon().expect("a stabilising horizon up to 12");
    let alpha = est.alpha[n - 2].approx;
    let loops = |horizon, alpha| {
        check_closed_loops::<_, RiccatiQp>(
            arm,
            horizon,
            &est.samples[..6 * 8],
            60,
            1e-6,
            alpha,
            nmpc_models::arm::run::solver_settings(),
            Default::default(),
        )
        .unwrap()
    };
    // At the estimated horizon and at a longer one, V_N decreases along every loop as
    // (2.37) with the estimated α_N asks.
    let at_n = loops(n, alpha);
    println!(
        "N = {n}: min empirical α {:.4} over {} steps",
        at_n.min_empirical_alpha, at_n.steps
    );
    assert!(at_n.holds(), "N = {n}: {at_n:?}");
    let longer = loops(n + 8, est.alpha[n + 6].approx);
    assert!(longer.holds(), "N = {}: {longer:?}", n + 8);
    // N = 1 (shorter): ℓ does not depend on the torque, so V_1 = ℓ(x) whatever the
    // control, and the arm falls under gravity: V_1 does not decrease.
    let shorter = loops(1, 0.0);
    println!(
        "N = 1: decreasing {} of {} loops",
        shorter.decreasing, shorter.loops
    );
    assert!(shorter.decreasing < shorter.loops);
}

/// The path-following problems of chapter 5 as a family whose stage polynomials are
/// refitted around each sample's path parameter θ₀ = z₃ (as the closed loop refits them
/// around θ(n)).
struct PathFamily {
    setup: nmpc_models::path_following::Setup,
}

impl nmpc_certify::estimate::ProblemFamily<nmpc_models::path_following::augmented::Model>
    for PathFamily
{
    type Error = nmpc_models::ScenarioError;

    fn ocp(
        &self,
        horizon: usize,
    ) -> Result<nmpc::Ocp<nmpc_models::path_following::augmented::Model>, Self::Error> {
        let setup = nmpc_models::path_following::Setup {
            horizon,
            ..self.setup.clone()
        };
        setup.ocp(0.5 * setup.path.theta_min())
    }

    fn stage_params(
        &self,
        z: &[f64],
        horizon: usize,
        params: &mut [f64],
    ) -> Result<bool, Self::Error> {
        use nmpc_models::path_following::augmented;
        let setup = nmpc_models::path_following::Setup {
            horizon,
            ..self.setup.clone()
        };
        let mut polys = Vec::new();
        setup.approximator().fit(z[3], &mut polys)?;
        for (k, poly) in polys.iter().enumerate() {
            params[k * augmented::NP..(k + 1) * augmented::NP]
                .copy_from_slice(&setup.stage_params(poly));
        }
        Ok(true)
    }
}

/// Measured (24 samples, K = 30, one ascent start per horizon, 173 s in the test profile on
/// the shared machine): γ̂_2 = 1.955, γ̂_30 = 13.25, estimated N̂ = 2 with α̂_2 = 0.087,
/// against the proven N̂ = 29 (the closed form (5.12) has γ_i = i up to k_m + 1 = 28, so
/// α_N = 0 exactly there). 148 of 720 (sample, k) pairs ended at the 100-iteration limit
/// of the chapter's full-step SQP (counted, left out), mostly far from the path at long
/// horizons: the estimate is least trustworthy there.
#[test]
#[ignore = "about three minutes in the test profile: K = 30 horizons of the path-following OCP"]
fn path_following_estimated_horizon_is_at_most_the_analytic_29() {
    use nmpc_models::path_following::{closed_loop, Setup as PathSetup};
    let setup = PathSetup::sinusoid().unwrap();
    let (_, _, analytic) = closed_loop::certificate(&setup).unwrap();
    assert_eq!(analytic, Some(29));
    let (b1, b2) = setup.position_bounds;
    let theta_min = setup.path.theta_min();
    let set = StateBox::new(
        vec![b1[0], b2[0], -PI, theta_min],
        vec![b1[1], b2[1], PI, 0.0],
    )
    .unwrap();
    let kmax = 30;
    let settings = EstimatorSettings {
        max_horizon: kmax,
        sampling: Sampling::Halton { samples: 24 },
        ascent_starts: 1,
        ascent_evaluations: 6,
        // The chapter's solver settings (full steps, 100 iterations), which its closed
        // loops use.
        sqp: closed_loop::settings(),
        ..EstimatorSettings::default()
    };
    let est = estimate::<_, RiccatiQp>(PathFamily { setup }, &set, &settings, Default::default())
        .unwrap();
    for (k, h) in est.horizons.iter().enumerate() {
        println!(
            "k = {:>2}: γ̂ = {:>8.4}, failed {:?}, cold better {}",
            k + 1,
            est.gamma[k],
            h.failed,
            h.cold_better
        );
    }
    println!(
        "α: {:?}",
        est.alpha.iter().map(|a| a.approx).collect::<Vec<_>>()
    );
    println!(
        "N̂ = {:?}, failed solves {}",
        est.horizon(),
        est.failed_solves()
    );
    let n = est
        .horizon()
        .expect("the estimate finds a horizon up to 30");
    assert!(n <= 29, "estimated N̂ = {n} above the proven 29");
    // The estimate lies below the proof's growth bound γ_i ≤ i of (5.12).
    for (k, g) in est.gamma.iter().enumerate() {
        assert!(*g <= (k + 1) as f64 + 1e-9, "γ̂_{} = {g}", k + 1);
    }
    // Failures are counted per horizon and left out.
    for h in &est.horizons {
        assert_eq!(h.solved + h.failed_samples(), est.sample_count());
    }
}
