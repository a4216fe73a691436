//! Filter line search (Fletcher & Leyffer 2002; in the form of Wächter & Biegler 2006,
//! "On the implementation of an interior-point filter line-search algorithm for
//! large-scale nonlinear programming", Math. Program. 106, §2.3, as in IPOPT).
//!
//! Instead of one merit function, a trial point `w(α) = w + αΔw` is judged by the pair
//! `(θ, φ)`: the violation of the hard constraints `θ(w) = ‖c(w)‖₁` (as in
//! [`super::line_search`]) and the objective `φ(w) = J(w) + P(w)` with the soft penalty `P`
//! ([`super::kkt`]). The filter `F` holds pairs that are forbidden within a solve; `w(α)`
//! is acceptable to it when, for every `(θ_j, φ_j) ∈ F`, `θ(w(α)) < θ_j` or
//! `φ(w(α)) < φ_j`. With `m = ∇Jᵀ Δw + P′(w; Δw)` (the bound of [`super::kkt::soft_slope`]
//! on the soft penalty's part) the predicted change of the objective:
//!
//! - **f-type step** (the *switching condition* `m < 0` and `α (−m)^{s_φ} > δ θ(w)^{s_θ}`
//!   holds and `θ(w) ≤ θ_min`): accept if `φ(w(α)) ≤ φ(w) + η α m` (Armijo on the
//!   objective); the filter is left as it is.
//! - **h-type step** (otherwise): accept if `θ(w(α)) ≤ (1 − γ_θ) θ(w)` or
//!   `φ(w(α)) ≤ φ(w) − γ_φ θ(w)`; the filter is then augmented by
//!   `((1 − γ_θ) θ(w), φ(w) − γ_φ θ(w))`.
//! - Always `θ(w(α)) ≤ θ_max`.
//!
//! Constants as in IPOPT: `γ_θ = 10⁻⁵`, `γ_φ = 10⁻⁵`, `δ = 1`, `s_θ = 1.1`, `s_φ = 2.3`,
//! `θ_max = 10⁴ max(1, θ(w₀))`, `θ_min = 10⁻⁴ max(1, θ(w₀))` with `w₀` the solve's first
//! iterate; `η` and the backtracking factor are the settings' `armijo` and `backtrack`.
//!
//! When the full step is rejected and does not reduce `θ`, one second-order correction
//! (Wächter & Biegler §2.4 with `p_max = 1`; [`super::correction`]) is judged by the same
//! tests before backtracking, if [`crate::SqpSettings::second_order_correction`] is on.
//!
//! As in [`super::line_search`], the tests allow for rounding in `φ`, for the QP's duality
//! gap (`α · gap` on `φ`) and for the linearised dynamics defect that the step as taken
//! (clamped to the bounds) leaves (`α · defect` on `θ`): near a solution the remaining
//! decreases are of that order, and asking for more rejects every step.

use crate::prelude::*;

/// IPOPT's `γ_θ`.
const GAMMA_THETA: f64 = 1e-5;
/// IPOPT's `γ_φ`.
const GAMMA_PHI: f64 = 1e-5;
/// IPOPT's `δ` of the switching condition.
const DELTA: f64 = 1.0;
/// IPOPT's `s_θ`.
const S_THETA: f64 = 1.1;
/// IPOPT's `s_φ`.
const S_PHI: f64 = 2.3;

/// The filter of one solve: at most one entry per SQP iteration, in storage sized at
/// set-up.
#[derive(Clone, Debug)]
pub struct Filter {
    entries: Vec<(f64, f64)>,
    capacity: usize,
    theta_max: f64,
    theta_min: f64,
}

/// What the SQP knows at the current iterate, for one filter decision.
#[derive(Clone, Copy, Debug)]
pub struct Point {
    /// `θ(w)`.
    pub theta: f64,
    /// `φ(w)`.
    pub phi: f64,
    /// `m = ∇J(w)ᵀΔw` plus the bound on the soft penalty's slope.
    pub slope: f64,
}

/// A trial's verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Accepted as an f-type step (filter unchanged).
    AcceptF,
    /// Accepted as an h-type step (augment the filter with [`Filter::augment`]).
    AcceptH,
    /// Rejected.
    Reject,
}

impl Filter {
    /// An empty filter with room for `capacity` entries (the SQP's `max_iter`).
    pub fn new(capacity: usize) -> Self {
        Self {
            entries: Vec::with_capacity(capacity),
            capacity,
            theta_max: f64::INFINITY,
            theta_min: 0.0,
        }
    }

    /// Starts a solve at a first iterate with violation `theta0`.
    pub fn reset(&mut self, theta0: f64) {
        self.entries.clear();
        let scale = theta0.max(1.0);
        self.theta_max = 1e4 * scale;
        self.theta_min = 1e-4 * scale;
    }

    /// Whether `(θ, φ)` is acceptable to the filter (and below `θ_max`).
    fn acceptable(&self, theta: f64, phi: f64) -> bool {
        theta <= self.theta_max && self.entries.iter().all(|&(t, p)| theta < t || phi < p)
    }

    /// Judges the trial `(θ_t, φ_t)` at step length `alpha` from `at`;
    /// `(phi_slack, theta_slack)` are the allowances for rounding and the QP's inexactness (see the
    /// module documentation).
    pub fn judge(
        &self,
        at: &Point,
        alpha: f64,
        theta_t: f64,
        phi_t: f64,
        armijo: f64,
        (phi_slack, theta_slack): (f64, f64),
    ) -> Verdict {
        // The filter itself is asked about the trial less its allowance: an entry added
        // at the current iterate must not reject a step that only rounding keeps from
        // improving on it.
        if !self.acceptable((theta_t - theta_slack).max(0.0), phi_t - phi_slack) {
            return Verdict::Reject;
        }
        let m = at.slope;
        let switching = m < 0.0 && alpha * (-m).powf(S_PHI) > DELTA * at.theta.powf(S_THETA);
        if switching && at.theta <= self.theta_min {
            if phi_t <= at.phi + armijo * alpha * m + phi_slack {
                Verdict::AcceptF
            } else {
                Verdict::Reject
            }
        } else if theta_t <= (1.0 - GAMMA_THETA) * at.theta + theta_slack
            || phi_t <= at.phi - GAMMA_PHI * at.theta + phi_slack
        {
            Verdict::AcceptH
        } else {
            Verdict::Reject
        }
    }

    /// Adds the envelope of `at` after an h-type step (never beyond the storage sized at
    /// set-up: when full, the entry with the largest `θ` is replaced, which keeps the
    /// filter's forbidden region nested in the one it would have had).
    pub fn augment(&mut self, at: &Point) {
        let entry = (
            (1.0 - GAMMA_THETA) * at.theta,
            at.phi - GAMMA_PHI * at.theta,
        );
        // Entries dominated by the new one are redundant.
        self.entries
            .retain(|&(t, p)| !(t >= entry.0 && p >= entry.1));
        if self.entries.len() < self.capacity.max(1) {
            self.entries.push(entry);
        } else if let Some(last) = self.entries.iter_mut().max_by(|a, b| a.0.total_cmp(&b.0)) {
            *last = entry;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn h_and_f_type_steps_and_the_filter_envelope() {
        let mut f = Filter::new(4);
        f.reset(2.0);
        // Infeasible point, objective going up: an h-type step that halves θ is accepted.
        let at = Point {
            theta: 2.0,
            phi: 1.0,
            slope: 0.5,
        };
        assert_eq!(
            f.judge(&at, 1.0, 1.0, 3.0, 1e-4, (0.0, 0.0)),
            Verdict::AcceptH
        );
        // Neither θ nor φ improves: rejected.
        assert_eq!(
            f.judge(&at, 1.0, 2.5, 1.5, 1e-4, (0.0, 0.0)),
            Verdict::Reject
        );
        f.augment(&at);
        // A later point back at (θ, φ) = (2, 1) is in the forbidden region.
        assert!(!f.acceptable(2.0, 1.0));
        assert!(f.acceptable(1.0, 5.0));
        assert!(f.acceptable(3.0, 0.5));
        // Nearly feasible with a descent direction: f-type, Armijo on φ only.
        let at = Point {
            theta: 1e-9,
            phi: 1.0,
            slope: -1.0,
        };
        assert_eq!(
            f.judge(&at, 1.0, 1e-6, 0.5, 1e-4, (0.0, 0.0)),
            Verdict::AcceptF
        );
        assert_eq!(
            f.judge(&at, 1.0, 1e-6, 0.99995, 1e-4, (0.0, 0.0)),
            Verdict::Reject
        );
        // θ beyond θ_max = 10⁴ · 2 is always rejected.
        assert_eq!(
            f.judge(&at, 1.0, 3e4, -1e9, 1e-4, (0.0, 0.0)),
            Verdict::Reject
        );
    }

    #[test]
    fn augment_keeps_the_storage_bounded() {
        let mut f = Filter::new(2);
        f.reset(1.0);
        for i in 0..10 {
            // Each entry trades θ against φ, so none dominates another.
            let at = Point {
                theta: 1.0 + i as f64,
                phi: 10.0 - i as f64,
                slope: 0.0,
            };
            f.augment(&at);
            assert!(f.entries.len() <= 2);
            assert!(f.entries.capacity() <= 2);
        }
    }
}
