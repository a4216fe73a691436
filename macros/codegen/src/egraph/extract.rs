//! DAG-aware extraction: choose one e-node per e-class so that the expressions of all roots,
//! with every shared e-class computed once, cost least (see `cost`), and write the choice
//! into a [`Graph`].
//!
//! egg's `Extractor` minimises *tree* cost, which counts a shared subexpression once per
//! use and so prefers forms that avoid sharing. Here:
//! 1. **Tree costs** (a Bellman–Ford fixpoint over all classes) give a first selection:
//!    for every class its cheapest e-node as a standalone tree.
//! 2. **Local search on the DAG cost**: for each class in use and each alternative
//!    e-node, switch, measure the exact change of the DAG cost with reference counts
//!    (a class's cost is paid while at least one chosen parent or a root uses it), keep the
//!    switch if it lowers the cost and leaves the selection acyclic, else undo it. Sweeps
//!    repeat until nothing improves, within a work budget counted in steps (never time).
//! 3. The search runs from the tree selection and from the selection of the input's own
//!    e-nodes (always available, so the result is never worse than the input by this cost)
//!    and keeps the cheaper result.
//!
//! The chosen e-nodes are written into the graph bottom-up with memoisation (no
//! `RecExpr`, whose construction unfolds shared nodes).

use egg::{EGraph, Id, Language};

use super::cost;
use super::facts::FactsAnalysis;
use super::lang::Math;
use crate::ir::{Graph, NodeId};

/// Sentinel for "no class" in dense index tables.
const NONE: u32 = u32::MAX;

/// One candidate e-node of a class, with dense child indices.
#[derive(Clone, Copy, Debug)]
struct Cand {
    node: Math,
    children: [u32; 2],
    arity: u8,
    cost: u64,
}

impl Cand {
    fn children(&self) -> &[u32] {
        &self.children[..self.arity as usize]
    }
}

/// The e-graph flattened into dense arrays, classes sorted by id (for determinism).
pub struct Flat {
    /// Canonical class id of each dense class.
    ids: Vec<Id>,
    /// Dense index of each class id (`NONE` for non-canonical ids).
    dense: Vec<u32>,
    /// Candidates of each dense class.
    cands: Vec<Vec<Cand>>,
}

impl Flat {
    /// Flattens `egraph` (which must be rebuilt).
    pub fn new(egraph: &EGraph<Math, FactsAnalysis>) -> Flat {
        let mut ids: Vec<Id> = egraph.classes().map(|c| c.id).collect();
        ids.sort();
        let max = ids.iter().map(|&i| usize::from(i)).max().unwrap_or(0);
        let mut dense = vec![NONE; max + 1];
        for (k, &id) in ids.iter().enumerate() {
            dense[usize::from(id)] = k as u32;
        }
        let cands = ids
            .iter()
            .map(|&id| {
                egraph[id]
                    .nodes
                    .iter()
                    .map(|n| {
                        let mut children = [NONE; 2];
                        for (slot, c) in children.iter_mut().zip(n.children()) {
                            *slot = dense[usize::from(egraph.find(*c))];
                        }
                        let cost = cost::enode_cost(n, |k| egraph[n.children()[k]].data);
                        Cand {
                            node: *n,
                            children,
                            arity: n.children().len() as u8,
                            cost,
                        }
                    })
                    .collect()
            })
            .collect();
        Flat { ids, dense, cands }
    }

    /// Dense index of the class of `id`.
    pub fn class_of(&self, egraph: &EGraph<Math, FactsAnalysis>, id: Id) -> u32 {
        self.dense[usize::from(egraph.find(id))]
    }

    /// The candidate index of `node` (canonical) in dense class `c`.
    pub fn position(&self, c: u32, node: &Math) -> Option<u32> {
        self.cands[c as usize]
            .iter()
            .position(|k| k.node == *node)
            .map(|k| k as u32)
    }

    /// Number of classes.
    fn len(&self) -> usize {
        self.ids.len()
    }

    /// Per class, the candidate of least tree cost (`None` if no candidate is finite).
    pub fn tree_selection(&self) -> Vec<Option<u32>> {
        let n = self.len();
        let mut best: Vec<f64> = vec![f64::INFINITY; n];
        let mut choice: Vec<Option<u32>> = vec![None; n];
        loop {
            let mut changed = false;
            for c in 0..n {
                for (k, cand) in self.cands[c].iter().enumerate() {
                    let mut total = cand.cost as f64;
                    for &ch in cand.children() {
                        total += best[ch as usize];
                    }
                    if total < best[c] {
                        best[c] = total;
                        choice[c] = Some(k as u32);
                        changed = true;
                    }
                }
            }
            if !changed {
                return choice;
            }
        }
    }
}

/// A selection with reference counts of the classes the roots use.
struct Selection<'a> {
    flat: &'a Flat,
    sel: Vec<u32>,
    /// Number of uses by chosen parents of used classes, plus root uses.
    rc: Vec<u32>,
    /// DAG cost of the used classes.
    total: u64,
    stack: Vec<u32>,
    /// Steps taken by reference counting, for the work budget.
    work: u64,
    /// Steps taken by cycle checks, for their own budget.
    dfs_work: u64,
    /// DFS stamps for the cycle check.
    entered: Vec<u32>,
    finished: Vec<u32>,
    stamp: u32,
}

impl<'a> Selection<'a> {
    fn new(flat: &'a Flat, sel: Vec<u32>, roots: &[u32]) -> Self {
        let n = flat.len();
        let mut s = Selection {
            flat,
            sel,
            rc: vec![0; n],
            total: 0,
            stack: Vec::new(),
            work: 0,
            dfs_work: 0,
            entered: vec![0; n],
            finished: vec![0; n],
            stamp: 0,
        };
        for &r in roots {
            s.add_ref(r);
        }
        s
    }

    fn cand(&self, c: u32) -> &'a Cand {
        &self.flat.cands[c as usize][self.sel[c as usize] as usize]
    }

    /// One more use of `c`; a class that becomes used pays its cost and uses its children.
    fn add_ref(&mut self, c: u32) {
        self.stack.push(c);
        while let Some(x) = self.stack.pop() {
            self.work += 1;
            self.rc[x as usize] += 1;
            if self.rc[x as usize] == 1 {
                let cand = self.cand(x);
                self.total += cand.cost;
                self.stack.extend_from_slice(cand.children());
            }
        }
    }

    /// One use of `c` less; a class that becomes unused refunds its cost and releases its
    /// children.
    fn del_ref(&mut self, c: u32) {
        self.stack.push(c);
        while let Some(x) = self.stack.pop() {
            self.work += 1;
            self.rc[x as usize] -= 1;
            if self.rc[x as usize] == 0 {
                let cand = self.cand(x);
                self.total -= cand.cost;
                self.stack.extend_from_slice(cand.children());
            }
        }
    }

    /// Chooses candidate `k` for the used class `c` (new children are used before the old
    /// ones are released, so shared children are never released and re-added).
    fn switch(&mut self, c: u32, k: u32) {
        let old = *self.cand(c);
        self.sel[c as usize] = k;
        let new = *self.cand(c);
        for &ch in new.children() {
            self.add_ref(ch);
        }
        self.total = self.total + new.cost - old.cost;
        for &ch in old.children() {
            self.del_ref(ch);
        }
    }

    /// Whether the selection below `c` is acyclic.
    fn acyclic_below(&mut self, c: u32) -> bool {
        self.acyclic_below_all(&[c])
    }

    /// Whether the selection below all of `starts` is acyclic (one iterative DFS with
    /// stamps: a class entered but not finished and met again closes a cycle).
    fn acyclic_below_all(&mut self, starts: &[u32]) -> bool {
        self.stamp += 1;
        let stamp = self.stamp;
        for &c in starts {
            if self.entered[c as usize] == stamp {
                continue;
            }
            if !self.dfs_from(c, stamp) {
                return false;
            }
        }
        true
    }

    fn dfs_from(&mut self, c: u32, stamp: u32) -> bool {
        let mut stack: Vec<(u32, usize)> = vec![(c, 0)];
        self.entered[c as usize] = stamp;
        while let Some(&mut (x, ref mut next)) = stack.last_mut() {
            let children = self.cand(x).children();
            if *next < children.len() {
                let ch = children[*next];
                *next += 1;
                self.dfs_work += 1;
                if self.entered[ch as usize] == stamp {
                    if self.finished[ch as usize] != stamp {
                        return false;
                    }
                } else {
                    self.entered[ch as usize] = stamp;
                    stack.push((ch, 0));
                }
            } else {
                self.finished[x as usize] = stamp;
                stack.pop();
            }
        }
        true
    }

    /// Re-chooses the candidates of the unused classes for their cost *given* the used
    /// ones (which are paid already and cost nothing more): a Bellman–Ford fixpoint like
    /// the tree costs, with used classes as free leaves. A switch that starts using such
    /// a class then brings in a subexpression that shares what is already computed.
    ///
    /// Classes are visited in id order, which is nearly bottom-up (a class is created
    /// after its first children), so a few passes converge; the passes are capped because
    /// a selection that is not yet optimal is still valid.
    fn retarget_unused(&mut self, extractable: &[Vec<bool>]) {
        const MAX_PASSES: usize = 16;
        let n = self.flat.len();
        let mut best: Vec<u64> = (0..n)
            .map(|c| if self.rc[c] > 0 { 0 } else { u64::MAX })
            .collect();
        for _ in 0..MAX_PASSES {
            let mut changed = false;
            for c in 0..n {
                if self.rc[c] > 0 {
                    continue;
                }
                for (k, cand) in self.flat.cands[c].iter().enumerate() {
                    if !extractable[c][k] {
                        continue;
                    }
                    let total = cand
                        .children()
                        .iter()
                        .fold(cand.cost, |t, &ch| t.saturating_add(best[ch as usize]));
                    if total < best[c] {
                        best[c] = total;
                        self.sel[c] = k as u32;
                        changed = true;
                    }
                }
            }
            if !changed {
                return;
            }
        }
    }

    /// Heights of all classes in the current selection (`0` for leaves, `1 +` the
    /// largest child height otherwise), a valid topological labelling of the selection:
    /// every chosen e-node's children have smaller labels than its class. Classes on a
    /// cycle of the (unused part of the) selection, and their ancestors, get `u32::MAX`.
    fn heights(&mut self) -> Vec<u32> {
        const UNSEEN: u32 = u32::MAX - 1;
        const ON_STACK: u32 = u32::MAX - 2;
        let n = self.flat.len();
        let mut level = vec![UNSEEN; n];
        let mut stack: Vec<(u32, usize)> = Vec::new();
        for start in 0..n as u32 {
            if level[start as usize] != UNSEEN {
                continue;
            }
            level[start as usize] = ON_STACK;
            stack.push((start, 0));
            while let Some(&mut (x, ref mut next)) = stack.last_mut() {
                let children = self.cand(x).children();
                if *next < children.len() {
                    let ch = children[*next];
                    *next += 1;
                    if level[ch as usize] == UNSEEN {
                        level[ch as usize] = ON_STACK;
                        stack.push((ch, 0));
                    }
                } else {
                    let mut h = 0u32;
                    for &ch in children {
                        let l = level[ch as usize];
                        h = if l >= ON_STACK {
                            u32::MAX
                        } else {
                            h.max(l.saturating_add(1))
                        };
                        if h == u32::MAX {
                            break;
                        }
                    }
                    level[x as usize] = h;
                    stack.pop();
                }
            }
        }
        level
    }

    /// Local search: sweeps over used classes trying every alternative candidate.
    ///
    /// A candidate is tried only if all its children have smaller labels than its class
    /// (see [`Selection::heights`]); then the new selection is acyclic and the labels stay
    /// valid without recomputation. Labels are refreshed at the start of each sweep.
    fn improve(&mut self, extractable: &[Vec<bool>], budget: u64) {
        const MAX_SWEEPS: usize = 8;
        for _ in 0..MAX_SWEEPS {
            self.retarget_unused(extractable);
            let mut level = self.heights();
            let mut improved = false;
            for c in 0..self.flat.len() as u32 {
                let cands = &self.flat.cands[c as usize];
                if cands.len() < 2 || level[c as usize] == u32::MAX {
                    continue;
                }
                for k in 0..cands.len() as u32 {
                    if self.rc[c as usize] == 0 || self.work > budget {
                        break;
                    }
                    let cand = &cands[k as usize];
                    if k == self.sel[c as usize]
                        || !extractable[c as usize][k as usize]
                        || cand.children().contains(&c)
                    {
                        continue;
                    }
                    let labelled = cand
                        .children()
                        .iter()
                        .all(|&ch| level[ch as usize] < level[c as usize]);
                    let (before, old) = (self.total, self.sel[c as usize]);
                    self.switch(c, k);
                    // An improvement that breaks the labelling is kept only if a search
                    // below `c` (within its own budget) shows the selection is acyclic;
                    // the labels are then recomputed.
                    let accept = self.total < before
                        && (labelled || (self.dfs_work < budget && self.acyclic_below(c)));
                    if accept {
                        improved = true;
                        if !labelled {
                            level = self.heights();
                        }
                    } else {
                        self.switch(c, old);
                    }
                }
            }
            if !improved || self.work > budget {
                return;
            }
        }
    }
}

/// The result of [`extract`].
pub struct Extracted {
    /// New roots in the graph.
    pub roots: Vec<NodeId>,
    /// DAG cost of the chosen selection (cost units, penalties included).
    pub cost: u64,
}

/// Chooses the cheapest DAG for `roots` of `egraph` and writes it into `graph`.
///
/// `original` lists, for the classes of the input expression, the input's own e-node
/// (canonical); the selection of those e-nodes is one of the two starting points.
pub fn extract(
    egraph: &EGraph<Math, FactsAnalysis>,
    roots: &[Id],
    original: &[(Id, Math)],
    graph: &mut Graph,
) -> Extracted {
    let flat = Flat::new(egraph);
    let tree = flat.tree_selection();
    let extractable: Vec<Vec<bool>> = flat
        .cands
        .iter()
        .map(|cands| {
            cands
                .iter()
                .map(|cand| {
                    cand.children()
                        .iter()
                        .all(|&ch| tree[ch as usize].is_some())
                })
                .collect()
        })
        .collect();
    let base: Vec<u32> = tree.iter().map(|c| c.unwrap_or(0)).collect();
    let dense_roots: Vec<u32> = roots.iter().map(|&r| flat.class_of(egraph, r)).collect();

    // The input's own e-nodes: the first (lowest graph id) per class, which keeps the
    // selection acyclic (children always have lower ids than their parents).
    let mut from_input = base.clone();
    let mut seen = vec![false; flat.len()];
    for (id, node) in original {
        let c = flat.class_of(egraph, *id);
        if std::mem::replace(&mut seen[c as usize], true) {
            continue;
        }
        if let Some(k) = flat.position(c, node) {
            from_input[c as usize] = k;
        }
    }

    let budget = 64 * (flat.cands.iter().map(Vec::len).sum::<usize>() as u64) + 100_000;
    let mut best: Option<(u64, Vec<u32>)> = None;
    for start in [base, from_input] {
        let mut s = Selection::new(&flat, start, &dense_roots);
        // The tree selection is acyclic unless rounding of huge tree costs made two
        // classes tie; such a start is skipped (the input's selection always is acyclic).
        if !s.acyclic_below_all(&dense_roots) {
            continue;
        }
        s.dfs_work = 0;
        s.improve(&extractable, budget);
        if best.as_ref().is_none_or(|(cost, _)| s.total < *cost) {
            best = Some((s.total, s.sel));
        }
    }
    let (cost, sel) = best.expect("two starting points");
    let roots = write(&flat, &sel, &dense_roots, graph);
    Extracted { roots, cost }
}

/// Writes the selection below `roots` into `graph` through its smart constructors,
/// children first, each class once.
fn write(flat: &Flat, sel: &[u32], roots: &[u32], graph: &mut Graph) -> Vec<NodeId> {
    let mut image: Vec<Option<NodeId>> = vec![None; flat.len()];
    let mut stack: Vec<(u32, bool)> = roots.iter().map(|&r| (r, false)).collect();
    while let Some((c, expanded)) = stack.pop() {
        if image[c as usize].is_some() {
            continue;
        }
        let cand = &flat.cands[c as usize][sel[c as usize] as usize];
        if !expanded {
            stack.push((c, true));
            for &ch in cand.children() {
                if image[ch as usize].is_none() {
                    stack.push((ch, false));
                }
            }
            continue;
        }
        let child = |k: usize| image[cand.children[k] as usize].expect("child written first");
        let id = match cand.node {
            Math::Const(v) => graph.constant(v.value()),
            Math::Input(i) => graph.input(i),
            Math::Unary(op, _) => graph.unary(op, child(0)),
            Math::Binary(op, _) => graph.binary(op, child(0), child(1)),
        };
        image[c as usize] = Some(id);
    }
    roots
        .iter()
        .map(|&r| image[r as usize].expect("root written"))
        .collect()
}
