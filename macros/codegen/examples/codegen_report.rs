//! Operation counts per kernel and expansion times of the back end on the test models
//! (the holonomic robot of thesis eq. 2.47-2.48, and a 3R Newton-Euler arm of the size of the
//! thesis' chapter 6 model).
//!
//! ```sh
//! cargo run --release -p nmpc-codegen --example codegen_report            # counts and times
//! cargo run --release -p nmpc-codegen --example codegen_report -- arm.rs  # also write the arm's source
//! ```
//!
//! Times are wall-clock of one expansion each (`pipeline::items`, the work the macro does
//! after the front end), best of five; they are measurements, not assertions.

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::{Duration, Instant};

use nmpc_codegen::ir::ModelIr;
use nmpc_codegen::pipeline;
use nmpc_codegen::Options;
use support::models::{Arm, CartPendulum, Holonomic, HolonomicSinc, Nested};
use support::{model_ir, TestModel};

fn best_of<T>(n: usize, mut f: impl FnMut() -> T) -> (T, Duration) {
    let mut best = Duration::MAX;
    let mut last = None;
    for _ in 0..n {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed());
        last = Some(v);
    }
    (last.expect("n > 0"), best)
}

fn report<M: TestModel>() -> ModelIr {
    let ir = model_ir::<M>();
    let (gen, t_generate) = best_of(5, || pipeline::generate(&ir).expect("generates"));
    let (tokens, t_items) = best_of(5, || {
        pipeline::items(&ir, &Options::default()).expect("generates")
    });
    println!(
        "\n## {} (model DAG: {} ops; {} nodes after differentiation)",
        M::NAME,
        ir.graph.op_count(&ir.dynamics),
        gen.graph.len()
    );
    println!("| kernel | ops before pass 2 | ops emitted | chunks | lets (max/chunk) |");
    println!("|---|---:|---:|---:|---:|");
    for k in &gen.kernels {
        println!(
            "| {} | {} | {} | {} | {} |",
            k.kernel.kind.name(),
            k.ops_before_simplification,
            k.program.op_count(),
            k.program.chunks.len(),
            k.program.max_lets_per_chunk()
        );
    }
    println!(
        "generate: {:.1} ms; generate + emit tokens: {:.1} ms; {} bytes of tokens",
        t_generate.as_secs_f64() * 1e3,
        t_items.as_secs_f64() * 1e3,
        tokens.to_string().len()
    );
    ir
}

fn main() {
    report::<Holonomic>();
    report::<HolonomicSinc>();
    report::<CartPendulum>();
    report::<Nested>();
    let arm = report::<Arm>();
    if let Some(path) = std::env::args().nth(1) {
        let options = Options {
            krate: syn::parse_quote!(::nmpc_runtime),
        };
        let src = pipeline::source(&arm, &options).expect("generates");
        std::fs::write(&path, src).expect("writable path");
        println!("\nwrote the arm's generated items to {path}");
    }
}
