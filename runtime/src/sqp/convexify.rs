//! Making each Hessian block of the QP positive semidefinite.
//!
//! The Hessian of the Lagrangian of the multiple-shooting NLP is block diagonal: one
//! `(NX+NU)²` block per stage and an `NX²` terminal block. A block is convex exactly when
//! each connected component of its sparsity graph (variables as nodes, structural
//! non-zeros as edges) is, and the eigenvectors of a component stay within it, so each
//! component is decomposed on its own. This keeps the modified block inside the
//! *component closure* of the model's pattern — which is therefore the pattern the QP
//! reserves — and makes the eigen-decompositions smaller.

use crate::prelude::*;

use super::settings::Regularization;
use crate::linalg::SymmetricKernels;
use crate::model::Sparsity;

/// The connected components of an `n × n` symmetric sparsity pattern.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Components {
    n: usize,
    /// Variables of all components, component after component, each sorted.
    members: Vec<usize>,
    /// `members[starts[c]..starts[c+1]]` is component `c`.
    starts: Vec<usize>,
}

impl Components {
    /// Components of the graph with an edge for each listed entry of `pattern`
    /// (`n × n`, symmetric).
    pub fn of(pattern: &Sparsity, n: usize) -> Self {
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        for (r, c) in pattern.entries(n, n, true) {
            let (a, b) = (find(&mut parent, r), find(&mut parent, c));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
        let roots: Vec<usize> = (0..n).map(|i| find(&mut parent, i)).collect();
        let mut members = Vec::with_capacity(n);
        let mut starts = vec![0];
        for root in 0..n {
            if roots[root] != root {
                continue;
            }
            members.extend((0..n).filter(|&i| roots[i] == root));
            starts.push(members.len());
        }
        Self { n, members, starts }
    }

    /// The components, each as its sorted list of variables.
    pub fn iter(&self) -> impl Iterator<Item = &[usize]> {
        self.starts.windows(2).map(|w| &self.members[w[0]..w[1]])
    }

    /// Size of the largest component.
    pub fn largest(&self) -> usize {
        self.iter().map(<[usize]>::len).max().unwrap_or(0)
    }

    /// Upper-triangular entries of the component closure (every pair within a component,
    /// including the diagonal), sorted by column, then row.
    pub fn closure(&self) -> Vec<(usize, usize)> {
        let mut comp = vec![0; self.n];
        for (c, m) in self.iter().enumerate() {
            for &i in m {
                comp[i] = c;
            }
        }
        let mut out = Vec::new();
        for c in 0..self.n {
            for r in 0..=c {
                if comp[r] == comp[c] {
                    out.push((r, c));
                }
            }
        }
        out
    }
}

/// Upper-triangular pattern `pattern ∪ diagonal`, sorted by column, then row.
pub fn with_diagonal(pattern: &Sparsity, n: usize) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = pattern
        .entries(n, n, true)
        .map(|(r, c)| (r.min(c), r.max(c)))
        .chain((0..n).map(|i| (i, i)))
        .collect();
    out.sort_by_key(|&(r, c)| (c, r));
    out.dedup();
    out
}

/// Zeroes the off-diagonal entries of the rows and columns of the `n × n` column-major
/// `block` whose variables `i` are fixed (`fixed(i)`: `lower = upper`), and replaces their
/// diagonal by its absolute value: a fixed variable's step is fixed, so its couplings only
/// set its own bound multiplier and must not be mirrored into the free variables' block
/// (see `sqp::convexify`).
pub fn decouple_fixed(block: &mut [f64], n: usize, fixed: impl Fn(usize) -> bool) {
    for i in (0..n).filter(|&i| fixed(i)) {
        for j in (0..n).filter(|&j| j != i) {
            block[i + j * n] = 0.0;
            block[j + i * n] = 0.0;
        }
        block[i + i * n] = block[i + i * n].abs();
    }
}

/// Regularises the blocks of one size with preallocated scratch space.
#[derive(Clone, Debug)]
pub struct BlockConvexifier {
    n: usize,
    components: Components,
    /// The eigen-decomposition and Cholesky test of each component's order, chosen once
    /// here rather than on every call (see `crate::linalg`).
    kernels: Vec<SymmetricKernels>,
    sub: Vec<f64>,
    vectors: Vec<f64>,
    lambda: Vec<f64>,
    work: Vec<f64>,
    /// Scratch of the Cholesky test (`m² + m`).
    rebuilt: Vec<f64>,
}

impl BlockConvexifier {
    /// Scratch space for `n × n` blocks with the given pattern, and the kernels of its
    /// components' orders.
    pub fn new(pattern: &Sparsity, n: usize) -> Self {
        let components = Components::of(pattern, n);
        let m = components.largest();
        let kernels = components
            .iter()
            .map(|members| SymmetricKernels::new(members.len()))
            .collect();
        Self {
            n,
            components,
            kernels,
            sub: vec![0.0; m * m],
            vectors: vec![0.0; m * m],
            lambda: vec![0.0; m],
            work: vec![0.0; m],
            rebuilt: vec![0.0; m * m + m],
        }
    }

    /// The components of the block pattern.
    pub fn components(&self) -> &Components {
        &self.components
    }

    /// Makes the full-storage, column-major `n × n` symmetric `block` positive
    /// semidefinite component by component (see [`Regularization`]); components whose
    /// smallest eigenvalue is non-negative are not touched. Returns whether anything
    /// changed. Expects finite entries.
    pub fn apply(&mut self, block: &mut [f64], rule: Regularization, min_eigenvalue: f64) -> bool {
        if rule == Regularization::None {
            return false;
        }
        let n = self.n;
        let mut changed = false;
        for c in 0..self.components.starts.len() - 1 {
            let members =
                &self.components.members[self.components.starts[c]..self.components.starts[c + 1]];
            let m = members.len();
            let kernels = self.kernels[c];
            // Most blocks are positive definite; a Cholesky factorisation proves it at a
            // fraction of the cost of the eigen-decomposition. A component of every
            // variable (`members = 0..n`) is the block itself, tested without a copy.
            if m == n {
                if kernels.is_positive_definite(block, &mut self.rebuilt) {
                    continue;
                }
                self.sub[..n * n].copy_from_slice(&block[..n * n]);
            } else {
                for (j, &gj) in members.iter().enumerate() {
                    for (i, &gi) in members.iter().enumerate() {
                        self.sub[i + j * m] = block[gi + gj * n];
                    }
                }
                if kernels.is_positive_definite(&self.sub, &mut self.rebuilt) {
                    continue;
                }
            }
            let scale = self.sub[..m * m].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if !kernels.symmetric_eigen(
                &self.sub,
                &mut self.vectors,
                &mut self.lambda,
                &mut self.work,
            ) {
                // Cannot happen for finite input; leave the block to the QP backend.
                continue;
            }
            // Rounding makes the eigenvalues of a semidefinite matrix come out as tiny
            // negatives; those are not negative curvature.
            let negligible = 64.0 * f64::EPSILON * scale;
            if self.lambda[..m].iter().all(|&l| l >= -negligible) {
                continue;
            }
            // `V Λ̃ Vᵀ = H + Σ_k (λ̃_k − λ_k) v_k v_kᵀ`: only the eigenpairs the rule changes
            // (the negative and the too small ones, usually a few) are added to the
            // block, `O(m²)` each instead of the `O(m³)` of rebuilding it from all pairs.
            for k in 0..m {
                let l = self.lambda[k];
                let modified = match rule {
                    Regularization::Mirror => l.abs().max(min_eigenvalue),
                    Regularization::Clip => l.max(min_eigenvalue),
                    Regularization::None => l,
                };
                let c = modified - l;
                if c == 0.0 {
                    continue;
                }
                let v = &self.vectors[k * m..(k + 1) * m];
                for (j, &gj) in members.iter().enumerate() {
                    let cj = c * v[j];
                    for (i, &gi) in members.iter().enumerate().take(j + 1) {
                        let update = cj * v[i];
                        block[gi + gj * n] += update;
                        if i != j {
                            block[gj + gi * n] += update;
                        }
                    }
                }
            }
            changed = true;
        }
        changed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PATTERN: Sparsity = Sparsity::Entries(&[(0, 0), (0, 2), (1, 1), (2, 2)]);

    #[test]
    fn components_and_closure_follow_the_pattern() {
        let c = Components::of(&PATTERN, 4);
        let comps: Vec<&[usize]> = c.iter().collect();
        assert_eq!(comps, vec![&[0, 2][..], &[1][..], &[3][..]]);
        assert_eq!(c.closure(), vec![(0, 0), (1, 1), (0, 2), (2, 2), (3, 3)]);
        assert_eq!(
            with_diagonal(&PATTERN, 4),
            vec![(0, 0), (1, 1), (0, 2), (2, 2), (3, 3)]
        );
    }

    #[test]
    fn mirroring_flips_negative_curvature_and_keeps_convex_components() {
        // Component {0, 2}: [[1, 2], [2, 1]] has eigenvalues 3 and −1; {1}: 5 (convex).
        let mut h = vec![0.0; 16];
        h[0] = 1.0;
        h[2 * 4 + 2] = 1.0;
        h[2 * 4] = 2.0;
        h[2] = 2.0;
        h[4 + 1] = 5.0;
        let mut conv = BlockConvexifier::new(&PATTERN, 4);
        assert!(conv.apply(&mut h, Regularization::Mirror, 1e-8));
        // Mirrored: eigenvalues 3 and 1 with the same eigenvectors (1,1)/√2, (1,−1)/√2:
        // [[2, 1], [1, 2]].
        for (i, want) in [(0, 2.0), (2, 1.0), (8, 1.0), (10, 2.0), (5, 5.0)] {
            assert!((h[i] - want).abs() < 1e-12, "entry {i}: {} vs {want}", h[i]);
        }
        let before = h.clone();
        assert!(!conv.apply(&mut h, Regularization::Mirror, 1e-8));
        assert_eq!(h, before);
    }

    #[test]
    fn clipping_removes_negative_curvature() {
        let mut h = vec![1.0, 2.0, 2.0, 1.0];
        let mut conv = BlockConvexifier::new(&Sparsity::Dense, 2);
        assert!(conv.apply(&mut h, Regularization::Clip, 0.0));
        // Eigenvalues 3 (kept) and 0 (clipped): 3·(1,1)(1,1)ᵀ/2.
        for v in &h {
            assert!((v - 1.5).abs() < 1e-12);
        }
    }
}
