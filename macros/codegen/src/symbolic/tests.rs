//! Symbolic evaluation against plain Rust: every fixture model in `tests/fixtures` is
//! compiled into this test binary as ordinary Rust (`include!`) and also read by the front
//! end as tokens (`include_str!`); the DAG evaluated by the reference interpreter must give
//! the same numbers as the compiled functions at random points.

use crate::front::{parse_model, parse_model_with_limits, Limits};
use crate::ir::{evaluate, Dims, Inputs, ModelIr, TimeDomain};
use syn::parse::Parser;

// The fixtures are written in the model language's style (index loops, explicit copies),
// which clippy would rather see as iterators; that style is the point of the fixtures.
#[allow(dead_code, clippy::all)]
mod holonomic {
    include!("../../tests/fixtures/holonomic.rs");
}
#[allow(dead_code, clippy::all)]
mod arm {
    include!("../../tests/fixtures/arm.rs");
}
#[allow(dead_code, clippy::all)]
mod cartpole {
    include!("../../tests/fixtures/cartpole.rs");
}
#[allow(dead_code, clippy::all)]
mod newton_euler {
    include!("../../tests/fixtures/newton_euler.rs");
}
#[allow(dead_code, clippy::all)]
mod tour {
    include!("../../tests/fixtures/tour.rs");
}

const HOLONOMIC: &str = include_str!("../../tests/fixtures/holonomic.rs");
const ARM: &str = include_str!("../../tests/fixtures/arm.rs");
const CARTPOLE: &str = include_str!("../../tests/fixtures/cartpole.rs");
const NEWTON_EULER: &str = include_str!("../../tests/fixtures/newton_euler.rs");
const TOUR: &str = include_str!("../../tests/fixtures/tour.rs");

/// The module `pub mod name { src }` with the kernel attribute `roles[k].1` added to the
/// function `roles[k].0`.
pub(crate) fn module(src: &str, name: &str, roles: &[(&str, &str)]) -> syn::ItemMod {
    let file: syn::File = syn::parse_str(src).expect("the fixture parses");
    let mut items = file.items;
    for (func, attr) in roles {
        let attrs = syn::Attribute::parse_outer
            .parse_str(&format!("#[{attr}]"))
            .expect("the attribute parses");
        let item = items
            .iter_mut()
            .find_map(|i| match i {
                syn::Item::Fn(f) if f.sig.ident == func => Some(f),
                _ => None,
            })
            .unwrap_or_else(|| panic!("the fixture has no function `{func}`"));
        item.attrs.extend(attrs);
    }
    let mut m: syn::ItemMod = syn::parse_str(&format!("pub mod {name} {{}}")).expect("module");
    m.content.as_mut().expect("inline module").1 = items;
    m
}

fn read(src: &str, name: &str, roles: &[(&str, &str)]) -> ModelIr {
    match parse_model(&module(src, name, roles)) {
        Ok(ir) => ir,
        Err(e) => {
            let all: Vec<String> = e.into_iter().map(|e| e.to_string()).collect();
            panic!("the fixture `{name}` has errors: {all:#?}")
        }
    }
}

/// A small deterministic generator (64-bit LCG, top 53 bits) for test points.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let unit = (self.0 >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }

    fn array<const N: usize>(&mut self, lo: f64, hi: f64) -> [f64; N] {
        std::array::from_fn(|_| self.uniform(lo, hi))
    }
}

fn assert_close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        let tol = 1e-14 * g.abs().max(w.abs());
        assert!(
            (g - w).abs() <= tol,
            "{what}[{k}]: symbolic {g:e} vs plain Rust {w:e}"
        );
    }
}

fn expect_err(r: Result<ModelIr, syn::Error>) -> syn::Error {
    match r {
        Ok(_) => panic!("expected errors"),
        Err(e) => e,
    }
}

fn eval(ir: &ModelIr, roots: &[crate::ir::NodeId], x: &[f64], u: &[f64], p: &[f64]) -> Vec<f64> {
    let inputs = Inputs {
        x,
        u,
        p,
        ..Default::default()
    };
    evaluate(&ir.graph, roots, &inputs)
}

#[test]
fn holonomic_literal_model_matches_plain_rust() {
    let ir = read(
        HOLONOMIC,
        "holonomic",
        &[
            ("f", "dynamics(discrete)"),
            ("l", "stage_cost"),
            ("wheels", "path_constraint"),
        ],
    );
    assert_eq!(ir.name, "holonomic");
    assert_eq!(
        ir.dims,
        Dims {
            nx: 3,
            nu: 3,
            np: 0,
            ng: 4,
            ngt: 0
        }
    );
    assert_eq!(ir.time_domain, TimeDomain::Discrete);
    assert!(ir.terminal_cost.is_none() && ir.terminal_constraints.is_empty());
    let mut rng = Rng(1);
    for _ in 0..100 {
        let x = rng.array::<3>(-2.0, 2.0);
        let u = rng.array::<3>(-1.5, 1.5);
        let p: [f64; 0] = [];
        assert_close(
            &eval(&ir, &ir.dynamics, &x, &u, &p),
            &holonomic::f(x, u, p),
            "f",
        );
        assert_close(
            &eval(&ir, &[ir.stage_cost], &x, &u, &p),
            &[holonomic::l(x, u, p)],
            "l",
        );
        assert_close(
            &eval(&ir, &ir.path_constraints, &x, &u, &p),
            &holonomic::wheels(x, u, p),
            "wheels",
        );
    }
}

#[test]
fn arm_with_matrices_helpers_and_reverse_loops_matches_plain_rust() {
    let ir = read(
        ARM,
        "arm",
        &[
            ("f", "dynamics(discrete)"),
            ("l", "stage_cost"),
            ("g", "path_constraint"),
            ("terminal", "terminal_cost"),
            ("terminal_g", "terminal_constraint"),
        ],
    );
    assert_eq!(
        ir.dims,
        Dims {
            nx: 6,
            nu: 3,
            np: 2,
            ng: 3,
            ngt: 2
        }
    );
    let terminal = ir.terminal_cost.expect("terminal cost");
    let mut rng = Rng(2);
    for _ in 0..50 {
        let x = rng.array::<6>(-3.0, 3.0);
        let u = rng.array::<3>(-1.0, 1.0);
        let p = rng.array::<2>(-1.0, 1.0);
        assert_close(&eval(&ir, &ir.dynamics, &x, &u, &p), &arm::f(x, u, p), "f");
        assert_close(
            &eval(&ir, &[ir.stage_cost], &x, &u, &p),
            &[arm::l(x, u, p)],
            "l",
        );
        assert_close(
            &eval(&ir, &ir.path_constraints, &x, &u, &p),
            &arm::g(x, u, p),
            "g",
        );
        assert_close(
            &eval(&ir, &[terminal], &x, &[], &p),
            &[arm::terminal(x, p)],
            "F",
        );
        assert_close(
            &eval(&ir, &ir.terminal_constraints, &x, &[], &p),
            &arm::terminal_g(x, p),
            "gT",
        );
    }
}

#[test]
fn continuous_cartpole_with_parameters_matches_plain_rust() {
    let ir = read(
        CARTPOLE,
        "cartpole",
        &[
            ("f", "dynamics(continuous, rk4_steps = STEPS)"),
            ("l", "stage_cost"),
            ("terminal", "terminal_cost"),
            ("terminal_g", "terminal_constraint"),
        ],
    );
    assert_eq!(ir.time_domain, TimeDomain::Continuous { rk4_steps: 4 });
    assert_eq!(
        ir.dims,
        Dims {
            nx: 4,
            nu: 1,
            np: 3,
            ng: 0,
            ngt: 2
        }
    );
    let terminal = ir.terminal_cost.expect("terminal cost");
    let mut rng = Rng(3);
    for _ in 0..100 {
        let x = rng.array::<4>(-1.0, 1.0);
        let u = rng.array::<1>(-10.0, 10.0);
        let p = [
            rng.uniform(0.5, 2.0),
            rng.uniform(0.1, 1.0),
            rng.uniform(0.3, 1.0),
        ];
        assert_close(
            &eval(&ir, &ir.dynamics, &x, &u, &p),
            &cartpole::f(x, u, p),
            "f",
        );
        assert_close(
            &eval(&ir, &[ir.stage_cost], &x, &u, &p),
            &[cartpole::l(x, u, p)],
            "l",
        );
        assert_close(
            &eval(&ir, &[terminal], &x, &[], &p),
            &[cartpole::terminal(x, p)],
            "F",
        );
        assert_close(
            &eval(&ir, &ir.terminal_constraints, &x, &[], &p),
            &cartpole::terminal_g(x, p),
            "gT",
        );
    }
}

#[test]
fn newton_euler_arm_with_adjoints_and_tuples_matches_plain_rust() {
    let ir = read(
        NEWTON_EULER,
        "newton_euler",
        &[("f", "dynamics(discrete)"), ("l", "stage_cost")],
    );
    let mut rng = Rng(5);
    for _ in 0..50 {
        let x = rng.array::<6>(-3.0, 3.0);
        let u = rng.array::<3>(-2.0, 2.0);
        let p: [f64; 0] = [];
        assert_close(
            &eval(&ir, &ir.dynamics, &x, &u, &p),
            &newton_euler::f(x, u, p),
            "f",
        );
        assert_close(
            &eval(&ir, &[ir.stage_cost], &x, &u, &p),
            &[newton_euler::l(x, u, p)],
            "l",
        );
    }
}

#[test]
fn language_tour_matches_plain_rust() {
    let ir = read(
        TOUR,
        "tour",
        &[("f", "dynamics(discrete)"), ("l", "stage_cost")],
    );
    let mut rng = Rng(4);
    for _ in 0..100 {
        let x = rng.array::<4>(-1.0, 1.0);
        let u = rng.array::<2>(-1.0, 1.0);
        let p = rng.array::<1>(-1.0, 1.0);
        assert_close(&eval(&ir, &ir.dynamics, &x, &u, &p), &tour::f(x, u, p), "f");
        assert_close(
            &eval(&ir, &[ir.stage_cost], &x, &u, &p),
            &[tour::l(x, u, p)],
            "l",
        );
    }
}

#[test]
fn repeated_subexpressions_are_shared() {
    // The same helper on the same arguments, called from many places and loop iterations,
    // produces one set of nodes: the DAG stays the size of the distinct maths.
    let m: syn::ItemMod = syn::parse_quote! {
        pub mod shared {
            fn heavy(a: f64, b: f64) -> f64 {
                (a * b).sin() + (a + b).exp() / (a - b).cos()
            }
            #[dynamics(discrete)]
            pub fn f(x: [f64; 2], u: [f64; 1], _p: [f64; 0]) -> [f64; 2] {
                let mut s = 0.0;
                for _ in 0..50 {
                    s += heavy(x[0], x[1]);
                }
                [x[0] + heavy(x[0], x[1]) * u[0], s]
            }
            #[stage_cost]
            pub fn l(x: [f64; 2], u: [f64; 1], _p: [f64; 0]) -> f64 {
                heavy(x[0], x[1]) + heavy(x[0], x[1]) * u[0]
            }
        }
    };
    let ir = parse_model(&m).expect("valid model");
    // heavy: *, sin, +, exp, -, cos, /, + = 8 operations, shared by every call.
    let heavy_ops = 8;
    assert_eq!(ir.graph.op_count(&[ir.stage_cost]), heavy_ops + 2);
    // f: heavy once, x0 + heavy*u0 (2 ops), and the running sum s: 49 additions of the
    // same node (s + h, (s + h) + h, ...), each a new node.
    assert_eq!(ir.graph.op_count(&ir.dynamics), heavy_ops + 2 + 49);
    let all: Vec<_> = ir.dynamics.iter().copied().chain([ir.stage_cost]).collect();
    assert_eq!(ir.graph.op_count(&all), heavy_ops + 2 + 49 + 1);
}

#[test]
fn evaluation_limits_are_compile_errors() {
    let m: syn::ItemMod = syn::parse_quote! {
        pub mod big {
            #[dynamics(discrete)]
            pub fn f(x: [f64; 1], u: [f64; 1], _p: [f64; 0]) -> [f64; 1] {
                let mut s = x[0];
                for i in 0..100 {
                    for j in 0..100 {
                        s = s * u[0] + (i * j) as f64;
                    }
                }
                [s]
            }
            #[stage_cost]
            pub fn l(x: [f64; 1], _u: [f64; 1], _p: [f64; 0]) -> f64 {
                x[0]
            }
        }
    };
    assert!(parse_model(&m).is_ok());
    let limits = Limits {
        max_steps: 20_000,
        ..Limits::default()
    };
    let e = expect_err(parse_model_with_limits(&m, &limits));
    assert!(
        e.to_string().contains("exceeds the limit of 20000 steps"),
        "{e}"
    );
    let limits = Limits {
        max_nodes: 1_000,
        ..Limits::default()
    };
    let e = expect_err(parse_model_with_limits(&m, &limits));
    assert!(e.to_string().contains("limit of 1000 DAG nodes"), "{e}");
    let limits = Limits {
        max_loop_iterations: 50,
        ..Limits::default()
    };
    let e = expect_err(parse_model_with_limits(&m, &limits));
    assert!(
        e.to_string()
            .contains("unrolls to 100 iterations; the limit is 50"),
        "{e}"
    );
}
