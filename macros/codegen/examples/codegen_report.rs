//! Operation counts per kernel and expansion times of the back end on the test models
//! (the holonomic robot of thesis eq. 2.47-2.48, and a 3R Newton-Euler arm of the size of the
//! thesis' chapter 6 model).
//!
//! ```sh
//! cargo run --release -p nmpc-codegen --example codegen_report            # counts and times
//! cargo run --release -p nmpc-codegen --example codegen_report -- DIR   # also write DIR/<model>.rs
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
use support::models::{Arm, CartPendulum, Holonomic, HolonomicSinc, Nested, SpatialArm};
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

fn report<M: TestModel>(dir: Option<&str>) {
    let ir = model_ir::<M>();
    let (gen, t_generate) = best_of(5, || pipeline::generate(&ir).expect("generates"));
    let (tokens, t_items) = best_of(5, || {
        pipeline::items(&ir, &Options::default()).expect("generates")
    });
    println!(
        "\n## {} (model outputs: {} ops; {} nodes after differentiation)",
        M::NAME,
        ir.graph.op_count(&outputs(&ir)),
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
    if let Some(dir) = dir {
        // For compiling the generated code alone with rustc, against the runtime's trait.
        let options = Options {
            krate: syn::parse_quote!(::nmpc_runtime),
        };
        let src = pipeline::source(&ir, &options).expect("generates");
        let path = format!("{dir}/{}.rs", M::NAME);
        std::fs::write(&path, src).expect("writable directory");
        println!("wrote {path}");
    }
}

/// Every output root of the model (before differentiation).
fn outputs(ir: &ModelIr) -> Vec<nmpc_codegen::ir::NodeId> {
    let mut roots = ir.dynamics.clone();
    roots.push(ir.stage_cost);
    roots.extend(&ir.path_constraints);
    roots.extend(ir.terminal_cost);
    roots.extend(&ir.terminal_constraints);
    roots
}

fn main() {
    let dir = std::env::args().nth(1);
    let dir = dir.as_deref();
    report::<Holonomic>(dir);
    report::<HolonomicSinc>(dir);
    report::<CartPendulum>(dir);
    report::<Nested>(dir);
    report::<Arm>(dir);
    report::<SpatialArm>(dir);
}
