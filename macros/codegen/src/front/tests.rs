//! Errors of the front end: each test feeds a faulty module and checks the message and the
//! exact source text the error is spanned at.

use super::*;

/// The errors of `pub mod m { items }` as `(message, spanned source text)`.
fn errors(items: &str) -> Vec<(String, String)> {
    let m: syn::ItemMod =
        syn::parse_str(&format!("pub mod m {{ {items} }}")).expect("the test module parses");
    match parse_model(&m) {
        Ok(_) => panic!("expected errors"),
        Err(e) => e
            .into_iter()
            .map(|e| (e.to_string(), e.span().source_text().unwrap_or_default()))
            .collect(),
    }
}

/// Asserts that exactly one error matches `needle` and that it is spanned at `at`.
fn expect_one(errs: &[(String, String)], needle: &str, at: &str) {
    let hits: Vec<_> = errs.iter().filter(|(m, _)| m.contains(needle)).collect();
    assert_eq!(
        hits.len(),
        1,
        "one error containing {needle:?} in {errs:#?}"
    );
    assert_eq!(hits[0].1, at, "span of {:?}", hits[0].0);
}

/// A valid dynamics and stage cost around `body`, the body of an extra kernel or helper.
fn with_kernels(extra: &str) -> String {
    format!(
        "#[dynamics(discrete)]
         pub fn f(x: [f64; 2], u: [f64; 1], _p: [f64; 0]) -> [f64; 2] {{ [x[0] + u[0], x[1]] }}
         #[stage_cost]
         pub fn l(x: [f64; 2], _u: [f64; 1], _p: [f64; 0]) -> f64 {{ x[0] * x[0] }}
         {extra}"
    )
}

/// A path constraint with `body` (inputs `x: [f64; 2]`, `u: [f64; 1]`, `_p: [f64; 0]`).
fn constraint(body: &str) -> String {
    with_kernels(&format!(
        "#[path_constraint]
         pub fn g(x: [f64; 2], u: [f64; 1], _p: [f64; 0]) -> [f64; 1] {{ {body} }}"
    ))
}

#[test]
fn unknown_function_and_method() {
    let e = errors(&constraint("[bar(x[0]) + x[1].foo() + x[0].log(2.0)]"));
    expect_one(&e, "unknown function `bar`", "bar");
    expect_one(&e, "unknown method `foo`", "foo");
    expect_one(&e, "unknown method `log`", "log");
    assert!(e.iter().any(|(m, _)| m.contains("with `ln()`")));
    let e = errors(&constraint("[sinc(x[0])]"));
    expect_one(&e, "use nmpc::sinc;", "sinc");
}

#[test]
fn sinc_and_f64_function_syntax_resolve() {
    let m: syn::ItemMod = syn::parse_quote! {
        pub mod m {
            use nmpc::sinc as s;
            #[dynamics(discrete)]
            pub fn f(x: [f64; 1], u: [f64; 1], _p: [f64; 0]) -> [f64; 1] {
                [nmpc::sinc(x[0]) + ::nmpc::special::sinc(u[0]) + s(x[0]) + f64::cos(u[0])]
            }
            #[stage_cost]
            pub fn l(x: [f64; 1], _u: [f64; 1], _p: [f64; 0]) -> f64 { f64::powi(x[0], 2) }
        }
    };
    let ir = parse_model(&m).expect("valid");
    let v = crate::ir::evaluate(
        &ir.graph,
        &ir.dynamics,
        &crate::ir::Inputs {
            x: &[0.3],
            u: &[0.7],
            ..Default::default()
        },
    );
    let want = 2.0 * nmpc_special::sinc(0.3) + nmpc_special::sinc(0.7) + 0.7f64.cos();
    assert!((v[0] - want).abs() < 1e-15);
}

#[test]
fn non_constant_loop_bounds_and_indices() {
    let e = errors(&constraint(
        "let mut s = 0.0;
         for i in 0..(u[0] as usize) { s += x[i]; }
         [s + x[x[1] as usize] + x[u[0]]]",
    ));
    expect_one(&e, "non-constant loop bound", "u[0] as usize");
    expect_one(&e, "non-constant array index", "x[1] as usize");
    expect_one(
        &e,
        "an array index must be a compile-time constant usize, found `f64`",
        "u[0]",
    );
}

#[test]
fn index_out_of_range_is_reported_once_per_place() {
    let e = errors(&constraint(
        "let mut m = [[0.0; 2]; 3];
         for i in 0..3 { m[i][2] = x[0]; }
         [x[2] + m[3][0]]",
    ));
    // The write in the loop is reported once (not per iteration), at the index; the reads
    // at the indexing expression.
    let twos: Vec<&str> = e
        .iter()
        .filter(|(m, _)| {
            m.contains(
                "index out of range: the index is 2 but the array is `[f64; 2]` (valid \
                        indices are 0..2)",
            )
        })
        .map(|(_, at)| at.as_str())
        .collect();
    assert_eq!(twos, ["2", "x[2]"], "{e:#?}");
    expect_one(
        &e,
        "the index is 3 but the array is `[[f64; 2]; 3]`",
        "m[3]",
    );
    assert_eq!(e.len(), 3, "{e:#?}");
}

#[test]
fn array_length_mismatches() {
    let e = errors(
        &(constraint(
            "let a: [f64; 3] = [x[0], x[1]];
             let b = helper(&[x[0], x[1], x[0]]);
             [b]",
        ) + "fn helper(v: &[f64; 2]) -> f64 { v[0] }"),
    );
    expect_one(
        &e,
        "the type annotation expects `[f64; 3]`, found `[f64; 2]` (array length mismatch",
        "[x[0], x[1]]",
    );
    expect_one(&e, "argument 1 of `helper`", "&[x[0], x[1], x[0]]");
    let e = errors(
        "#[dynamics(discrete)]
         pub fn f(x: [f64; 3], u: [f64; 1], _p: [f64; 0]) -> [f64; 3] { [x[0], x[1]] }
         #[stage_cost]
         pub fn l(x: [f64; 2], _u: [f64; 1], _p: [f64; 0]) -> f64 { x[0] }",
    );
    expect_one(&e, "the return type of `f`", "[x[0], x[1]]");
    expect_one(
        &e,
        "array length mismatch: `x` has 2 elements here, but 3 in the #[dynamics] function `f`",
        "[f64; 2]",
    );
}

#[test]
fn recursion_direct_and_mutual() {
    let e = errors(
        &(constraint("[a(x[0]) + fact(x[1])]")
            + "fn a(v: f64) -> f64 { b(v) + 1.0 }
           fn b(v: f64) -> f64 { if true { a(v) } else { v } }
           fn fact(v: f64) -> f64 { v * fact(v - 1.0) }"),
    );
    expect_one(&e, "`a` -> `b` -> `a` form a cycle", "a(v)");
    expect_one(&e, "`fact` calls itself", "fact(v - 1.0)");
    assert_eq!(e.len(), 2, "{e:#?}");
}

#[test]
fn missing_duplicate_and_misplaced_kernels() {
    let e = errors("pub fn f(x: [f64; 1]) -> f64 { x[0] }");
    expect_one(&e, "has no dynamics", "m");
    expect_one(&e, "has no stage cost", "m");
    let e = errors(&with_kernels(
        "#[stage_cost]
         pub fn l2(x: [f64; 2], _u: [f64; 1], _p: [f64; 0]) -> f64 { x[1] }
         #[terminal_cost]
         #[terminal_constraint]
         pub fn t(x: [f64; 2], _p: [f64; 0]) -> f64 { x[1] }
         #[path_constraint]
         pub const C: f64 = 1.0;",
    ));
    expect_one(
        &e,
        "duplicate #[stage_cost]: `l` is already",
        "#[stage_cost]",
    );
    expect_one(
        &e,
        "`t` is already the #[terminal_cost] function",
        "#[terminal_constraint]",
    );
    expect_one(
        &e,
        "#[path_constraint] marks a function",
        "#[path_constraint]",
    );
}

#[test]
fn wrong_kernel_signatures() {
    let e = errors(
        "#[dynamics(discrete)]
         pub fn f(x: [f64; 2], u: f64, _p: [f64; 0]) -> [f64; 2] { x }
         #[stage_cost]
         pub fn l(x: [f64; 2], u: [f64; 1]) -> f64 { x[0] }
         #[terminal_cost]
         pub fn t(x: [f64; 2], _p: [f64; 0]) -> [f64; 1] { [x[0]] }
         #[path_constraint]
         pub fn g(x: [[f64; 2]; 1], _u: [f64; 1], _p: [f64; 0]) -> f64 { x[0][0] }",
    );
    expect_one(&e, "parameter 2 is `f64` and must be `[f64; NU]`", "f64");
    expect_one(&e, "`l` has 2 parameters", "x: [f64; 2], u: [f64; 1]");
    expect_one(
        &e,
        "#[terminal_cost] function: it returns `[f64; 1]`",
        "[f64; 1]",
    );
    expect_one(&e, "parameter 1 is `[[f64; 2]; 1]`", "[[f64; 2]; 1]");
    expect_one(&e, "#[path_constraint] function: it returns `f64`", "f64");
    // Sizes are compared across kernels even when a kernel's signature is otherwise wrong.
    let e = errors(
        "#[dynamics(discrete)]
         pub fn f(x: [f64; 2], u: [f64; 1], _p: [f64; 0]) -> [f64; 2] { x }
         #[stage_cost]
         pub fn l(x: [f64; 3], u: f64, _p: [f64; 1]) -> f64 { x[0] + x[3] * u }",
    );
    // The body of the mis-signed kernel is still checked.
    expect_one(&e, "the index is 3 but the array is `[f64; 3]`", "x[3]");
    expect_one(
        &e,
        "`x` has 3 elements here, but 2 in the #[dynamics] function `f`",
        "[f64; 3]",
    );
    expect_one(
        &e,
        "`p` has 1 elements here, but 0 in the #[dynamics] function `f`",
        "[f64; 1]",
    );
    expect_one(&e, "parameter 2 is `f64`", "f64");
    assert_eq!(e.len(), 4, "{e:#?}");
}

#[test]
fn dynamics_attribute_forms() {
    let kernels = |attr: &str| {
        format!(
            "const K: usize = 0;
             const R: f64 = 2.0;
             #[{attr}]
             pub fn f(x: [f64; 1], u: [f64; 1], _p: [f64; 0]) -> [f64; 1] {{ [x[0] + u[0]] }}
             #[stage_cost]
             pub fn l(x: [f64; 1], _u: [f64; 1], _p: [f64; 0]) -> f64 {{ x[0] }}"
        )
    };
    let e = errors(&kernels("dynamics"));
    expect_one(&e, "expected `#[dynamics(discrete)]`", "#[dynamics]");
    let e = errors(&kernels("dynamics(continuous)"));
    expect_one(
        &e,
        "need the number of RK4 steps",
        "#[dynamics(continuous)]",
    );
    let e = errors(&kernels("dynamics(discrete, rk4_steps = 2)"));
    expect_one(
        &e,
        "applies to continuous dynamics only",
        "#[dynamics(discrete, rk4_steps = 2)]",
    );
    let e = errors(&kernels("dynamics(continuous, rk4_steps = K)"));
    expect_one(&e, "at least 1", "#[dynamics(continuous, rk4_steps = K)]");
    let e = errors(&kernels("dynamics(continuous, rk4_steps = R)"));
    expect_one(
        &e,
        "but `R` is `f64`",
        "#[dynamics(continuous, rk4_steps = R)]",
    );
    let e = errors(&kernels("dynamics(continuous, rk4_steps = 2 * K)"));
    expect_one(&e, "positive integer literal or a usize `const`", "2 * K");
    let e = errors(&kernels("dynamics(sampled)"));
    expect_one(&e, "unknown dynamics option", "sampled");
    let e = errors(&kernels("stage_cost(x)"));
    expect_one(&e, "#[stage_cost] takes no arguments", "#[stage_cost(x)]");
}

#[test]
fn data_dependent_conditions_suggest_min_max_abs() {
    let e = errors(&constraint(
        "let y = if x[0] > 0.0 { x[0] } else { -x[0] };
         [y]",
    ));
    expect_one(
        &e,
        "`>` compares values that depend on the model's inputs",
        "x[0] > 0.0",
    );
    assert!(e[0].0.contains("`a.max(b)`, `a.min(b)` or `a.abs()`"));
    assert_eq!(e.len(), 1, "{e:#?}");
}

#[test]
fn unsupported_syntax() {
    let e = errors(&constraint(
        "let mut s = 0.0;
         while s < 1.0 { s += 1.0; }
         loop { break; }
         let k = match 1 { _ => 2.0 };
         let h = |a: f64| a * 2.0;
         let hh = h(1.0);
         let t = x.iter().sum::<f64>();
         println!(\"{}\", s);
         let pair = S { a: 1.0 };
         [s + k]",
    ));
    expect_one(
        &e,
        "`while` loops are not supported",
        "while s < 1.0 { s += 1.0; }",
    );
    expect_one(&e, "`loop` is not supported", "loop { break; }");
    expect_one(&e, "`match` is not supported", "match 1 { _ => 2.0 }");
    expect_one(&e, "closures are not supported", "|a: f64| a * 2.0");
    // The rest of a chain on an erroneous value is not reported again.
    expect_one(&e, "unknown method `iter`", "iter");
    assert!(!e.iter().any(|(m, _)| m.contains("`sum`")), "{e:#?}");
    expect_one(&e, "macro invocations (`println!`)", "println!(\"{}\", s)");
    expect_one(&e, "structs are not supported", "S { a: 1.0 }");
    // A call of the closure's name is not a second error.
    assert!(!e.iter().any(|(m, _)| m.contains("`h`")), "{e:#?}");
    assert_eq!(e.len(), 7, "{e:#?}");
}

#[test]
fn undefined_names_and_immutable_assignments() {
    let e = errors(&constraint(
        "let a = 1.0;
         a = 2.0;
         u = [0.0];
         for i in 0..2 { i = 3; }
         y = 1.0;
         [a + z]",
    ));
    expect_one(
        &e,
        "cannot assign to `a`: it is not mutable; declare it `let mut a`",
        "a",
    );
    expect_one(&e, "cannot assign to the parameter `u`", "u");
    expect_one(&e, "cannot assign to the loop variable `i`", "i");
    expect_one(&e, "cannot find variable `y` to assign to", "y");
    expect_one(&e, "cannot find value `z`", "z");
}

#[test]
fn type_mismatches() {
    let e = errors(&constraint(
        "let a = x[0] * 2;
         let b: usize = x[0];
         let c = x + 1.0;
         let d = (3).sin();
         let mut m = [0.0; 2];
         m[0] = 1;
         [a]",
    ));
    expect_one(
        &e,
        "`*` cannot combine `f64` and `usize` (write f64 literals",
        "x[0] * 2",
    );
    expect_one(
        &e,
        "the type annotation expects `usize`, found `f64`",
        "x[0]",
    );
    expect_one(
        &e,
        "`+` cannot combine `[f64; 2]` and `f64` (arithmetic on whole arrays",
        "x + 1.0",
    );
    expect_one(
        &e,
        "`sin` is an f64 function, but its argument is `usize`",
        "(3).sin()",
    );
    assert_eq!(e.len(), 5, "{e:#?}");
    expect_one(&e, "the assigned place expects `f64`, found `usize`", "1");
}

#[test]
fn errors_in_all_kernels_are_reported_together() {
    let e = errors(
        "#[dynamics(discrete)]
         pub fn f(x: [f64; 2], u: [f64; 1], _p: [f64; 0]) -> [f64; 2] { [x[0].foo(), x[5]] }
         #[stage_cost]
         pub fn l(x: [f64; 2], u: [f64; 1], _p: [f64; 0]) -> f64 {
             if u[0] < 0.0 { 1.0 } else { 0.0 }
         }
         #[terminal_cost]
         pub fn t(x: [f64; 2], _p: [f64; 0]) -> f64 { x[0] * 2 }
         #[path_constraint]
         pub fn g(x: [f64; 2], _u: [f64; 1], _p: [f64; 0]) -> [f64; 1] { [undefined] }",
    );
    expect_one(&e, "unknown method `foo`", "foo");
    expect_one(&e, "the index is 5", "x[5]");
    expect_one(&e, "`<` compares values", "u[0] < 0.0");
    expect_one(&e, "`*` cannot combine", "x[0] * 2");
    expect_one(&e, "cannot find value `undefined`", "undefined");
    assert_eq!(e.len(), 5, "{e:#?}");
}

#[test]
fn items_outside_the_language() {
    let e = errors(&with_kernels(
        "pub struct S;
         impl S {}
         static K: f64 = 1.0;
         mod inner {}
         #[cfg(test)]
         mod tests { fn anything() -> String { String::new() } }
         #[cfg(feature = \"x\")]
         pub const C: f64 = 1.0;
         #[test]
         fn a_test() {}
         type Model = f64;",
    ));
    expect_one(&e, "a `struct` is not allowed here", "pub struct S;");
    expect_one(&e, "an `impl` block is not allowed here", "impl S {}");
    expect_one(&e, "a `static` is not allowed here", "static K: f64 = 1.0;");
    expect_one(&e, "nested modules are not allowed", "mod inner {}");
    expect_one(&e, "conditional compilation", "#[cfg(feature = \"x\")]");
    expect_one(&e, "the name `Model` is reserved", "Model");
    assert_eq!(e.len(), 6, "{e:#?}");
}

#[test]
fn constants_are_checked() {
    let e = errors(&with_kernels(
        "const A: f64 = B + 1.0;
         const B: f64 = A * 2.0;
         const C: f64 = 1.0 / 0.0;
         const D: usize = 2.5;
         const E: [f64; 2] = [1.0, 2.0, 3.0];",
    ));
    expect_one(&e, "the constant `A` is defined in terms of itself", "A");
    expect_one(
        &e,
        "the constant `C` does not evaluate to a finite number",
        "1.0 / 0.0",
    );
    expect_one(&e, "the type of `D` expects `usize`, found `f64`", "2.5");
    expect_one(&e, "the type of `E` expects `[f64; 2]`", "[1.0, 2.0, 3.0]");
    assert_eq!(e.len(), 4, "{e:#?}");
}

#[test]
fn usize_arithmetic_is_checked() {
    let e = errors(
        &(constraint(
            "let mut s = 0.0;
             for i in 0..2 { s += x[i - 1]; }
             [s + (1 / (N - N)) as f64]",
        ) + "const N: usize = 3;"),
    );
    expect_one(&e, "usize underflow: 0 - 1 is negative", "i - 1");
    expect_one(&e, "division by zero: 1 / 0", "1 / (N - N)");
}

#[test]
fn strip_removes_only_kernel_attributes() {
    let mut m: syn::ItemMod = syn::parse_quote! {
        pub mod m {
            /// Docs stay.
            #[dynamics(continuous, rk4_steps = 2)]
            #[inline]
            pub fn f(x: [f64; 1], u: [f64; 1], _p: [f64; 0]) -> [f64; 1] { [x[0] + u[0]] }
            #[stage_cost]
            pub fn l(x: [f64; 1], _u: [f64; 1], _p: [f64; 0]) -> f64 { x[0] }
            #[terminal_cost]
            pub const MISPLACED: f64 = 1.0;
        }
    };
    strip_nmpc_attributes(&mut m);
    let text = quote::quote!(#m).to_string();
    for attr in ["dynamics", "stage_cost", "terminal_cost"] {
        assert!(!text.contains(attr), "{attr} left in {text}");
    }
    assert!(text.contains("inline") && text.contains("Docs stay"));
}

#[test]
fn nesting_limit_is_an_error_not_a_stack_overflow() {
    let sum = (0..40)
        .map(|i| format!("x[{}]", i % 2))
        .collect::<Vec<_>>()
        .join(" + ");
    let src = format!("pub mod m {{ {} }}", constraint(&format!("[{sum}]")));
    let m: syn::ItemMod = syn::parse_str(&src).expect("parses");
    let limits = Limits {
        max_nesting: 20,
        ..Limits::default()
    };
    let e = match parse_model_with_limits(&m, &limits) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    };
    assert!(e.to_string().contains("nests more than 20 levels"), "{e}");
    assert!(parse_model(&m).is_ok());
}

/// The tokens `crate::expand` returns, as a string.
fn expand(attr: proc_macro2::TokenStream, item: &str) -> String {
    crate::expand(attr, item.parse().expect("tokens")).to_string()
}

#[test]
fn expand_reports_every_error_and_keeps_the_plain_module() {
    let item = format!("pub mod m {{ {} }}", constraint("[x[0].foo() + x[7]]"));
    let out = expand(proc_macro2::TokenStream::new(), &item);
    assert_eq!(out.matches("compile_error").count(), 2, "{out}");
    assert!(out.contains("unknown method `foo`") && out.contains("the index is 7"));
    // The module's items are emitted without the kernel attributes, and no `Model`.
    assert!(out.contains("pub fn g"));
    assert!(!out.contains("path_constraint") && !out.contains("dynamics"));
    assert!(!out.contains("struct Model"));
}

#[test]
fn expand_rejects_other_items_and_bodiless_modules() {
    let out = expand(proc_macro2::TokenStream::new(), "pub fn f() -> f64 { 1.0 }");
    assert!(out.contains("#[nmpc_model] applies to a module"), "{out}");
    assert!(out.contains("pub fn f"));
    let out = expand(proc_macro2::TokenStream::new(), "pub mod m;");
    assert!(out.contains("needs the model inline"), "{out}");
}

#[test]
fn expand_reports_bad_options_together_with_model_errors() {
    let item = "pub mod m { pub fn f() -> f64 { 1.0 } }";
    let out = expand(quote::quote!(krate = ::x), item);
    assert!(out.contains("unknown nmpc_model option `krate`"), "{out}");
    assert!(out.contains("has no dynamics") && out.contains("has no stage cost"));
}

#[test]
fn evaluation_depth_limit_is_an_error_not_a_stack_overflow() {
    // A chain of 30 helpers, each nesting 21 levels deep: 630 levels of evaluation, more
    // than the default limit, which keeps even a debug build's 2 MiB test thread safe.
    let mut extra = String::new();
    for k in 0..30 {
        let sum = vec!["v"; 20].join(" + ");
        let next = if k == 29 {
            "v".to_string()
        } else {
            format!("h{}(v)", k + 1)
        };
        extra.push_str(&format!("fn h{k}(v: f64) -> f64 {{ {next} + {sum} }}\n"));
    }
    let src = format!("pub mod m {{ {} {extra} }}", constraint("[h0(x[0])]"));
    let m: syn::ItemMod = syn::parse_str(&src).expect("parses");
    let e = match parse_model(&m) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    };
    assert!(
        e.to_string()
            .contains("evaluation nests deeper than 500 levels"),
        "{e}"
    );
}

#[test]
fn the_documented_example_is_a_valid_model() {
    // The example of the language description in this module's docs, read from the source.
    let docs = include_str!("mod.rs");
    let mut code = String::new();
    let mut inside = false;
    for line in docs.lines() {
        let Some(text) = line.strip_prefix("//!") else {
            continue;
        };
        let text = text.strip_prefix(' ').unwrap_or(text);
        if text.starts_with("```") {
            if inside {
                break;
            }
            inside = true;
            continue;
        }
        if inside {
            code.push_str(text);
            code.push('\n');
        }
    }
    let file: syn::File = syn::parse_str(&code).expect("the example parses");
    let module = file
        .items
        .iter()
        .find_map(|i| match i {
            syn::Item::Mod(m) => Some(m),
            _ => None,
        })
        .expect("the example has a module");
    let ir = match parse_model(module) {
        Ok(ir) => ir,
        Err(e) => panic!("the documented example has errors: {e}"),
    };
    assert_eq!(
        (ir.dims.nx, ir.dims.nu, ir.dims.np, ir.dims.ng),
        (3, 2, 0, 1)
    );
    assert!(ir.terminal_cost.is_some());
    // x⁺ at x = (1, 2, 0.5), u = (2, 0.3): the forward-Euler step of the docs.
    let x = [1.0, 2.0, 0.5];
    let u = [2.0, 0.3];
    let v = crate::ir::evaluate(
        &ir.graph,
        &ir.dynamics,
        &crate::ir::Inputs {
            x: &x,
            u: &u,
            ..Default::default()
        },
    );
    let want = [
        1.0 + 0.1 * 2.0 * 0.5f64.cos(),
        2.0 + 0.1 * 2.0 * 0.5f64.sin(),
        0.5 + 0.1 * 0.3,
    ];
    assert_eq!(v, want);
}

#[test]
fn expand_of_a_valid_model_keeps_the_plain_module() {
    let item = format!("pub mod m {{ {} }}", with_kernels(""));
    let out = expand(proc_macro2::TokenStream::new(), &item);
    assert!(
        out.contains("pub fn f") && out.contains("pub fn l"),
        "{out}"
    );
    // The kernel attributes are stripped; the generated `Model` follows the items.
    assert!(
        !out.contains("# [dynamics") && !out.contains("# [stage_cost"),
        "{out}"
    );
    assert!(out.contains("pub struct Model"), "{out}");
}
