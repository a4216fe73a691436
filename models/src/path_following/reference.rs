//! The reference paths of §5.5.2 and how they become the model's per-stage polynomial
//! parameters at every sample.

use crate::path_following::certificate::{Polyline, ReferencePath, Sinusoid};

use super::fit::{chebyshev_points, LocalPolynomial};
use crate::ScenarioError;

/// A reference path p : [θ̄, 0] → ℝ³ of the scenarios. Both kinds extend beyond θ = 0
/// (the sinusoid analytically, the polyline along its last segment); the fits may sample
/// there, while the OCP keeps θ ≤ 0.
#[derive(Clone, Debug, PartialEq)]
pub enum Path {
    /// The sinusoid (5.22).
    Sinusoid(Sinusoid),
    /// A piecewise-linear path through via points (5.23).
    Polyline(Polyline),
}

impl Path {
    /// The planar path `(p₁(θ), p₂(θ))` at `samples` parameters evenly spaced over
    /// `[θ_min, 0]` (for plots; at least the two ends).
    pub fn polyline(&self, samples: usize) -> Vec<[f64; 2]> {
        let n = samples.max(2);
        let lo = self.theta_min();
        (0..n)
            .map(|i| {
                let p = self.point(lo * (1.0 - i as f64 / (n - 1) as f64));
                [p[0], p[1]]
            })
            .collect()
    }

    fn inner(&self) -> &dyn ReferencePath {
        match self {
            Path::Sinusoid(s) => s,
            Path::Polyline(p) => p,
        }
    }
}

impl ReferencePath for Path {
    fn theta_min(&self) -> f64 {
        self.inner().theta_min()
    }
    fn point(&self, theta: f64) -> [f64; 3] {
        self.inner().point(theta)
    }
    fn tangent(&self, theta: f64) -> [f64; 3] {
        self.inner().tangent(theta)
    }
    fn planar_speed_bound(&self) -> f64 {
        self.inner().planar_speed_bound()
    }
}

/// How the path is approximated by the model's local polynomials at each sample, given
/// the current path parameter θ(n).
///
/// Along any admissible prediction θ_k ∈ [θ(n), θ(n) + k·v̄τ], since v ∈ [0, v̄]: that is
/// the window every stage's polynomial must represent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Approximation {
    /// One polynomial per stage k, fitted by least squares to the true path at `samples`
    /// Chebyshev points of the stage's window [θ(n), θ(n) + max(k, 1)·v̄τ] and centred in
    /// it (stage 0 uses the window of stage 1, since θ_0 = θ(n) is fixed).
    PerStage {
        /// Polynomial degree (at most `augmented::DEGREE`).
        degree: usize,
        /// Sample points per window (at least degree + 1).
        samples: usize,
    },
    /// The thesis' regression (5.24): one polynomial for all stages, fitted by least
    /// squares to the path at θ_i = θ(n) + iΔθ, i = 0..points−1, Δθ = v̄τ (with
    /// points = N this covers the windows of the stages 0..N−1 that carry a cost), and
    /// centred in that window.
    Regression {
        /// Polynomial degree (at most `augmented::DEGREE`).
        degree: usize,
        /// The number M of regression points.
        points: usize,
    },
}

/// Fits the stage polynomials of a horizon at every sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Approximator {
    /// The true path.
    pub path: Path,
    /// The approximation rule.
    pub approximation: Approximation,
    /// The path-speed bound v̄ (5.6).
    pub v_bar: f64,
    /// The sampling time τ.
    pub tau: f64,
    /// The horizon N (polynomials are produced for the stages 0..=N).
    pub horizon: usize,
}

impl Approximator {
    /// The window [lo, hi] of path parameters that stage `k` can reach from θ(n) = `theta`.
    pub fn stage_window(&self, theta: f64, k: usize) -> (f64, f64) {
        let steps = match self.approximation {
            Approximation::PerStage { .. } => k.max(1),
            Approximation::Regression { points, .. } => points.saturating_sub(1).max(1),
        };
        (theta, theta + steps as f64 * self.v_bar * self.tau)
    }

    /// The polynomials of the stages 0..=N for the current path parameter `theta`, written
    /// into `out` (resized to N + 1).
    pub fn fit(&self, theta: f64, out: &mut Vec<LocalPolynomial>) -> Result<(), ScenarioError> {
        out.clear();
        match self.approximation {
            Approximation::PerStage { degree, samples } => {
                for k in 0..=self.horizon {
                    let (lo, hi) = self.stage_window(theta, k);
                    let pts: Vec<(f64, [f64; 3])> = chebyshev_points(lo, hi, samples)
                        .into_iter()
                        .map(|t| (t, self.path.point(t)))
                        .collect();
                    out.push(LocalPolynomial::fit(&pts, 0.5 * (lo + hi), degree)?);
                }
            }
            Approximation::Regression { degree, points } => {
                let step = self.v_bar * self.tau;
                let pts: Vec<(f64, [f64; 3])> = (0..points)
                    .map(|i| {
                        let t = theta + i as f64 * step;
                        (t, self.path.point(t))
                    })
                    .collect();
                let (lo, hi) = self.stage_window(theta, 0);
                let poly = LocalPolynomial::fit(&pts, 0.5 * (lo + hi), degree)?;
                out.resize(self.horizon + 1, poly);
            }
        }
        Ok(())
    }

    /// The largest ‖p̃_k(θ) − p(θ)‖ between the stage polynomials `polys` (from
    /// [`Approximator::fit`] at `theta`) and the true path, over 16 equispaced points of each
    /// window of the stages 0..N−1 intersected with θ ≤ 0 (where the OCP can go).
    pub fn error(&self, theta: f64, polys: &[LocalPolynomial]) -> f64 {
        let mut worst = 0f64;
        for (k, poly) in polys.iter().enumerate().take(self.horizon) {
            let (lo, hi) = self.stage_window(theta, k.max(1));
            let hi = hi.min(0.0).max(lo);
            for i in 0..16 {
                let t = lo + (hi - lo) * i as f64 / 15.0;
                let (a, b) = (poly.point(t), self.path.point(t));
                let d = (0..3).map(|j| (a[j] - b[j]).powi(2)).sum::<f64>().sqrt();
                worst = worst.max(d);
            }
        }
        worst
    }
}

/// argmin_{θ ∈ [θ̄, 0]} ‖x − p(θ)‖ over the first `dims` coordinates (3 for the state
/// distance of §5.2.1, 2 for the planar distance): a scan of 20 001 points, then a
/// golden-section refinement around the best (the first one on ties, i.e. the smallest θ,
/// so that a closed path is followed from its start). Returns (θ, distance).
pub fn nearest_parameter(path: &dyn ReferencePath, x: &[f64], dims: usize) -> (f64, f64) {
    let dist = |t: f64| {
        let p = path.point(t);
        (0..dims).map(|j| (x[j] - p[j]).powi(2)).sum::<f64>().sqrt()
    };
    let (lo, n) = (path.theta_min(), 20_000);
    let h = -lo / n as f64;
    let mut best = (lo, dist(lo));
    for i in 1..=n {
        let t = lo + i as f64 * h;
        let d = dist(t);
        if d < best.1 {
            best = (t, d);
        }
    }
    let (mut a, mut b) = ((best.0 - h).max(lo), (best.0 + h).min(0.0));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if dist(c) <= dist(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let t = 0.5 * (a + b);
    if dist(t) < best.1 {
        (t, dist(t))
    } else {
        best
    }
}
