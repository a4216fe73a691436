//! Symbolic evaluation: runs each kernel of a lowered model with its inputs as DAG leaves
//! (`x[i]` is `Input::State(i)`, `u[i]` is `Input::Control(i)`, `p[i]` is `Input::Param(i)`),
//! unrolling constant loops and inlining helper calls, and collects the outputs as scalar
//! expressions in one shared [`Graph`](crate::ir::Graph): a [`ModelIr`].
//!
//! See [`eval`] for the semantics and [`Limits`] for the bounds that keep evaluation finite.

pub mod eval;
pub mod limits;
pub mod value;

pub use limits::Limits;

use crate::front::ast::{KernelRole, ModelDef};
use crate::front::kernels::{Arg, Signatures};
use crate::ir::{Input, ModelIr, NodeId};

use eval::Evaluator;

/// Evaluates every kernel with a valid signature and assembles the model. Returns `None`
/// when something is missing or failed (the errors are in the evaluator's diagnostics);
/// kernels are evaluated even then, so that errors in all of them are reported.
pub fn build_model<'a>(
    def: &ModelDef<'a>,
    ev: &mut Evaluator<'_, 'a>,
    sigs: &Signatures,
) -> Option<ModelIr> {
    let mut dynamics: Option<Vec<NodeId>> = None;
    let mut stage_cost: Option<NodeId> = None;
    let mut terminal_cost: Option<NodeId> = None;
    let mut path_constraints: Option<Vec<NodeId>> = None;
    let mut terminal_constraints: Option<Vec<NodeId>> = None;
    for sig in &sigs.kernels {
        let args = sig
            .inputs
            .iter()
            .map(|&(arg, n)| {
                let leaf: fn(u32) -> Input = match arg {
                    Arg::State => Input::State,
                    Arg::Control => Input::Control,
                    Arg::Param => Input::Param,
                };
                ev.input_array(leaf, n)
            })
            .collect();
        let Some(value) = ev.kernel(sig.func, args) else {
            continue;
        };
        if value.is_poisoned() {
            continue;
        }
        let Some(roots) = value.reals() else {
            continue;
        };
        match sig.role {
            KernelRole::Dynamics => dynamics = Some(roots),
            KernelRole::StageCost => stage_cost = roots.first().copied(),
            KernelRole::TerminalCost => terminal_cost = roots.first().copied(),
            KernelRole::PathConstraint => path_constraints = Some(roots),
            KernelRole::TerminalConstraint => terminal_constraints = Some(roots),
        }
    }
    // Kernels whose signature is wrong for their role are still evaluated, with
    // placeholder arguments, so that the errors in their bodies are reported too.
    for k in &def.kernels {
        if !sigs.kernels.iter().any(|s| s.func == k.func) {
            ev.check_body(k.func);
        }
    }
    if ev.diag().has_errors() {
        return None;
    }
    let has = |role: KernelRole| def.kernels.iter().any(|k| k.role == role);
    let ir = ModelIr {
        name: def.name.to_string(),
        dims: sigs.dims,
        time_domain: sigs.time_domain?,
        graph: std::mem::take(&mut ev.graph),
        dynamics: dynamics?,
        stage_cost: stage_cost?,
        path_constraints: if has(KernelRole::PathConstraint) {
            path_constraints?
        } else {
            Vec::new()
        },
        terminal_cost: if has(KernelRole::TerminalCost) {
            Some(terminal_cost?)
        } else {
            None
        },
        terminal_constraints: if has(KernelRole::TerminalConstraint) {
            terminal_constraints?
        } else {
            Vec::new()
        },
    };
    Some(ir)
}

#[cfg(test)]
pub(crate) mod tests;
