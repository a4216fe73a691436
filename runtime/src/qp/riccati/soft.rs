//! Soft sides of the rows and their elimination from the interior point's Newton system.
//!
//! # Problem
//! A soft side relaxes `σ aᵀy ≤ b` to `σ aᵀy ≤ b + t` with a slack `t ≥ 0` charged
//! `z t + ½ Z t²` in the objective (see [`crate::qp`]). With the slack `s ≥ 0` of the
//! relaxed side (multiplier `λ ≥ 0`) and the multiplier `κ ≥ 0` of `t ≥ 0`, the
//! interior point drives, per soft side,
//!
//! ```text
//! r_i = σ aᵀy + s − t − b        (primal)
//! r_t = z + Z t − λ − κ          (stationarity in t)
//! r_c = s λ − σμ,   r_k = t κ − σμ   (complementarity)
//! ```
//!
//! to zero, and adds `σ λ a` to the stationarity `r_d` of `y`, as a hard side does.
//!
//! # Elimination
//! The Newton equations of one soft side are
//!
//! ```text
//! σ aᵀΔy + Δs − Δt = −r_i,   Z Δt − Δλ − Δκ = −r_t,
//! λ Δs + s Δλ = −r_c,         κ Δt + t Δκ = −r_k.
//! ```
//!
//! The last two give `Δs = −(r_c + s Δλ)/λ` and `Δκ = −(r_k + κ Δt)/t`; the second then
//! gives `Δt = (Δλ − r_t − r_k/t)/W` with `W = Z + κ/t > 0`, and the first
//!
//! ```text
//! Δλ = w (σ aᵀΔy + e),   w = 1 / (s/λ + 1/W),   e = r_i − r_c/λ + (r_t + r_k/t)/W.
//! ```
//!
//! So the side adds `σ a Δλ = a (w aᵀΔy + σ w e)`, i.e. the weight `w` on `a aᵀ` and the
//! gradient term `γ = σ w e`, to its stage's Newton block: the same diagonal,
//! stage-local form as a hard side, whose weight `λ/s` and term `σ(λ r_i − r_c)/s` are the
//! limit `W → ∞` (`Δt = 0`). The weight is smaller than the hard one (`1/w = s/λ + 1/W`):
//! where the side is violated (`t > 0`, `κ → 0`) it tends to `Z` (to `0` for an ℓ1-only
//! penalty) instead of growing without bound, which is what keeps the Newton system of a
//! QP with inconsistent hard rows well-posed once they are soft. From `Δy` the side
//! recovers `Δλ`, then `Δt`, `Δs = −r_i − σaᵀΔy + Δt` and `Δκ`.
//!
//! The soft sides live in their own lists (box sides first, as for the hard ones) so that
//! the hard sides' loops are unchanged and a QP without soft sides costs nothing more.

use crate::prelude::*;

use super::rows::norm_inf;

/// The soft sides of the rows: per side its subject (a variable, or a general row), sign,
/// bound and weights, the iterate `(s, λ, t, κ)`, residuals, elimination terms and
/// directions.
#[derive(Clone, Debug, Default)]
pub struct SoftSides {
    /// Number of soft sides, and how many of them are box sides (listed first).
    pub count: usize,
    pub boxes: usize,
    pub subject: Vec<usize>,
    pub sign: Vec<f64>,
    pub bound: Vec<f64>,
    pub l1: Vec<f64>,
    pub l2: Vec<f64>,
    s: Vec<f64>,
    lambda: Vec<f64>,
    t: Vec<f64>,
    kappa: Vec<f64>,
    r_i: Vec<f64>,
    r_t: Vec<f64>,
    r_c: Vec<f64>,
    r_k: Vec<f64>,
    /// `w`, `1/W`, `1/λ` and `1/t` (set when factorising), `e` (per right-hand side).
    w: Vec<f64>,
    inv_w: Vec<f64>,
    inv_lambda: Vec<f64>,
    inv_t: Vec<f64>,
    e: Vec<f64>,
    ds: Vec<f64>,
    dlambda: Vec<f64>,
    dt: Vec<f64>,
    dkappa: Vec<f64>,
}

/// The soft sides' residual norms and complementarity sum (see [`SoftSides::residuals`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct SoftResiduals {
    /// `‖r_i‖∞` (NaN if one is NaN).
    pub primal: f64,
    /// `‖r_t‖∞`.
    pub dual: f64,
    /// `Σ sλ + tκ`.
    pub complementarity: f64,
    /// `‖λ‖∞`.
    pub multiplier_scale: f64,
}

impl SoftSides {
    /// Storage for at most `capacity` soft sides.
    pub fn new(capacity: usize) -> Self {
        let v = || vec![0.0; capacity];
        Self {
            count: 0,
            boxes: 0,
            subject: vec![0; capacity],
            sign: v(),
            bound: v(),
            l1: v(),
            l2: v(),
            s: v(),
            lambda: v(),
            t: v(),
            kappa: v(),
            r_i: v(),
            r_t: v(),
            r_c: v(),
            r_k: v(),
            w: v(),
            inv_w: v(),
            inv_lambda: v(),
            inv_t: v(),
            e: v(),
            ds: v(),
            dlambda: v(),
            dt: v(),
            dkappa: v(),
        }
    }

    /// Appends a side (during `Rows::fill`).
    pub fn push(&mut self, subject: usize, sign: f64, bound: f64, l1: f64, l2: f64) {
        let i = self.count;
        self.subject[i] = subject;
        self.sign[i] = sign;
        self.bound[i] = bound;
        self.l1[i] = l1;
        self.l2[i] = l2;
        self.count += 1;
    }

    /// Number of complementarity pairs (`2` per soft side).
    pub fn pairs(&self) -> usize {
        2 * self.count
    }

    /// `‖b‖∞` of the soft sides.
    pub fn rhs_norm(&self) -> f64 {
        norm_inf(&self.bound[..self.count])
    }

    /// `‖z‖∞`, the scale of the slacks' stationarity.
    pub fn weight_norm(&self) -> f64 {
        norm_inf(&self.l1[..self.count])
    }

    /// The ranges of the box and the general soft sides.
    fn ranges(&self) -> [core::ops::Range<usize>; 2] {
        [0..self.boxes, self.boxes..self.count]
    }

    /// `s = λ = t = κ = 1` (the least-squares start).
    pub fn unit_start(&mut self) {
        let m = self.count;
        for v in [&mut self.s, &mut self.lambda, &mut self.t, &mut self.kappa] {
            v[..m].fill(1.0);
        }
    }

    /// After the least-squares solve, with `lhs(i) = aᵀy` of side `i`: with the violation
    /// `v = σaᵀy − b`, `t = max(v, 0) + 0.1`, `s = t − v` (so `r_i = 0`, both at least
    /// 0.1) and `λ = κ = max(1, ½(z + Z t))` (about centred on `r_t = 0`). On the
    /// benchmark QP (`benches/soft_qp.rs`, cold starts) the offset 0.1 instead of 1 took
    /// 6 instead of 9 interior-point iterations with every side satisfied, 11 instead of
    /// 13 with sides violated (0.01: the same as 0.1); `λ = 1, κ = z + Z t − 1` took 17
    /// and 16, `λ = κ = √(½(z + Zt))` 23 and 20.
    pub fn finish_start(&mut self, lhs: impl Fn(usize, usize) -> f64) {
        for (part, range) in self.ranges().into_iter().enumerate() {
            for i in range {
                let v = self.sign[i] * lhs(part, self.subject[i]) - self.bound[i];
                let t = v.max(0.0) + 0.1;
                self.t[i] = t;
                self.s[i] = t - v;
                let l = (0.5 * (self.l1[i] + self.l2[i] * t)).max(1.0);
                self.lambda[i] = l;
                self.kappa[i] = l;
            }
        }
    }

    /// Warm start from the guessed signed multiplier `nu(i)` of each side: as a hard side
    /// (`s = max(b, floor²/max(σν, floor))`), with `t = max(s − b, floor)` (so that
    /// `r_i = 0` where possible), `λ = min(max(σν, floor²/s), z + Z t)` and
    /// `κ = max(z + Z t − λ, floor²/t)`. Returns whether a guess was non-zero.
    pub fn warm_start(&mut self, nu: impl Fn(usize, usize) -> f64, floor: f64) -> bool {
        let mut informative = false;
        for (part, range) in self.ranges().into_iter().enumerate() {
            for i in range {
                let nu = nu(part, self.subject[i]);
                informative |= nu != 0.0;
                let guess = self.sign[i] * nu;
                let b = self.bound[i];
                let s = b.max(floor * floor / guess.max(floor));
                let t = (s - b).max(floor);
                let cap = self.l1[i] + self.l2[i] * t;
                let lambda = guess.max(floor * floor / s).min(cap);
                self.s[i] = s;
                self.t[i] = t;
                self.lambda[i] = lambda;
                self.kappa[i] = (cap - lambda).max(floor * floor / t);
            }
        }
        informative
    }

    /// Residuals at the iterate: `lhs[part]` holds `aᵀy` (`y` for box sides, the general
    /// rows' values for general sides), `out[part]` receives `σλ` (added to `r_d`, or to
    /// the general rows' multipliers). Sets the predictor's `r_c = sλ`, `r_k = tκ`.
    pub fn residuals(&mut self, lhs: [&[f64]; 2], out: [&mut [f64]; 2]) -> SoftResiduals {
        let mut r = SoftResiduals::default();
        let mut nan = false;
        for ((range, lhs), out) in self.ranges().into_iter().zip(lhs).zip(out) {
            for i in range {
                let (sign, s, l, t, k) = (
                    self.sign[i],
                    self.s[i],
                    self.lambda[i],
                    self.t[i],
                    self.kappa[i],
                );
                let subject = self.subject[i];
                let ri = sign * lhs[subject] + s - t - self.bound[i];
                let rt = self.l1[i] + self.l2[i] * t - l - k;
                out[subject] += sign * l;
                self.r_i[i] = ri;
                self.r_t[i] = rt;
                self.r_c[i] = s * l;
                self.r_k[i] = t * k;
                r.complementarity += s * l + t * k;
                nan |= ri.is_nan() || rt.is_nan();
                r.primal = r.primal.max(ri.abs());
                r.dual = r.dual.max(rt.abs());
            }
        }
        if nan {
            r.primal = f64::NAN;
            r.dual = f64::NAN;
        }
        r.multiplier_scale = norm_inf(&self.lambda[..self.count]);
        r
    }

    /// Sets `r_c = r_k = c` (the least-squares start's right-hand side).
    pub fn set_complementarity(&mut self, c: f64) {
        let m = self.count;
        self.r_c[..m].fill(c);
        self.r_k[..m].fill(c);
    }

    /// The elimination (see the module documentation): for `FACTORIZE` the weights `w`
    /// (added to `weights[part][subject]`), else Mehrotra's corrector
    /// `r_c += Δs_aff Δλ_aff − σμ`, `r_k += Δt_aff Δκ_aff − σμ`; then `e` and the gradient
    /// terms `σ w e` (added to `gradient[part][subject]`).
    pub fn eliminate<const FACTORIZE: bool>(
        &mut self,
        sigma_mu: f64,
        weights: [&mut [f64]; 2],
        gradient: [&mut [f64]; 2],
    ) {
        for ((range, weights), gradient) in self.ranges().into_iter().zip(weights).zip(gradient) {
            // Slices of one length: the compiler drops the per-side bounds checks.
            let n = range.len();
            let (subject, sign, l2) = (
                &self.subject[range.clone()][..n],
                &self.sign[range.clone()][..n],
                &self.l2[range.clone()][..n],
            );
            let (s, l, t, k) = (
                &self.s[range.clone()][..n],
                &self.lambda[range.clone()][..n],
                &self.t[range.clone()][..n],
                &self.kappa[range.clone()][..n],
            );
            let (r_i, r_t, ds, dl, dt, dk) = (
                &self.r_i[range.clone()][..n],
                &self.r_t[range.clone()][..n],
                &self.ds[range.clone()][..n],
                &self.dlambda[range.clone()][..n],
                &self.dt[range.clone()][..n],
                &self.dkappa[range.clone()][..n],
            );
            let (r_c, r_k, w, inv_w, inv_l, inv_t, e) = (
                &mut self.r_c[range.clone()][..n],
                &mut self.r_k[range.clone()][..n],
                &mut self.w[range.clone()][..n],
                &mut self.inv_w[range.clone()][..n],
                &mut self.inv_lambda[range.clone()][..n],
                &mut self.inv_t[range.clone()][..n],
                &mut self.e[range][..n],
            );
            let weights = &mut weights[..gradient.len()];
            for i in 0..n {
                if FACTORIZE {
                    let (il, it) = (1.0 / l[i], 1.0 / t[i]);
                    let iw = 1.0 / (l2[i] + k[i] * it);
                    let wi = 1.0 / (s[i] * il + iw);
                    (inv_l[i], inv_t[i], inv_w[i], w[i]) = (il, it, iw, wi);
                    weights[subject[i]] += wi;
                } else {
                    r_c[i] += ds[i] * dl[i] - sigma_mu;
                    r_k[i] += dt[i] * dk[i] - sigma_mu;
                }
                let ei = r_i[i] - r_c[i] * inv_l[i] + (r_t[i] + r_k[i] * inv_t[i]) * inv_w[i];
                e[i] = ei;
                gradient[subject[i]] += sign[i] * w[i] * ei;
            }
        }
    }

    /// The directions from `lhs[part] = aᵀΔy`, and the step limit `(α_primal, α_dual)` in
    /// the running minima `alpha`.
    pub fn recover(&mut self, lhs: [&[f64]; 2], alpha: &mut (f64, f64)) {
        // As for a hard side: only where the full step leaves the orthant.
        #[inline(always)]
        fn limit(x: f64, dx: f64, alpha: &mut f64) {
            if x + dx < 0.0 && x + *alpha * dx < 0.0 {
                *alpha = -x / dx;
            }
        }
        for (range, lhs) in self.ranges().into_iter().zip(lhs) {
            let n = range.len();
            let (subject, sign) = (
                &self.subject[range.clone()][..n],
                &self.sign[range.clone()][..n],
            );
            let (s, l, t, k) = (
                &self.s[range.clone()][..n],
                &self.lambda[range.clone()][..n],
                &self.t[range.clone()][..n],
                &self.kappa[range.clone()][..n],
            );
            let (r_i, r_t, r_k, w, inv_w, inv_t, e) = (
                &self.r_i[range.clone()][..n],
                &self.r_t[range.clone()][..n],
                &self.r_k[range.clone()][..n],
                &self.w[range.clone()][..n],
                &self.inv_w[range.clone()][..n],
                &self.inv_t[range.clone()][..n],
                &self.e[range.clone()][..n],
            );
            let (ds_out, dl_out, dt_out, dk_out) = (
                &mut self.ds[range.clone()][..n],
                &mut self.dlambda[range.clone()][..n],
                &mut self.dt[range.clone()][..n],
                &mut self.dkappa[range][..n],
            );
            for i in 0..n {
                let a = sign[i] * lhs[subject[i]];
                let dl = w[i] * (a + e[i]);
                let dt = (dl - r_t[i] - r_k[i] * inv_t[i]) * inv_w[i];
                let ds = -r_i[i] - a + dt;
                let dk = -(r_k[i] + k[i] * dt) * inv_t[i];
                (ds_out[i], dl_out[i], dt_out[i], dk_out[i]) = (ds, dl, dt, dk);
                limit(s[i], ds, &mut alpha.0);
                limit(t[i], dt, &mut alpha.0);
                limit(l[i], dl, &mut alpha.1);
                limit(k[i], dk, &mut alpha.1);
            }
        }
    }

    /// `Σ (s + αΔs)(λ + αΔλ) + (t + αΔt)(κ + αΔκ)`.
    pub fn complementarity_after(&self, alpha: f64) -> f64 {
        let mut sum = 0.0;
        for i in 0..self.count {
            sum += (self.s[i] + alpha * self.ds[i]) * (self.lambda[i] + alpha * self.dlambda[i])
                + (self.t[i] + alpha * self.dt[i]) * (self.kappa[i] + alpha * self.dkappa[i]);
        }
        sum
    }

    /// The coefficients `(Σ sΔλ + λΔs + tΔκ + κΔt, Σ ΔsΔλ + ΔtΔκ)` of
    /// [`SoftSides::complementarity_after`] as a quadratic in `α` (its slope at `α = 0` and
    /// its curvature).
    pub fn complementarity_slope_curvature(&self) -> (f64, f64) {
        let (mut slope, mut curvature) = (0.0, 0.0);
        for i in 0..self.count {
            slope += self.s[i] * self.dlambda[i]
                + self.lambda[i] * self.ds[i]
                + self.t[i] * self.dkappa[i]
                + self.kappa[i] * self.dt[i];
            curvature += self.ds[i] * self.dlambda[i] + self.dt[i] * self.dkappa[i];
        }
        (slope, curvature)
    }

    /// `Σ sλ + tκ`.
    pub fn complementarity(&self) -> f64 {
        (0..self.count)
            .map(|i| self.s[i] * self.lambda[i] + self.t[i] * self.kappa[i])
            .sum()
    }

    /// `(s, λ, t, κ) += α (Δs, Δλ, Δt, Δκ)`.
    pub fn take_step(&mut self, alpha: f64) {
        let m = self.count;
        for (x, dx) in [
            (&mut self.s, &self.ds),
            (&mut self.lambda, &self.dlambda),
            (&mut self.t, &self.dt),
            (&mut self.kappa, &self.dkappa),
        ] {
            for (x, dx) in x[..m].iter_mut().zip(&dx[..m]) {
                *x += alpha * dx;
            }
        }
    }

    /// Whether every multiplier and slack is finite.
    pub fn finite(&self) -> bool {
        let m = self.count;
        [&self.lambda, &self.kappa, &self.t]
            .iter()
            .all(|v| v[..m].iter().all(|x| x.is_finite()))
    }

    /// `bᵀλ` over the soft sides (their part of a Farkas certificate's value).
    pub fn farkas_value(&self) -> f64 {
        (0..self.count)
            .map(|i| self.bound[i] * self.lambda[i])
            .sum()
    }

    /// Calls `f(part, subject, σλ)` for every side (the signed multipliers).
    pub fn output(&self, mut f: impl FnMut(usize, usize, f64)) {
        for (part, range) in self.ranges().into_iter().enumerate() {
            for i in range {
                f(part, self.subject[i], self.sign[i] * self.lambda[i]);
            }
        }
    }
}
