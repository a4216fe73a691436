//! The OCP of thesis §3.3 for the holonomic model: horizon, sampling time, weights,
//! state set X and wheel-speed set (3.1), and the solver built from them.

use std::f64::consts::PI;

use crate::point_stabilization::certificate::{check_weights, WeightCheck};
use nmpc::{Ocp, QpSolver, Sqp, SqpSettings};
use nmpc_certify::exact::parse_decimal;
use nmpc_certify::BigRational;

use super::holonomic;
use crate::ScenarioError;

/// Diagonal weights of the running cost (3.2), `Q = diag(q)`, `R = diag(r)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// Diagonal of Q (positions, orientation).
    pub q: [f64; 3],
    /// Diagonal of R (linear, lateral and angular speed).
    pub r: [f64; 3],
}

impl Weights {
    /// `Q = diag(1, 1, 2)`, `R = λ·Q`: the weights that reproduce Table 3.1 with λ = 0.05
    /// (the thesis does not print Q and R; see the module docs for the fit). For λ = 0.05
    /// they violate the first inequality of (3.6), r₁ ≤ λq₁/2.
    pub fn table_3_1(lambda: f64) -> Self {
        Self::proportional([1.0, 1.0, 2.0], lambda)
    }

    /// `R = λ·Q` for a given Q diagonal (the weight ratio λ of §3.5 read literally as
    /// r_i/q_i).
    pub fn proportional(q: [f64; 3], lambda: f64) -> Self {
        Weights {
            q,
            r: q.map(|qi| lambda * qi),
        }
    }

    /// The largest R that satisfies (3.6) for Q = diag(q₁, q₁, q₃) and λ:
    /// r₁ = r₂ = λq₁/2, r₃ = λq₃.
    pub fn assumption_3_6(q1: f64, q3: f64, lambda: f64) -> Self {
        Weights {
            q: [q1, q1, q3],
            r: [0.5 * lambda * q1, 0.5 * lambda * q1, lambda * q3],
        }
    }

    /// Checks assumption (3.6) exactly ([`check_weights`]),
    /// reading every weight and λ as the shortest decimal that prints it (so `0.025` is
    /// 1/40, not the nearest double).
    pub fn check_assumption_3_6(&self, lambda: f64) -> Result<WeightCheck, ScenarioError> {
        let exact = |v: f64| -> Result<BigRational, ScenarioError> {
            parse_decimal(&format!("{v}")).map_err(|e| ScenarioError(e.to_string()))
        };
        let q = [exact(self.q[0])?, exact(self.q[1])?, exact(self.q[2])?];
        let r = [exact(self.r[0])?, exact(self.r[1])?, exact(self.r[2])?];
        check_weights(&q, &r, &exact(lambda)?).map_err(|e| ScenarioError(e.to_string()))
    }

    /// `ℓ*(x) = min_{u∈U} ℓ(x, u) = ‖x‖²_Q`, attained at u = 0 ∈ U (the denominator of
    /// Table 3.1).
    pub fn state_cost(&self, x: &[f64]) -> f64 {
        (0..3).map(|i| self.q[i] * x[i] * x[i]).sum()
    }
}

/// Everything that defines the point-stabilisation OCP (3.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setup {
    /// Prediction horizon N (§3.5.1: 2).
    pub horizon: usize,
    /// Sampling time τ in s (§3.5.1: 0.025).
    pub tau: f64,
    /// Weights of (3.2).
    pub weights: Weights,
    /// The weight ratio λ of §3.5 the weights were built from; the certificate figures
    /// (ᾱ₂ of (3.18), k_m* of (3.17)) use it.
    pub lambda: f64,
    /// Wheel-speed limit ū_w in rad/s (§3.5: 12).
    pub wheel_limit: f64,
    /// Half-widths x̄₁ = x̄₂ of the position box of X in m (§3.5: 2).
    pub position_bound: f64,
}

impl Setup {
    /// §3.5.1: N = 2, τ = 0.025 s, λ = 0.05 with the weights of [`Weights::table_3_1`],
    /// ū_w = 12 rad/s, X = [−2, 2]² × [−π, π].
    pub fn thesis() -> Self {
        Setup {
            horizon: 2,
            tau: 0.025,
            weights: Weights::table_3_1(0.05),
            lambda: 0.05,
            wheel_limit: holonomic::MAX_WHEEL_SPEED,
            position_bound: 2.0,
        }
    }

    /// The thesis set-up with weight ratio λ (weights [`Weights::table_3_1`]`(λ)`),
    /// horizon N and sampling time τ: the sweeps of Figs. 3.3–3.4.
    pub fn sweep(horizon: usize, lambda: f64, tau: f64) -> Self {
        Setup {
            horizon,
            tau,
            weights: Weights::table_3_1(lambda),
            lambda,
            ..Setup::thesis()
        }
    }

    /// The model's run-time parameters `(τ, q₁, q₂, q₃, r₁, r₂, r₃)`.
    pub fn params(&self) -> [f64; holonomic::NP] {
        let (q, r) = (self.weights.q, self.weights.r);
        [self.tau, q[0], q[1], q[2], r[0], r[1], r[2]]
    }

    /// Checks N ≥ 1, and τ, every weight, ū_w and x̄ finite and positive.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.horizon == 0 {
            return Err(ScenarioError("the horizon N must be at least 1".into()));
        }
        let named = [
            ("tau", self.tau),
            ("lambda", self.lambda),
            ("wheel_limit", self.wheel_limit),
            ("position_bound", self.position_bound),
        ];
        let weights = self.weights.q.iter().chain(&self.weights.r);
        for (name, v) in named.into_iter().chain(weights.map(|&w| ("weight", w))) {
            if !(v.is_finite() && v > 0.0) {
                return Err(ScenarioError(format!(
                    "{name} must be finite and positive, got {v}"
                )));
            }
        }
        Ok(())
    }

    /// The OCP (3.4): `x_k ∈ X = [−x̄, x̄]² × [−π, π]` for k = 1..N, the four wheel speeds
    /// `|H u_k / r| ≤ ū_w` (3.1) for k = 0..N−1, and the parameters on every stage.
    pub fn ocp(&self) -> Result<Ocp<holonomic::Model>, ScenarioError> {
        self.validate()?;
        let (b, w) = (self.position_bound, self.wheel_limit);
        let err = |e: nmpc::OcpError| ScenarioError(e.to_string());
        Ocp::new(holonomic::Model, self.horizon)
            .and_then(|o| o.state_bounds(&[-b, -b, -PI], &[b, b, PI]))
            .and_then(|o| o.path_bounds(&[-w; 4], &[w; 4]))
            .and_then(|o| o.params(&self.params()))
            .map_err(err)
    }

    /// An SQP solver for [`Setup::ocp`] with QP backend `Q`.
    pub fn solver<Q: QpSolver>(
        &self,
        settings: SqpSettings,
        qp_settings: Q::Settings,
    ) -> Result<Sqp<holonomic::Model, Q>, ScenarioError> {
        Sqp::with_qp_settings(self.ocp()?, settings, qp_settings)
            .map_err(|e| ScenarioError(e.to_string()))
    }
}

/// SQP settings with tolerances a thousand times below the defaults, for figures printed
/// to four decimals (Table 3.1); pair them with [`tight_qp_settings`].
pub fn tight_settings() -> SqpSettings {
    SqpSettings {
        max_iter: 200,
        tol_stationarity: 1e-9,
        tol_primal: 1e-11,
        tol_complementarity: 1e-9,
        ..SqpSettings::default()
    }
}

/// Interior-point tolerances of 1e-12 for either QP backend (defaults: Riccati 1e-9, clarabel 1e-10).
pub trait TightQp: QpSolver {
    /// The backend's settings with gap and feasibility tolerances of 1e-12.
    fn tight() -> Self::Settings;
}

impl TightQp for nmpc::RiccatiQp {
    fn tight() -> Self::Settings {
        nmpc::RiccatiSettings {
            tol_gap: 1e-12,
            tol_feas: 1e-12,
            ..Default::default()
        }
    }
}

impl TightQp for nmpc::ClarabelQp {
    fn tight() -> Self::Settings {
        nmpc::ClarabelSettings {
            tol_gap: 1e-12,
            tol_feas: 1e-12,
            ..Default::default()
        }
    }
}

/// [`TightQp::tight`] for backend `Q`.
pub fn tight_qp_settings<Q: TightQp>() -> Q::Settings {
    Q::tight()
}
