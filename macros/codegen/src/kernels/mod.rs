//! Kernel assembly: which expressions each method of the `Model` trait computes and where it
//! stores them.
//!
//! A [`Kernel`] is one trait method: its output buffers and a list of `(target, root)` pairs.
//! The individual kernels (`dynamics`, `dynamics_jacobian`, …) and the fused ones
//! (`stage_values`, `stage_derivatives`, `terminal_derivatives`) are assembled from the same
//! [`StageFunctions`] and [`TerminalFunctions`], so the fused kernels compute exactly the
//! expressions of the individual ones; all outputs of one kernel are then simplified together
//! (e-graph pass 2) and lowered as one program, which computes shared subexpressions once.
//!
//! Storage follows the trait: dense, column-major, every entry written (structural zeros
//! included, as the literal `0`); a Hessian's upper-triangular entry `(i, k)` is stored at
//! both `(i, k)` and `(k, i)`.

use crate::diff::SymmetricMatrix;
use crate::ir::NodeId;

/// The methods of the `Model` trait that the generator implements.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum KernelKind {
    /// `dynamics(x, u, p, dt, out)`: `x⁺`.
    Dynamics,
    /// `dynamics_jacobian(x, u, p, dt, out)`: `[∂f/∂x | ∂f/∂u]`.
    DynamicsJacobian,
    /// `stage_cost(x, u, p, dt) -> ℓ`.
    StageCost,
    /// `stage_cost_gradient(x, u, p, dt, out)`: `∇_(x,u) ℓ`.
    StageCostGradient,
    /// `path_constraints(x, u, p, dt, out)`: `g`.
    PathConstraints,
    /// `path_constraints_jacobian(x, u, p, dt, out)`: `∂g/∂(x,u)`.
    PathConstraintsJacobian,
    /// `lagrangian_hessian(x, u, p, dt, sigma, mu, nu, out)`: `∇²(σℓ + μᵀf + νᵀg)`.
    LagrangianHessian,
    /// `terminal_cost(x, p) -> F`.
    TerminalCost,
    /// `terminal_cost_gradient(x, p, out)`: `∇_x F`.
    TerminalCostGradient,
    /// `terminal_constraints(x, p, out)`: `g_T`.
    TerminalConstraints,
    /// `terminal_constraints_jacobian(x, p, out)`: `∂g_T/∂x`.
    TerminalConstraintsJacobian,
    /// `terminal_lagrangian_hessian(x, p, sigma, nu, out)`: `∇²_x(σF + νᵀg_T)`.
    TerminalLagrangianHessian,
    /// `stage_values(x, u, p, dt, dynamics, constraints) -> ℓ`.
    StageValues,
    /// `stage_derivatives(x, u, p, dt, sigma, mu, nu, out) -> ℓ`.
    StageDerivatives,
    /// `terminal_derivatives(x, p, sigma, nu, out) -> F`.
    TerminalDerivatives,
}

impl KernelKind {
    /// Every kernel, in the order they are emitted and reported.
    pub const ALL: [KernelKind; 15] = [
        KernelKind::Dynamics,
        KernelKind::DynamicsJacobian,
        KernelKind::StageCost,
        KernelKind::StageCostGradient,
        KernelKind::PathConstraints,
        KernelKind::PathConstraintsJacobian,
        KernelKind::LagrangianHessian,
        KernelKind::TerminalCost,
        KernelKind::TerminalCostGradient,
        KernelKind::TerminalConstraints,
        KernelKind::TerminalConstraintsJacobian,
        KernelKind::TerminalLagrangianHessian,
        KernelKind::StageValues,
        KernelKind::StageDerivatives,
        KernelKind::TerminalDerivatives,
    ];

    /// The name of the trait method.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::Dynamics => "dynamics",
            KernelKind::DynamicsJacobian => "dynamics_jacobian",
            KernelKind::StageCost => "stage_cost",
            KernelKind::StageCostGradient => "stage_cost_gradient",
            KernelKind::PathConstraints => "path_constraints",
            KernelKind::PathConstraintsJacobian => "path_constraints_jacobian",
            KernelKind::LagrangianHessian => "lagrangian_hessian",
            KernelKind::TerminalCost => "terminal_cost",
            KernelKind::TerminalCostGradient => "terminal_cost_gradient",
            KernelKind::TerminalConstraints => "terminal_constraints",
            KernelKind::TerminalConstraintsJacobian => "terminal_constraints_jacobian",
            KernelKind::TerminalLagrangianHessian => "terminal_lagrangian_hessian",
            KernelKind::StageValues => "stage_values",
            KernelKind::StageDerivatives => "stage_derivatives",
            KernelKind::TerminalDerivatives => "terminal_derivatives",
        }
    }

    /// Whether the kernel is evaluated at the end of the horizon (arguments `x, p`) rather
    /// than on a stage (arguments `x, u, p, dt`).
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            KernelKind::TerminalCost
                | KernelKind::TerminalCostGradient
                | KernelKind::TerminalConstraints
                | KernelKind::TerminalConstraintsJacobian
                | KernelKind::TerminalLagrangianHessian
                | KernelKind::TerminalDerivatives
        )
    }

    /// Whether the kernel takes Lagrange multipliers (`sigma`, `mu` on stages, `nu`).
    pub fn has_multipliers(self) -> bool {
        matches!(
            self,
            KernelKind::LagrangianHessian
                | KernelKind::TerminalLagrangianHessian
                | KernelKind::StageDerivatives
                | KernelKind::TerminalDerivatives
        )
    }

    /// Whether the method returns an `f64` (the cost).
    pub fn returns_value(self) -> bool {
        matches!(
            self,
            KernelKind::StageCost
                | KernelKind::TerminalCost
                | KernelKind::StageValues
                | KernelKind::StageDerivatives
                | KernelKind::TerminalDerivatives
        )
    }

    /// Whether the output buffers are fields of an output struct (`StageDerivatives`,
    /// `TerminalDerivatives`) passed as `out`, rather than `&mut [f64]` parameters.
    pub fn has_output_struct(self) -> bool {
        matches!(
            self,
            KernelKind::StageDerivatives | KernelKind::TerminalDerivatives
        )
    }
}

/// One output buffer of a kernel: a `&mut [f64]` parameter, or a field of the output struct.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Buffer {
    /// The parameter or field name.
    pub name: &'static str,
    /// Its length.
    pub len: usize,
}

/// Where a kernel puts one value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// `buffers[buffer][index]`.
    Buffer {
        /// Index into [`Kernel::buffers`].
        buffer: usize,
        /// Index into the buffer.
        index: usize,
    },
    /// The method's return value.
    Return,
}

/// One stored value: `target = root`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Output {
    /// Where.
    pub target: Target,
    /// What.
    pub root: NodeId,
}

/// One trait method's computation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Kernel {
    /// Which method.
    pub kind: KernelKind,
    /// Its output buffers, in parameter (or field) order.
    pub buffers: Vec<Buffer>,
    /// Every value it stores, each buffer entry exactly once.
    pub outputs: Vec<Output>,
}

impl Kernel {
    /// The roots of all outputs, in output order (with repetitions).
    pub fn roots(&self) -> Vec<NodeId> {
        self.outputs.iter().map(|o| o.root).collect()
    }

    /// The same kernel with its roots replaced by `roots` (same order), e.g. after
    /// simplification.
    pub fn with_roots(&self, roots: &[NodeId]) -> Kernel {
        assert_eq!(roots.len(), self.outputs.len());
        Kernel {
            kind: self.kind,
            buffers: self.buffers.clone(),
            outputs: self
                .outputs
                .iter()
                .zip(roots)
                .map(|(o, &root)| Output {
                    target: o.target,
                    root,
                })
                .collect(),
        }
    }
}

/// A dense matrix of nodes, column-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Matrix {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Entry `(i, j)` at `i + j * rows`.
    pub entries: Vec<NodeId>,
}

impl Matrix {
    /// The matrix with rows `rows[i][j]` (all of length `cols`).
    pub fn from_rows(rows: &[Vec<NodeId>], cols: usize) -> Self {
        let r = rows.len();
        let mut entries = Vec::with_capacity(r * cols);
        for j in 0..cols {
            for row in rows {
                entries.push(row[j]);
            }
        }
        Matrix {
            rows: r,
            cols,
            entries,
        }
    }

    /// Entries `((i, j), node)` column by column.
    pub fn iter(&self) -> impl Iterator<Item = ((usize, usize), NodeId)> + '_ {
        self.entries
            .iter()
            .enumerate()
            .map(move |(k, &id)| ((k % self.rows.max(1), k / self.rows.max(1)), id))
    }
}

/// Everything the stage kernels compute, as expressions over `(x, u, p, dt, σ, μ, ν)`.
#[derive(Clone, Debug)]
pub struct StageFunctions {
    /// `f` (the discretised `x⁺`), `NX`.
    pub dynamics: Vec<NodeId>,
    /// `[∂f/∂x | ∂f/∂u]`, `NX × (NX+NU)`.
    pub dynamics_jacobian: Matrix,
    /// `ℓ`.
    pub cost: NodeId,
    /// `∇ℓ`, `NX+NU`.
    pub cost_gradient: Vec<NodeId>,
    /// `g`, `NG`.
    pub constraints: Vec<NodeId>,
    /// `∂g/∂(x,u)`, `NG × (NX+NU)`.
    pub constraints_jacobian: Matrix,
    /// `∇²(σℓ + μᵀf + νᵀg)`, `(NX+NU)²`.
    pub hessian: SymmetricMatrix,
}

/// Everything the terminal kernels compute, as expressions over `(x, p, σ, ν)`.
#[derive(Clone, Debug)]
pub struct TerminalFunctions {
    /// `F` (the constant `0` without a terminal cost).
    pub cost: NodeId,
    /// `∇F`, `NX`.
    pub cost_gradient: Vec<NodeId>,
    /// `g_T`, `NGT`.
    pub constraints: Vec<NodeId>,
    /// `∂g_T/∂x`, `NGT × NX`.
    pub constraints_jacobian: Matrix,
    /// `∇²(σF + νᵀg_T)`, `NX²`.
    pub hessian: SymmetricMatrix,
}

/// Collects a kernel's buffers and outputs.
struct Builder {
    kind: KernelKind,
    buffers: Vec<Buffer>,
    outputs: Vec<Output>,
}

impl Builder {
    fn new(kind: KernelKind) -> Self {
        Builder {
            kind,
            buffers: Vec::new(),
            outputs: Vec::new(),
        }
    }

    fn buffer(&mut self, name: &'static str, len: usize) -> usize {
        self.buffers.push(Buffer { name, len });
        self.buffers.len() - 1
    }

    fn vector(&mut self, name: &'static str, values: &[NodeId]) -> &mut Self {
        let buffer = self.buffer(name, values.len());
        for (index, &root) in values.iter().enumerate() {
            self.outputs.push(Output {
                target: Target::Buffer { buffer, index },
                root,
            });
        }
        self
    }

    fn matrix(&mut self, name: &'static str, m: &Matrix) -> &mut Self {
        self.vector(name, &m.entries)
    }

    /// Column-major `n × n`, each upper entry stored at `(i, k)` and mirrored to `(k, i)`.
    fn symmetric(&mut self, name: &'static str, h: &SymmetricMatrix) -> &mut Self {
        let n = h.n();
        let buffer = self.buffer(name, n * n);
        for (i, k, root) in h.upper() {
            self.outputs.push(Output {
                target: Target::Buffer {
                    buffer,
                    index: i + k * n,
                },
                root,
            });
            if i != k {
                self.outputs.push(Output {
                    target: Target::Buffer {
                        buffer,
                        index: k + i * n,
                    },
                    root,
                });
            }
        }
        self
    }

    fn returns(&mut self, root: NodeId) -> &mut Self {
        self.outputs.push(Output {
            target: Target::Return,
            root,
        });
        self
    }

    fn build(&mut self) -> Kernel {
        Kernel {
            kind: self.kind,
            buffers: std::mem::take(&mut self.buffers),
            outputs: std::mem::take(&mut self.outputs),
        }
    }
}

/// All kernels of [`KernelKind::ALL`], in that order.
pub fn assemble(stage: &StageFunctions, terminal: &TerminalFunctions) -> Vec<Kernel> {
    KernelKind::ALL
        .iter()
        .map(|&kind| {
            let mut b = Builder::new(kind);
            match kind {
                KernelKind::Dynamics => b.vector("out", &stage.dynamics),
                KernelKind::DynamicsJacobian => b.matrix("out", &stage.dynamics_jacobian),
                KernelKind::StageCost => b.returns(stage.cost),
                KernelKind::StageCostGradient => b.vector("out", &stage.cost_gradient),
                KernelKind::PathConstraints => b.vector("out", &stage.constraints),
                KernelKind::PathConstraintsJacobian => b.matrix("out", &stage.constraints_jacobian),
                KernelKind::LagrangianHessian => b.symmetric("out", &stage.hessian),
                KernelKind::TerminalCost => b.returns(terminal.cost),
                KernelKind::TerminalCostGradient => b.vector("out", &terminal.cost_gradient),
                KernelKind::TerminalConstraints => b.vector("out", &terminal.constraints),
                KernelKind::TerminalConstraintsJacobian => {
                    b.matrix("out", &terminal.constraints_jacobian)
                }
                KernelKind::TerminalLagrangianHessian => b.symmetric("out", &terminal.hessian),
                KernelKind::StageValues => b
                    .vector("dynamics", &stage.dynamics)
                    .vector("constraints", &stage.constraints)
                    .returns(stage.cost),
                KernelKind::StageDerivatives => b
                    .vector("dynamics", &stage.dynamics)
                    .matrix("dynamics_jacobian", &stage.dynamics_jacobian)
                    .vector("cost_gradient", &stage.cost_gradient)
                    .vector("constraints", &stage.constraints)
                    .matrix("constraints_jacobian", &stage.constraints_jacobian)
                    .symmetric("lagrangian_hessian", &stage.hessian)
                    .returns(stage.cost),
                KernelKind::TerminalDerivatives => b
                    .vector("cost_gradient", &terminal.cost_gradient)
                    .vector("constraints", &terminal.constraints)
                    .matrix("constraints_jacobian", &terminal.constraints_jacobian)
                    .symmetric("lagrangian_hessian", &terminal.hessian)
                    .returns(terminal.cost),
            };
            b.build()
        })
        .collect()
}
