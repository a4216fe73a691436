//! E-graph simplification (egg): pass 1 on a model's own outputs (normal forms, removable
//! singularities rewritten before differentiation) and pass 2 on every generated kernel
//! (all outputs under one root, bounded saturation, weighted-flop extraction).
//!
//! Until the e-graph lands, [`simplify`] is the identity: it returns the roots unchanged,
//! which is a valid (if unsimplified) result for every caller.

use crate::ir::{Graph, NodeId};

/// Which of the two passes runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    /// Pass 1, on the model's outputs before differentiation: normal forms and rewrites of
    /// removable singularities (e.g. a difference of sines over `u` into a `sinc` product).
    ModelOutputs,
    /// Pass 2, on all outputs of one kernel after differentiation: sharing and flop cost.
    Kernel,
}

/// Limits of one run. Saturation stops at whichever limit is hit first; there is no
/// wall-clock limit, so the result is deterministic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimplifySettings {
    /// Which pass.
    pub pass: Pass,
    /// Maximum number of e-nodes.
    pub node_limit: usize,
    /// Maximum number of rewrite iterations.
    pub iter_limit: usize,
}

impl SimplifySettings {
    /// Default limits for `pass`.
    pub fn for_pass(pass: Pass) -> Self {
        SimplifySettings {
            pass,
            node_limit: 20_000,
            iter_limit: 8,
        }
    }
}

/// What one run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimplifyStats {
    /// Operations reachable from the roots before.
    pub ops_before: usize,
    /// Operations reachable from the returned roots.
    pub ops_after: usize,
}

/// Simplifies the expressions `roots` of `graph`, adding the simplified nodes to `graph`,
/// and returns the new roots (same order) with statistics. Every returned root is equal to
/// the corresponding input root as a real function wherever the input is finite.
pub fn simplify(
    graph: &mut Graph,
    roots: &[NodeId],
    settings: &SimplifySettings,
) -> (Vec<NodeId>, SimplifyStats) {
    let _ = settings;
    let ops = graph.op_count(roots);
    (
        roots.to_vec(),
        SimplifyStats {
            ops_before: ops,
            ops_after: ops,
        },
    )
}
