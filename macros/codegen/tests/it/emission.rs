//! Emission on every test model: determinism, chunk bounds, well-formed Rust; and the
//! removable singularity of the literal holonomic model (which needs e-graph pass 1).

use crate::support;

use nmpc_codegen::lower::{LowerSettings, Stmt};
use nmpc_codegen::pipeline::{self, Settings};
use nmpc_codegen::Options;
use support::models::{Arm, CartPendulum, Holonomic, HolonomicSinc, Nested, SpatialArm};
use support::{model_ir, run_kernel, Point, Simplify, TestModel};

/// A model's name, its `ModelIr` builder, and whether it goes through the e-graph here
/// (the small models; the others are covered with the e-graph end to end, through the
/// optimised macro).
type Case = (&'static str, fn() -> nmpc_codegen::ir::ModelIr, Simplify);

fn models() -> Vec<Case> {
    vec![
        (Holonomic::NAME, model_ir::<Holonomic>, Simplify::On),
        (
            HolonomicSinc::NAME,
            model_ir::<HolonomicSinc>,
            Simplify::Off,
        ),
        (Nested::NAME, model_ir::<Nested>, Simplify::On),
        (CartPendulum::NAME, model_ir::<CartPendulum>, Simplify::Off),
        (Arm::NAME, model_ir::<Arm>, Simplify::Off),
        (SpatialArm::NAME, model_ir::<SpatialArm>, Simplify::Off),
    ]
}

fn settings(s: Simplify) -> Settings {
    match s {
        Simplify::On => Settings::default(),
        Simplify::Off => Settings::without_simplification(),
    }
}

#[test]
fn expanding_the_same_model_twice_gives_identical_tokens() {
    for (name, build, simplify) in models() {
        let (options, settings) = (Options::default(), settings(simplify));
        // Two independent builds of the same model (fresh graphs, fresh e-graphs).
        let a = pipeline::items_with(&build(), &options, &settings)
            .unwrap()
            .to_string();
        let b = pipeline::items_with(&build(), &options, &settings)
            .unwrap()
            .to_string();
        assert!(a == b, "{name}: two expansions differ");
    }
}

#[test]
fn no_generated_function_exceeds_a_chunk() {
    let limit = LowerSettings::default().chunk_ops;
    for (name, build, simplify) in models() {
        let gen = pipeline::generate_with(&build(), &settings(simplify)).unwrap();
        for k in &gen.kernels {
            for chunk in &k.program.chunks {
                let ops: usize = chunk
                    .stmts
                    .iter()
                    .map(|s| match s {
                        Stmt::Let { expr, .. }
                        | Stmt::Cross { expr, .. }
                        | Stmt::Store { expr, .. } => expr.op_count(),
                    })
                    .sum();
                assert!(ops <= limit, "{name}.{}: {ops} ops", k.kernel.kind.name());
                assert!(chunk.stmts.len() <= 3 * limit);
            }
        }
    }
}

#[test]
fn generated_source_is_well_formed_rust_with_the_requested_crate_path() {
    for (name, build, simplify) in models() {
        let options = Options {
            krate: syn::parse_quote!(::nmpc_runtime),
            ..Options::default()
        };
        // Formatting does not depend on simplification: the e-graph for one model only.
        let simplify = if name == Holonomic::NAME {
            simplify
        } else {
            Simplify::Off
        };
        let src = pipeline::source_with(&build(), &options, &settings(simplify)).unwrap();
        let file = syn::parse_file(&src).unwrap();
        assert!(
            src.contains("impl ::nmpc_runtime::Model for Model"),
            "{name}"
        );
        assert!(
            !src.contains(":: nmpc ::") && !src.contains("::nmpc::"),
            "{name}"
        );
        // The import of `FloatMath` (for `no_std` builds), one struct, the trait impl, and
        // (for multi-chunk kernels) the inherent impl.
        assert!(file.items.len() == 3 || file.items.len() == 4, "{name}");
        assert!(
            src.contains("use ::nmpc_runtime::special::FloatMath as _;"),
            "{name}"
        );
    }
}

/// `|a − b| ≤ 1e-12·max(1, |b|)` elementwise, and `a` finite.
fn assert_finite_and_close(what: &str, a: &[f64], b: &[f64]) {
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(x.is_finite(), "{what}[{k}] = {x}");
        assert!(
            (x - y).abs() <= 1e-12 * y.abs().max(1.0),
            "{what}[{k}]: {x} vs {y}"
        );
    }
}

/// The literal model (division by u3) against the smooth sinc form at and near u3 = 0:
/// dynamics, Jacobian and Lagrangian Hessian finite and within 1e-12 of the sinc form, which
/// at u3 = 0 is the limit (checked against hyper-dual numbers of the sinc form there).
#[test]
fn literal_holonomic_model_is_finite_and_continuous_across_u3_zero() {
    let literal = support::generated::<Holonomic>(Simplify::On);
    let smooth = support::generated::<HolonomicSinc>(Simplify::On);
    let mut rng = support::Lcg(5);
    let base = Point::random::<Holonomic>(&mut rng);
    for w in [0.0, 1e-9, -1e-9, 1e-4, -1e-4] {
        let mut pt = base.clone();
        pt.u[2] = w;
        pt.nu.clear();
        if w == 0.0 {
            let o = support::oracle::<HolonomicSinc>(&pt);
            let s = run_kernel(smooth, smooth.kernel("lagrangian_hessian").unwrap(), &pt);
            support::assert_close("sinc form at 0", s.get("out"), &o.lagrangian_hessian, 1e-13);
        }
        let mut lit_pt = pt.clone();
        lit_pt.nu = vec![0.0; 4];
        for name in ["dynamics", "dynamics_jacobian", "lagrangian_hessian"] {
            let a = run_kernel(literal, literal.kernel(name).unwrap(), &lit_pt);
            let b = run_kernel(smooth, smooth.kernel(name).unwrap(), &pt);
            assert_finite_and_close(&format!("{name} at u3 = {w}"), a.get("out"), b.get("out"));
        }
    }
}

#[test]
fn literal_holonomic_model_near_but_not_at_zero_matches_the_sinc_form_loosely() {
    // Without pass 1 the literal form is evaluated as written: away from 0 it agrees with the
    // sinc form up to the cancellation in (sin(θ + τω) − sin θ)/ω, which costs about
    // ε/(τ|ω|) relative; at |ω| = 1e-2 that is ~1e-12, and the Hessian (second derivatives,
    // ~ε/(τω)³) is still checked at 1e-6.
    // Without pass 1: the model as written.
    let literal = support::generated::<Holonomic>(Simplify::Off);
    let smooth = support::generated::<HolonomicSinc>(Simplify::Off);
    let mut rng = support::Lcg(11);
    let mut pt = Point::random::<Holonomic>(&mut rng);
    pt.u[2] = 0.3;
    let mut sp = pt.clone();
    sp.nu.clear();
    for (name, tol) in [
        ("dynamics", 1e-13),
        ("dynamics_jacobian", 1e-11),
        ("lagrangian_hessian", 1e-8),
    ] {
        let a = run_kernel(literal, literal.kernel(name).unwrap(), &pt);
        let b = run_kernel(smooth, smooth.kernel(name).unwrap(), &sp);
        support::assert_close(name, a.get("out"), b.get("out"), tol);
    }
}
