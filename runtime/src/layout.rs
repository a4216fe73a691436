//! Where each stage's variables live in the stacked multiple-shooting vector.
//!
//! The decision variable of the discretised OCP (thesis eq. 2.10) is
//!
//! ```text
//! w = (x_0, u_0, x_1, u_1, …, x_{N−1}, u_{N−1}, x_N) ∈ ℝ^{N·(NX+NU) + NX}
//! ```
//!
//! so stage `k < N` owns the contiguous block `z_k = (x_k, u_k)` starting at `k·(NX+NU)`
//! and the terminal state `x_N` closes the vector. Every buffer of the solver that is
//! indexed "per variable" (iterate, step, gradient, bounds, bound multipliers) uses this
//! layout, so that stage `k`'s slices can be handed to the model kernels without copying.

use core::ops::Range;

use crate::model::Model;

/// Dimensions of an optimal control problem over `horizon` stages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OcpDims {
    /// Number of shooting intervals `N`.
    pub horizon: usize,
    /// Number of states `NX`.
    pub nx: usize,
    /// Number of controls `NU`.
    pub nu: usize,
    /// Number of parameters per stage `NP`.
    pub np: usize,
    /// Number of path constraints per stage `NG`.
    pub ng: usize,
    /// Number of terminal constraints `NGT`.
    pub ngt: usize,
}

impl OcpDims {
    /// The dimensions of model `M` over `horizon` intervals.
    pub fn of<M: Model>(horizon: usize) -> Self {
        Self {
            horizon,
            nx: M::NX,
            nu: M::NU,
            np: M::NP,
            ng: M::NG,
            ngt: M::NGT,
        }
    }

    /// Length `NX + NU` of a stage variable `z_k = (x_k, u_k)`.
    pub fn nz(&self) -> usize {
        self.nx + self.nu
    }

    /// Length `N·(NX+NU) + NX` of the stacked variable `w`.
    pub fn n_variables(&self) -> usize {
        self.horizon * self.nz() + self.nx
    }

    /// Range of `x_k` in `w`, for `k = 0..=N`.
    pub fn x(&self, k: usize) -> Range<usize> {
        let start = k * self.nz();
        start..start + self.nx
    }

    /// Range of `u_k` in `w`, for `k = 0..N`.
    pub fn u(&self, k: usize) -> Range<usize> {
        let start = k * self.nz() + self.nx;
        start..start + self.nu
    }

    /// Range of `z_k = (x_k, u_k)` in `w`, for `k = 0..N`.
    pub fn z(&self, k: usize) -> Range<usize> {
        let start = k * self.nz();
        start..start + self.nz()
    }

    /// Range of stage `k`'s block in a buffer holding `len` entries per stage.
    pub fn block(k: usize, len: usize) -> Range<usize> {
        k * len..(k + 1) * len
    }

    /// Number of equality rows of the QP: the initial condition and `N` dynamics blocks.
    pub fn n_equalities(&self) -> usize {
        (self.horizon + 1) * self.nx
    }

    /// Number of *constraint rows*: every variable of `w` (its bounds), then the path
    /// constraints stage after stage (`N·NG`), then the terminal constraints (`NGT`). The
    /// layout of the per-constraint soft-constraint data.
    pub fn n_rows(&self) -> usize {
        self.n_variables() + self.horizon * self.ng + self.ngt
    }

    /// Length of the per-stage Hessian storage: `N` blocks of `(NX+NU)²` and one `NX²`.
    pub fn hessian_len(&self) -> usize {
        self.horizon * self.nz() * self.nz() + self.nx * self.nx
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_blocks_tile_the_stacked_vector() {
        let d = OcpDims {
            horizon: 3,
            nx: 2,
            nu: 1,
            np: 0,
            ng: 0,
            ngt: 0,
        };
        assert_eq!(d.n_variables(), 11);
        assert_eq!(d.x(0), 0..2);
        assert_eq!(d.u(0), 2..3);
        assert_eq!(d.x(1), 3..5);
        assert_eq!(d.z(2), 6..9);
        assert_eq!(d.x(3), 9..11);
    }
}
