//! Time to read each fixture model (front end and symbolic evaluation, no differentiation):
//! the front end's share of the macro's expansion time. Also prints the size of each
//! model's DAG once.
//!
//! `cargo bench -p nmpc-codegen --bench front_end`

use criterion::{criterion_group, criterion_main, Criterion};
use syn::parse::Parser;

/// `pub mod name { src }` with the kernel attributes `roles` added.
fn module(src: &str, name: &str, roles: &[(&str, &str)]) -> syn::ItemMod {
    let file: syn::File = syn::parse_str(src).expect("the fixture parses");
    let mut items = file.items;
    for (func, attr) in roles {
        let attrs = syn::Attribute::parse_outer
            .parse_str(&format!("#[{attr}]"))
            .expect("the attribute parses");
        for item in &mut items {
            if let syn::Item::Fn(f) = item {
                if f.sig.ident == func {
                    f.attrs.extend(attrs.clone());
                }
            }
        }
    }
    let mut m: syn::ItemMod = syn::parse_str(&format!("pub mod {name} {{}}")).expect("module");
    m.content.as_mut().expect("inline module").1 = items;
    m
}

fn fixtures() -> Vec<(&'static str, syn::ItemMod)> {
    let stage = [("f", "dynamics(discrete)"), ("l", "stage_cost")];
    vec![
        (
            "holonomic",
            module(
                include_str!("../tests/fixtures/holonomic.rs"),
                "holonomic",
                &[
                    ("f", "dynamics(discrete)"),
                    ("l", "stage_cost"),
                    ("wheels", "path_constraint"),
                ],
            ),
        ),
        (
            "arm",
            module(
                include_str!("../tests/fixtures/arm.rs"),
                "arm",
                &[
                    ("f", "dynamics(discrete)"),
                    ("l", "stage_cost"),
                    ("g", "path_constraint"),
                    ("terminal", "terminal_cost"),
                    ("terminal_g", "terminal_constraint"),
                ],
            ),
        ),
        (
            "newton_euler",
            module(
                include_str!("../tests/fixtures/newton_euler.rs"),
                "newton_euler",
                &stage,
            ),
        ),
        (
            "tour",
            module(include_str!("../tests/fixtures/tour.rs"), "tour", &stage),
        ),
    ]
}

fn bench(c: &mut Criterion) {
    for (name, m) in fixtures() {
        let Ok(ir) = nmpc_codegen::front::parse_model(&m) else {
            panic!("fixture {name} has errors");
        };
        let mut roots = ir.dynamics.clone();
        roots.push(ir.stage_cost);
        roots.extend(&ir.path_constraints);
        roots.extend(ir.terminal_cost);
        roots.extend(&ir.terminal_constraints);
        eprintln!(
            "{name}: {} DAG nodes, {} operations reachable from the outputs",
            ir.graph.len(),
            ir.graph.op_count(&roots)
        );
        c.bench_function(&format!("parse_model/{name}"), |b| {
            b.iter(|| nmpc_codegen::front::parse_model(&m).is_ok())
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
