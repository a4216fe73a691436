//! Lowering: a kernel's DAG becomes a straight-line program, split into chunks.
//!
//! # Shape of a program
//! Every operation node reachable from the kernel's roots is computed exactly once. A node
//! with a single use in the same chunk is *inlined* into its user's expression (up to
//! [`LowerSettings::inline_limit`] operations per inlined subtree, so expressions stay
//! shallow); every other node becomes one `let` ([`Stmt::Let`]). Constants and input reads
//! are operands, not statements.
//!
//! # Chunks
//! The program is cut into [`Chunk`]s of at most [`LowerSettings::chunk_ops`] operations,
//! each emitted as its own function, so that rustc never meets thousands of `let`s in one
//! body (debug-info generation crashes on that, and compile time grows faster than linearly).
//! Nodes are scheduled in depth-first post-order from the roots, in output order, which keeps
//! each output's computation together and so keeps the values that cross a chunk boundary
//! few. A value used in a later chunk is written to a fixed-size stack array `w`
//! ([`Stmt::Cross`]) and read back as [`Operand::Cross`]; slots are reused once every chunk
//! reading them has run (the smallest free slot is taken, so allocation is deterministic).
//! A multi-chunk kernel's return value travels in a slot of its own.
//!
//! The numbers of operations are preserved exactly: [`Program::op_count`] equals
//! `graph.op_count(roots)`.

pub mod interpret;

use std::collections::BTreeSet;

use crate::ir::{BinaryOp, Graph, Input, Node, NodeId, UnaryOp};
use crate::kernels::{Kernel, Target};

pub use interpret::interpret;

/// Limits of lowering.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LowerSettings {
    /// Maximum number of operations per chunk (a few hundred keeps rustc fast).
    pub chunk_ops: usize,
    /// Maximum number of operations in an inlined subexpression.
    pub inline_limit: usize,
}

impl Default for LowerSettings {
    fn default() -> Self {
        LowerSettings {
            chunk_ops: 256,
            inline_limit: 8,
        }
    }
}

/// A leaf of an expression.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Operand {
    /// A literal.
    Const(f64),
    /// A kernel argument.
    Input(Input),
    /// A `let` of the current chunk (`t{n}`).
    Local(u32),
    /// A value from an earlier chunk, `w[slot]`.
    Cross(u32),
}

/// An expression tree (inlined single-use nodes).
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    /// A leaf.
    Operand(Operand),
    /// `op(a)`
    Unary(UnaryOp, Box<Expr>),
    /// `op(a, b)`
    Binary(BinaryOp, Box<Expr>, Box<Expr>),
}

impl Expr {
    /// Number of operations in the tree.
    pub fn op_count(&self) -> usize {
        match self {
            Expr::Operand(_) => 0,
            Expr::Unary(_, a) => 1 + a.op_count(),
            Expr::Binary(_, a, b) => 1 + a.op_count() + b.op_count(),
        }
    }
}

/// One statement of a chunk.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// `let t{local} = expr;`
    Let {
        /// The local's number within the chunk.
        local: u32,
        /// Its value.
        expr: Expr,
    },
    /// `w[slot] = expr;` (a value needed by a later chunk).
    Cross {
        /// The slot.
        slot: u32,
        /// Its value.
        expr: Expr,
    },
    /// `buffer[index] = expr;` (a kernel output; never [`Target::Return`]).
    Store {
        /// Where.
        target: Target,
        /// What.
        expr: Expr,
    },
}

/// A function's worth of statements.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Chunk {
    /// The statements, in execution order.
    pub stmts: Vec<Stmt>,
}

/// A lowered kernel.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    /// The chunks, run in order; locals are scoped to their chunk.
    pub chunks: Vec<Chunk>,
    /// Size of the crossing array `w` (0 when nothing crosses a chunk boundary).
    pub cross_slots: usize,
    /// The return value, evaluated after the last chunk in that chunk's scope (for a
    /// multi-chunk kernel it is always `w[slot]`).
    pub ret: Option<Expr>,
}

impl Program {
    /// Number of arithmetic operations and calls in the program.
    pub fn op_count(&self) -> usize {
        let stmts = self.chunks.iter().flat_map(|c| &c.stmts);
        let body: usize = stmts
            .map(|s| match s {
                Stmt::Let { expr, .. } | Stmt::Cross { expr, .. } | Stmt::Store { expr, .. } => {
                    expr.op_count()
                }
            })
            .sum();
        body + self.ret.as_ref().map_or(0, Expr::op_count)
    }

    /// Number of `let`s in the largest chunk.
    pub fn max_lets_per_chunk(&self) -> usize {
        self.chunks
            .iter()
            .map(|c| {
                c.stmts
                    .iter()
                    .filter(|s| matches!(s, Stmt::Let { .. }))
                    .count()
            })
            .max()
            .unwrap_or(0)
    }
}

/// How one operation node is materialised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Place {
    /// Not yet decided / not an operation.
    None,
    /// Inlined into its single user.
    Inline,
    /// `let t{local}` in its chunk, possibly also copied to `w[slot]`.
    Let { local: u32, slot: Option<u32> },
    /// Only needed by later chunks: `w[slot] = …`.
    CrossOnly { slot: u32 },
}

/// Per-node facts gathered before emitting statements.
#[derive(Clone, Copy, Debug)]
struct Info {
    uses: u32,
    chunk: u32,
    /// Whether some use is in the node's own chunk.
    local_use: bool,
    /// The last chunk using the node.
    last_use: u32,
    /// Operations of the node's expression when everything inlinable below it is inlined.
    size: usize,
    place: Place,
}

const UNSCHEDULED: u32 = u32::MAX;

/// Lowers `kernel` (whose roots live in `graph`) into a chunked straight-line program.
pub fn lower(graph: &Graph, kernel: &Kernel, settings: &LowerSettings) -> Program {
    let chunk_ops = settings.chunk_ops.max(1);
    let mut info = vec![
        Info {
            uses: 0,
            chunk: UNSCHEDULED,
            local_use: false,
            last_use: 0,
            size: 0,
            place: Place::None,
        };
        graph.len()
    ];

    // 1. Schedule: depth-first post-order of the operation nodes, roots in output order,
    //    cut into chunks of `chunk_ops` operations.
    let roots = kernel.roots();
    let order = post_order(graph, &roots);
    for (position, &id) in order.iter().enumerate() {
        info[id.index()].chunk = (position / chunk_ops) as u32;
    }
    let chunks = order.len().div_ceil(chunk_ops).max(1);
    let last_chunk = (chunks - 1) as u32;

    // 2. Uses: every edge from a scheduled operation, and every output. An output is stored
    //    in the chunk that computes its root (constant and input roots in the last chunk); a
    //    multi-chunk kernel's return value is copied to its own slot there.
    for &id in &order {
        let c = info[id.index()].chunk;
        for child in graph.node(id).children() {
            note_use(&mut info, child, c);
        }
    }
    let multi = chunks > 1;
    for out in &kernel.outputs {
        let c = info[out.root.index()].chunk;
        note_use(
            &mut info,
            out.root,
            if c == UNSCHEDULED { last_chunk } else { c },
        );
    }

    // 3. Inlining: a single use in the same chunk, and a small enough expression.
    for &id in &order {
        let children: Vec<NodeId> = graph.node(id).children().collect();
        let mut size = 1;
        for child in children {
            let ci = info[child.index()];
            if ci.place == Place::Inline {
                size += ci.size;
            }
        }
        let i = &mut info[id.index()];
        i.size = size;
        let single_local_use = i.uses == 1 && i.local_use && i.last_use == i.chunk;
        if single_local_use && size <= settings.inline_limit.max(1) {
            i.place = Place::Inline;
        }
    }

    // 4. Places, chunk by chunk: locals numbered per chunk, slots reused after last use.
    let mut free: BTreeSet<u32> = BTreeSet::new();
    let mut cross_slots: u32 = 0;
    let mut held: Vec<(u32, u32)> = Vec::new(); // (last use chunk, slot)
    let mut next_local = 0u32;
    let mut current = 0u32;
    for &id in &order {
        let c = info[id.index()].chunk;
        if c != current {
            current = c;
            next_local = 0;
            // Slots whose last reader ran before this chunk are free again.
            held.retain(|&(last, slot)| {
                if last < c {
                    free.insert(slot);
                    false
                } else {
                    true
                }
            });
        }
        let i = info[id.index()];
        if i.place == Place::Inline {
            continue;
        }
        let crosses = i.last_use > i.chunk;
        let slot = crosses.then(|| {
            let slot = free.pop_first().unwrap_or_else(|| {
                cross_slots += 1;
                cross_slots - 1
            });
            held.push((i.last_use, slot));
            slot
        });
        info[id.index()].place = match (i.local_use, slot) {
            (false, Some(slot)) => Place::CrossOnly { slot },
            _ => {
                next_local += 1;
                Place::Let {
                    local: next_local - 1,
                    slot,
                }
            }
        };
    }

    // 5. Statements.
    let mut program_chunks: Vec<Chunk> = (0..chunks).map(|_| Chunk::default()).collect();
    let mut stores_of: Vec<Vec<Target>> = vec![Vec::new(); graph.len()];
    let mut late_stores: Vec<(Target, NodeId)> = Vec::new();
    let mut ret_root: Option<NodeId> = None;
    for out in &kernel.outputs {
        if out.target == Target::Return {
            ret_root = Some(out.root);
            if !multi || info[out.root.index()].chunk == UNSCHEDULED {
                continue;
            }
        }
        if info[out.root.index()].chunk == UNSCHEDULED {
            late_stores.push((out.target, out.root));
        } else {
            stores_of[out.root.index()].push(out.target);
        }
    }
    let ret_slot =
        (multi && ret_root.is_some_and(|r| info[r.index()].chunk != UNSCHEDULED)).then(|| {
            cross_slots += 1;
            cross_slots - 1
        });
    for &id in &order {
        let i = info[id.index()];
        let stmts = &mut program_chunks[i.chunk as usize].stmts;
        match i.place {
            Place::Inline => {
                // Emitted inside its user, unless the user is a store.
                if let Some(&target) = stores_of[id.index()].first() {
                    let expr = expression(graph, &info, id, i.chunk);
                    push_store(stmts, target, expr, ret_slot);
                }
            }
            Place::Let { local, slot } => {
                let expr = node_expression(graph, &info, id, i.chunk);
                stmts.push(Stmt::Let { local, expr });
                if let Some(slot) = slot {
                    stmts.push(Stmt::Cross {
                        slot,
                        expr: Expr::Operand(Operand::Local(local)),
                    });
                }
                for &target in &stores_of[id.index()] {
                    let expr = Expr::Operand(Operand::Local(local));
                    push_store(stmts, target, expr, ret_slot);
                }
            }
            Place::CrossOnly { slot } => {
                let expr = node_expression(graph, &info, id, i.chunk);
                stmts.push(Stmt::Cross { slot, expr });
            }
            Place::None => unreachable!("every scheduled node has a place"),
        }
    }
    for (target, root) in late_stores {
        let expr = expression(graph, &info, root, last_chunk);
        program_chunks[last_chunk as usize]
            .stmts
            .push(Stmt::Store { target, expr });
    }
    let ret = ret_root.map(|r| match ret_slot {
        Some(slot) => Expr::Operand(Operand::Cross(slot)),
        None => expression(graph, &info, r, last_chunk),
    });
    Program {
        chunks: program_chunks,
        cross_slots: cross_slots as usize,
        ret,
    }
}

/// Records a use of `id` by a statement in `user_chunk` (leaves are not scheduled and need
/// no bookkeeping).
fn note_use(info: &mut [Info], id: NodeId, user_chunk: u32) {
    let i = &mut info[id.index()];
    if i.chunk == UNSCHEDULED {
        return;
    }
    i.uses += 1;
    i.local_use |= user_chunk == i.chunk;
    i.last_use = i.last_use.max(user_chunk);
}

/// A store statement; a return value of a multi-chunk program goes to its slot.
fn push_store(stmts: &mut Vec<Stmt>, target: Target, expr: Expr, ret_slot: Option<u32>) {
    match target {
        Target::Return => stmts.push(Stmt::Cross {
            slot: ret_slot.expect("a multi-chunk return has a slot"),
            expr,
        }),
        target => stmts.push(Stmt::Store { target, expr }),
    }
}

/// The expression computing `id` itself (its operator over its children's references).
fn node_expression(graph: &Graph, info: &[Info], id: NodeId, chunk: u32) -> Expr {
    match graph.node(id) {
        Node::Unary(op, a) => Expr::Unary(op, Box::new(expression(graph, info, a, chunk))),
        Node::Binary(op, a, b) => Expr::Binary(
            op,
            Box::new(expression(graph, info, a, chunk)),
            Box::new(expression(graph, info, b, chunk)),
        ),
        Node::Const(c) => Expr::Operand(Operand::Const(c.value())),
        Node::Input(input) => Expr::Operand(Operand::Input(input)),
    }
}

/// A reference to the value of `id` from a statement in `chunk`.
fn expression(graph: &Graph, info: &[Info], id: NodeId, chunk: u32) -> Expr {
    match graph.node(id) {
        Node::Const(c) => Expr::Operand(Operand::Const(c.value())),
        Node::Input(input) => Expr::Operand(Operand::Input(input)),
        Node::Unary(..) | Node::Binary(..) => {
            let i = info[id.index()];
            match i.place {
                Place::Inline => node_expression(graph, info, id, chunk),
                Place::Let { local, .. } if i.chunk == chunk => {
                    Expr::Operand(Operand::Local(local))
                }
                Place::Let {
                    slot: Some(slot), ..
                }
                | Place::CrossOnly { slot } => Expr::Operand(Operand::Cross(slot)),
                Place::Let { slot: None, .. } | Place::None => {
                    unreachable!("a value used outside its chunk has a slot")
                }
            }
        }
    }
}

/// Operation nodes reachable from `roots`, children before parents, in the order a
/// depth-first traversal from each root (in order, arguments left to right) finishes them.
/// Iterative, so deep expressions (long sums, RK4 chains) cannot overflow the stack.
fn post_order(graph: &Graph, roots: &[NodeId]) -> Vec<NodeId> {
    let mut visited = vec![false; graph.len()];
    let mut order = Vec::new();
    let mut stack: Vec<(NodeId, bool)> = Vec::new();
    for &root in roots {
        stack.push((root, false));
        while let Some((id, expanded)) = stack.pop() {
            if !graph.node(id).is_op() {
                continue;
            }
            if expanded {
                order.push(id);
                continue;
            }
            if std::mem::replace(&mut visited[id.index()], true) {
                continue;
            }
            stack.push((id, true));
            let children: Vec<NodeId> = graph.node(id).children().collect();
            for &child in children.iter().rev() {
                if graph.node(child).is_op() && !visited[child.index()] {
                    stack.push((child, false));
                }
            }
        }
    }
    order
}

#[cfg(test)]
mod tests;
