//! Lowering against the reference interpreter: every program must compute exactly (bit for
//! bit: the same operations on the same values) what `ir::evaluate` computes on the roots.

use super::*;
use crate::ir::{evaluate, Inputs};
use crate::kernels::{Buffer, Output};

/// A small deterministic generator (64-bit LCG), so failures are reproducible.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// A random DAG over 3 states and 2 controls with heavy sharing, and a kernel storing
/// `outputs` of its nodes (some twice) plus a return value.
fn random_kernel(seed: u64, nodes: usize, outputs: usize) -> (Graph, Kernel) {
    let mut rng = Lcg(seed);
    let mut g = Graph::new();
    let mut pool: Vec<NodeId> = (0..3).map(|i| g.input(Input::State(i))).collect();
    pool.extend((0..2).map(|j| g.input(Input::Control(j))));
    pool.push(g.constant(0.75));
    while pool.len() < nodes {
        let a = pool[rng.below(pool.len())];
        // Prefer recent nodes so that depth grows.
        let b = pool[pool.len() - 1 - rng.below(pool.len().min(6))];
        let id = match rng.below(7) {
            0 => g.add(a, b),
            1 => g.sub(a, b),
            2 => g.mul(a, b),
            3 => g.unary(UnaryOp::Sin, a),
            4 => g.unary(UnaryOp::Tanh, b),
            5 => g.binary(BinaryOp::Hypot, a, b),
            _ => g.neg(b),
        };
        if !pool.contains(&id) {
            pool.push(id);
        }
    }
    let mut outs = Vec::new();
    for index in 0..outputs {
        let root = pool[pool.len() - 1 - rng.below(pool.len() / 2)];
        outs.push(Output {
            target: Target::Buffer { buffer: 0, index },
            root,
        });
    }
    // A constant and an input as roots, and a duplicated root.
    outs.push(Output {
        target: Target::Buffer {
            buffer: 1,
            index: 0,
        },
        root: pool[5],
    });
    outs.push(Output {
        target: Target::Buffer {
            buffer: 1,
            index: 1,
        },
        root: pool[1],
    });
    outs.push(Output {
        target: Target::Buffer {
            buffer: 1,
            index: 2,
        },
        root: outs[0].root,
    });
    outs.push(Output {
        target: Target::Return,
        root: *pool.last().unwrap(),
    });
    let kernel = Kernel {
        kind: crate::kernels::KernelKind::StageValues,
        buffers: vec![
            Buffer {
                name: "a",
                len: outputs,
            },
            Buffer { name: "b", len: 3 },
        ],
        outputs: outs,
    };
    (g, kernel)
}

fn check(graph: &Graph, kernel: &Kernel, settings: &LowerSettings) -> Program {
    let program = lower(graph, kernel, settings);
    let inputs = Inputs {
        x: &[0.3, -1.1, 0.45],
        u: &[1.7, -0.2],
        ..Default::default()
    };
    let roots = kernel.roots();
    let want = evaluate(graph, &roots, &inputs);
    let mut buffers: Vec<Vec<f64>> = kernel
        .buffers
        .iter()
        .map(|b| vec![f64::NAN; b.len])
        .collect();
    let ret = interpret(&program, &inputs, &mut buffers);
    for (o, w) in kernel.outputs.iter().zip(&want) {
        let got = match o.target {
            Target::Buffer { buffer, index } => buffers[buffer][index],
            Target::Return => ret.expect("a return value"),
        };
        assert_eq!(got.to_bits(), w.to_bits(), "{:?}: {got} vs {w}", o.target);
    }
    assert_eq!(
        program.op_count(),
        graph.op_count(&roots),
        "operation count preserved"
    );
    program
}

#[test]
fn random_programs_match_the_interpreter_for_all_chunk_sizes() {
    for seed in 1..=12 {
        let (g, k) = random_kernel(seed, 160, 9);
        for chunk_ops in [1, 2, 7, 31, 1000] {
            for inline_limit in [1, 4, 64] {
                let settings = LowerSettings {
                    chunk_ops,
                    inline_limit,
                };
                let p = check(&g, &k, &settings);
                let ops = g.op_count(&k.roots());
                assert_eq!(p.chunks.len(), ops.div_ceil(chunk_ops).max(1));
                for c in &p.chunks {
                    let n: usize = c
                        .stmts
                        .iter()
                        .map(|s| match s {
                            Stmt::Let { expr, .. }
                            | Stmt::Cross { expr, .. }
                            | Stmt::Store { expr, .. } => expr.op_count(),
                        })
                        .sum();
                    assert!(n <= chunk_ops, "chunk has {n} > {chunk_ops} operations");
                }
            }
        }
    }
}

#[test]
fn shared_nodes_are_one_let_and_single_uses_are_inlined() {
    // e = sin(x0 + x1); out = [e * e, (x0 + x1) * 2]: `x0 + x1` and `e` are shared (lets), the
    // products are single-use roots (inlined into their stores).
    let mut g = Graph::new();
    let x0 = g.input(Input::State(0));
    let x1 = g.input(Input::State(1));
    let s = g.add(x0, x1);
    let e = g.unary(UnaryOp::Sin, s);
    let ee = g.mul(e, e);
    let two = g.constant(2.0);
    let s2 = g.mul(s, two);
    let kernel = Kernel {
        kind: crate::kernels::KernelKind::Dynamics,
        buffers: vec![Buffer {
            name: "out",
            len: 2,
        }],
        outputs: vec![
            Output {
                target: Target::Buffer {
                    buffer: 0,
                    index: 0,
                },
                root: ee,
            },
            Output {
                target: Target::Buffer {
                    buffer: 0,
                    index: 1,
                },
                root: s2,
            },
        ],
    };
    let p = check(&g, &kernel, &LowerSettings::default());
    assert_eq!(p.chunks.len(), 1);
    let stmts = &p.chunks[0].stmts;
    let lets = stmts
        .iter()
        .filter(|s| matches!(s, Stmt::Let { .. }))
        .count();
    assert_eq!(lets, 2, "{stmts:?}");
    assert_eq!(p.cross_slots, 0);
    assert_eq!(
        stmts.len(),
        4,
        "two lets, two stores with inlined products: {stmts:?}"
    );
}

#[test]
fn a_long_chain_crosses_chunks_through_few_reused_slots() {
    // x_{k+1} = sin(x_k) · x_0: every chunk needs the previous chunk's last value and x0·…;
    // reuse keeps the crossing array at a constant size.
    let mut g = Graph::new();
    let x0 = g.input(Input::State(0));
    let mut v = x0;
    for _ in 0..500 {
        let s = g.unary(UnaryOp::Sin, v);
        v = g.mul(s, x0);
    }
    let kernel = Kernel {
        kind: crate::kernels::KernelKind::StageCost,
        buffers: vec![],
        outputs: vec![Output {
            target: Target::Return,
            root: v,
        }],
    };
    let settings = LowerSettings {
        chunk_ops: 50,
        inline_limit: 8,
    };
    let p = check(&g, &kernel, &settings);
    assert_eq!(p.chunks.len(), 20);
    assert!(p.cross_slots <= 3, "{} slots", p.cross_slots);
    assert!(matches!(p.ret, Some(Expr::Operand(Operand::Cross(_)))));
    // Inlining is bounded: no expression deeper than the limit.
    for c in &p.chunks {
        for s in &c.stmts {
            if let Stmt::Let { expr, .. } | Stmt::Cross { expr, .. } = s {
                assert!(expr.op_count() <= 2 * settings.inline_limit + 1);
            }
        }
    }
}

#[test]
fn lowering_is_deterministic() {
    let (g, k) = random_kernel(99, 300, 12);
    let s = LowerSettings {
        chunk_ops: 40,
        inline_limit: 6,
    };
    assert_eq!(lower(&g, &k, &s), lower(&g, &k, &s));
}
