//! The regulation OCP (4.10) of §4.3 for either model: bounds, admissible-set rows, the
//! intersample tightening and the orientation restriction, built from one settings value.

use crate::acceleration::admissible::{AxisLimits, PlanarAdmissibleSet};
use nmpc::{Ocp, OcpError};

use super::{double_integrator, robot};
use crate::ScenarioError;

/// How the admissible-set rows are tightened at the sampling instants.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tightening {
    /// Impose A with x̄ᵢ − εᵢ, εᵢ = āᵢτ²σ⁵/2 the intersample overshoot bound
    /// ([`AxisLimits::intersample_overshoot`]): predicted samples in the tightened set keep
    /// the continuous trajectory between them inside A (module docs of
    /// [`crate::acceleration`]).
    IntersampleBound,
    /// Impose A itself at the samples (the continuous trajectory may leave it by up to εᵢ
    /// between samples).
    None,
}

/// The free-orientation variant of the 6-state model (an extension the thesis leaves to
/// future work, §4.6): orientation and turn rate bounded instead of fixed, with an inner
/// approximation S of the admissible set (see the chapter module's docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeOrientation {
    /// x̄₃ > 0: |x₃| ≤ x̄₃ (rad).
    pub angle: f64,
    /// x̄₆ = ω̄ > 0: |x₆| ≤ ω̄ (rad/s).
    pub rate: f64,
    /// ū₃ > 0: |u₃| ≤ ū₃ (rad/s²).
    pub angular_acceleration: f64,
    /// ρ > 0: ‖(x₄, x₅)‖₂ ≤ ρ (m/s), with ρ ≤ v̄ᵢ.
    pub speed_radius: f64,
}

impl FreeOrientation {
    /// The world-frame deceleration a_w = (ā − ω̄ρ)/√2 that S assumes per axis, for the
    /// body acceleration limit ā of that axis (> 0 is required).
    pub fn world_deceleration(&self, body_acceleration: f64) -> f64 {
        (body_acceleration - self.rate * self.speed_radius) / std::f64::consts::SQRT_2
    }
}

/// Whether the 6-state model keeps its orientation fixed (the thesis) or not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Orientation {
    /// x̄₃ = x̄₆ = 0 (§4.2.3): x₃ = x₆ = 0 at every predicted state, so u₃ = 0 and the model
    /// is (4.6).
    Fixed {
        /// ū₃ > 0 of (4.2) (the thesis leaves it open; it cannot matter since u₃ = 0).
        angular_acceleration: f64,
    },
    /// Bounded orientation and turn rate, see [`FreeOrientation`].
    Free(FreeOrientation),
}

/// The settings of the regulation problem (4.10): limits, sampling, horizon, tightening.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegulationSettings {
    /// Limits (x̄ᵢ, v̄ᵢ, āᵢ) of the axes i = 1 (x₁, x₄, u₁) and 2 (x₂, x₅, u₂).
    pub axes: [AxisLimits; 2],
    /// τ = δ > 0 (s): sampling period and control horizon (m = 1).
    pub sampling_time: f64,
    /// N ≥ 1: the prediction horizon is T = Nτ.
    pub horizon: usize,
    /// Tightening of the admissible-set rows.
    pub tightening: Tightening,
}

impl RegulationSettings {
    /// §4.5.2: x̄ᵢ = 1 m, v̄ᵢ = 1 m/s, āᵢ = 1 m/s², τ = δ = 0.1 s, N = 25 (T = 2.5 s, the
    /// thesis' T̂ = 2.45 s rounded up to a whole number of intervals), tightened.
    pub fn thesis() -> Self {
        RegulationSettings {
            axes: PlanarAdmissibleSet::THESIS_SECTION_4_5.axes,
            sampling_time: 0.1,
            horizon: 25,
            tightening: Tightening::IntersampleBound,
        }
    }

    /// The same with another horizon N.
    pub fn with_horizon(self, horizon: usize) -> Self {
        RegulationSettings { horizon, ..self }
    }

    /// Checks finite positive limits, τ > 0 and N ≥ 1, and that the tightened set is not
    /// empty (εᵢ < x̄ᵢ).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        for (i, axis) in self.axes.iter().enumerate() {
            axis.validate()
                .map_err(|e| ScenarioError(format!("axis {}: {e}", i + 1)))?;
        }
        if !(self.sampling_time.is_finite() && self.sampling_time > 0.0) {
            return Err(ScenarioError(format!(
                "sampling time τ = {} must be finite and positive",
                self.sampling_time
            )));
        }
        if self.horizon == 0 {
            return Err(ScenarioError("the horizon N must be at least 1".into()));
        }
        for i in 0..2 {
            if self.margin(i) >= self.axes[i].position {
                return Err(ScenarioError(format!(
                    "axis {}: the intersample margin {} leaves no admissible position (x̄ = {})",
                    i + 1,
                    self.margin(i),
                    self.axes[i].position
                )));
            }
        }
        Ok(())
    }

    /// T = Nτ (s).
    pub fn prediction_horizon(&self) -> f64 {
        self.horizon as f64 * self.sampling_time
    }

    /// εᵢ: how much the admissible-set rows of axis i ∈ {0, 1} are tightened.
    pub fn margin(&self, axis: usize) -> f64 {
        match self.tightening {
            Tightening::IntersampleBound => {
                self.axes[axis].intersample_overshoot(self.sampling_time)
            }
            Tightening::None => 0.0,
        }
    }

    /// A_ε: the admissible set with x̄ᵢ − εᵢ, which the OCP imposes on x₁..x_N (the
    /// controller's set of admissible initial states).
    pub fn controller_set(&self) -> PlanarAdmissibleSet {
        let mut set = PlanarAdmissibleSet { axes: self.axes };
        for (i, axis) in set.axes.iter_mut().enumerate() {
            axis.position -= self.margin(i);
        }
        set
    }

    /// The bounds of the rows (g⁺ᵢ, g⁻ᵢ) of both axes, with deceleration-independent
    /// limits ±(x̄ᵢ − εᵢ): lower and upper, 4 entries each.
    fn admissible_row_bounds(&self) -> ([f64; 4], [f64; 4]) {
        let inf = f64::INFINITY;
        let (b1, b2) = (
            self.axes[0].position - self.margin(0),
            self.axes[1].position - self.margin(1),
        );
        ([-inf, -b1, -inf, -b2], [b1, inf, b2, inf])
    }

    /// OCP (4.10) over the reduced model (4.6): T = Nτ, |uᵢ| ≤ āᵢ, |xᵢ| ≤ x̄ᵢ,
    /// |x_{i+3}| ≤ v̄ᵢ and x_k ∈ A_ε for k = 1..N (path rows on x₁..x_{N−1}, terminal rows
    /// on x_N; the rows on x₀ are left open because x₀ is the measurement).
    pub fn double_integrator_ocp(&self) -> Result<Ocp<double_integrator::Model>, ScenarioError> {
        self.validate()?;
        let [a, b] = self.axes;
        let (row_lo, row_hi) = self.admissible_row_bounds();
        let mut ocp = Ocp::new(double_integrator::Model, self.horizon)
            .and_then(|o| o.dt(self.sampling_time))
            .and_then(|o| {
                o.state_bounds(
                    &[-a.position, -b.position, -a.velocity, -b.velocity],
                    &[a.position, b.position, a.velocity, b.velocity],
                )
            })
            .and_then(|o| {
                o.control_bounds(
                    &[-a.acceleration, -b.acceleration],
                    &[a.acceleration, b.acceleration],
                )
            })
            .and_then(|o| o.params(&[a.acceleration, b.acceleration]))
            .and_then(|o| o.terminal_bounds(&row_lo, &row_hi))
            .map_err(ocp_error)?;
        for k in 1..self.horizon {
            ocp = ocp.path_bounds_at(k, &row_lo, &row_hi).map_err(ocp_error)?;
        }
        Ok(ocp)
    }

    /// OCP (4.10) over the 6-state model (2.45). With [`Orientation::Fixed`]: the bounds of
    /// [`Self::double_integrator_ocp`] on (x₁, x₂, x₄, x₅), x₃ = x₆ = 0 on x₁..x_N (the
    /// thesis' x̄₃ = x̄₆ = 0), |u₃| ≤ ū₃, rows g₁..g₄ with aᵢ = āᵢ. With
    /// [`Orientation::Free`]: |x₃| ≤ x̄₃, |x₆| ≤ ω̄ and the rows g₅..g₁₁ of the inner set S
    /// (world rows with a_w and the tightening εᵢ, orientation rows with ±x̄₃, speed disk ρ²).
    pub fn robot_ocp(&self, orientation: &Orientation) -> Result<Ocp<robot::Model>, ScenarioError> {
        self.validate()?;
        let [a, b] = self.axes;
        let inf = f64::INFINITY;
        let (row_lo, row_hi) = self.admissible_row_bounds();
        let mut lo = [-inf; robot::NG];
        let mut hi = [inf; robot::NG];
        let (angle, rate, turn, decel) = match orientation {
            Orientation::Fixed {
                angular_acceleration,
            } => {
                // Body rows g₁..g₄ only (see the model's docs for why not the world rows).
                lo[..4].copy_from_slice(&row_lo);
                hi[..4].copy_from_slice(&row_hi);
                (
                    0.0,
                    0.0,
                    *angular_acceleration,
                    [a.acceleration, b.acceleration],
                )
            }
            Orientation::Free(free) => {
                let decel = [
                    free.world_deceleration(a.acceleration),
                    free.world_deceleration(b.acceleration),
                ];
                validate_free(free, &self.axes, decel)?;
                // World rows g₅..g₈, orientation rows g₉, g₁₀, speed disk g₁₁.
                lo[4..8].copy_from_slice(&row_lo);
                hi[4..8].copy_from_slice(&row_hi);
                lo[8] = -inf;
                hi[8] = free.angle;
                lo[9] = -free.angle;
                hi[9] = inf;
                hi[10] = free.speed_radius * free.speed_radius;
                (free.angle, free.rate, free.angular_acceleration, decel)
            }
        };
        if !(turn.is_finite() && turn > 0.0) {
            return Err(ScenarioError(format!(
                "the angular acceleration limit ū₃ = {turn} must be finite and positive"
            )));
        }
        let mut ocp = Ocp::new(robot::Model, self.horizon)
            .and_then(|o| o.dt(self.sampling_time))
            .and_then(|o| {
                o.state_bounds(
                    &[
                        -a.position,
                        -b.position,
                        -angle,
                        -a.velocity,
                        -b.velocity,
                        -rate,
                    ],
                    &[a.position, b.position, angle, a.velocity, b.velocity, rate],
                )
            })
            .and_then(|o| {
                o.control_bounds(
                    &[-a.acceleration, -b.acceleration, -turn],
                    &[a.acceleration, b.acceleration, turn],
                )
            })
            .and_then(|o| o.params(&[decel[0], decel[1], turn]))
            .and_then(|o| o.terminal_bounds(&lo, &hi))
            .map_err(ocp_error)?;
        for k in 1..self.horizon {
            ocp = ocp.path_bounds_at(k, &lo, &hi).map_err(ocp_error)?;
        }
        Ok(ocp)
    }
}

/// Checks the free-orientation limits: all finite and positive, ρ ≤ v̄ᵢ, a_w > 0.
fn validate_free(
    free: &FreeOrientation,
    axes: &[AxisLimits; 2],
    decel: [f64; 2],
) -> Result<(), ScenarioError> {
    for (name, v) in [
        ("x̄₃", free.angle),
        ("ω̄", free.rate),
        ("ū₃", free.angular_acceleration),
        ("ρ", free.speed_radius),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(ScenarioError(format!(
                "free orientation: {name} = {v} must be finite and positive"
            )));
        }
    }
    for i in 0..2 {
        if free.speed_radius > axes[i].velocity {
            return Err(ScenarioError(format!(
                "free orientation: ρ = {} exceeds v̄{} = {}",
                free.speed_radius,
                i + 1,
                axes[i].velocity
            )));
        }
        if decel[i] <= 0.0 {
            return Err(ScenarioError(format!(
                "free orientation: ω̄ρ = {} leaves no deceleration on axis {} (ā = {})",
                free.rate * free.speed_radius,
                i + 1,
                axes[i].acceleration
            )));
        }
    }
    Ok(())
}

/// An OCP set-up error as a scenario error.
fn ocp_error(e: OcpError) -> ScenarioError {
    ScenarioError(format!("OCP set-up: {e}"))
}
