//! The primal-dual iterate and its initialisation (cold start, shifted warm start).

use crate::prelude::*;

use crate::layout::OcpDims;
use crate::model::Model;
use crate::ocp::Ocp;
use crate::qp::QpSolution;

/// How [`Iterate::shift`] fills the stage that enters the horizon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tail {
    /// The last control and state are duplicated.
    Duplicate,
    /// The last control is duplicated, the last state is `f(x_{N−1}, u_{N−1})`.
    Propagate,
    /// The controls become `(u_1, …, u_{N−2}, u_{N−2}, u_{N−1})`: the old last control stays
    /// last, the penultimate one is repeated, and `x_{N−1}`, `x_N` are propagated (as
    /// [`Tail::Propagate`] for `N = 1`).
    RepeatPenultimate,
}

/// Primal variables and multipliers, in the layouts of [`crate::layout`] and
/// [`crate::qp`] (signed inequality multipliers).
#[derive(Clone, Debug, PartialEq)]
pub struct Iterate {
    /// The stacked variable `w`.
    pub w: Vec<f64>,
    /// `λ_0, …, λ_N` (`(N+1)·NX`).
    pub equality: Vec<f64>,
    /// Bound multipliers, one per variable.
    pub bounds: Vec<f64>,
    /// Path constraint multipliers (`N·NG`).
    pub path: Vec<f64>,
    /// Terminal constraint multipliers (`NGT`).
    pub terminal: Vec<f64>,
}

/// Absolute bounds of every variable and constraint, with `±∞` for "none".
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    /// Lower bounds of `w` (`−∞` on `x_0`).
    pub lower: Vec<f64>,
    /// Upper bounds of `w`.
    pub upper: Vec<f64>,
    /// Lower bounds of the path constraints (`N·NG`).
    pub path_lower: Vec<f64>,
    /// Upper bounds of the path constraints.
    pub path_upper: Vec<f64>,
    /// Lower bounds of the terminal constraints.
    pub terminal_lower: Vec<f64>,
    /// Upper bounds of the terminal constraints.
    pub terminal_upper: Vec<f64>,
    /// The soft-constraint weights per constraint row ([`OcpDims::n_rows`]): `[z_lower,
    /// z_upper, Z_lower, Z_upper]`, `+∞` on hard sides.
    pub soft: [Vec<f64>; 4],
    /// The hard variable bounds (soft sides `∓∞`): what iterates are projected onto.
    pub hard_lower: Vec<f64>,
    /// The hard upper variable bounds.
    pub hard_upper: Vec<f64>,
    /// Whether any side is soft (the penalty's terms are skipped otherwise).
    pub any_soft: bool,
}

impl Bounds {
    /// The bounds of `ocp`, flattened.
    pub fn of<M: Model>(ocp: &Ocp<M>) -> Self {
        let d = ocp.dims();
        let n = d.n_variables();
        let mut lower = vec![f64::NEG_INFINITY; n];
        let mut upper = vec![f64::INFINITY; n];
        ocp.variable_bounds(&mut lower, &mut upper);
        let mut path_lower = Vec::with_capacity(d.horizon * d.ng);
        let mut path_upper = Vec::with_capacity(d.horizon * d.ng);
        for k in 0..d.horizon {
            let (lo, hi) = ocp.path_bounds_of(k);
            path_lower.extend_from_slice(lo);
            path_upper.extend_from_slice(hi);
        }
        let (tl, tu) = ocp.terminal_bounds_of();
        let mut b = Self {
            hard_lower: lower.clone(),
            hard_upper: upper.clone(),
            lower,
            upper,
            path_lower,
            path_upper,
            terminal_lower: tl.to_vec(),
            terminal_upper: tu.to_vec(),
            soft: ocp.soft_weights().map(<[f64]>::to_vec),
            any_soft: false,
        };
        b.harden();
        b
    }

    /// `hard_lower`, `hard_upper` from the bounds and the soft sides.
    fn harden(&mut self) {
        self.any_soft = self.soft[..2].iter().flatten().any(|w| w.is_finite());
        for i in 0..self.lower.len() {
            self.hard_lower[i] = if self.soft[0][i].is_finite() {
                f64::NEG_INFINITY
            } else {
                self.lower[i]
            };
            self.hard_upper[i] = if self.soft[1][i].is_finite() {
                f64::INFINITY
            } else {
                self.upper[i]
            };
        }
    }

    /// Whether side `upper` of constraint row `row` ([`OcpDims::n_rows`]) is soft.
    #[inline]
    pub fn is_soft(&self, row: usize, upper: bool) -> bool {
        self.soft[usize::from(upper)][row].is_finite()
    }

    /// Copies the bounds of `ocp` (of the same dimensions) in place.
    pub fn refresh<M: Model>(&mut self, ocp: &Ocp<M>) {
        let d = ocp.dims();
        ocp.variable_bounds(&mut self.lower, &mut self.upper);
        for k in 0..d.horizon {
            let (lo, hi) = ocp.path_bounds_of(k);
            self.path_lower[OcpDims::block(k, d.ng)].copy_from_slice(lo);
            self.path_upper[OcpDims::block(k, d.ng)].copy_from_slice(hi);
        }
        let (tl, tu) = ocp.terminal_bounds_of();
        self.terminal_lower.copy_from_slice(tl);
        self.terminal_upper.copy_from_slice(tu);
        for (out, w) in self.soft.iter_mut().zip(ocp.soft_weights()) {
            out.copy_from_slice(w);
        }
        self.harden();
    }

    /// Projects `w` onto the hard variable bounds (soft sides are not projected onto: the
    /// iterate may violate them, at a price).
    pub fn clamp(&self, w: &mut [f64]) {
        for ((v, &lo), &hi) in w.iter_mut().zip(&self.hard_lower).zip(&self.hard_upper) {
            *v = v.clamp(lo, hi);
        }
    }
}

impl Iterate {
    /// Zeroed storage.
    pub fn new(d: &OcpDims) -> Self {
        Self {
            w: vec![0.0; d.n_variables()],
            equality: vec![0.0; d.n_equalities()],
            bounds: vec![0.0; d.n_variables()],
            path: vec![0.0; d.horizon * d.ng],
            terminal: vec![0.0; d.ngt],
        }
    }

    /// Zeroes every multiplier.
    pub fn clear_multipliers(&mut self) {
        self.equality.fill(0.0);
        self.bounds.fill(0.0);
        self.path.fill(0.0);
        self.terminal.fill(0.0);
    }

    /// Cold start: every state `x̂`, every control zero (then projected onto the bounds),
    /// multipliers zero.
    pub fn cold(&mut self, d: &OcpDims, x0: &[f64]) {
        for k in 0..=d.horizon {
            self.w[d.x(k)].copy_from_slice(x0);
            if k < d.horizon {
                self.w[d.u(k)].fill(0.0);
            }
        }
        self.clear_multipliers();
    }

    /// Moves the primal-dual iterate one stage forward: stage `k` takes stage `k+1`'s
    /// values, and `tail` fills the stage that enters the horizon (see [`Tail`]).
    /// `scratch` needs `NX` entries.
    pub fn shift<M: Model>(&mut self, ocp: &Ocp<M>, tail: Tail, scratch: &mut [f64]) {
        let d = ocp.dims();
        let (nx, nz, n) = (d.nx, d.nz(), d.horizon);
        if tail == Tail::RepeatPenultimate && n >= 2 {
            // z_0..z_{N−3} ← z_1..z_{N−2} (z_{N−2} stays), then x_{N−2} ← x_{N−1}: the
            // controls are (u_1, …, u_{N−2}, u_{N−2}, u_{N−1}).
            shift_blocks(&mut self.w[..(n - 1) * nz], nz);
            shift_blocks(&mut self.bounds[..(n - 1) * nz], nz);
            for v in [&mut self.w, &mut self.bounds] {
                v.copy_within(d.x(n - 1), d.x(n - 2).start);
                // x_{N−1}'s multipliers (and its state, if the propagation fails) from x_N.
                v.copy_within(d.x(n), d.x(n - 1).start);
            }
            self.propagate(ocp, n - 2, scratch);
            self.propagate(ocp, n - 1, scratch);
            // λ_{k+1} belongs to stage k's dynamics: λ_1..λ_{N−2} ← λ_2..λ_{N−1}, λ_{N−1}
            // and λ_N stay; the path multipliers follow their stages.
            shift_blocks(&mut self.equality[nx..n * nx], nx);
            shift_blocks(&mut self.path[..(n - 1) * d.ng], d.ng);
            return;
        }
        // Stage blocks z_0..z_{N−2} ← z_1..z_{N−1}, then x_{N−1} ← x_N (u_{N−1} stays).
        shift_blocks(&mut self.w[..n * nz], nz);
        shift_blocks(&mut self.bounds[..n * nz], nz);
        let (head, x_n) = self.w.split_at_mut(n * nz);
        head[(n - 1) * nz..(n - 1) * nz + nx].copy_from_slice(x_n);
        let (head, nu_n) = self.bounds.split_at_mut(n * nz);
        head[(n - 1) * nz..(n - 1) * nz + nx].copy_from_slice(nu_n);
        if tail != Tail::Duplicate {
            self.propagate(ocp, n - 1, scratch);
        }
        // λ_1..λ_N belong to the dynamics of stages 0..N−1; λ_0 (the initial condition)
        // is recomputed from stationarity at every evaluation.
        shift_blocks(&mut self.equality[nx..], nx);
        shift_blocks(&mut self.path, d.ng);
    }

    /// `x_{k+1} = f(x_k, u_k, p_k)` if that is finite (else `x_{k+1}` is left as it is).
    fn propagate<M: Model>(&mut self, ocp: &Ocp<M>, k: usize, scratch: &mut [f64]) {
        let d = ocp.dims();
        let z = &self.w[d.z(k)];
        ocp.model().dynamics(
            &z[..d.nx],
            &z[d.nx..],
            ocp.stage_params_of(k),
            ocp.interval(),
            scratch,
        );
        if scratch.iter().all(|v| v.is_finite()) {
            self.w[d.x(k + 1)].copy_from_slice(scratch);
        }
    }

    /// Zeroes multipliers that belong to absent bound sides (after a shift moved them
    /// onto stages with different bounds), and the bound multipliers of `x_0`.
    pub fn sanitize(&mut self, d: &OcpDims, b: &Bounds) {
        self.bounds[d.x(0)].fill(0.0);
        drop_absent(&mut self.bounds, &b.lower, &b.upper);
        drop_absent(&mut self.path, &b.path_lower, &b.path_upper);
        drop_absent(&mut self.terminal, &b.terminal_lower, &b.terminal_upper);
    }

    /// `self ← self + α (step, qp duals − self duals)`: the primal step and the convex
    /// combination of old and QP multipliers.
    pub fn take_step(&mut self, alpha: f64, qp: &QpSolution) {
        for (w, s) in self.w.iter_mut().zip(&qp.step) {
            *w += alpha * s;
        }
        blend(&mut self.equality, &qp.equality, alpha);
        blend(&mut self.bounds, &qp.bounds, alpha);
        blend(&mut self.path, &qp.path, alpha);
        blend(&mut self.terminal, &qp.terminal, alpha);
    }
}

/// Shifts the `len`-sized blocks of `v` one block towards the front; the last block is
/// kept (duplicated).
fn shift_blocks(v: &mut [f64], len: usize) {
    if len > 0 && v.len() > len {
        v.copy_within(len.., 0);
    }
}

fn blend(old: &mut [f64], new: &[f64], alpha: f64) {
    for (o, n) in old.iter_mut().zip(new) {
        *o += alpha * (n - *o);
    }
}

fn drop_absent(nu: &mut [f64], lower: &[f64], upper: &[f64]) {
    for ((v, lo), hi) in nu.iter_mut().zip(lower).zip(upper) {
        if (*v > 0.0 && hi.is_infinite()) || (*v < 0.0 && lo.is_infinite()) {
            *v = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_shift_forward_and_the_last_is_duplicated() {
        let mut v = vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        shift_blocks(&mut v, 2);
        assert_eq!(v, vec![3.0, 4.0, 5.0, 6.0, 5.0, 6.0]);
    }
}
