//! Admissible sets of the acceleration-limited robot (thesis §4.2.2–4.2.3, theory of
//! barriers): the viability kernel of a double-integrator axis and of the planar model (4.6).
//!
//! # One axis
//! ẋ = v, v̇ = u with |x| ≤ x̄, |v| ≤ v̄ and |u| ≤ ā. Let s(x, v) = x + v|v|/(2ā) be the
//! position where full braking (u = −ā·sgn v) brings the axis to rest. The admissible set
//! (viability kernel) is
//!
//! ```text
//! A = { (x, v) : |x| ≤ x̄,  |v| ≤ v̄,  −x̄ ≤ x + v|v|/(2ā) ≤ x̄ }.
//! ```
//!
//! *Every state of the kernel is in A.* Let (x₀, v₀) have v₀ > 0 and s(x₀, v₀) > x̄. For
//! every admissible control, v(t) ≥ v₀ − āt, hence at t* = v₀/ā
//! x(t*) = x₀ + ∫₀^{t*} v ≥ x₀ + ∫₀^{t*} (v₀ − āt) dt = x₀ + v₀²/(2ā) = s(x₀, v₀) > x̄: the
//! bound is violated whatever the control (mirror the argument for v₀ < 0), and states with
//! |x| > x̄ or |v| > v̄ are not even in X.
//!
//! *Every state of A is in the kernel.* From (x₀, v₀) ∈ A brake fully until v = 0, then
//! hold u = 0. While braking |v| decreases, so |v| ≤ v̄, and x moves monotonically from x₀
//! to s(x₀, v₀); both ends lie in [−x̄, x̄], hence so does the whole path, and the rest
//! point stays there. So A is exactly the viability kernel.
//!
//! The barrier [∂A]₋ (the part of ∂A inside the open constraint set) consists of the two
//! braking parabolas x = x̄ − v²/(2ā) (v > 0) and x = −x̄ + v²/(2ā) (v < 0); they meet the
//! constraint x = ±x̄ tangentially at v = 0, as Theorem 4.1 requires ((4.5) gives the
//! tangent point y = (x̄, 0)). A is convex: x ≤ x̄ − max(v,0)²/(2ā) is the hypograph of a
//! concave function of v, and likewise for the lower side. The largest speed in A is
//! v_max = min(v̄, 2√(āx̄)).
//!
//! # Constraint functions for a model
//! A `#[nmpc_model]` model imposes A with simple bounds |x| ≤ x̄, |v| ≤ v̄ and one two-sided
//! path constraint using only `+ - * /` and `abs`:
//!
//! ```text
//! −x̄ ≤ x + v * v.abs() / (2.0 * a_bar) ≤ x̄
//! ```
//!
//! v|v| is continuously differentiable (derivative 2|v|); its second derivative 2·sgn v
//! jumps at v = 0 but has well-defined one-sided values. See
//! [`AxisLimits::stopping_position`] and its gradient.
//!
//! *Sampled constraints.* An OCP checks A only at the sample instants. Under a control held
//! constant over a step of length h between two samples in A, the position between them
//! exceeds x̄ by at most āh²σ⁵/2 ≈ 0.0451·āh², σ = (√5 − 1)/2
//! ([`AxisLimits::intersample_overshoot`]). If v does not change sign within the step, x is
//! monotone and its extremes are the samples. If it does, say v > 0 and u = −w with
//! w ∈ (0, ā], at t_c = v/w ∈ (0, h), the peak x + v²/(2w) exceeds x̄ by at most
//! v²/(2w) − v²/(2ā) = (w t_c²/2)(1 − w/ā), because s(x, v) = x + v²/(2ā) ≤ x̄; and by at
//! most w(h − t_c)²/2, because the motion reverses and the end sample, peak − w(h − t_c)²/2,
//! is ≤ x̄. With ρ = 1 − w/ā the smaller bound is largest at t_c = h/(1 + √ρ), where it is
//! (ā h²/2)·σ²(1 − σ)/(1 + σ) with σ = √ρ; that is maximal at σ² + σ = 1, i.e.
//! σ = (√5 − 1)/2, and equals āh²σ⁵/2. The bound is attained from the barrier point with
//! v = āhσ² under u = −āσ (the end sample then lies exactly on x = x̄). Imposing A with
//! x̄ − āh²σ⁵/2 in place of x̄ therefore keeps the continuous trajectory in |x| ≤ x̄.
//! Velocities are linear over a step and need no margin.
//!
//! # The planar model (4.6)
//! With the orientation fixed, (4.6) is two independent double integrators (x₁, x₄) and
//! (x₂, x₅) with independent control bounds, so its kernel is the product of the two axes'
//! kernels ([`PlanarAdmissibleSet`]).

use nmpc_certify::polynomial::Polynomial;
use nmpc_certify::CertificateError;

/// The limits of one double-integrator axis: |x| ≤ x̄, |v| ≤ v̄, |u| ≤ ā.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisLimits {
    /// x̄ > 0 (m).
    pub position: f64,
    /// v̄ > 0 (m/s).
    pub velocity: f64,
    /// ā > 0 (m/s²).
    pub acceleration: f64,
}

/// Slacks of the three constraints that define A (positive inside).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisMargin {
    /// x̄ − |x| (m).
    pub position: f64,
    /// v̄ − |v| (m/s).
    pub velocity: f64,
    /// x̄ − |x + v|v|/(2ā)| (m): how far the braking stop lies from the nearer wall.
    pub braking: f64,
}

impl AxisMargin {
    /// Whether all slacks are ≥ 0, i.e. the state is in A.
    pub fn inside(&self) -> bool {
        self.position >= 0.0 && self.velocity >= 0.0 && self.braking >= 0.0
    }
}

impl AxisLimits {
    /// Limits x̄, v̄, ā, all finite and > 0.
    pub fn new(position: f64, velocity: f64, acceleration: f64) -> Result<Self, CertificateError> {
        let l = AxisLimits {
            position,
            velocity,
            acceleration,
        };
        l.validate()?;
        Ok(l)
    }

    /// Checks that all limits are finite and > 0.
    pub fn validate(&self) -> Result<(), CertificateError> {
        CertificateError::check_positive("position", self.position)?;
        CertificateError::check_positive("velocity", self.velocity)?;
        CertificateError::check_positive("acceleration", self.acceleration)?;
        Ok(())
    }

    /// s(x, v) = x + v|v|/(2ā), the rest position under full braking; the path
    /// constraint of a model is −x̄ ≤ s(x, v) ≤ x̄.
    pub fn stopping_position(&self, x: f64, v: f64) -> f64 {
        x + v * v.abs() / (2.0 * self.acceleration)
    }

    /// ∇s = (1, |v|/ā), continuous everywhere.
    pub fn stopping_position_gradient(&self, _x: f64, v: f64) -> [f64; 2] {
        [1.0, v.abs() / self.acceleration]
    }

    /// The barrier constraints in the form g ≤ 0: [s − x̄, −s − x̄].
    pub fn barrier_constraints(&self, x: f64, v: f64) -> [f64; 2] {
        let s = self.stopping_position(x, v);
        [s - self.position, -s - self.position]
    }

    /// The constraint slacks at (x, v).
    pub fn margin(&self, x: f64, v: f64) -> AxisMargin {
        AxisMargin {
            position: self.position - x.abs(),
            velocity: self.velocity - v.abs(),
            braking: self.position - self.stopping_position(x, v).abs(),
        }
    }

    /// Whether (x, v) ∈ A (the closed set; NaN is never inside).
    pub fn contains(&self, x: f64, v: f64) -> bool {
        self.margin(x, v).inside()
    }

    /// v_max = min(v̄, 2√(āx̄)), the largest speed of a state in A (beyond 2√(āx̄) even a
    /// start at the far wall cannot stop before the near one).
    pub fn reachable_speed(&self) -> f64 {
        self.velocity
            .min(2.0 * (self.acceleration * self.position).sqrt())
    }

    /// The full-braking control −ā·sgn v (0 at rest), which keeps every state of A in A.
    pub fn braking_control(&self, v: f64) -> f64 {
        if v > 0.0 {
            -self.acceleration
        } else if v < 0.0 {
            self.acceleration
        } else {
            0.0
        }
    }

    /// The tight bound āh²σ⁵/2 (σ = (√5 − 1)/2, so about 0.0451·āh²) on how far the
    /// position can leave [−x̄, x̄] between two samples h apart when both samples are in A
    /// and the control is held constant over the step (see the module docs).
    pub fn intersample_overshoot(&self, h: f64) -> f64 {
        let sigma = 0.5 * (5f64.sqrt() - 1.0);
        0.5 * self.acceleration * h * h * sigma.powi(5)
    }

    /// `n` ≥ 2 points on each branch of the barrier [∂A]₋: the upper branch
    /// x = x̄ − v²/(2ā), v ∈ [0, v_max], then the lower branch x = −x̄ + v²/(2ā),
    /// v ∈ [−v_max, 0], as (x, v) pairs.
    pub fn barrier_curve(&self, n: usize) -> Vec<[f64; 2]> {
        let n = n.max(2);
        let vm = self.reachable_speed();
        let mut out = Vec::with_capacity(2 * n);
        for i in 0..n {
            let v = vm * i as f64 / (n - 1) as f64;
            out.push([self.position - v * v / (2.0 * self.acceleration), v]);
        }
        for i in 0..n {
            let v = -vm * i as f64 / (n - 1) as f64;
            out.push([-self.position + v * v / (2.0 * self.acceleration), v]);
        }
        out
    }

    /// The signed Euclidean distance from (x, v) to ∂A in the (x (m), v (m/s)) plane:
    /// positive inside A, negative outside, zero on the boundary. (Mixing units is the
    /// caller's choice of scale; rescale v before calling to weigh it differently.)
    ///
    /// ∂A consists of the vertical segments x = ±x̄, the horizontal segments v = ±v_max and
    /// the two braking parabolas; the distance to a parabola arc is minimised over the
    /// real roots of a cubic (the stationarity condition), found by root isolation.
    pub fn signed_distance(&self, x: f64, v: f64) -> Result<f64, CertificateError> {
        CertificateError::check_finite("x", x)?;
        CertificateError::check_finite("v", v)?;
        let (xb, a) = (self.position, self.acceleration);
        let vm = self.reachable_speed();
        let top_right = xb - vm * vm / (2.0 * a);
        let mut d = f64::INFINITY;
        // Vertical segments: x = x̄ for v ∈ [−v_max, 0], x = −x̄ for v ∈ [0, v_max].
        d = d.min(segment_distance([x, v], [xb, -vm], [xb, 0.0]));
        d = d.min(segment_distance([x, v], [-xb, 0.0], [-xb, vm]));
        // Horizontal segments: v = v_max for x ∈ [−x̄, x̄ − v_max²/(2ā)], and the mirror.
        d = d.min(segment_distance([x, v], [-xb, vm], [top_right, vm]));
        d = d.min(segment_distance([x, v], [-top_right, -vm], [xb, -vm]));
        // The two parabolas (the lower one by the symmetry (x, v) ↦ (−x, −v)).
        d = d.min(self.upper_arc_distance(x, v));
        d = d.min(self.upper_arc_distance(-x, -v));
        Ok(if self.contains(x, v) { d } else { -d })
    }

    /// Distance from (x₀, v₀) to the arc x = x̄ − v²/(2ā), v ∈ [0, v_max]:
    /// D(v) = (x̄ − v²/(2ā) − x₀)² + (v − v₀)² is stationary where
    /// v³/(2ā²) + v(1 − (x̄ − x₀)/ā) − v₀ = 0.
    fn upper_arc_distance(&self, x0: f64, v0: f64) -> f64 {
        let (xb, a) = (self.position, self.acceleration);
        let vm = self.reachable_speed();
        let dist = |v: f64| {
            let x = xb - v * v / (2.0 * a);
            (x - x0).hypot(v - v0)
        };
        let stationary = Polynomial::new(vec![-v0, 1.0 - (xb - x0) / a, 0.0, 1.0 / (2.0 * a * a)]);
        stationary
            .real_roots_in(0.0, vm)
            .into_iter()
            .chain([0.0, vm])
            .map(dist)
            .fold(f64::INFINITY, f64::min)
    }
}

/// Distance from p to the segment [a, b].
fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * d[0]).hypot(p[1] - a[1] - t * d[1])
}

/// The admissible set of the reduced planar model (4.6), state (x₁, x₂, x₄, x₅): the
/// product of the kernels of the axes (x₁, x₄) and (x₂, x₅).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarAdmissibleSet {
    /// Limits of the axes 1 (x₁, x₄, u₁) and 2 (x₂, x₅, u₂).
    pub axes: [AxisLimits; 2],
}

impl PlanarAdmissibleSet {
    /// The set of §4.5.2: x̄ = 1 m, v̄ = 1 m/s, ā = 1 m/s² on both axes.
    pub const THESIS_SECTION_4_5: PlanarAdmissibleSet = PlanarAdmissibleSet {
        axes: [
            AxisLimits {
                position: 1.0,
                velocity: 1.0,
                acceleration: 1.0,
            },
            AxisLimits {
                position: 1.0,
                velocity: 1.0,
                acceleration: 1.0,
            },
        ],
    };

    /// Checks both axes.
    pub fn validate(&self) -> Result<(), CertificateError> {
        self.axes[0].validate()?;
        self.axes[1].validate()
    }

    /// Whether x = (x₁, x₂, x₄, x₅) ∈ A.
    pub fn contains(&self, x: [f64; 4]) -> bool {
        self.axes[0].contains(x[0], x[2]) && self.axes[1].contains(x[1], x[3])
    }

    /// The four barrier constraints (g ≤ 0): axis 1 upper and lower, axis 2 upper and
    /// lower, as in [`AxisLimits::barrier_constraints`].
    pub fn barrier_constraints(&self, x: [f64; 4]) -> [f64; 4] {
        let a = self.axes[0].barrier_constraints(x[0], x[2]);
        let b = self.axes[1].barrier_constraints(x[1], x[3]);
        [a[0], a[1], b[0], b[1]]
    }

    /// The smallest of the six slacks of both axes (positive inside); NaN if any slack is
    /// NaN (a NaN state), never a finite margin that would hide it (`f64::min` skips NaN).
    pub fn margin(&self, x: [f64; 4]) -> f64 {
        let a = self.axes[0].margin(x[0], x[2]);
        let b = self.axes[1].margin(x[1], x[3]);
        [
            a.position, a.velocity, a.braking, b.position, b.velocity, b.braking,
        ]
        .into_iter()
        .fold(f64::INFINITY, |m, s| {
            if s.is_nan() || m.is_nan() {
                f64::NAN
            } else {
                m.min(s)
            }
        })
    }
}
