//! The MPFC problems of §5.5.2 (sinusoid and via points): horizon, sampling time,
//! weights, sets Z and W, the path and its approximation, and the solver.

use crate::path_following::certificate::{check_weights, v_bar, Polyline, ReferencePath, Sinusoid};
use crate::point_stabilization::certificate::WeightCheck;
use nmpc::{Ocp, QpSolver, Sqp, SqpSettings};
use nmpc_certify::exact::parse_decimal;
use nmpc_certify::BigRational;

use super::augmented;
use super::fit::LocalPolynomial;
use super::reference::{Approximation, Approximator, Path};
use crate::ScenarioError;

/// The weights of (5.4): `Q = diag(q₁, q₂, q₃, q̂)`, `R = diag(r₁, r₂, r₃, r̂)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// (q₁, q₂, q₃, q̂).
    pub q: [f64; 4],
    /// (r₁, r₂, r₃, r̂).
    pub r: [f64; 4],
}

impl Weights {
    /// Checks (5.13) exactly for weight ratios λ, λ̂ (each weight read as the shortest
    /// decimal that prints it), with the certificates' reading (also r₃ ≤ λq₃).
    pub fn check_assumption_5_13(
        &self,
        lambda: f64,
        lambda_hat: f64,
    ) -> Result<WeightCheck, ScenarioError> {
        let exact = |v: f64| -> Result<BigRational, ScenarioError> {
            parse_decimal(&format!("{v}")).map_err(|e| ScenarioError(e.to_string()))
        };
        let q = [
            exact(self.q[0])?,
            exact(self.q[1])?,
            exact(self.q[2])?,
            exact(self.q[3])?,
        ];
        let r = [
            exact(self.r[0])?,
            exact(self.r[1])?,
            exact(self.r[2])?,
            exact(self.r[3])?,
        ];
        check_weights(&q, &r, &exact(lambda)?, &exact(lambda_hat)?)
            .map_err(|e| ScenarioError(e.to_string()))
    }
}

/// Everything that defines one MPFC problem (5.8).
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// The true reference path.
    pub path: Path,
    /// How the path becomes the model's stage polynomials.
    pub approximation: Approximation,
    /// Horizon N.
    pub horizon: usize,
    /// Sampling time τ (s).
    pub tau: f64,
    /// Weights of (5.4).
    pub weights: Weights,
    /// ū of U = [−ū₁, ū₁] × [−ū₂, ū₂] × [−ū₃, ū₃] (5.1).
    pub u_bar: [f64; 3],
    /// v̄ of V = [0, v̄] (5.6).
    pub v_bar: f64,
    /// Planar position bounds of X: ([x₁ lo, x₁ hi], [x₂ lo, x₂ hi]).
    pub position_bounds: ([f64; 2], [f64; 2]),
    /// The weight ratios λ, λ̂ of (5.13) (for the certificate figures).
    pub lambda: (f64, f64),
}

/// The path-speed bound v̄ of (5.6) from [`v_bar`], on a grid
/// of 20 001 parameter values.
pub fn path_speed_bound(path: &Path, u_bar: [f64; 3], tau: f64) -> Result<f64, ScenarioError> {
    v_bar(path, u_bar, tau, 20_001).map_err(|e| ScenarioError(e.to_string()))
}

impl Setup {
    /// §5.5.2, the sinusoid (5.22): p(θ) = (θ, 10 sin(θ/2), 0), θ ∈ [−15, 0], U = [−2, 2]³,
    /// τ = 0.2 s, N = 28, q_i = 200, r_i = 10, q̂ = 1, r̂ = 0.1, λ = λ̂ = 0.1, v̄ from (5.6)
    /// (0.4: |p₂′| ≤ 5). The printed X = [−8, 2] × [−2, 2] × ℝ does not contain the path
    /// (x₁ reaches −15, |x₂| reaches 10); we use X = [−16, 2] × [−11, 11] × ℝ, the
    /// printed box widened to contain the path with a 1 m margin. The path is fitted per
    /// stage with degree-5 polynomials ([`Approximation::PerStage`]).
    pub fn sinusoid() -> Result<Self, ScenarioError> {
        let path = Path::Sinusoid(Sinusoid::THESIS);
        let (u_bar, tau) = ([2.0; 3], 0.2);
        Ok(Setup {
            v_bar: path_speed_bound(&path, u_bar, tau)?,
            path,
            approximation: Approximation::PerStage {
                degree: augmented::DEGREE,
                samples: 2 * augmented::NC,
            },
            horizon: 28,
            tau,
            weights: Weights {
                q: [200.0, 200.0, 200.0, 1.0],
                r: [10.0, 10.0, 10.0, 0.1],
            },
            u_bar,
            position_bounds: ([-16.0, 2.0], [-11.0, 11.0]),
            lambda: (0.1, 0.1),
        })
    }

    /// §5.5.2, via points: the corners of a 4 m × 4 m square joined by (5.23), p₃ = 0,
    /// θ ∈ [−16, 0], U = [−2, 2]³, τ = 0.1 s, N = 35, q_i = 200, r_i = 10, q̂ = 10³,
    /// r̂ = 0.1, the regression (5.24) over the next M = N points with Δθ = v̄τ.
    ///
    /// The caption of Fig. 5.5 ends the path at p(0) = (−5, 0, 0), outside the printed
    /// X = [−3, 3]² × S, and a 4 m square cannot both end there and lie in X. We keep X and
    /// take the square with corners (±2, ±2), traversed counter-clockwise from (−2, −2)
    /// back to it (`Polyline::square(2)`), so p(0) = (−2, −2, 0); x₃ is unbounded (S is
    /// the circle). v̄ = 2 from (5.6), so Δθ = 0.2 m and the regression window is 6.8 m.
    /// The regression degree is 5.
    pub fn square() -> Result<Self, ScenarioError> {
        let polyline = Polyline::square(2.0).map_err(|e| ScenarioError(e.to_string()))?;
        let path = Path::Polyline(polyline);
        let (u_bar, tau, horizon) = ([2.0; 3], 0.1, 35);
        Ok(Setup {
            v_bar: path_speed_bound(&path, u_bar, tau)?,
            path,
            approximation: Approximation::Regression {
                degree: 5,
                points: horizon,
            },
            horizon,
            tau,
            weights: Weights {
                q: [200.0, 200.0, 200.0, 1e3],
                r: [10.0, 10.0, 10.0, 0.1],
            },
            u_bar,
            position_bounds: ([-3.0, 3.0], [-3.0, 3.0]),
            lambda: (0.1, 0.1),
        })
    }

    /// The approximator of this set-up.
    pub fn approximator(&self) -> Approximator {
        Approximator {
            path: self.path.clone(),
            approximation: self.approximation,
            v_bar: self.v_bar,
            tau: self.tau,
            horizon: self.horizon,
        }
    }

    /// The parameter vector of one stage: τ, the weights, and the polynomial `poly`.
    pub fn stage_params(&self, poly: &LocalPolynomial) -> [f64; augmented::NP] {
        let mut p = [0.0; augmented::NP];
        p[augmented::TAU] = self.tau;
        p[augmented::Q..augmented::Q + 4].copy_from_slice(&self.weights.q);
        p[augmented::R..augmented::R + 4].copy_from_slice(&self.weights.r);
        p[augmented::CENTRE] = poly.centre;
        for (j, c) in poly.coefficients.iter().enumerate() {
            let at = augmented::COEFFICIENTS + j * augmented::NC;
            p[at..at + augmented::NC].copy_from_slice(c);
        }
        p
    }

    /// Checks N ≥ 1, that τ, the weights, ū and v̄ are finite and positive, that the
    /// position box is non-empty and that θ̄ is finite and negative.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.horizon == 0 {
            return Err(ScenarioError("the horizon N must be at least 1".into()));
        }
        let w = &self.weights;
        let positive = [self.tau, self.v_bar]
            .iter()
            .chain(&w.q)
            .chain(&w.r)
            .chain(&self.u_bar)
            .all(|v| v.is_finite() && *v > 0.0);
        if !positive {
            return Err(ScenarioError(
                "τ, v̄, ū and the weights must be finite and positive".into(),
            ));
        }
        let (b1, b2) = self.position_bounds;
        if !(b1[0] < b1[1] && b2[0] < b2[1]) {
            return Err(ScenarioError("the position box of X is empty".into()));
        }
        let theta_min = self.path.theta_min();
        if !(theta_min.is_finite() && theta_min < 0.0) {
            return Err(ScenarioError(format!(
                "the path parameter range [θ̄, 0] needs a finite θ̄ < 0, got {theta_min}"
            )));
        }
        Ok(())
    }

    /// The OCP (5.8): z_k ∈ Z = X × [θ̄, 0] for k = 1..N, w_k ∈ W = U × [0, v̄], and the
    /// stage parameters fitted at θ = `theta0`.
    pub fn ocp(&self, theta0: f64) -> Result<Ocp<augmented::Model>, ScenarioError> {
        self.validate()?;
        let (b1, b2) = self.position_bounds;
        let u = self.u_bar;
        let err = |e: nmpc::OcpError| ScenarioError(e.to_string());
        let mut ocp = Ocp::new(augmented::Model, self.horizon)
            .and_then(|o| {
                o.state_bounds(
                    &[b1[0], b2[0], f64::NEG_INFINITY, self.path.theta_min()],
                    &[b1[1], b2[1], f64::INFINITY, 0.0],
                )
            })
            .and_then(|o| {
                o.control_bounds(&[-u[0], -u[1], -u[2], 0.0], &[u[0], u[1], u[2], self.v_bar])
            })
            .map_err(err)?;
        let mut polys = Vec::new();
        self.approximator().fit(theta0, &mut polys)?;
        for (k, poly) in polys.iter().enumerate() {
            ocp.set_stage_params(k, &self.stage_params(poly))
                .map_err(err)?;
        }
        Ok(ocp)
    }

    /// An SQP solver for [`Setup::ocp`] with QP backend `Q`.
    pub fn solver<Q: QpSolver>(
        &self,
        theta0: f64,
        settings: SqpSettings,
        qp_settings: Q::Settings,
    ) -> Result<Sqp<augmented::Model, Q>, ScenarioError> {
        Sqp::with_qp_settings(self.ocp(theta0)?, settings, qp_settings)
            .map_err(|e| ScenarioError(e.to_string()))
    }
}
