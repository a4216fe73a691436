//! Consistency checks of a [`ModelIr`] before code generation: the front end should never
//! hand over a model that fails them, but generated code that reads `u` in a terminal kernel
//! would not compile, so the back end says precisely what is wrong instead.

use super::CodegenError;
use crate::ir::{Graph, Input, ModelIr, Node, NodeId, TimeDomain};

/// Which inputs a model function may read.
#[derive(Clone, Copy)]
enum Scope {
    Stage,
    Terminal,
}

/// Checks sizes and the inputs each function reads.
pub fn validate(model: &ModelIr) -> Result<(), CodegenError> {
    let d = model.dims;
    let bad = |m: String| Err(CodegenError::InvalidModel(m));
    if model.dynamics.len() != d.nx {
        return bad(format!(
            "the dynamics have {} outputs but the model has {} states",
            model.dynamics.len(),
            d.nx
        ));
    }
    if model.path_constraints.len() != d.ng {
        return bad(format!(
            "{} path constraint expressions for NG = {}",
            model.path_constraints.len(),
            d.ng
        ));
    }
    if model.terminal_constraints.len() != d.ngt {
        return bad(format!(
            "{} terminal constraint expressions for NGT = {}",
            model.terminal_constraints.len(),
            d.ngt
        ));
    }
    if let TimeDomain::Continuous { rk4_steps: 0 } = model.time_domain {
        return bad("a continuous model needs at least one RK4 step".into());
    }
    let g = &model.graph;
    let in_graph = |id: NodeId| id.index() < g.len();
    let all: Vec<NodeId> = model
        .dynamics
        .iter()
        .chain([&model.stage_cost])
        .chain(&model.path_constraints)
        .chain(model.terminal_cost.as_ref())
        .chain(&model.terminal_constraints)
        .copied()
        .collect();
    if let Some(id) = all.iter().find(|&&id| !in_graph(id)) {
        return bad(format!("root {id:?} is not a node of the model's graph"));
    }
    let stage: Vec<NodeId> = model
        .dynamics
        .iter()
        .chain([&model.stage_cost])
        .chain(&model.path_constraints)
        .copied()
        .collect();
    check_inputs(g, &stage, model, Scope::Stage, "stage functions")?;
    let terminal: Vec<NodeId> = model
        .terminal_cost
        .iter()
        .chain(&model.terminal_constraints)
        .copied()
        .collect();
    check_inputs(g, &terminal, model, Scope::Terminal, "terminal functions")
}

fn check_inputs(
    g: &Graph,
    roots: &[NodeId],
    model: &ModelIr,
    scope: Scope,
    what: &str,
) -> Result<(), CodegenError> {
    let d = model.dims;
    for id in g.reachable(roots) {
        let Node::Input(input) = g.node(id) else {
            continue;
        };
        let ok = match (input, scope) {
            (Input::State(i), _) => (i as usize) < d.nx,
            (Input::Param(i), _) => (i as usize) < d.np,
            (Input::Control(i), Scope::Stage) => (i as usize) < d.nu,
            (Input::Control(_), Scope::Terminal) => false,
            (
                Input::Dt
                | Input::Sigma
                | Input::DynamicsMultiplier(_)
                | Input::ConstraintMultiplier(_),
                _,
            ) => false,
        };
        if !ok {
            return Err(CodegenError::InvalidModel(format!(
                "the {what} read {input:?}, which is not one of their inputs (NX = {}, NU = {}, NP = {})",
                d.nx, d.nu, d.np
            )));
        }
    }
    Ok(())
}
