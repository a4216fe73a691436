//! The call graph of the module's functions: helpers are inlined, so calls must not form a
//! cycle. Each cycle is reported once, at a call that closes it, and every function on a
//! cycle is marked [`FnDef::recursive`](super::ast::FnDef::recursive) so that evaluation does not follow it.

use super::ast::ModelDef;
use super::diag::Diagnostics;

/// Finds the strongly connected components of the call graph (Tarjan's algorithm) and
/// reports every component that contains a cycle.
pub fn check_recursion(def: &mut ModelDef<'_>, diag: &mut Diagnostics) {
    let edges: Vec<Vec<usize>> = def
        .fns
        .iter()
        .map(|f| f.calls.iter().map(|(c, _)| c.0).collect())
        .collect();
    let components = tarjan(&edges);
    for comp in components {
        let cyclic = comp.len() > 1 || edges[comp[0]].contains(&comp[0]);
        if !cyclic {
            continue;
        }
        let mut members = comp.clone();
        members.sort_unstable();
        for &m in &members {
            def.fns[m].recursive = true;
        }
        // Describe one cycle through the first member (in source order): follow calls that
        // stay in the component, breadth first, back to the start.
        let start = members[0];
        let path = cycle_through(start, &edges, &members);
        let names: Vec<String> = path
            .iter()
            .map(|&f| format!("`{}`", def.fns[f].name))
            .collect();
        let closing = path[path.len() - 2];
        let at = def.fns[closing]
            .calls
            .iter()
            .find(|(c, _)| c.0 == start)
            .map(|(_, at)| *at)
            .expect("the cycle's last edge is a call");
        let message = if path.len() == 2 {
            format!(
                "recursion is not supported: {} calls itself; the functions of a model are \
                 inlined at compile time, so their calls must not form a cycle",
                names[0]
            )
        } else {
            format!(
                "recursion is not supported: {} form a cycle of calls; the functions of a model \
                 are inlined at compile time, so their calls must not form a cycle",
                names.join(" -> ")
            )
        };
        diag.error(at, message);
    }
}

/// A shortest cycle `start -> ... -> start` inside `members`, as the list of functions
/// including `start` at both ends.
fn cycle_through(start: usize, edges: &[Vec<usize>], members: &[usize]) -> Vec<usize> {
    let mut prev: Vec<Option<usize>> = vec![None; edges.len()];
    let mut queue = std::collections::VecDeque::from([start]);
    let mut seen = vec![false; edges.len()];
    while let Some(f) = queue.pop_front() {
        for &g in &edges[f] {
            if !members.contains(&g) {
                continue;
            }
            if g == start {
                let mut path = vec![start];
                let mut cur = f;
                while cur != start {
                    path.push(cur);
                    cur = prev[cur].expect("visited nodes have a predecessor");
                }
                path.push(start);
                path.reverse();
                return path;
            }
            if !seen[g] {
                seen[g] = true;
                prev[g] = Some(f);
                queue.push_back(g);
            }
        }
    }
    unreachable!("a strongly connected component with a cycle has a cycle through each member")
}

/// Tarjan's strongly connected components, iteratively (no recursion on deep call chains).
fn tarjan(edges: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let n = edges.len();
    let mut index = vec![usize::MAX; n];
    let mut low = vec![0; n];
    let mut on_stack = vec![false; n];
    let mut stack = Vec::new();
    let mut out = Vec::new();
    let mut next = 0;
    for root in 0..n {
        if index[root] != usize::MAX {
            continue;
        }
        // Each frame: (node, position in its edge list).
        let mut work = vec![(root, 0usize)];
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root);
        on_stack[root] = true;
        while let Some(&mut (v, ref mut pos)) = work.last_mut() {
            if *pos < edges[v].len() {
                let w = edges[v][*pos];
                *pos += 1;
                if index[w] == usize::MAX {
                    index[w] = next;
                    low[w] = next;
                    next += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    work.push((w, 0));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
            } else {
                work.pop();
                if let Some(&(parent, _)) = work.last() {
                    low[parent] = low[parent].min(low[v]);
                }
                if low[v] == index[v] {
                    let mut comp = Vec::new();
                    loop {
                        let w = stack.pop().expect("the component is on the stack");
                        on_stack[w] = false;
                        comp.push(w);
                        if w == v {
                            break;
                        }
                    }
                    out.push(comp);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tarjan_finds_cycles_and_singletons() {
        // 0 -> 1 -> 2 -> 0, 3 -> 3, 4 -> 0
        let edges = vec![vec![1], vec![2], vec![0], vec![3], vec![0]];
        let mut comps: Vec<Vec<usize>> = tarjan(&edges)
            .into_iter()
            .map(|mut c| {
                c.sort();
                c
            })
            .collect();
        comps.sort();
        assert_eq!(comps, vec![vec![0, 1, 2], vec![3], vec![4]]);
        assert_eq!(cycle_through(0, &edges, &[0, 1, 2]), vec![0, 1, 2, 0]);
        assert_eq!(cycle_through(3, &edges, &[3]), vec![3, 3]);
    }
}
