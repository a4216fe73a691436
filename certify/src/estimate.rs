//! Estimated growth bounds for any model: γ̂_k = sup V_k/ℓ* from sampled initial states,
//! the α_N of (2.36) they imply, the shortest horizon with α_N > 0, and a closed-loop check.
//!
//! # What is estimated
//! Theorem 2.1 (thesis §2.2.2–2.2.3) needs a growth sequence with (2.35)
//!
//! ```text
//! V_k(x) ≤ γ_k ℓ*(x)   for all x ∈ X and k ≥ 1,   ℓ*(x) = min_{u∈U} ℓ(x, u),
//! ```
//!
//! where V_k is the optimal value of the OCP without terminal ingredients over k intervals
//! (`J_k = Σ_{j=0}^{k−1} ℓ(x_j, u_j)`, the convention of [`nmpc_runtime::ocp`]). The smallest such
//! γ_k is γ_k* = sup_{x∈X, ℓ*(x)>0} V_k(x)/ℓ*(x). [`estimate`] approximates it from below
//! by sampling:
//!
//! 1. **Samples.** x^(1..S) from a box X = [x_lo, x_hi] ([`StateBox`]), by the Halton
//!    low-discrepancy sequence (bases 2, 3, 5, …; the point with index 0, the lower corner,
//!    is skipped) or a full grid ([`Sampling`]).
//! 2. **ℓ\*(x)** is the optimal value of the same OCP with horizon 1 and *no* state bounds
//!    on x_1 (and no terminal constraints): min_u ℓ(x, u) over the control bounds and the
//!    path constraints g(x, u), i.e. exactly min_{u∈U} ℓ(x, u). It is solved by nmpc's SQP
//!    from u = 0 (projected onto the bounds); every control u_0 of a V_k solution also lies
//!    in U, so ℓ*(x) ≤ ℓ(x, u_0) and the smallest of these values is used.
//! 3. **V_k(x), k = 1…K**, by the SQP on one solver per horizon, from two starts: *warm*,
//!    the optimal trajectory of horizon k−1 extended by one stage (the last control
//!    repeated, the new state propagated through the model), and *cold*, every state x
//!    and every control 0. The smaller of the solved values is V_k(x). A start whose
//!    status is not [`SolveStatus::Solved`] is **never used**; when neither start solves,
//!    the failure is counted per horizon and status ([`HorizonStats`]) and the sample is
//!    left out for that k.
//! 4. **Local ascent.** From the `ascent_starts` worst samples of each k, projected
//!    gradient ascent on r_k(x) = V_k(x)/ℓ*(x) inside X. The gradients come from the
//!    solver: the multiplier of the initial-value constraint is λ_0 = −∇V(x̂)
//!    ([`nmpc_runtime::Multipliers`]), both for V_k and for ℓ* (the horizon-1 problem of step 2),
//!    so ∇r_k = (∇V_k − r_k ∇ℓ*)/ℓ*. A step is accepted only if r_k increases; the step
//!    length (a fraction of the box width per coordinate) doubles after a success and
//!    halves after a failure.
//! 5. **Sequence.** γ̂_k = max(1, max_{j≤k} sup_samples V_j/ℓ*): V_k ≥ V_{k−1} ≥ ℓ* for
//!    ℓ ≥ 0, so the true γ_k* is ≥ 1 and non-decreasing, as [`GrowthSequence`] requires;
//!    the running maximum only removes sampling noise.
//! 6. **Verdicts** in exact rational arithmetic ([`GrowthSequence`], each γ̂_k read as the
//!    exact value of its double): α_N of (2.36) for N = 2…K, the shortest N with α_N > 0
//!    (α_N = 0 is not stabilising), and the performance bound (2.38)
//!    V_∞^{μ_N}(x) ≤ V_∞(x)/α_N.
//!
//! # What it is not
//! An **estimate from samples, not a proof.** Sampling can miss the supremum (it
//! underestimates γ_k*), and every SQP solution is a local minimum, which overestimates
//! V_k and ℓ* (so a ratio can err either way). The convergence table
//! ([`GrowthEstimate::convergence`]) shows how the figures move with the number of samples.
//! Where a proof exists (the thesis' closed forms), it is the certificate; the estimate
//! shows how tight it is.

use crate::discrete::{AlphaEntry, GrowthSequence, HorizonSearch};
use crate::exact::{from_f64, one, to_f64};
use crate::figure::nullable;
use crate::monitor::{check_relaxed_lyapunov, MonitorSettings};
use crate::{BigRational, CertificateError, Figure, FigureValue};
use nmpc_runtime::closed_loop::{simulate_with_update, Plant, Simulation};
use nmpc_runtime::{Model, Ocp, QpSolver, SolveStatus, Sqp, SqpSettings, WarmStart};
use serde::{Deserialize, Serialize};

/// The OCPs of an estimate: one per horizon, and optionally stage parameters that depend
/// on the initial state.
///
/// Any closure `Fn(usize) -> Result<Ocp<M>, E>` (with a displayable `E`) is a family without
/// state-dependent parameters. Implement the trait when the parameters follow the sample,
/// as a reference path refitted around the initial path parameter does.
pub trait ProblemFamily<M: Model> {
    /// Why a problem could not be built (reported in [`CertificateError::Problem`]).
    type Error: std::fmt::Display;

    /// The OCP over `horizon` intervals (no terminal cost: the estimate is for MPC
    /// without terminal ingredients).
    fn ocp(&self, horizon: usize) -> Result<Ocp<M>, Self::Error>;

    /// Writes the parameters p_0..p_N of the OCP over `horizon` = N intervals for the
    /// initial state `x` into `params` (`(N+1)·NP` entries, stage by stage) and returns
    /// `true`; or returns `false` to keep the parameters of [`ProblemFamily::ocp`] (the
    /// default). Called before every solve.
    fn stage_params(
        &self,
        x: &[f64],
        horizon: usize,
        params: &mut [f64],
    ) -> Result<bool, Self::Error> {
        let _ = (x, horizon, params);
        Ok(false)
    }
}

impl<M: Model, E: std::fmt::Display, F: Fn(usize) -> Result<Ocp<M>, E>> ProblemFamily<M> for F {
    type Error = E;

    fn ocp(&self, horizon: usize) -> Result<Ocp<M>, E> {
        self(horizon)
    }
}

/// Sets the state-dependent parameters of `family` on `sqp` for a solve from `x`.
fn apply_params<M: Model, Q: QpSolver>(
    family: &impl ProblemFamily<M>,
    sqp: &mut Sqp<M, Q>,
    x: &[f64],
    buffer: &mut Vec<f64>,
) -> Result<(), CertificateError> {
    let n = sqp.ocp().horizon();
    buffer.resize((n + 1) * M::NP, 0.0);
    if family.stage_params(x, n, buffer).map_err(problem_error)? {
        for k in 0..=n {
            sqp.set_stage_params(k, &buffer[k * M::NP..(k + 1) * M::NP])
                .map_err(problem_error)?;
        }
    }
    Ok(())
}

/// The box X = [lower, upper] the initial states are sampled from.
#[derive(Clone, Debug, PartialEq)]
pub struct StateBox {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl StateBox {
    /// A box with finite bounds `lower ≤ upper` (equal bounds fix a coordinate).
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, CertificateError> {
        if lower.is_empty() || lower.len() != upper.len() {
            return Err(CertificateError::invalid(
                "state box",
                format!(
                    "needs as many (≥ 1) lower as upper bounds, got {} and {}",
                    lower.len(),
                    upper.len()
                ),
            ));
        }
        for (i, (lo, hi)) in lower.iter().zip(&upper).enumerate() {
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(CertificateError::invalid(
                    "state box",
                    format!("coordinate {i}: bounds must be finite, got [{lo}, {hi}]"),
                ));
            }
            if lo > hi {
                return Err(CertificateError::invalid(
                    "state box",
                    format!("coordinate {i}: lower bound {lo} exceeds upper bound {hi}"),
                ));
            }
        }
        Ok(StateBox { lower, upper })
    }

    /// Lower bounds.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Number of coordinates.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// The projection of `x` onto the box (coordinate-wise clamping).
    fn project(&self, x: &mut [f64]) {
        for ((x, lo), hi) in x.iter_mut().zip(&self.lower).zip(&self.upper) {
            *x = x.clamp(*lo, *hi);
        }
    }

    /// The sample points, flattened (`points × dim`).
    pub fn samples(&self, sampling: &Sampling) -> Result<Vec<f64>, CertificateError> {
        let n = self.dim();
        match *sampling {
            Sampling::Halton { samples } => {
                if samples == 0 {
                    return Err(CertificateError::invalid("samples", "must be ≥ 1"));
                }
                let bases = first_primes(n);
                let mut out = Vec::with_capacity(samples * n);
                for i in 1..=samples {
                    for (d, &b) in bases.iter().enumerate() {
                        let h = radical_inverse(i as u64, b);
                        out.push(self.lower[d] + h * (self.upper[d] - self.lower[d]));
                    }
                }
                Ok(out)
            }
            Sampling::Grid { per_dimension } => {
                if per_dimension < 2 {
                    return Err(CertificateError::invalid(
                        "per_dimension",
                        format!("a grid needs ≥ 2 points per coordinate, got {per_dimension}"),
                    ));
                }
                let total = (0..n).try_fold(1usize, |acc, _| acc.checked_mul(per_dimension));
                let total = match total {
                    Some(t) if t <= MAX_GRID_POINTS => t,
                    _ => {
                        return Err(CertificateError::invalid(
                            "per_dimension",
                            format!(
                                "{per_dimension}^{n} grid points exceed the limit of \
                                 {MAX_GRID_POINTS}; use the Halton sequence"
                            ),
                        ))
                    }
                };
                let mut out = Vec::with_capacity(total * n);
                let step = (per_dimension - 1) as f64;
                for mut i in 0..total {
                    for d in 0..n {
                        let j = (i % per_dimension) as f64;
                        i /= per_dimension;
                        out.push(self.lower[d] + j / step * (self.upper[d] - self.lower[d]));
                    }
                }
                Ok(out)
            }
        }
    }
}

/// The most points a grid may have.
pub const MAX_GRID_POINTS: usize = 10_000_000;

/// How initial states are drawn from the [`StateBox`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// The first `samples` points of the Halton sequence (bases the first primes), which
    /// fills the box evenly at every prefix length, so the convergence table can use
    /// prefixes.
    Halton {
        /// Number of points.
        samples: usize,
    },
    /// A full grid with `per_dimension` equally spaced points per coordinate, bounds
    /// included (`per_dimension^NX` points).
    Grid {
        /// Points per coordinate (≥ 2).
        per_dimension: usize,
    },
}

/// Settings of [`estimate`].
#[derive(Clone, Debug, PartialEq)]
pub struct EstimatorSettings {
    /// The largest horizon K of the V_k; also the largest N whose α_N is decided. The
    /// estimate says nothing about γ_k for k > K.
    pub max_horizon: usize,
    /// How initial states are sampled.
    pub sampling: Sampling,
    /// When V_k is also solved from the cold start (it is always solved from the warm
    /// one, and from the cold one when the warm one fails).
    pub cold_starts: ColdStarts,
    /// Number of worst samples per horizon from which local ascent starts (0: none).
    pub ascent_starts: usize,
    /// Evaluations of V_k/ℓ* per ascent start (each is one ℓ* and one or two V_k solves).
    pub ascent_evaluations: usize,
    /// Samples with ℓ*(x) at or below this are left out: (2.35) holds trivially where
    /// ℓ* = 0 (V_k = 0 there if the origin of the cost is an equilibrium), and the ratio is
    /// numerically meaningless near it.
    pub min_state_cost: f64,
    /// Solver settings for every solve (`warm_start` is overridden: the estimator sets
    /// its own initial guesses). Tolerances below the defaults matter when γ̂ is
    /// compared with a closed form to many digits.
    pub sqp: SqpSettings,
}

impl Default for EstimatorSettings {
    fn default() -> Self {
        EstimatorSettings {
            max_horizon: 10,
            sampling: Sampling::Halton { samples: 1000 },
            cold_starts: ColdStarts::Adaptive,
            ascent_starts: 3,
            ascent_evaluations: 20,
            min_state_cost: 1e-9,
            sqp: SqpSettings::default(),
        }
    }
}

impl EstimatorSettings {
    /// Checks K ≥ 1, a finite non-negative `min_state_cost` and valid solver settings.
    pub fn validate(&self) -> Result<(), CertificateError> {
        if self.max_horizon == 0 {
            return Err(CertificateError::invalid("max_horizon", "must be ≥ 1"));
        }
        CertificateError::check_nonnegative("min_state_cost", self.min_state_cost)?;
        self.sqp.validate().map_err(|e| CertificateError::Problem {
            reason: e.to_string(),
        })?;
        Ok(())
    }
}

/// When the estimator also solves V_k from the cold start (every state x̂, every control
/// 0) besides the warm one (the optimal trajectory of horizon k − 1, extended). A cold
/// start protects against a warm start that lands in a worse local minimum; it roughly
/// doubles the cost of a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColdStarts {
    /// On every sample.
    Always,
    /// On every sample until [`ADAPTIVE_QUIET`] consecutive cold starts of a horizon have
    /// not improved on the warm start by more than [`COLD_GAIN_TOLERANCE`] (relative),
    /// then on every [`ADAPTIVE_STRIDE`]-th sample of that horizon (and back to every
    /// sample after the next improvement). In the measurements of `benches/RESULTS.md` no
    /// cold start ever improved a value beyond 3e-8 relative (solver noise), so this halves
    /// the time.
    Adaptive,
    /// Only where the warm start fails.
    OnFailure,
}

/// Consecutive cold starts without gain after which [`ColdStarts::Adaptive`] thins them.
pub const ADAPTIVE_QUIET: usize = 100;
/// One sample in this many keeps its cold start under [`ColdStarts::Adaptive`] once thinned.
pub const ADAPTIVE_STRIDE: usize = 10;
/// A cold start "helps" when its value is below the warm one by more than this, relative
/// (above the SQP's default tolerances, below any difference that matters for γ̂).
pub const COLD_GAIN_TOLERANCE: f64 = 1e-6;

/// What happened to the solves of one horizon k.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HorizonStats {
    /// k.
    pub horizon: usize,
    /// Samples with a solved V_k (used in γ̂_k).
    pub solved: usize,
    /// Samples where no start solved, by the status of the last start.
    pub failed: Vec<(SolveStatus, usize)>,
    /// Individual starts that did not solve (including those another start made up for).
    pub failed_starts: usize,
    /// Samples where the cold start solved and the warm one failed, or gave a value
    /// larger by more than [`COLD_GAIN_TOLERANCE`] relative (a different local minimum,
    /// not solver noise).
    pub cold_better: usize,
    /// The largest relative gain (V_warm − V_cold)/V_cold of the cold start (0 when it
    /// never helped): how much a warm-only estimate would have overestimated V_k.
    pub largest_cold_gain: f64,
    /// sup over the samples of V_k/ℓ* (before ascent and running maximum; NaN if no
    /// sample solved).
    pub sampled_sup: f64,
    /// The sample index attaining `sampled_sup`.
    pub sampled_argmax: Option<usize>,
    /// The best ratio local ascent reached (NaN without ascent).
    pub ascent_sup: f64,
    /// The state where `ascent_sup` was reached.
    pub ascent_argmax: Option<Vec<f64>>,
    /// Ascent evaluations whose ℓ* or V_k solve failed (the step was rejected).
    pub ascent_failures: usize,
}

impl HorizonStats {
    /// Samples where no start solved.
    pub fn failed_samples(&self) -> usize {
        self.failed.iter().map(|(_, n)| n).sum()
    }

    fn count_failure(&mut self, status: SolveStatus) {
        match self.failed.iter_mut().find(|(s, _)| *s == status) {
            Some((_, n)) => *n += 1,
            None => self.failed.push((status, 1)),
        }
    }
}

/// One row of the convergence table: the estimate from the first `samples` samples
/// (without ascent). Serialised with its field names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceRow {
    /// Number of samples used.
    pub samples: usize,
    /// γ̂_1..γ̂_K from them.
    #[serde(with = "nullable::seq")]
    pub gamma: Vec<f64>,
    /// The shortest N ≤ K with α_N > 0, if any.
    pub shortest_horizon: Option<usize>,
    /// α at that N (display value).
    pub alpha: Option<f64>,
}

/// The result of [`estimate`]; see the [module documentation](self).
#[derive(Clone, Debug, PartialEq)]
pub struct GrowthEstimate {
    /// NX.
    pub nx: usize,
    /// K.
    pub max_horizon: usize,
    /// The sampled initial states, flattened (`samples × NX`).
    pub samples: Vec<f64>,
    /// ℓ*(x) per sample (NaN where its solve failed).
    pub state_cost: Vec<f64>,
    /// V_k(x) per sample and horizon, `values[s·K + k − 1]` (NaN where no start solved).
    pub values: Vec<f64>,
    /// Samples whose ℓ* solve failed (they are left out of every ratio).
    pub state_cost_failures: usize,
    /// Samples left out because ℓ* ≤ `min_state_cost`.
    pub zero_state_cost: usize,
    /// Pairs (sample, k) with V_k < V_{k−1} − tolerance: a local minimum of the SQP above
    /// the global one (for ℓ ≥ 0, V_k ≥ V_{k−1} always holds for the global minima).
    pub non_monotone: usize,
    /// Per-horizon statistics, k = 1..K.
    pub horizons: Vec<HorizonStats>,
    /// γ̂_1..γ̂_K (after ascent, running maximum, at least 1).
    pub gamma: Vec<f64>,
    /// The same, exactly, as used for the verdicts.
    pub sequence: GrowthSequence,
    /// α_N of (2.36) for N = 2..=K (exact sign, display value).
    pub alpha: Vec<AlphaEntry>,
    /// The shortest N ≤ K with α_N > 0 (`None` if K < 2).
    pub shortest_horizon: Option<HorizonSearch>,
    /// How the figures move with the number of samples.
    pub convergence: Vec<ConvergenceRow>,
}

impl GrowthEstimate {
    /// Number of samples.
    pub fn sample_count(&self) -> usize {
        self.state_cost.len()
    }

    /// The sample `s`.
    pub fn sample(&self, s: usize) -> &[f64] {
        &self.samples[s * self.nx..(s + 1) * self.nx]
    }

    /// V_k(x^(s))/ℓ*(x^(s)) (`None` where a solve failed or ℓ* was too small).
    pub fn ratio(&self, s: usize, k: usize) -> Option<f64> {
        let l = self.state_cost[s];
        let v = self.values[s * self.max_horizon + k - 1];
        (l.is_finite() && v.is_finite() && l > 0.0).then(|| v / l)
    }

    /// The exact α_N from γ̂ (`Err` for N > K: γ̂ beyond K is unknown).
    pub fn alpha_exact(&self, n: usize) -> Result<BigRational, CertificateError> {
        self.sequence.alpha(n)
    }

    /// The shortest estimated stabilising horizon, if one was found up to K.
    pub fn horizon(&self) -> Option<usize> {
        self.shortest_horizon
            .as_ref()
            .and_then(HorizonSearch::horizon)
    }

    /// The bound factor 1/α_N of (2.38) at the shortest stabilising horizon:
    /// V_∞^{μ_N}(x) ≤ V_∞(x)/α_N.
    pub fn performance_bound(&self) -> Option<BigRational> {
        match &self.shortest_horizon {
            Some(HorizonSearch::Found { alpha, .. }) => Some(one() / alpha),
            _ => None,
        }
    }

    /// Every sample failure summed over the horizons.
    pub fn failed_solves(&self) -> usize {
        self.state_cost_failures
            + self
                .horizons
                .iter()
                .map(HorizonStats::failed_samples)
                .sum::<usize>()
    }

    /// What the estimate reports, without the samples and values: the form written as
    /// JSON (see [`EstimateSummary`]).
    pub fn summary(&self) -> EstimateSummary {
        EstimateSummary {
            samples: self.sample_count(),
            max_horizon: self.max_horizon,
            state_cost_failures: self.state_cost_failures,
            zero_state_cost: self.zero_state_cost,
            non_monotone: self.non_monotone,
            gamma: self.gamma.clone(),
            horizons: self.horizons.iter().map(HorizonSummary::from).collect(),
            alpha: self.alpha.clone(),
            shortest_horizon: self.horizon(),
            alpha_shortest: match &self.shortest_horizon {
                Some(HorizonSearch::Found { alpha, .. }) => Some(alpha.clone()),
                _ => None,
            },
            performance_bound: self.performance_bound().map(|b| to_f64(&b)),
            convergence: self.convergence.clone(),
            figures: self.figures(),
        }
    }

    /// The estimate as printable figures (γ̂_k, failures, α_N, N̂, (2.38)).
    pub fn figures(&self) -> Vec<Figure> {
        let mut f = vec![
            Figure::new(
                "samples",
                "sampled initial states (an estimate from samples, not a proof)",
                "(2.35)",
                FigureValue::Integer(self.sample_count() as u64),
            ),
            Figure::new(
                "failed_solves",
                "samples × horizons without a solved ℓ* or V_k (left out, never used)",
                "",
                FigureValue::Integer(self.failed_solves() as u64),
            ),
            Figure::new(
                "zero_state_cost",
                "samples left out with ℓ* ≈ 0",
                "(2.35)",
                FigureValue::Integer(self.zero_state_cost as u64),
            ),
        ];
        for (k, g) in self.gamma.iter().enumerate() {
            f.push(Figure::new(
                format!("gamma_{}", k + 1),
                "estimated growth bound γ̂_k = sup V_k/ℓ*",
                "(2.35)",
                FigureValue::Real(*g),
            ));
        }
        f.push(Figure::new(
            "shortest_horizon",
            "shortest N ≤ K with estimated α_N > 0",
            "(2.36)",
            match self.horizon() {
                Some(n) => FigureValue::Integer(n as u64),
                None => FigureValue::Text(format!("none up to K = {}", self.max_horizon)),
            },
        ));
        if let Some(HorizonSearch::Found { alpha, .. }) = &self.shortest_horizon {
            f.push(Figure::new(
                "alpha_shortest",
                "estimated α_N at the shortest stabilising N",
                "(2.36)",
                FigureValue::Exact(alpha.clone()),
            ));
        }
        if let Some(b) = self.performance_bound() {
            f.push(Figure::new(
                "performance_bound",
                "V_∞^{μ_N} ≤ V_∞/α_N: the factor 1/α_N",
                "(2.38)",
                FigureValue::Real(to_f64(&b)),
            ));
        }
        f
    }
}

/// What [`GrowthEstimate`] reports, in the form written as JSON (the field names are the
/// JSON keys, in this order; non-finite numbers are `null` and read back as NaN):
/// `{"samples", "max_horizon", "state_cost_failures", "zero_state_cost", "non_monotone",
/// "gamma", "horizons": [{"k", "solved", "failed": {status: count}, "failed_starts",
/// "cold_better", "largest_cold_gain", "sampled_sup", "ascent_sup"}], "alpha": [{"N",
/// "sign", "approx"}], "shortest_horizon", "alpha_shortest": {"exact", "approx"},
/// "performance_bound", "convergence": [{"samples", "gamma", "shortest_horizon",
/// "alpha"}], "figures"}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimateSummary {
    /// Number of samples.
    pub samples: usize,
    /// K.
    pub max_horizon: usize,
    /// Samples whose ℓ* solve failed.
    pub state_cost_failures: usize,
    /// Samples left out with ℓ* ≈ 0.
    pub zero_state_cost: usize,
    /// Pairs (sample, k) with V_k < V_{k−1} (local minima above the global one).
    pub non_monotone: usize,
    /// γ̂_1..γ̂_K.
    #[serde(with = "nullable::seq")]
    pub gamma: Vec<f64>,
    /// Per-horizon statistics, k = 1..K.
    pub horizons: Vec<HorizonSummary>,
    /// α_N of (2.36) for N = 2..=K.
    pub alpha: Vec<AlphaEntry>,
    /// The shortest N ≤ K with α_N > 0.
    pub shortest_horizon: Option<usize>,
    /// α_N at that N, exactly (written as `{"exact": "p/q", "approx": ..}`).
    #[serde(with = "exact_option")]
    pub alpha_shortest: Option<BigRational>,
    /// 1/α_N of (2.38) at that N.
    pub performance_bound: Option<f64>,
    /// The convergence table.
    pub convergence: Vec<ConvergenceRow>,
    /// [`GrowthEstimate::figures`].
    pub figures: Vec<Figure>,
}

impl EstimateSummary {
    /// The summary as JSON (serde_json).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("an estimate summary is always serialisable")
    }
}

/// [`HorizonStats`] as reported: the failures by status name, without the arguments of
/// the suprema.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HorizonSummary {
    /// k.
    pub k: usize,
    /// Samples with a solved V_k.
    pub solved: usize,
    /// Samples where no start solved, by the status of the last start (its display name).
    #[serde(with = "counts")]
    pub failed: Vec<(String, usize)>,
    /// Individual starts that did not solve.
    pub failed_starts: usize,
    /// Samples where the cold start was better.
    pub cold_better: usize,
    /// The largest relative gain of a cold start.
    #[serde(with = "nullable")]
    pub largest_cold_gain: f64,
    /// sup over the samples of V_k/ℓ* (NaN if none solved).
    #[serde(with = "nullable")]
    pub sampled_sup: f64,
    /// The best ratio local ascent reached (NaN without ascent).
    #[serde(with = "nullable")]
    pub ascent_sup: f64,
}

impl HorizonSummary {
    /// Samples where no start solved.
    pub fn failed_samples(&self) -> usize {
        self.failed.iter().map(|(_, n)| n).sum()
    }
}

impl From<&HorizonStats> for HorizonSummary {
    fn from(h: &HorizonStats) -> Self {
        HorizonSummary {
            k: h.horizon,
            solved: h.solved,
            failed: h.failed.iter().map(|(s, n)| (s.to_string(), *n)).collect(),
            failed_starts: h.failed_starts,
            cold_better: h.cold_better,
            largest_cold_gain: h.largest_cold_gain,
            sampled_sup: h.sampled_sup,
            ascent_sup: h.ascent_sup,
        }
    }
}

/// An estimate with the closed-loop check at its shortest horizon (`None` if there was
/// none or the check could not run), as `{"estimate": .., "closed_loops": ..}`: what the
/// program `nmpc certify model` generates prints for the command to read back.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimateReport {
    /// The estimate.
    pub estimate: EstimateSummary,
    /// The closed loops.
    pub closed_loops: Option<ClosedLoopCheck>,
}

impl EstimateReport {
    /// The report as JSON (serde_json).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("an estimate report is always serialisable")
    }
}

/// `(name, count)` pairs as a JSON object `{name: count}` in their order.
mod counts {
    use serde::de::{MapAccess, Visitor};
    use serde::{Deserializer, Serializer};
    use std::fmt;

    pub(super) fn serialize<S: Serializer>(
        v: &[(String, usize)],
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        serializer.collect_map(v.iter().map(|(k, n)| (k, n)))
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Vec<(String, usize)>, D::Error> {
        struct Counts;
        impl<'de> Visitor<'de> for Counts {
            type Value = Vec<(String, usize)>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object of counts")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(entry) = map.next_entry()? {
                    out.push(entry);
                }
                Ok(out)
            }
        }
        deserializer.deserialize_map(Counts)
    }
}

/// `Option<BigRational>` in the form of [`FigureValue::Exact`], `null` for `None`.
mod exact_option {
    use crate::{BigRational, FigureValue};
    use serde::de::Error;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub(super) fn serialize<S: Serializer>(
        q: &Option<BigRational>,
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        q.clone().map(FigureValue::Exact).serialize(serializer)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Option<BigRational>, D::Error> {
        match Option::<FigureValue>::deserialize(deserializer)? {
            None => Ok(None),
            Some(FigureValue::Exact(q)) => Ok(Some(q)),
            Some(other) => Err(D::Error::custom(format!(
                "expected an exact value {{\"exact\", \"approx\"}}, got {other:?}"
            ))),
        }
    }
}

/// A solved value with its gradient and trajectory.
struct Solved {
    value: f64,
    /// ∇ of the value with respect to x̂: −λ_0.
    gradient: Vec<f64>,
    /// x_0..x_k, flattened.
    x: Vec<f64>,
    /// u_0..u_{k−1}, flattened.
    u: Vec<f64>,
}

/// The solvers of one estimate: ℓ* (horizon 1, no state bounds) and V_1..V_K.
struct Solvers<'f, M: Model, Q: QpSolver, P: ProblemFamily<M>> {
    family: &'f P,
    params: Vec<f64>,
    state_cost: Sqp<M, Q>,
    horizons: Vec<Sqp<M, Q>>,
    cold_starts: ColdStarts,
    /// Per horizon: calls of `value`, and consecutive cold starts that did not help.
    calls: Vec<usize>,
    quiet: Vec<usize>,
    nx: usize,
    nu: usize,
}

fn problem_error(e: impl std::fmt::Display) -> CertificateError {
    CertificateError::Problem {
        reason: e.to_string(),
    }
}

impl<'f, M: Model, Q: QpSolver, P: ProblemFamily<M>> Solvers<'f, M, Q, P> {
    fn new(
        problem: &'f P,
        settings: &EstimatorSettings,
        qp_settings: &Q::Settings,
    ) -> Result<Self, CertificateError> {
        let sqp = SqpSettings {
            warm_start: WarmStart::Cold,
            ..settings.sqp.clone()
        };
        let (nx, nu) = (M::NX, M::NU);
        let build = |ocp: Ocp<M>| {
            Sqp::<M, Q>::with_qp_settings(ocp, sqp.clone(), qp_settings.clone())
                .map_err(problem_error)
        };
        let free = (vec![f64::NEG_INFINITY; nx], vec![f64::INFINITY; nx]);
        let mut l_ocp = problem
            .ocp(1)
            .map_err(problem_error)?
            .state_bounds_at(1, &free.0, &free.1)
            .map_err(problem_error)?;
        if M::NGT > 0 {
            let (lo, hi) = (vec![f64::NEG_INFINITY; M::NGT], vec![f64::INFINITY; M::NGT]);
            l_ocp = l_ocp.terminal_bounds(&lo, &hi).map_err(problem_error)?;
        }
        let state_cost = build(l_ocp)?;
        let mut horizons = Vec::with_capacity(settings.max_horizon);
        for k in 1..=settings.max_horizon {
            let ocp = problem.ocp(k).map_err(problem_error)?;
            if ocp.horizon() != k {
                return Err(CertificateError::Problem {
                    reason: format!(
                        "asked for horizon {k}, the problem builder returned horizon {}",
                        ocp.horizon()
                    ),
                });
            }
            horizons.push(build(ocp)?);
        }
        Ok(Solvers {
            family: problem,
            params: Vec::new(),
            state_cost,
            horizons,
            cold_starts: settings.cold_starts,
            calls: vec![0; settings.max_horizon],
            quiet: vec![0; settings.max_horizon],
            nx,
            nu,
        })
    }

    /// Solves V_k (or ℓ* for `k = 0`) from `x` with the given guess, returning the solved
    /// value or the status.
    fn solve_from(
        &mut self,
        k: usize,
        x: &[f64],
        guess_x: &[f64],
        guess_u: &[f64],
    ) -> Result<Result<Solved, SolveStatus>, CertificateError> {
        let sqp = if k == 0 {
            &mut self.state_cost
        } else {
            &mut self.horizons[k - 1]
        };
        apply_params(self.family, sqp, x, &mut self.params)?;
        sqp.set_initial_guess(guess_x, guess_u)
            .map_err(problem_error)?;
        let s = sqp.solve(x).map_err(problem_error)?;
        if !s.status.is_solved() || !s.objective.is_finite() {
            return Ok(Err(s.status));
        }
        Ok(Ok(Solved {
            value: s.objective,
            gradient: s.multipliers.initial().iter().map(|l| -l).collect(),
            x: s.states().flatten().copied().collect(),
            u: s.controls().flatten().copied().collect(),
        }))
    }

    fn cold_guess(&self, x: &[f64], k: usize) -> (Vec<f64>, Vec<f64>) {
        (x.repeat(k + 1), vec![0.0; k * self.nu])
    }

    /// ℓ*(x) from u = 0.
    fn state_cost(&mut self, x: &[f64]) -> Result<Result<Solved, SolveStatus>, CertificateError> {
        let (gx, gu) = self.cold_guess(x, 1);
        self.solve_from(0, x, &gx, &gu)
    }

    /// The warm guess for horizon k from a solution of horizon k − 1 (x_0..x_{k−1},
    /// u_0..u_{k−2}): the last control repeated (u = `fallback_u` if k = 1) and
    /// x_k = f(x_{k−1}, u_{k−1}).
    fn extend(
        &mut self,
        k: usize,
        prev_x: &[f64],
        prev_u: &[f64],
        fallback_u: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), CertificateError> {
        let (nx, nu) = (self.nx, self.nu);
        // The propagation below uses the parameters of this sample.
        apply_params(
            self.family,
            &mut self.horizons[k - 1],
            &prev_x[..nx],
            &mut self.params,
        )?;
        let last_u = if prev_u.is_empty() {
            fallback_u
        } else {
            &prev_u[prev_u.len() - nu..]
        };
        let mut u = prev_u.to_vec();
        u.extend_from_slice(last_u);
        let ocp = self.horizons[k - 1].ocp();
        let mut next = vec![0.0; nx];
        let x_last = &prev_x[prev_x.len() - nx..];
        ocp.model().dynamics(
            x_last,
            last_u,
            ocp.stage_params_of(k - 1),
            ocp.interval(),
            &mut next,
        );
        let mut xs = prev_x.to_vec();
        if next.iter().all(|v| v.is_finite()) {
            xs.extend_from_slice(&next);
        } else {
            xs.extend_from_slice(x_last);
        }
        Ok((xs, u))
    }

    /// V_k(x) from the warm guess (if any) and the cold one; the smaller solved value.
    /// Returns the result, the failed starts and the relative gain of the cold start
    /// over the warm one (+∞ if only the cold one solved, 0 if it did not help).
    fn value(
        &mut self,
        k: usize,
        x: &[f64],
        warm: Option<(Vec<f64>, Vec<f64>)>,
    ) -> Result<(Result<Solved, SolveStatus>, usize, f64), CertificateError> {
        let mut failed = 0;
        let mut best: Result<Solved, SolveStatus> = Err(SolveStatus::MaxIterations);
        let had_warm = warm.is_some();
        if let Some((gx, gu)) = warm {
            best = self.solve_from(k, x, &gx, &gu)?;
            failed += best.is_err() as usize;
        }
        let mut cold_gain = 0.0;
        let call = self.calls[k - 1];
        self.calls[k - 1] += 1;
        let routine = match self.cold_starts {
            ColdStarts::Always => true,
            ColdStarts::OnFailure => false,
            ColdStarts::Adaptive => {
                self.quiet[k - 1] < ADAPTIVE_QUIET || call % ADAPTIVE_STRIDE == 0
            }
        };
        let mut ran_cold = false;
        if !had_warm || routine || best.is_err() {
            ran_cold = true;
            let (gx, gu) = self.cold_guess(x, k);
            let cold = self.solve_from(k, x, &gx, &gu)?;
            match (&best, cold) {
                (_, Err(status)) => {
                    failed += 1;
                    if best.is_err() {
                        best = Err(status);
                    }
                }
                (Ok(b), Ok(c)) => {
                    if c.value < b.value {
                        cold_gain = (b.value - c.value) / c.value.abs().max(f64::MIN_POSITIVE);
                        best = Ok(c);
                    }
                }
                (Err(_), Ok(c)) => {
                    if had_warm {
                        cold_gain = f64::INFINITY;
                    }
                    best = Ok(c);
                }
            }
        }
        if ran_cold && had_warm {
            if cold_gain > COLD_GAIN_TOLERANCE {
                self.quiet[k - 1] = 0;
            } else {
                self.quiet[k - 1] += 1;
            }
        }
        Ok((best, failed, cold_gain))
    }

    /// r_k(x) = V_k(x)/ℓ*(x) with its gradient, for local ascent; `None` if a solve failed
    /// or ℓ* is too small.
    fn ratio(
        &mut self,
        k: usize,
        x: &[f64],
        min_state_cost: f64,
        warm: Option<(Vec<f64>, Vec<f64>)>,
    ) -> Result<Option<(f64, Vec<f64>, Solved)>, CertificateError> {
        let Ok(l) = self.state_cost(x)? else {
            return Ok(None);
        };
        let (v, _, _) = self.value(k, x, warm)?;
        let Ok(v) = v else {
            return Ok(None);
        };
        let l_value = l.value.min(first_stage_cost(
            &self.horizons[k - 1],
            &v,
            self.nx,
            self.nu,
        ));
        if l_value <= min_state_cost {
            return Ok(None);
        }
        let r = v.value / l_value;
        let grad = v
            .gradient
            .iter()
            .zip(&l.gradient)
            .map(|(gv, gl)| (gv - r * gl) / l_value)
            .collect();
        Ok(Some((r, grad, v)))
    }
}

/// ℓ(x_0, u_0) of a solution: an upper bound on ℓ*(x_0), since u_0 ∈ U.
fn first_stage_cost<M: Model, Q: QpSolver>(
    sqp: &Sqp<M, Q>,
    s: &Solved,
    nx: usize,
    nu: usize,
) -> f64 {
    let ocp = sqp.ocp();
    let c = ocp.model().stage_cost(
        &s.x[..nx],
        &s.u[..nu],
        ocp.stage_params_of(0),
        ocp.interval(),
    );
    if c.is_finite() {
        c
    } else {
        f64::INFINITY
    }
}

/// Estimates the growth bounds γ̂_1..γ̂_K of the OCP family `problem(k)` (the OCP over k
/// intervals; no terminal cost) on `set`, and the α_N and shortest horizon they imply;
/// see the [module documentation](self) for the method.
///
/// `Err` for bad input (settings, a box of the wrong dimension, a model with a terminal
/// cost, an OCP the builder cannot make); failed solves are counted in the result.
pub fn estimate<M: Model, Q: QpSolver>(
    problem: impl ProblemFamily<M>,
    set: &StateBox,
    settings: &EstimatorSettings,
    qp_settings: Q::Settings,
) -> Result<GrowthEstimate, CertificateError> {
    settings.validate()?;
    if M::HAS_TERMINAL_COST {
        return Err(CertificateError::invalid(
            "model",
            format!(
                "{} has a terminal cost; the growth bounds of (2.35) are for MPC without \
                 terminal ingredients (estimate `WithoutTerminalCost(model)` for the MPC \
                 without it)",
                M::NAME
            ),
        ));
    }
    if set.dim() != M::NX {
        return Err(CertificateError::invalid(
            "state box",
            format!("has {} coordinates, the model {} states", set.dim(), M::NX),
        ));
    }
    let (nx, nu, kmax) = (M::NX, M::NU, settings.max_horizon);
    let mut solvers = Solvers::<M, Q, _>::new(&problem, settings, &qp_settings)?;
    let samples = set.samples(&settings.sampling)?;
    let count = samples.len() / nx;

    let mut state_cost = vec![f64::NAN; count];
    let mut values = vec![f64::NAN; count * kmax];
    let mut horizons: Vec<HorizonStats> = (1..=kmax)
        .map(|k| HorizonStats {
            horizon: k,
            sampled_sup: f64::NAN,
            ascent_sup: f64::NAN,
            ..HorizonStats::default()
        })
        .collect();
    let mut state_cost_failures = 0;
    let mut zero_state_cost = 0;
    let mut non_monotone = 0;

    for s in 0..count {
        let x = &samples[s * nx..(s + 1) * nx];
        let l = solvers.state_cost(x)?;
        // A failed ℓ* solve leaves the sample out of every ratio, even though the V_k
        // solves below would give upper bounds ℓ(x, u_0) on ℓ*: the estimate uses solved
        // minimisations only.
        let (mut l_value, l_u, l_solved) = match l {
            Ok(l) => (l.value, l.u, true),
            Err(_) => {
                state_cost_failures += 1;
                (f64::INFINITY, vec![0.0; nu], false)
            }
        };
        let mut prev: Option<(Vec<f64>, Vec<f64>)> = None;
        let mut prev_value = f64::NEG_INFINITY;
        for k in 1..=kmax {
            let warm = match &prev {
                Some((px, pu)) => Some(solvers.extend(k, px, pu, &l_u)?),
                None if k == 1 => Some(solvers.extend(1, x, &[], &l_u)?),
                None => None,
            };
            let (v, failed, cold_gain) = solvers.value(k, x, warm)?;
            let stats = &mut horizons[k - 1];
            stats.failed_starts += failed;
            stats.cold_better += (cold_gain > COLD_GAIN_TOLERANCE) as usize;
            if cold_gain.is_finite() {
                stats.largest_cold_gain = stats.largest_cold_gain.max(cold_gain);
            }
            match v {
                Ok(v) => {
                    stats.solved += 1;
                    values[s * kmax + k - 1] = v.value;
                    if v.value < prev_value - 1e-8 * (1.0 + prev_value.abs()) {
                        non_monotone += 1;
                    }
                    prev_value = v.value;
                    l_value = l_value.min(first_stage_cost(&solvers.horizons[k - 1], &v, nx, nu));
                    prev = Some((v.x, v.u));
                }
                Err(status) => {
                    stats.count_failure(status);
                    prev = None;
                }
            }
        }
        if l_solved && l_value.is_finite() {
            state_cost[s] = l_value;
            if l_value <= settings.min_state_cost {
                zero_state_cost += 1;
            }
        }
    }

    let usable = |s: usize| state_cost[s].is_finite() && state_cost[s] > settings.min_state_cost;
    let ratio = |s: usize, k: usize| -> Option<f64> {
        let v = values[s * kmax + k - 1];
        (usable(s) && v.is_finite()).then(|| v / state_cost[s])
    };

    // Sampled suprema and the convergence table over sample prefixes.
    for (k, stats) in horizons.iter_mut().enumerate() {
        for s in 0..count {
            if let Some(r) = ratio(s, k + 1) {
                if stats.sampled_sup.is_nan() || r > stats.sampled_sup {
                    stats.sampled_sup = r;
                    stats.sampled_argmax = Some(s);
                }
            }
        }
    }
    let mut convergence = Vec::new();
    for n in prefix_sizes(count) {
        let sups: Vec<f64> = (1..=kmax)
            .map(|k| {
                (0..n)
                    .filter_map(|s| ratio(s, k))
                    .fold(
                        f64::NAN,
                        |a: f64, r| if a.is_nan() || r > a { r } else { a },
                    )
            })
            .collect();
        let gamma = monotone(&sups);
        let (shortest_horizon, alpha) = match verdict(&gamma)? {
            (_, Some(HorizonSearch::Found { horizon, alpha, .. })) => {
                (Some(horizon), Some(to_f64(&alpha)))
            }
            _ => (None, None),
        };
        convergence.push(ConvergenceRow {
            samples: n,
            gamma,
            shortest_horizon,
            alpha,
        });
    }

    // Local ascent from the worst samples of each horizon.
    if settings.ascent_starts > 0 && settings.ascent_evaluations > 0 {
        for k in 1..=kmax {
            let mut order: Vec<(usize, f64)> = (0..count)
                .filter_map(|s| ratio(s, k).map(|r| (s, r)))
                .collect();
            order.sort_by(|a, b| b.1.total_cmp(&a.1));
            for &(s, _) in order.iter().take(settings.ascent_starts) {
                let start = samples[s * nx..(s + 1) * nx].to_vec();
                let (best, x_best, failures) = ascend(&mut solvers, k, start, set, settings)?;
                let stats = &mut horizons[k - 1];
                stats.ascent_failures += failures;
                if let Some(r) = best {
                    if stats.ascent_sup.is_nan() || r > stats.ascent_sup {
                        stats.ascent_sup = r;
                        stats.ascent_argmax = Some(x_best);
                    }
                }
            }
        }
    }

    let sups: Vec<f64> = horizons
        .iter()
        .map(|h| match (h.sampled_sup.is_nan(), h.ascent_sup.is_nan()) {
            (false, false) => h.sampled_sup.max(h.ascent_sup),
            (false, true) => h.sampled_sup,
            (true, false) => h.ascent_sup,
            (true, true) => f64::NAN,
        })
        .collect();
    if let Some(k) = sups.iter().position(|v| v.is_nan()) {
        return Err(CertificateError::Problem {
            reason: format!(
                "no sample has a solved V_{} with ℓ* > {}: nothing to estimate from \
                 ({} ℓ* failures, {} samples with ℓ* ≈ 0, {} V_{} failures)",
                k + 1,
                settings.min_state_cost,
                state_cost_failures,
                zero_state_cost,
                horizons[k].failed_samples(),
                k + 1
            ),
        });
    }
    let gamma = monotone(&sups);
    let (sequence, shortest_horizon) = verdict(&gamma)?;
    let alpha = sequence.alpha_table(kmax)?;
    Ok(GrowthEstimate {
        nx,
        max_horizon: kmax,
        samples,
        state_cost,
        values,
        state_cost_failures,
        zero_state_cost,
        non_monotone,
        horizons,
        gamma,
        sequence,
        alpha,
        shortest_horizon,
        convergence,
    })
}

/// Projected gradient ascent on r_k from `x`: returns the best ratio reached (if any
/// evaluation succeeded), where, and the number of failed evaluations.
fn ascend<M: Model, Q: QpSolver, P: ProblemFamily<M>>(
    solvers: &mut Solvers<'_, M, Q, P>,
    k: usize,
    mut x: Vec<f64>,
    set: &StateBox,
    settings: &EstimatorSettings,
) -> Result<(Option<f64>, Vec<f64>, usize), CertificateError> {
    let mut failures = 0;
    let Some((mut r, mut grad, mut sol)) = solvers.ratio(k, &x, settings.min_state_cost, None)?
    else {
        return Ok((None, x, 1));
    };
    let width: Vec<f64> = set
        .lower
        .iter()
        .zip(&set.upper)
        .map(|(lo, hi)| hi - lo)
        .collect();
    let mut step = 0.25;
    for _ in 1..settings.ascent_evaluations {
        // The projected gradient: no movement out of the box, none along fixed coordinates.
        let mut d: Vec<f64> = grad.clone();
        for i in 0..x.len() {
            let at_lo = x[i] <= set.lower[i] && d[i] < 0.0;
            let at_hi = x[i] >= set.upper[i] && d[i] > 0.0;
            if at_lo || at_hi || width[i] == 0.0 || !d[i].is_finite() {
                d[i] = 0.0;
            }
        }
        // Scale so that the largest coordinate moves by `step` of its box width.
        let scale = d
            .iter()
            .zip(&width)
            .filter(|(_, w)| **w > 0.0)
            .map(|(di, w)| di.abs() / w)
            .fold(0.0, f64::max);
        if scale == 0.0 || step < 1e-6 {
            break;
        }
        let mut trial: Vec<f64> = x
            .iter()
            .zip(&d)
            .map(|(xi, di)| xi + step * di / scale)
            .collect();
        set.project(&mut trial);
        let warm = Some((sol.x.clone(), sol.u.clone()));
        match solvers.ratio(k, &trial, settings.min_state_cost, warm)? {
            Some((rt, gt, st)) if rt > r => {
                (r, grad, sol, x) = (rt, gt, st, trial);
                step = (2.0 * step).min(0.5);
            }
            Some(_) => step *= 0.5,
            None => {
                failures += 1;
                step *= 0.5;
            }
        }
    }
    Ok((Some(r), x, failures))
}

/// γ̂_k = max(1, max_{j≤k} sup_j).
fn monotone(sups: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(sups.len());
    let mut running = 1.0_f64;
    for &s in sups {
        if s.is_finite() {
            running = running.max(s);
        }
        out.push(running);
    }
    out
}

/// The exact sequence from γ̂ and the shortest horizon with α_N > 0 (none for K < 2).
fn verdict(gamma: &[f64]) -> Result<(GrowthSequence, Option<HorizonSearch>), CertificateError> {
    let exact = gamma
        .iter()
        .map(|&g| from_f64(g))
        .collect::<Result<Vec<_>, _>>()?;
    let sequence = GrowthSequence::from_values(exact, false)?;
    let search = if gamma.len() >= 2 {
        Some(sequence.minimal_horizon(1, gamma.len())?)
    } else {
        None
    };
    Ok((sequence, search))
}

/// Prefix lengths of the convergence table: 10, 20, 50, 100, 200, 500, … below `count`,
/// and `count` itself.
fn prefix_sizes(count: usize) -> Vec<usize> {
    let mut out = Vec::new();
    let mut decade = 10;
    'outer: loop {
        for m in [1, 2, 5] {
            let n = m * decade;
            if n >= count {
                break 'outer;
            }
            out.push(n);
        }
        decade *= 10;
    }
    out.push(count);
    out
}

/// The first `n` primes (the Halton bases).
fn first_primes(n: usize) -> Vec<u64> {
    let mut primes = Vec::with_capacity(n);
    let mut c = 2u64;
    while primes.len() < n {
        if primes
            .iter()
            .take_while(|p| *p * *p <= c)
            .all(|p| c % p != 0)
        {
            primes.push(c);
        }
        c += 1;
    }
    primes
}

/// The radical inverse of `i` in base `b`: the digits of i mirrored at the radix point,
/// Σ d_j b^{−j−1} for i = Σ d_j b^j.
fn radical_inverse(mut i: u64, b: u64) -> f64 {
    let inv = 1.0 / b as f64;
    let (mut f, mut r) = (inv, 0.0);
    while i > 0 {
        r += (i % b) as f64 * f;
        i /= b;
        f *= inv;
    }
    r
}

/// [`estimate`] for the OCPs of a controller configuration: `config` with horizon k for
/// V_k (its bounds, parameters and interval), over `model`.
pub fn estimate_config<M: Model + Clone, Q: QpSolver>(
    model: M,
    config: &nmpc_runtime::ControllerConfig,
    set: &StateBox,
    settings: &EstimatorSettings,
    qp_settings: Q::Settings,
) -> Result<GrowthEstimate, CertificateError> {
    let problem = |k: usize| {
        nmpc_runtime::ControllerConfig {
            horizon: k,
            ..config.clone()
        }
        .ocp(model.clone())
    };
    estimate::<M, Q>(problem, set, settings, qp_settings)
}

impl StateBox {
    /// The box of a controller configuration's state bounds (`Err` naming the first
    /// unbounded coordinate: sampling needs a bounded set).
    pub fn from_config<M: Model>(
        config: &nmpc_runtime::ControllerConfig,
    ) -> Result<Self, CertificateError> {
        let [(lower, upper), ..] = config.bounds.resolve::<M>();
        StateBox::new(lower, upper)
    }
}

/// The result of [`check_closed_loops`]: V_N along closed loops from given initial states
/// against the relaxed Lyapunov inequality (2.37) with an estimated α_N.
///
/// Serialised with its field names; non-finite numbers (a `min_empirical_alpha` of +∞
/// when no step had ℓ > 0) are `null` and read back as NaN.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopCheck {
    /// N.
    pub horizon: usize,
    /// The α the loops were checked against.
    #[serde(with = "nullable")]
    pub alpha: f64,
    /// Number of loops.
    pub loops: usize,
    /// Loops along which V_N decreased at every step (to the monitor's tolerance).
    pub decreasing: usize,
    /// Loops that satisfied (2.37) with `alpha` at every step.
    pub satisfied: usize,
    /// Total steps checked.
    pub steps: usize,
    /// Steps that violated (2.37) with `alpha`.
    pub violations: usize,
    /// Solves that did not reach [`SolveStatus::Solved`] (their loop stops there).
    pub failed_solves: usize,
    /// The smallest empirical α̂ = (V(x_n) − V(x_{n+1}))/ℓ(x_n, μ_N(x_n)) seen.
    #[serde(with = "nullable")]
    pub min_empirical_alpha: f64,
    /// V_N along each loop (until it stopped).
    #[serde(with = "nullable::seqs")]
    pub value_functions: Vec<Vec<f64>>,
}

/// Runs the closed loop with horizon N (`problem(N)`, the model as plant) from each of
/// `initial_states` (flattened, `NX` each) for up to `steps` steps, stopping a loop early
/// once ℓ*-scale values are negligible (V_N ≤ `stop_value`), and checks the relaxed
/// Lyapunov inequality (2.37) with `alpha` along each (tolerances of `monitor`).
#[allow(clippy::too_many_arguments)]
pub fn check_closed_loops<M: Model, Q: QpSolver>(
    problem: impl ProblemFamily<M>,
    horizon: usize,
    initial_states: &[f64],
    steps: usize,
    stop_value: f64,
    alpha: f64,
    sqp_settings: SqpSettings,
    qp_settings: Q::Settings,
) -> Result<ClosedLoopCheck, CertificateError> {
    let nx = M::NX;
    if initial_states.is_empty() || initial_states.len() % nx != 0 {
        return Err(CertificateError::invalid(
            "initial_states",
            format!(
                "needs a positive multiple of NX = {nx} values, got {}",
                initial_states.len()
            ),
        ));
    }
    CertificateError::check_nonnegative("stop_value", stop_value)?;
    let monitor = MonitorSettings {
        certified_alpha: alpha.clamp(0.0, 1.0),
        ..MonitorSettings::default()
    };
    monitor.validate()?;
    let ocp = problem.ocp(horizon).map_err(problem_error)?;
    let mut sqp =
        Sqp::<M, Q>::with_qp_settings(ocp, sqp_settings, qp_settings).map_err(problem_error)?;
    let mut out = ClosedLoopCheck {
        horizon,
        alpha,
        loops: 0,
        decreasing: 0,
        satisfied: 0,
        steps: 0,
        violations: 0,
        failed_solves: 0,
        min_empirical_alpha: f64::INFINITY,
        value_functions: Vec::new(),
    };
    let decrease = MonitorSettings {
        certified_alpha: 0.0,
        ..monitor
    };
    for x0 in initial_states.chunks(nx) {
        sqp.reset();
        let options = Simulation {
            max_steps: steps,
            stop_on_failure: true,
        };
        let mut params = Vec::new();
        let mut hook_error = None;
        let record = simulate_with_update(
            &mut sqp,
            x0,
            &options,
            ModelPlant,
            |_, x, sqp| {
                if hook_error.is_none() {
                    if let Err(e) = apply_params(&problem, sqp, x, &mut params) {
                        hook_error = Some(e);
                    }
                }
            },
            |_, _| false,
        )
        .map_err(problem_error)?;
        if let Some(e) = hook_error {
            return Err(e);
        }
        // Keep the solved prefix; a failed solve ends the loop's check there.
        let solved = record
            .status
            .iter()
            .position(|s| !s.is_solved())
            .unwrap_or(record.status.len());
        out.failed_solves += record.status.len() - solved;
        // Stop where V_N has become negligible: the decrease there is solver noise.
        let used = record.value_function[..solved]
            .iter()
            .position(|v| *v <= stop_value)
            .map_or(solved, |p| p + 1);
        let values = &record.value_function[..used];
        let costs = &record.stage_cost[..used.saturating_sub(1)];
        out.loops += 1;
        if values.len() >= 2 {
            let report = check_relaxed_lyapunov(values, costs, &monitor)?;
            let plain = check_relaxed_lyapunov(values, costs, &decrease)?;
            out.steps += values.len() - 1;
            out.violations += report.violations.len();
            out.satisfied += report.holds() as usize;
            out.decreasing += plain.holds() as usize;
            for w in 0..values.len() - 1 {
                if costs[w] > 0.0 {
                    let a = (values[w] - values[w + 1]) / costs[w];
                    out.min_empirical_alpha = out.min_empirical_alpha.min(a);
                }
            }
        } else {
            out.satisfied += 1;
            out.decreasing += 1;
        }
        out.value_functions.push(values.to_vec());
    }
    Ok(out)
}

/// The plant of the closed-loop check: the model itself, with the stage-0 parameters.
struct ModelPlant;

impl<M: Model> Plant<M> for ModelPlant {
    fn step<Q: QpSolver>(&mut self, sqp: &Sqp<M, Q>, x: &[f64], u: &[f64], out: &mut [f64]) {
        let ocp = sqp.ocp();
        ocp.model()
            .dynamics(x, u, ocp.stage_params_of(0), ocp.interval(), out);
    }
}

impl ClosedLoopCheck {
    /// The check as JSON (serde_json; non-finite numbers are `null`).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a closed-loop check is always serialisable")
    }

    /// Whether every loop decreased V_N and satisfied (2.37) without a failed solve.
    pub fn holds(&self) -> bool {
        self.failed_solves == 0 && self.satisfied == self.loops && self.decreasing == self.loops
    }
}
