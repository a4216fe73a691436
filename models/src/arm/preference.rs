//! The sigmoid preference function of the dual-objective cost (thesis §6.4.2, eq. (6.20)).
//!
//! `φ(k) = 1 / (1 + e^{−ρ(σ − k)})` moves the weight from the torque to the position error
//! as the maneuver goes on: `φ ≈ 1` at the start, `φ(σ) = ½`, `φ → 0` for `k ≫ σ`. The
//! shift `σ = ν‖x(q₀) − x*‖` grows with the distance the end effector has to travel.
//!
//! # Units (the thesis is silent)
//! `k` counts sampling intervals: it is the time index of the stage, the global
//! closed-loop step `n` at which the OCP is solved plus the stage index `j = 0..N−1` within
//! the horizon, `k = n + j` (so the prediction sees the weight the plant will see when it
//! gets there). Hence `ρ` is per step, `σ` is in steps and `ν` in steps per metre; `x₀` is
//! the end effector at the start of the closed loop (not of each horizon), so `σ` is fixed
//! for a run.

/// The steepness `ρ` \[1/step\] (§6.4.2).
pub const RHO: f64 = 0.2;
/// The scale `ν` \[step/m\] of the shift `σ = ν‖x₀ − x*‖` (§6.4.2).
pub const NU: f64 = 7.0;

/// The shift `σ = ν‖x₀ − x*‖` \[steps\] for the initial end-effector position `x0` and the
/// target `target`.
pub fn shift(x0: [f64; 2], target: [f64; 2]) -> f64 {
    NU * (x0[0] - target[0]).hypot(x0[1] - target[1])
}

/// `φ(k) = 1 / (1 + e^{−ρ(σ − k)})` (6.20) at time index `k` \[steps\]. Finite for every
/// finite input: the exponential may overflow to `+∞`, which gives `φ = 0`.
pub fn weight(k: f64, rho: f64, sigma: f64) -> f64 {
    1.0 / (1.0 + (-rho * (sigma - k)).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sigmoid_is_one_half_at_the_shift_and_decreases() {
        assert!((weight(7.5, RHO, 7.5) - 0.5).abs() < 1e-15);
        assert!(weight(0.0, RHO, 7.5) > weight(1.0, RHO, 7.5));
        // Symmetry of the logistic function: φ(σ − d) + φ(σ + d) = 1.
        assert!((weight(2.5, RHO, 7.5) + weight(12.5, RHO, 7.5) - 1.0).abs() < 1e-15);
        assert_eq!(weight(1e6, RHO, 7.5), 0.0);
        assert_eq!(weight(-1e6, RHO, 7.5), 1.0);
    }

    #[test]
    fn the_shift_scales_the_distance() {
        // From the stretched arm (1.5, 0) to (0.5, 0.5): ‖·‖ = √1.25.
        let s = shift([1.5, 0.0], [0.5, 0.5]);
        assert!((s - 7.0 * 1.25f64.sqrt()).abs() < 1e-12);
    }
}
