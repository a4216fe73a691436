//! Path following (thesis chapter 5, Proposition 4): the growth bound of the two-step
//! maneuver "straight to the nearest path point in k_m steps, then along the path to its
//! end in k_n steps", and the maneuver lengths from the constraint sets.
//!
//! # Growth bound
//! With weights satisfying (5.13), the running costs along the maneuver are bounded by
//! c(j)·ℓ*(z₀) with (5.14)
//!
//! ```text
//! c(j) = max{1, ((k_m − j)/k_m)² + λ/(τ²k_m²)}        j = 0, …, k_m − 1
//! c(j) = ((k_m + k_n − j)/k_n)² + λ̂/(τ²k_n²)           j = k_m, …, k_m + k_n − 1
//! c(j) = 0                                            otherwise,
//! ```
//!
//! and γ_i = min{i, Σ_{j<i} c(j)} (5.12). Since every c(j) ≥ 1 for j < k_m and
//! c(k_m) = 1 + λ̂/(τ²k_n²) > 1, the sums exceed i up to i = k_m + 1, so γ_i = i for
//! i ≤ k_m + 1; and γ_i = i for all i ≤ N makes α_N of (2.36) *exactly* 0
//! (∏_{k=2}^N k − ∏_{k=2}^N (k−1) = (N−1)!(N−1)). Hence α_N = 0 for every N ≤ k_m + 1,
//! and N̂ ≥ k_m + 2 whatever λ, λ̂. Floating-point evaluation returns ±2.2e-16 at some of
//! these N; the exact arithmetic of [`discrete`](nmpc_certify::discrete) does not.
//!
//! # Maneuver lengths (5.15)
//! k_m = max{k_{m,tran}, k_{m,rot}}, k_{m,tran} = ⌈d_max/(τ·min{ū₁, ū₂})⌉,
//! k_{m,rot} = ⌈π/(τū₃)⌉ and k_n = |θ̄|/(τv̄), which must be an integer number of steps
//! with v = −θ₀/(τk_n) ≤ v̄, so it is rounded up here. d_max is printed as
//! max_{θ∈[θ̄,0], x∈X} ‖x_{1,2} − p_{1,2}(θ)‖ ([`d_max_printed`]). The maneuver only needs
//! the distance to the *nearest* path point (e₀ = p(θ₀) − x₀ with θ₀ the closest
//! parameter), max_{x∈X} min_θ ‖x − p(θ)‖ ([`d_max_nearest`]), and if the path lies in X
//! the printed value is at most the diameter of X ([`DMaxReading`]).
//!
//! v̄ (5.6) is the largest v with u_ref(θ, v) ∈ U for all θ, where u_ref is (5.5) with
//! p(θ⁺) − p(θ) ≈ p′(θ)vτ (the thesis' linearisation) and the robot on the path
//! (x₃ = p₃(θ), u₃ = p₃′(θ)v): u_ref = (R(p₃ + τu₃/2)ᵀ p′_{1,2} v / sinc(τu₃/2), p₃′ v).
//! For paths of constant orientation (both thesis scenarios) u_ref is linear in v and
//! v̄ = min_θ min_i ū_i / |[R(p₃)ᵀp′(θ)]_i|.

use std::f64::consts::PI;

use nmpc::sinc;
use nmpc_certify::discrete::{GrowthSequence, HorizonSearch};
use nmpc_certify::exact::{check_positive, int, parse_decimal};
use nmpc_certify::{BigRational, CertificateError, Figure, FigureValue};
use num_bigint::BigInt;
use num_traits::Zero;

use crate::point_stabilization::certificate::{maneuver_steps, WeightCheck};

/// The parameters of Proposition 4: λ, λ̂ and τ exact, maneuver lengths k_m, k_n ≥ 2.
#[derive(Clone, Debug, PartialEq)]
pub struct PathFollowing {
    lambda: BigRational,
    lambda_hat: BigRational,
    tau: BigRational,
    k_m: u64,
    k_n: u64,
}

impl PathFollowing {
    /// λ, λ̂, τ > 0 and k_m, k_n ≥ 2.
    pub fn new(
        lambda: BigRational,
        lambda_hat: BigRational,
        tau: BigRational,
        k_m: u64,
        k_n: u64,
    ) -> Result<Self, CertificateError> {
        check_positive("lambda", &lambda)?;
        check_positive("lambda_hat", &lambda_hat)?;
        check_positive("tau", &tau)?;
        for (name, k) in [("k_m", k_m), ("k_n", k_n)] {
            if k < 2 {
                return Err(CertificateError::invalid(
                    name,
                    format!("Proposition 4 needs ≥ 2, got {k}"),
                ));
            }
        }
        Ok(PathFollowing {
            lambda,
            lambda_hat,
            tau,
            k_m,
            k_n,
        })
    }

    /// From exact decimal strings for λ, λ̂, τ.
    pub fn from_decimals(
        lambda: &str,
        lambda_hat: &str,
        tau: &str,
        k_m: u64,
        k_n: u64,
    ) -> Result<Self, CertificateError> {
        Self::new(
            parse_decimal(lambda)?,
            parse_decimal(lambda_hat)?,
            parse_decimal(tau)?,
            k_m,
            k_n,
        )
    }

    /// k_m.
    pub fn k_m(&self) -> u64 {
        self.k_m
    }

    /// k_n.
    pub fn k_n(&self) -> u64 {
        self.k_n
    }

    /// c(j) of (5.14).
    pub fn rate(&self, j: u64) -> BigRational {
        let tau2 = &self.tau * &self.tau;
        let (km, kn) = (self.k_m, self.k_n);
        if j < km {
            let frac = BigRational::new(BigInt::from(km - j), BigInt::from(km));
            let v = &frac * &frac + &self.lambda / (&tau2 * int((km * km) as i64));
            if v > int(1) {
                v
            } else {
                int(1)
            }
        } else if j < km + kn {
            let frac = BigRational::new(BigInt::from(km + kn - j), BigInt::from(kn));
            &frac * &frac + &self.lambda_hat / (&tau2 * int((kn * kn) as i64))
        } else {
            BigRational::zero()
        }
    }

    /// γ_i = min{i, Σ_{j<i} c(j)} of (5.12).
    pub fn growth_sequence(&self) -> Result<GrowthSequence, CertificateError> {
        let rates: Vec<BigRational> = (0..self.k_m + self.k_n).map(|j| self.rate(j)).collect();
        GrowthSequence::from_rates_capped(&rates)
    }

    /// N̂ = min{N ≥ 2 : α_N > 0} with α_N of (2.36), searched up to `limit`.
    pub fn minimal_horizon(&self, limit: usize) -> Result<HorizonSearch, CertificateError> {
        self.growth_sequence()?.minimal_horizon(1, limit)
    }

    /// The certificate's numbers as figures (N̂ searched up to `limit`).
    pub fn figures(&self, limit: usize) -> Result<Vec<Figure>, CertificateError> {
        let search = self.minimal_horizon(limit)?;
        let mut f = vec![
            Figure::new(
                "k_m",
                "steps to the path",
                "(5.15)",
                FigureValue::Integer(self.k_m),
            ),
            Figure::new(
                "k_n",
                "steps along the path",
                "(5.15)",
                FigureValue::Integer(self.k_n),
            ),
        ];
        match search {
            HorizonSearch::Found {
                horizon,
                alpha,
                previous_alpha,
                positive_through,
                ..
            } => {
                f.push(Figure::new(
                    "N_hat",
                    "least N with α_N > 0 (exact; α = 0 is not stabilising)",
                    "(2.36), §5.5.1",
                    FigureValue::Integer(horizon as u64),
                ));
                f.push(Figure::new(
                    "alpha_N_hat",
                    "α at N̂",
                    "(2.36)",
                    FigureValue::Exact(alpha),
                ));
                if let Some(prev) = previous_alpha {
                    f.push(Figure::new(
                        "alpha_N_hat_minus_1",
                        "α at N̂ − 1",
                        "(2.36)",
                        FigureValue::Exact(prev),
                    ));
                }
                f.push(Figure::new(
                    "positive_through",
                    "α_N > 0 for all N from N̂ up to this horizon",
                    "(2.36)",
                    FigureValue::Integer(positive_through as u64),
                ));
            }
            HorizonSearch::NoneBelowLimit { limit, .. } => f.push(Figure::new(
                "N_hat",
                "least N with α_N > 0",
                "(2.36), §5.5.1",
                FigureValue::Text(format!("none below the limit {limit}")),
            )),
        }
        Ok(f)
    }
}

/// Checks (5.13) exactly for Q = diag(q₁, q₂, q₃, q̂), R = diag(r₁, r₂, r₃, r̂) (all > 0):
/// q₁ = q₂, r₁ = r₂, r₁ ≤ λq₁/2, r₃ ≤ λq₁ (as printed), r̂ ≤ λ̂q̂, and also r₃ ≤ λq₃,
/// which is what the proof uses to bound r₃u₃² = r₃e_{0,3}²/(τ²k_m²) by λ/(τ²k_m²)·q₃e_{0,3}²
/// (the two coincide when q₁ = q₃, as in §5.5.2).
pub fn check_weights(
    q: &[BigRational; 4],
    r: &[BigRational; 4],
    lambda: &BigRational,
    lambda_hat: &BigRational,
) -> Result<WeightCheck, CertificateError> {
    for (name, v) in [
        ("q_1", &q[0]),
        ("q_2", &q[1]),
        ("q_3", &q[2]),
        ("q_hat", &q[3]),
        ("r_1", &r[0]),
        ("r_2", &r[1]),
        ("r_3", &r[2]),
        ("r_hat", &r[3]),
    ] {
        check_positive(name, v)?;
    }
    let half = BigRational::new(1.into(), 2.into());
    let conditions = vec![
        ("q_1 = q_2", q[0] == q[1]),
        ("r_1 = r_2", r[0] == r[1]),
        ("r_1 ≤ λ q_1 / 2", r[0] <= lambda * &q[0] * &half),
        ("r_3 ≤ λ q_1 (as printed)", r[2] <= lambda * &q[0]),
        ("r_3 ≤ λ q_3 (used by the proof)", r[2] <= lambda * &q[2]),
        ("r̂ ≤ λ̂ q̂", r[3] <= lambda_hat * &q[3]),
    ];
    let holds = conditions.iter().all(|(_, ok)| *ok);
    Ok(WeightCheck {
        conditions,
        holds,
        smallest_lambda: None,
    })
}

/// A reference path p : [θ̄, 0] → ℝ³ (2.49), θ̄ < 0.
pub trait ReferencePath {
    /// θ̄ < 0, the start of the parameter range.
    fn theta_min(&self) -> f64;
    /// p(θ).
    fn point(&self, theta: f64) -> [f64; 3];
    /// p′(θ) (one-sided where p has corners).
    fn tangent(&self, theta: f64) -> [f64; 3];
    /// An upper bound on ‖(p₁′, p₂′)‖ over [θ̄, 0], the Lipschitz constant of the planar
    /// path used in the error bounds of the distance searches.
    fn planar_speed_bound(&self) -> f64;
}

/// The sinusoid (5.22): p(θ) = (θ, A sin(ωθ), 0), θ ∈ [θ̄, 0].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sinusoid {
    /// Amplitude A.
    pub amplitude: f64,
    /// Frequency ω.
    pub frequency: f64,
    /// θ̄ < 0.
    pub theta_min: f64,
}

impl Sinusoid {
    /// The path of §5.5.2: A = 10, ω = 0.5, θ ∈ [−15, 0].
    pub const THESIS: Sinusoid = Sinusoid {
        amplitude: 10.0,
        frequency: 0.5,
        theta_min: -15.0,
    };
}

impl ReferencePath for Sinusoid {
    fn theta_min(&self) -> f64 {
        self.theta_min
    }
    fn point(&self, theta: f64) -> [f64; 3] {
        [theta, self.amplitude * (self.frequency * theta).sin(), 0.0]
    }
    fn tangent(&self, theta: f64) -> [f64; 3] {
        [
            1.0,
            self.amplitude * self.frequency * (self.frequency * theta).cos(),
            0.0,
        ]
    }
    fn planar_speed_bound(&self) -> f64 {
        (1.0 + (self.amplitude * self.frequency).powi(2)).sqrt()
    }
}

/// The piecewise-linear path through via points (5.23), parametrised by negative arc length
/// of the planar part: θ_n = 0 at the last point, θ_i = θ_{i+1} − ‖p̃_{i+1} − p̃_i‖.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyline {
    vertices: Vec<[f64; 3]>,
    thetas: Vec<f64>,
}

impl Polyline {
    /// A path through at least two points with distinct consecutive planar positions.
    pub fn new(vertices: Vec<[f64; 3]>) -> Result<Self, CertificateError> {
        if vertices.len() < 2 {
            return Err(CertificateError::invalid(
                "vertices",
                "need at least two points",
            ));
        }
        if vertices.iter().flatten().any(|c| !c.is_finite()) {
            return Err(CertificateError::NonFinite { name: "vertices" });
        }
        let mut thetas = vec![0.0; vertices.len()];
        for i in (0..vertices.len() - 1).rev() {
            let d =
                (vertices[i + 1][0] - vertices[i][0]).hypot(vertices[i + 1][1] - vertices[i][1]);
            if d == 0.0 {
                return Err(CertificateError::invalid(
                    "vertices",
                    format!("points {i} and {} coincide", i + 1),
                ));
            }
            thetas[i] = thetas[i + 1] - d;
        }
        Ok(Polyline { vertices, thetas })
    }

    /// The closed square with corners (±h, ±h), traversed counter-clockwise from (−h, −h)
    /// back to it with orientation 0: side 2h, θ̄ = −8h.
    pub fn square(half_side: f64) -> Result<Self, CertificateError> {
        let h = half_side;
        Polyline::new(vec![
            [-h, -h, 0.0],
            [h, -h, 0.0],
            [h, h, 0.0],
            [-h, h, 0.0],
            [-h, -h, 0.0],
        ])
    }

    /// The segment index containing θ (clamped to the parameter range).
    fn segment(&self, theta: f64) -> usize {
        let k = self.thetas.partition_point(|&t| t <= theta);
        k.saturating_sub(1).min(self.vertices.len() - 2)
    }
}

impl ReferencePath for Polyline {
    fn theta_min(&self) -> f64 {
        self.thetas[0]
    }
    fn point(&self, theta: f64) -> [f64; 3] {
        let i = self.segment(theta);
        let s = (theta - self.thetas[i]) / (self.thetas[i + 1] - self.thetas[i]);
        let (a, b) = (self.vertices[i], self.vertices[i + 1]);
        [0, 1, 2].map(|k| a[k] + s * (b[k] - a[k]))
    }
    fn tangent(&self, theta: f64) -> [f64; 3] {
        let i = self.segment(theta);
        let len = self.thetas[i + 1] - self.thetas[i];
        let (a, b) = (self.vertices[i], self.vertices[i + 1]);
        [0, 1, 2].map(|k| (b[k] - a[k]) / len)
    }
    fn planar_speed_bound(&self) -> f64 {
        // Arc-length parametrisation of the planar part.
        1.0
    }
}

/// An axis-aligned rectangle of planar positions [x₁ lo, x₁ hi] × [x₂ lo, x₂ hi].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rectangle {
    /// Bounds of x₁.
    pub x1: (f64, f64),
    /// Bounds of x₂.
    pub x2: (f64, f64),
}

impl Rectangle {
    /// Checks finite bounds with lo ≤ hi.
    pub fn validate(&self) -> Result<(), CertificateError> {
        for (name, (lo, hi)) in [("x1", self.x1), ("x2", self.x2)] {
            CertificateError::check_finite(name, lo)?;
            CertificateError::check_finite(name, hi)?;
            if lo > hi {
                return Err(CertificateError::invalid(
                    name,
                    format!("lo {lo} > hi {hi}"),
                ));
            }
        }
        Ok(())
    }

    /// The four corners.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        [
            [self.x1.0, self.x2.0],
            [self.x1.1, self.x2.0],
            [self.x1.0, self.x2.1],
            [self.x1.1, self.x2.1],
        ]
    }

    /// The diameter √(Δx₁² + Δx₂²).
    pub fn diameter(&self) -> f64 {
        (self.x1.1 - self.x1.0).hypot(self.x2.1 - self.x2.0)
    }

    /// The smallest rectangle containing this one and the planar samples of `path`
    /// (`samples` ≥ 2 parameter values; exact for paths whose extreme coordinates are at
    /// samples, e.g. polylines with the vertices' parameters among them).
    pub fn hull_with_path(&self, path: &dyn ReferencePath, samples: usize) -> Rectangle {
        let mut r = *self;
        let n = samples.max(2);
        for i in 0..n {
            let theta = path.theta_min() * (1.0 - i as f64 / (n - 1) as f64);
            let p = path.point(theta);
            r.x1 = (r.x1.0.min(p[0]), r.x1.1.max(p[0]));
            r.x2 = (r.x2.0.min(p[1]), r.x2.1.max(p[1]));
        }
        r
    }
}

/// A maximum known to lie in [lower, upper].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bracket {
    /// A value attained (a lower bound of the maximum).
    pub lower: f64,
    /// An upper bound of the maximum (from Lipschitz constants and grid spacings).
    pub upper: f64,
}

fn check_path(path: &dyn ReferencePath) -> Result<(), CertificateError> {
    let t = path.theta_min();
    CertificateError::check_finite("theta_min", t)?;
    if t >= 0.0 {
        return Err(CertificateError::invalid(
            "theta_min",
            format!("must be < 0, got {t}"),
        ));
    }
    CertificateError::check_nonnegative("planar_speed_bound", path.planar_speed_bound())?;
    Ok(())
}

/// d_max as printed in (5.15): max_{θ∈[θ̄,0], x∈X} ‖x − p_{1,2}(θ)‖. For fixed θ the
/// farthest point of a rectangle is a corner, so this is a maximum over θ of a function
/// with Lipschitz constant L = `planar_speed_bound`, taken on a grid of `samples` points
/// (spacing h): the bracket is [grid max, grid max + Lh/2].
pub fn d_max_printed(
    path: &dyn ReferencePath,
    rect: &Rectangle,
    samples: usize,
) -> Result<Bracket, CertificateError> {
    check_path(path)?;
    rect.validate()?;
    let n = samples.max(2);
    let h = -path.theta_min() / (n - 1) as f64;
    let corners = rect.corners();
    let mut best = 0f64;
    for i in 0..n {
        let p = path.point(path.theta_min() + i as f64 * h);
        for c in &corners {
            best = best.max((c[0] - p[0]).hypot(c[1] - p[1]));
        }
    }
    Ok(Bracket {
        lower: best,
        upper: best + path.planar_speed_bound() * h / 2.0,
    })
}

/// max_{x∈X} min_θ ‖x − p_{1,2}(θ)‖, the largest distance from a state to its nearest path
/// point (what the first maneuver part must cover), to within `tolerance` (m).
///
/// The path is replaced by `path_samples` points; every path point is within Lh_θ/2 of a
/// sample (L = `planar_speed_bound`), so the sampled distance overestimates the true one
/// by at most that. The maximum over X is found by branch and bound: x ↦ dist(x, samples)
/// is 1-Lipschitz, so a cell with centre c and half-diagonal r cannot exceed
/// dist(c) + r; the cell with the largest such bound is split in four until that bound is
/// within `tolerance` of the best value found. The bracket is
/// [best − Lh_θ/2, largest remaining cell bound].
pub fn d_max_nearest(
    path: &dyn ReferencePath,
    rect: &Rectangle,
    tolerance: f64,
    path_samples: usize,
) -> Result<Bracket, CertificateError> {
    check_path(path)?;
    rect.validate()?;
    CertificateError::check_positive("tolerance", tolerance)?;
    let n = path_samples.max(2);
    let h_theta = -path.theta_min() / (n - 1) as f64;
    let points: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let p = path.point(path.theta_min() + i as f64 * h_theta);
            [p[0], p[1]]
        })
        .collect();
    let dist = |x: [f64; 2]| {
        points
            .iter()
            .map(|p| (x[0] - p[0]).powi(2) + (x[1] - p[1]).powi(2))
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    };
    // A cell: centre, half-widths, and its upper bound dist(centre) + half-diagonal.
    #[derive(PartialEq)]
    struct Cell {
        bound: f64,
        centre: [f64; 2],
        half: [f64; 2],
    }
    impl Eq for Cell {}
    impl PartialOrd for Cell {
        fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(other))
        }
    }
    impl Ord for Cell {
        fn cmp(&self, other: &Self) -> std::cmp::Ordering {
            self.bound.total_cmp(&other.bound)
        }
    }
    let make = |centre: [f64; 2], half: [f64; 2]| {
        let d = dist(centre);
        (
            d,
            Cell {
                bound: d + half[0].hypot(half[1]),
                centre,
                half,
            },
        )
    };
    let centre = [0.5 * (rect.x1.0 + rect.x1.1), 0.5 * (rect.x2.0 + rect.x2.1)];
    let half = [0.5 * (rect.x1.1 - rect.x1.0), 0.5 * (rect.x2.1 - rect.x2.0)];
    let (mut best, root) = make(centre, half);
    // The corners are the usual maximisers; seeding with them tightens the search early.
    for c in rect.corners() {
        best = best.max(dist(c));
    }
    let mut heap = std::collections::BinaryHeap::from([root]);
    let mut splits = 0usize;
    let upper = loop {
        let cell = heap
            .pop()
            .expect("a cell is pushed back for every cell popped");
        if cell.bound <= best + tolerance {
            break cell.bound;
        }
        splits += 1;
        if splits > 1_000_000 {
            return Err(CertificateError::invalid(
                "tolerance",
                "branch and bound did not converge within 10^6 splits",
            ));
        }
        let h = [0.5 * cell.half[0], 0.5 * cell.half[1]];
        for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
            let c = [cell.centre[0] + sx * h[0], cell.centre[1] + sy * h[1]];
            let (d, child) = make(c, h);
            best = best.max(d);
            heap.push(child);
        }
    };
    let path_error = path.planar_speed_bound() * h_theta / 2.0;
    Ok(Bracket {
        lower: (best - path_error).max(0.0),
        upper: upper.max(best),
    })
}

/// k_{m,tran} = ⌈d_max / (τ·min{ū₁, ū₂})⌉ of (5.15) (rounded up conservatively).
pub fn k_m_translation(
    d_max: f64,
    tau: f64,
    u1_bar: f64,
    u2_bar: f64,
) -> Result<u64, CertificateError> {
    CertificateError::check_positive("u1_bar", u1_bar)?;
    CertificateError::check_positive("u2_bar", u2_bar)?;
    maneuver_steps(d_max / u1_bar.min(u2_bar), tau)
}

/// k_{m,rot} = ⌈π / (τū₃)⌉ of (5.15).
pub fn k_m_rotation(tau: f64, u3_bar: f64) -> Result<u64, CertificateError> {
    CertificateError::check_positive("u3_bar", u3_bar)?;
    maneuver_steps(PI / u3_bar, tau)
}

/// k_n = ⌈|θ̄| / (τv̄)⌉ of (5.15) (an integer number of steps, so v = −θ₀/(τk_n) ≤ v̄).
pub fn k_n(theta_min: f64, tau: f64, v_bar: f64) -> Result<u64, CertificateError> {
    CertificateError::check_positive("v_bar", v_bar)?;
    CertificateError::check_finite("theta_min", theta_min)?;
    maneuver_steps(theta_min.abs() / v_bar, tau)
}

/// u_ref(θ, v) of (5.5) with the linearisation p(θ⁺) − p(θ) ≈ p′(θ)vτ and the robot on
/// the path (x₃ = p₃(θ)); see the module docs.
pub fn reference_control(path: &dyn ReferencePath, theta: f64, v: f64, tau: f64) -> [f64; 3] {
    let p = path.point(theta);
    let dp = path.tangent(theta);
    let u3 = dp[2] * v;
    let half = tau * u3 / 2.0;
    let (s, c) = (p[2] + half).sin_cos();
    let scale = v / sinc(half);
    [
        (c * dp[0] + s * dp[1]) * scale,
        (-s * dp[0] + c * dp[1]) * scale,
        u3,
    ]
}

/// v̄ of (5.6): the largest v ≥ 0 with |u_ref,i(θ, v)| ≤ ū_i for all θ on a grid of
/// `samples` parameter values.
///
/// If p₃ is constant on the grid, u_ref is linear in v and v̄ = min_θ min_i ū_i/|u_ref,i(θ, 1)|
/// exactly. Otherwise the rotation by τu₃/2 and the factor 1/sinc(τu₃/2) make u_ref
/// nonlinear in v: the search doubles v from the linear estimate until some bound is
/// violated and then bisects (to relative 1e-12), which assumes that the feasible v form an
/// interval [0, v̄] (true for small τ|p₃′|v, where the linear part dominates).
pub fn v_bar(
    path: &dyn ReferencePath,
    u_bar: [f64; 3],
    tau: f64,
    samples: usize,
) -> Result<f64, CertificateError> {
    check_path(path)?;
    CertificateError::check_positive("tau", tau)?;
    for (name, u) in [
        ("u1_bar", u_bar[0]),
        ("u2_bar", u_bar[1]),
        ("u3_bar", u_bar[2]),
    ] {
        CertificateError::check_positive(name, u)?;
    }
    let n = samples.max(2);
    let thetas: Vec<f64> = (0..n)
        .map(|i| path.theta_min() * (1.0 - i as f64 / (n - 1) as f64))
        .collect();
    let feasible = |v: f64| {
        thetas.iter().all(|&th| {
            let u = reference_control(path, th, v, tau);
            (0..3).all(|k| u[k].abs() <= u_bar[k])
        })
    };
    // Linear case: u_ref = v·(R(p₃)ᵀp′, p₃′); its largest feasible v bounds the search.
    let mut hi = f64::INFINITY;
    for &th in &thetas {
        let u = reference_control(path, th, 1.0, 0.0);
        for k in 0..3 {
            if u[k].abs() > 0.0 {
                hi = hi.min(u_bar[k] / u[k].abs());
            }
        }
    }
    if !hi.is_finite() {
        return Err(CertificateError::invalid(
            "path",
            "p′ vanishes on the whole grid: v̄ is unbounded",
        ));
    }
    let constant_orientation = thetas.iter().all(|&th| path.tangent(th)[2] == 0.0);
    if constant_orientation {
        return Ok(hi);
    }
    let mut lo = 0.0;
    let mut doublings = 0;
    while feasible(hi) {
        lo = hi;
        hi *= 2.0;
        doublings += 1;
        if doublings > 60 {
            return Err(CertificateError::invalid(
                "path",
                "u_ref stays in U for arbitrarily large v: v̄ is unbounded",
            ));
        }
    }
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        if feasible(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// How d_max of (5.15) is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DMaxReading {
    /// max over θ and x ∈ X, as printed ([`d_max_printed`]).
    AsPrinted,
    /// The diameter of X (the printed value when the path lies in X is at most this).
    Diameter,
    /// max_{x∈X} of the distance to the nearest path point ([`d_max_nearest`]).
    NearestPoint,
}

/// The maneuver lengths of (5.15) for one scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ManeuverLengths {
    /// d_max; k_m uses the upper end of the bracket, so that it is safe.
    pub d_max: Bracket,
    /// k_{m,tran}.
    pub k_m_translation: u64,
    /// k_{m,rot}.
    pub k_m_rotation: u64,
    /// k_m = max{k_{m,tran}, k_{m,rot}}.
    pub k_m: u64,
    /// v̄ of (5.6).
    pub v_bar: f64,
    /// k_n.
    pub k_n: u64,
}

impl ManeuverLengths {
    /// The lengths as figures.
    pub fn figures(&self) -> Vec<Figure> {
        vec![
            Figure::new(
                "d_max",
                "largest distance to cover in the first maneuver part (bracket midpoint ± half width)",
                "(5.15)",
                FigureValue::RealWithError {
                    value: 0.5 * (self.d_max.lower + self.d_max.upper),
                    error: 0.5 * (self.d_max.upper - self.d_max.lower),
                },
            ),
            Figure::new(
                "k_m_translation",
                "⌈d_max/(τ min{ū_1, ū_2})⌉ (upper end of the d_max bracket)",
                "(5.15)",
                FigureValue::Integer(self.k_m_translation),
            ),
            Figure::new(
                "k_m_rotation",
                "⌈π/(τ ū_3)⌉",
                "(5.15)",
                FigureValue::Integer(self.k_m_rotation),
            ),
            Figure::new("k_m", "max{k_m,tran, k_m,rot}", "(5.15)", FigureValue::Integer(self.k_m)),
            Figure::new(
                "v_bar",
                "largest admissible path speed",
                "(5.6)",
                FigureValue::Real(self.v_bar),
            ),
            Figure::new("k_n", "⌈|θ̄|/(τ v̄)⌉", "(5.15)", FigureValue::Integer(self.k_n)),
        ]
    }
}

/// k_m, k_n of (5.15) for a path, state rectangle X, control bounds U = [−ū, ū] and τ,
/// with d_max read as `reading`.
pub fn maneuver_lengths(
    path: &dyn ReferencePath,
    rect: &Rectangle,
    u_bar: [f64; 3],
    tau: f64,
    reading: DMaxReading,
) -> Result<ManeuverLengths, CertificateError> {
    let d_max = match reading {
        DMaxReading::AsPrinted => d_max_printed(path, rect, 20_001)?,
        DMaxReading::Diameter => {
            rect.validate()?;
            Bracket {
                lower: rect.diameter(),
                upper: rect.diameter(),
            }
        }
        DMaxReading::NearestPoint => d_max_nearest(path, rect, 1e-3, 20_001)?,
    };
    let k_tran = k_m_translation(d_max.upper, tau, u_bar[0], u_bar[1])?;
    let k_rot = k_m_rotation(tau, u_bar[2])?;
    let v = v_bar(path, u_bar, tau, 20_001)?;
    Ok(ManeuverLengths {
        d_max,
        k_m_translation: k_tran,
        k_m_rotation: k_rot,
        k_m: k_tran.max(k_rot),
        v_bar: v,
        k_n: k_n(path.theta_min(), tau, v)?,
    })
}
