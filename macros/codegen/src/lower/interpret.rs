//! An interpreter of lowered programs, with the semantics the emitter gives them in Rust:
//! locals scoped to their chunk, one crossing array for the whole kernel, outputs stored into
//! buffers. Tests compare it with [`crate::ir::evaluate`] on the kernel's roots, which checks
//! lowering (scheduling, inlining, chunking, slot reuse) without compiling generated code.

use super::{Expr, Operand, Program, Stmt};
use crate::ir::Inputs;
use crate::kernels::Target;

/// Runs `program` on `inputs`, writing outputs into `buffers` (one per kernel buffer, of the
/// kernel's lengths), and returns the kernel's return value, if any.
///
/// # Panics
/// If the program reads a local or slot it has not written: that would be a lowering bug,
/// and the emitted Rust would not compile either.
pub fn interpret(program: &Program, inputs: &Inputs<'_>, buffers: &mut [Vec<f64>]) -> Option<f64> {
    let mut w: Vec<Option<f64>> = vec![None; program.cross_slots];
    let mut locals: Vec<Option<f64>> = Vec::new();
    for chunk in &program.chunks {
        locals.clear();
        for stmt in &chunk.stmts {
            match stmt {
                Stmt::Let { local, expr } => {
                    let v = eval(expr, inputs, &locals, &w);
                    let l = *local as usize;
                    if locals.len() <= l {
                        locals.resize(l + 1, None);
                    }
                    assert!(locals[l].is_none(), "local t{l} assigned twice");
                    locals[l] = Some(v);
                }
                Stmt::Cross { slot, expr } => {
                    w[*slot as usize] = Some(eval(expr, inputs, &locals, &w));
                }
                Stmt::Store { target, expr } => {
                    let v = eval(expr, inputs, &locals, &w);
                    match *target {
                        Target::Buffer { buffer, index } => buffers[buffer][index] = v,
                        Target::Return => panic!("returns are not stores"),
                    }
                }
            }
        }
    }
    program.ret.as_ref().map(|e| eval(e, inputs, &locals, &w))
}

fn eval(expr: &Expr, inputs: &Inputs<'_>, locals: &[Option<f64>], w: &[Option<f64>]) -> f64 {
    match expr {
        Expr::Operand(op) => match *op {
            Operand::Const(c) => c,
            Operand::Input(i) => inputs.get(i),
            Operand::Local(l) => locals
                .get(l as usize)
                .copied()
                .flatten()
                .unwrap_or_else(|| panic!("read of unset local t{l}")),
            Operand::Cross(s) => w[s as usize].unwrap_or_else(|| panic!("read of unset w[{s}]")),
        },
        Expr::Unary(op, a) => op.eval(eval(a, inputs, locals, w)),
        Expr::Binary(op, a, b) => op.eval(eval(a, inputs, locals, w), eval(b, inputs, locals, w)),
    }
}
