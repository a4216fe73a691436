//! Compile cost of the thesis models (issue 7), part 1: the time the code generator takes
//! to expand each model file, with the engine called as a library exactly as the
//! `#[nmpc_model]` macro calls it.
//!
//! Per model file `models/src/<chapter>/<name>_model.rs`:
//! - `expand/<name>/front`: `nmpc_codegen::front::parse_model` (syn AST → model IR:
//!   unrolling, inlining, the scalar DAG);
//! - `expand/<name>/macro`: `nmpc_codegen::expand` on the module, the whole macro (front end,
//!   e-graph passes, differentiation, lowering, emission of the tokens).
//!
//! The second part, the time rustc takes to build the expanded models, is
//! `benches/build_cost.sh`. This benchmark is built in release (`cargo bench`), i.e. with
//! the same optimised engine that `[profile.dev.build-override] opt-level = 3` gives the
//! macro in dev builds.
//!
//! ```sh
//! cargo bench --bench expand     # ~2 min
//! ```
#![warn(missing_docs)]

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};

/// The thesis model files, relative to the package root.
const MODELS: [&str; 6] = [
    "models/src/point_stabilization/holonomic_model.rs",
    "models/src/acceleration/double_integrator_model.rs",
    "models/src/acceleration/robot_model.rs",
    "models/src/path_following/augmented_model.rs",
    "models/src/arm/newton_euler_model.rs",
    "models/src/arm/lagrangian_model.rs",
];

/// The `#[nmpc_model]` module of a model file, without that attribute, and the attribute's
/// arguments (the tokens the macro receives).
fn model_module(path: &str) -> (proc_macro2::TokenStream, syn::ItemMod) {
    let full = format!("{}/{path}", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(&full).unwrap_or_else(|e| panic!("{full}: {e}"));
    let file = syn::parse_file(&src).unwrap_or_else(|e| panic!("{full}: {e}"));
    for item in file.items {
        let syn::Item::Mod(mut module) = item else {
            continue;
        };
        let Some(at) = module
            .attrs
            .iter()
            .position(|a| a.path().is_ident("nmpc_model"))
        else {
            continue;
        };
        let attr = module.attrs.remove(at);
        let args = match attr.meta {
            syn::Meta::List(list) => list.tokens,
            _ => Default::default(),
        };
        return (args, module);
    }
    panic!("{full}: no #[nmpc_model] module");
}

fn expand(c: &mut Criterion) {
    for path in MODELS {
        let (args, module) = model_module(path);
        let name = module.ident.to_string();
        let tokens = quote::ToTokens::into_token_stream(module.clone());
        let out = nmpc_codegen::expand(args.clone(), tokens.clone()).to_string();
        assert!(
            !out.contains("compile_error"),
            "{path} does not expand: {out}"
        );
        println!("{name}: {} bytes of generated tokens", out.len());
        c.bench_function(&format!("expand/{name}/front"), |b| {
            b.iter(|| nmpc_codegen::front::parse_model(std::hint::black_box(&module)).is_ok())
        });
        c.bench_function(&format!("expand/{name}/macro"), |b| {
            b.iter(|| nmpc_codegen::expand(args.clone(), tokens.clone()))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(3))
        .sample_size(10);
    targets = expand
}
criterion_main!(benches);
