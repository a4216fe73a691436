//! `nmpc export` end to end: export the holonomic robot of thesis chapter 3 (the models
//! crate's own model file, once as it is and once with test code and an import added for
//! the exporter to drop and to keep), build the exported crate offline, run its example,
//! and compare its controls with the macro path (the same model file compiled by
//! `#[nmpc_model]` in the models crate, the same problem, the same settings); check the
//! exported crate's dependency tree.
//!
//! Each exported crate builds in a target directory of its own under cargo's
//! `CARGO_TARGET_TMPDIR` (`target/tmp/export/<name>-target`), kept between runs: the first
//! (cold) build compiles the runtime and its dependencies, later ones only the exported crate.
//! This is the slow test of the CLI, and deliberately so: it is the only proof that an
//! exported controller compiles and behaves like the macro's.

use std::path::{Path, PathBuf};
use std::process::Command;

use nmpc::prelude::*;
// The model file compiled by the macro (in the models crate): the oracle of the exported
// kernels.
use nmpc_models::point_stabilization::holonomic;

/// The models crate's chapter-3 model file, the one the macro path compiles.
pub(crate) fn model_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models/src/point_stabilization/holonomic_model.rs")
}

/// The test code and the import that [`model_file_with_test_code`] adds to the model's
/// module: the exporter drops the first and keeps the second (which the exported crate then
/// compiles). Neither changes the model, so the macro path's oracle stays the same.
const ADDED_ITEMS: &str = r#"
    use std::f64::consts::PI;

    /// The orientation range of X = [−2, 2]² × [−π, π] (an imported constant).
    pub const THETA_MAX: f64 = PI;

    /// Test code: ignored by the generator and not exported.
    #[cfg(test)]
    pub mod tests {
        /// Would need a dev-dependency in a real model.
        pub fn only_in_tests() -> f64 {
            1.0
        }
    }
"#;

/// The models crate's model file with [`ADDED_ITEMS`] at the end of its `#[nmpc_model]`
/// module (the file's last `}`), written to `dir`.
fn model_file_with_test_code(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(model_file()).unwrap();
    let end = text.trim_end().len() - 1;
    assert_eq!(&text[end..end + 1], "}", "the module closes the file");
    let path = dir.join("holonomic_model.rs");
    std::fs::write(
        &path,
        format!("{}{ADDED_ITEMS}{}", &text[..end], &text[end..]),
    )
    .unwrap();
    path
}

/// τ and the Table 3.1 weights Q = diag(1, 1, 2), R = 0.05 Q (the models crate's fit).
const THESIS_PARAMS: [f64; 7] = [0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1];

const CONFIG: &str = r#"
horizon = 10
params = [0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1]
qp = "clarabel"

[bounds]
state_lower = [-3.0, -3.0, -4.0]
state_upper = [3.0, 3.0, 4.0]
path_lower = [-12.0, -12.0, -12.0, -12.0]
path_upper = [12.0, 12.0, 12.0, 12.0]

[solver]
max_iter = 30
tol_stationarity = 1e-9

[example]
x0 = [2.0, 2.0, 3.141592653589793]
steps = 25
"#;

pub(crate) fn cargo() -> Command {
    Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
}

pub(crate) fn run(cmd: &mut Command) -> String {
    let out = cmd.output().expect("command runs");
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The numbers between `key = [` and the next `]` of an example line.
pub(crate) fn array_after(line: &str, key: &str) -> Vec<f64> {
    let start = line.find(&format!("{key} = [")).unwrap() + key.len() + 4;
    let end = start + line[start..].find(']').unwrap();
    line[start..end]
        .split(", ")
        .map(|s| s.parse().unwrap())
        .collect()
}

/// The macro path: the same OCP, settings and closed loop as the exported example.
fn macro_path_controls(x0: [f64; 3], steps: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    let ocp = Ocp::new(holonomic::Model, 10)
        .unwrap()
        .state_bounds(&[-3.0, -3.0, -4.0], &[3.0, 3.0, 4.0])
        .unwrap()
        .path_bounds(&[-12.0; 4], &[12.0; 4])
        .unwrap()
        .params(&THESIS_PARAMS)
        .unwrap();
    let settings = SqpSettings {
        max_iter: 30,
        tol_stationarity: 1e-9,
        ..SqpSettings::default()
    };
    // The export's backend (`qp = "clarabel"` in CONFIG).
    let mut sqp =
        Sqp::<_, ClarabelQp>::with_qp_settings(ocp, settings, Default::default()).unwrap();
    let mut x = x0;
    let mut out = Vec::new();
    for _ in 0..steps {
        sqp.set_params(&THESIS_PARAMS).unwrap();
        let sol = sqp.solve(&x).unwrap();
        assert!(sol.status.is_solved(), "{:?}", sol.status);
        let u: [f64; 3] = sol.u(0).try_into().unwrap();
        out.push((x.to_vec(), u.to_vec()));
        let mut next = [0.0; 3];
        holonomic::Model.dynamics(&x, &u, &THESIS_PARAMS, 0.1, &mut next);
        x = next;
    }
    out
}

/// Exports `model` with `config` into `target/tmp/export/<name>`, builds the crate offline
/// (in a target directory of its own, `target/tmp/export/<name>-target`, kept between runs)
/// and returns its directory and the example's `step` lines.
///
/// Each export has its own target directory, so that the two tests build at the same time
/// (their example binaries have the same name). The build is unoptimised and has line tables
/// only, unlike the exported crate's own dev profile (which optimises its dependencies for
/// its users): the test checks that the crate compiles and what it computes, and Rust neither
/// reorders nor contracts floating-point operations, so the results are the same at every
/// optimisation level, while an optimised build of the dependency tree takes much longer.
fn export_build_run(name: &str, model: &Path, config: &str) -> (PathBuf, Vec<String>) {
    let dir = export_only(name, model, config);
    let target = dir.with_file_name(format!("{name}-target"));
    run(cargo()
        .current_dir(&dir)
        .env("CARGO_TARGET_DIR", &target)
        .env("CARGO_PROFILE_DEV_DEBUG", "line-tables-only")
        .args(["build", "--offline", "--lib", "--example", "closed_loop"])
        .args(["--config", r#"profile.dev.package."*".opt-level = 0"#]));
    let output = run(&mut Command::new(target.join("debug/examples/closed_loop")));
    (dir, step_lines(&output))
}

/// Checks an example's `--bench` line, `bench <language>: <n> steps; step median a us,
/// worst b us; outside the solver median c us, worst d us`: `n` steps, and
/// `0 ≤ c ≤ a ≤ b`, `c ≤ d` (the part outside the solver is part of the call). Says nothing
/// of the times themselves (benchmarks judge those, not tests).
pub(crate) fn assert_bench_line(output: &str, language: &str, steps: usize) {
    let prefix = format!("bench {language}: {steps} steps; step median ");
    let line = output
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no `{prefix}` line in:\n{output}"));
    let numbers: Vec<f64> = line[prefix.len()..]
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|w| w.parse().ok())
        .collect();
    let [a, b, c, d] = numbers[..] else {
        panic!("four times expected in {line}");
    };
    assert!(0.0 <= c && c <= a && a <= b && c <= d, "{line}");
}

/// The lines of an example's output that start with `step `.
pub(crate) fn step_lines(output: &str) -> Vec<String> {
    output
        .lines()
        .filter(|l| l.starts_with("step "))
        .map(str::to_string)
        .collect()
}

/// Exports `model` with `config` into `target/tmp/export/<name>` and returns its directory.
pub(crate) fn export_only(name: &str, model: &Path, config: &str) -> PathBuf {
    let base = Path::new(env!("CARGO_TARGET_TMPDIR")).join("export");
    let dir = base.join(name);
    std::fs::create_dir_all(&base).unwrap();
    let config_file = base.join(format!("{name}.toml"));
    std::fs::write(&config_file, config).unwrap();
    let summary = run(Command::new(env!("CARGO_BIN_EXE_nmpc")).args([
        "export".as_ref(),
        "--model".as_ref(),
        model.as_os_str(),
        "--out".as_ref(),
        dir.as_os_str(),
        "--config".as_ref(),
        config_file.as_os_str(),
    ]));
    assert!(summary.contains("exported"), "{summary}");
    dir
}

/// A C compiler: `$CC`, else `cc`.
fn c_compiler() -> Command {
    Command::new(std::env::var_os("CC").unwrap_or_else(|| "cc".into()))
}

/// Builds the exported crate's C package (`c/`, in the target directory of
/// [`export_build_run`], `target/tmp/export/<name>-target`), compiles `source` (relative to
/// the exported crate `dir`) against its header and static library `lib<lib>.a`, runs it and
/// returns its standard output.
fn build_and_run_c(dir: &Path, name: &str, source: &Path, lib: &str) -> String {
    let base = Path::new(env!("CARGO_TARGET_TMPDIR")).join("export");
    let target = base.join(format!("{name}-target"));
    run(cargo()
        .current_dir(dir.join("c"))
        .env("CARGO_TARGET_DIR", &target)
        .env("CARGO_PROFILE_DEV_DEBUG", "line-tables-only")
        .args(["build", "--offline"])
        .args(["--config", r#"profile.dev.package."*".opt-level = 0"#]));
    let exe = base.join(format!(
        "{name}-{}",
        source.file_stem().unwrap().to_str().unwrap()
    ));
    let archive = target.join(format!("debug/lib{lib}.a"));
    run(c_compiler()
        .current_dir(dir)
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-Ic/include",
        ])
        .arg(source)
        .arg(&archive)
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe));
    run(&mut Command::new(&exe))
}

/// Error paths of the C ABI, against the holonomic export: NULL pointers, a NaN state, an
/// unknown status code; then a good step still works and reports a solved status.
const C_ERRORS_TEST: &str = r#"
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "holonomic_controller.h"

#define CHECK(cond) do { if (!(cond)) { printf("FAILED: %s (line %d)\n", #cond, __LINE__); return 1; } } while (0)

int main(void) {
    int32_t error = -1;
    holonomic_controller *c = holonomic_controller_new(&error);
    CHECK(c != NULL && error == HOLONOMIC_CONTROLLER_OK);
    double x[HOLONOMIC_CONTROLLER_NX] = {1.0, -0.5, 0.3};
    double p[HOLONOMIC_CONTROLLER_NP] = {0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1};
    double u[HOLONOMIC_CONTROLLER_NU] = {7.0, 7.0, 7.0};
    holonomic_controller_step_report r;
    CHECK(holonomic_controller_step(NULL, x, p, u, &r) == HOLONOMIC_CONTROLLER_NULL_POINTER);
    CHECK(holonomic_controller_step(c, NULL, p, u, &r) == HOLONOMIC_CONTROLLER_NULL_POINTER);
    CHECK(holonomic_controller_step(c, x, NULL, u, &r) == HOLONOMIC_CONTROLLER_NULL_POINTER);
    CHECK(holonomic_controller_step(c, x, p, NULL, &r) == HOLONOMIC_CONTROLLER_NULL_POINTER);
    x[1] = NAN;
    CHECK(holonomic_controller_step(c, x, p, u, &r) == HOLONOMIC_CONTROLLER_INVALID_INPUT);
    p[0] = INFINITY;
    x[1] = -0.5;
    CHECK(holonomic_controller_step(c, x, p, u, &r) == HOLONOMIC_CONTROLLER_INVALID_INPUT);
    CHECK(u[0] == 7.0 && u[1] == 7.0 && u[2] == 7.0);
    CHECK(strcmp(holonomic_controller_status_name(99), "unknown") == 0);
    CHECK(strcmp(holonomic_controller_status_name(HOLONOMIC_CONTROLLER_MAX_ITERATIONS),
                 "MaxIterations") == 0);
    CHECK(holonomic_controller_reset(NULL) == HOLONOMIC_CONTROLLER_NULL_POINTER);
    /* Bounds at run time: within the structure fixed at _new, atomically. */
    double lo[4] = {-12.0, -12.0, -12.0, -12.0}, hi[4] = {12.0, 12.0, 12.0, 12.0};
    CHECK(holonomic_controller_set_bounds(c, 7, lo, hi) == HOLONOMIC_CONTROLLER_INVALID_INPUT);
    CHECK(holonomic_controller_set_bounds(c, HOLONOMIC_CONTROLLER_PATH_BOUNDS, NULL, hi)
          == HOLONOMIC_CONTROLLER_NULL_POINTER);
    lo[2] = -INFINITY;
    CHECK(holonomic_controller_set_bounds(c, HOLONOMIC_CONTROLLER_PATH_BOUNDS, lo, hi)
          == HOLONOMIC_CONTROLLER_INVALID_INPUT);
    double xlo[3] = {-1.0, -1.0, -1.0}, xhi[3] = {1.0, 1.0, 1.0};
    CHECK(holonomic_controller_set_bounds(c, HOLONOMIC_CONTROLLER_STATE_BOUNDS, xlo, xhi)
          == HOLONOMIC_CONTROLLER_INVALID_INPUT);
    lo[2] = -0.5;
    hi[0] = hi[1] = hi[2] = hi[3] = 0.5;
    lo[0] = lo[1] = lo[3] = -0.5;
    CHECK(holonomic_controller_set_bounds(c, HOLONOMIC_CONTROLLER_PATH_BOUNDS, lo, hi)
          == HOLONOMIC_CONTROLLER_OK);
    p[0] = 0.025;
    CHECK(holonomic_controller_step(c, x, p, u, NULL) == HOLONOMIC_CONTROLLER_OK);
    CHECK(holonomic_controller_reset(c) == HOLONOMIC_CONTROLLER_OK);
    CHECK(holonomic_controller_step(c, x, p, u, &r) == HOLONOMIC_CONTROLLER_OK);
    CHECK(r.status == HOLONOMIC_CONTROLLER_SOLVED && r.iterations > 0);
    CHECK(r.stationarity <= 1e-6 && r.solve_time > 0.0 && isfinite(r.objective));
    CHECK(fabs(u[0]) > 1e-3);
    /* The wheel speeds H u / r respect the new limit of 0.5 rad/s: u is small. */
    CHECK(fabs(u[0]) + fabs(u[1]) + fabs(u[2]) < 0.5);
    holonomic_controller_free(c);
    holonomic_controller_free(NULL);
    printf("ok\n");
    return 0;
}
"#;

/// Heap use of the C ABI: the program's own `malloc`, `calloc`, `realloc` and
/// `posix_memalign`/`aligned_alloc` (which take precedence over glibc's when linked into the
/// executable, and forward to glibc's `__libc_*` functions) count every allocation; a
/// controller is built (it allocates), then 40 steps and bound changes allocate nothing.
const C_ALLOCATIONS_TEST: &str = r#"
#define _GNU_SOURCE
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "holonomic_controller.h"

extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);
extern void *__libc_memalign(size_t, size_t);

static unsigned long allocations = 0;
void *malloc(size_t n) { allocations++; return __libc_malloc(n); }
void *calloc(size_t n, size_t m) { allocations++; return __libc_calloc(n, m); }
void *realloc(void *p, size_t n) { allocations++; return __libc_realloc(p, n); }
void *aligned_alloc(size_t a, size_t n) { allocations++; return __libc_memalign(a, n); }
int posix_memalign(void **p, size_t a, size_t n) {
    allocations++;
    *p = __libc_memalign(a, n);
    return *p == NULL ? 12 : 0;
}

int main(void) {
    int32_t error = -1;
    unsigned long start = allocations;
    holonomic_controller *c = holonomic_controller_new(&error);
    if (c == NULL) { printf("no controller\n"); return 1; }
    unsigned long built = allocations;
    double x[3] = {2.0, 2.0, 3.14159}, next[3], u[3];
    double p[7] = {0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1};
    double lo[4] = {-12.0, -12.0, -12.0, -12.0}, hi[4] = {12.0, 12.0, 12.0, 12.0};
    holonomic_controller_step_report r;
    for (int n = 0; n < 40; n++) {
        if (holonomic_controller_step(c, x, p, u, &r) != HOLONOMIC_CONTROLLER_OK) { printf("step\n"); return 1; }
        hi[n % 4] = n % 2 ? 12.0 : 10.0;
        if (holonomic_controller_set_bounds(c, HOLONOMIC_CONTROLLER_PATH_BOUNDS, lo, hi) != 0) { printf("bounds\n"); return 1; }
        holonomic_controller_model_dynamics(x, u, p, 0.1, next);
        memcpy(x, next, sizeof x);
    }
    unsigned long stepped = allocations;
    holonomic_controller_free(c);
    printf("built with %lu allocations, then %lu in 40 steps\n", built - start, stepped - built);
    return 0;
}
"#;

/// A controller from a TOML text, against the holonomic export (`@TOML@`: its
/// controller.toml; `@TOML3@`: the same with horizon 3): the same text steps exactly as the
/// built-in configuration, another horizon steps differently, and bad texts are refused
/// with a code and a reason; and `_step_stages` with equal stages steps as `_step`.
const C_TOML_TEST: &str = r#"
#include <stdio.h>
#include <string.h>
#include "holonomic_controller.h"

#define CHECK(cond) do { if (!(cond)) { printf("FAILED: %s (line %d): %s\n", #cond, __LINE__, message); return 1; } } while (0)

static const char *TOML = @TOML@;
static const char *TOML3 = @TOML3@;
static const char *WRONG_BACKEND = @WRONG_BACKEND@;
static const char *SHORT_PARAMS = @SHORT_PARAMS@;

int main(void) {
    int32_t error = -1;
    char message[512] = "untouched";
    holonomic_controller *a = holonomic_controller_new(&error);
    CHECK(a != NULL && error == HOLONOMIC_CONTROLLER_OK);
    holonomic_controller *b = holonomic_controller_new_from_toml(TOML, message, sizeof message, &error);
    CHECK(b != NULL && error == HOLONOMIC_CONTROLLER_OK && message[0] == 0);
    holonomic_controller *c = holonomic_controller_new_from_toml(TOML3, NULL, 0, &error);
    CHECK(c != NULL && error == HOLONOMIC_CONTROLLER_OK);
    double x[3] = {1.0, -0.5, 0.3};
    double p[7] = {0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1};
    double ua[3], ub[3], uc[3];
    for (int n = 0; n < 3; n++) {
        CHECK(holonomic_controller_step(a, x, p, ua, NULL) == HOLONOMIC_CONTROLLER_OK);
        CHECK(holonomic_controller_step(b, x, p, ub, NULL) == HOLONOMIC_CONTROLLER_OK);
        CHECK(holonomic_controller_step(c, x, p, uc, NULL) == HOLONOMIC_CONTROLLER_OK);
        CHECK(memcmp(ua, ub, sizeof ua) == 0);
        CHECK(ua[0] != uc[0] || ua[1] != uc[1] || ua[2] != uc[2]);
        x[0] *= 0.5;
    }
    /* Parameters per stage, all equal: the same step as with one parameter vector. */
    double stages[(HOLONOMIC_CONTROLLER_HORIZON + 1) * 7];
    for (int k = 0; k <= HOLONOMIC_CONTROLLER_HORIZON; k++) {
        memcpy(stages + 7 * k, p, sizeof p);
    }
    double us[3];
    CHECK(holonomic_controller_step(a, x, p, ua, NULL) == HOLONOMIC_CONTROLLER_OK);
    CHECK(holonomic_controller_step_stages(b, x, stages, sizeof stages / sizeof stages[0], us, NULL)
          == HOLONOMIC_CONTROLLER_OK);
    CHECK(memcmp(ua, us, sizeof ua) == 0);
    CHECK(holonomic_controller_step_stages(b, x, stages, 5, us, NULL)
          == HOLONOMIC_CONTROLLER_INVALID_INPUT);
    CHECK(holonomic_controller_new_from_toml("horizon = [", message, sizeof message, &error) == NULL);
    CHECK(error == HOLONOMIC_CONTROLLER_INVALID_CONFIG && strlen(message) > 0);
    CHECK(holonomic_controller_new_from_toml("horizon = 2\nspeed = 1\n", message, sizeof message, &error) == NULL);
    CHECK(error == HOLONOMIC_CONTROLLER_INVALID_CONFIG && strstr(message, "speed") != NULL);
    CHECK(holonomic_controller_new_from_toml(WRONG_BACKEND, message, sizeof message, &error) == NULL);
    CHECK(error == HOLONOMIC_CONTROLLER_INVALID_CONFIG && strstr(message, "riccati") != NULL);
    CHECK(holonomic_controller_new_from_toml(SHORT_PARAMS, message, sizeof message, &error) == NULL);
    CHECK(error == HOLONOMIC_CONTROLLER_SETUP_FAILED && strlen(message) > 0);
    CHECK(holonomic_controller_new_from_toml(NULL, message, sizeof message, &error) == NULL);
    CHECK(error == HOLONOMIC_CONTROLLER_NULL_POINTER);
    /* A short buffer holds the start of the reason, NUL-terminated. */
    CHECK(holonomic_controller_new_from_toml("horizon = [", message, 4, &error) == NULL);
    CHECK(strlen(message) == 3);
    holonomic_controller_free(a);
    holonomic_controller_free(b);
    holonomic_controller_free(c);
    printf("ok\n");
    return 0;
}
"#;

/// `text` as a C string literal.
fn c_string_literal(text: &str) -> String {
    let mut out = String::from("\"");
    for ch in text.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n\"\n    \""),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Asserts that the example's lines match the macro path's states and controls to 1e-12
/// (and report the status `Solved`, spelled `solved` in the example's language).
pub(crate) fn assert_matches(lines: &[String], reference: &[(Vec<f64>, Vec<f64>)], solved: &str) {
    assert_eq!(lines.len(), reference.len());
    for (n, (line, (x, u))) in lines.iter().zip(reference).enumerate() {
        assert!(line.contains(&format!("status = {solved}")), "{line}");
        let (xe, ue) = (array_after(line, "x"), array_after(line, "u"));
        assert_eq!((xe.len(), ue.len()), (x.len(), u.len()));
        for k in 0..x.len() {
            assert!((xe[k] - x[k]).abs() <= 1e-12, "step {n}: x {xe:?} vs {x:?}");
        }
        for k in 0..u.len() {
            assert!((ue[k] - u[k]).abs() <= 1e-12, "step {n}: u {ue:?} vs {u:?}");
        }
    }
    // The controls are not trivial: the robot moves.
    assert!(reference[0].1.iter().any(|u| u.abs() > 0.1));
}

/// Asserts that the exported crate in `dir` (package `holonomic-controller`) depends on
/// `nmpc-runtime` only and that no part of nmpc's compile-time side is in its dependency
/// tree (normal and build edges). Proc-macro crates (and syn, quote, proc-macro2) may appear
/// only below `nmpc-runtime → through`, or nowhere when `through` is `None`.
fn assert_runtime_only_tree(dir: &Path, through: Option<&str>) {
    let tree = run(cargo().current_dir(dir).args([
        "tree",
        "--offline",
        "-p",
        "holonomic-controller",
        "-e",
        "normal,build",
        "--prefix",
        "depth",
    ]));
    let mut ancestors: Vec<String> = Vec::new();
    let mut direct = Vec::new();
    for line in tree.lines().filter(|l| !l.trim().is_empty()) {
        let digits: String = line.chars().take_while(char::is_ascii_digit).collect();
        let depth: usize = digits.parse().unwrap();
        let name = line[digits.len()..].split(' ').next().unwrap().to_string();
        ancestors.truncate(depth);
        ancestors.push(name.clone());
        for banned in [
            "nmpc",
            "nmpc-macros",
            "nmpc-codegen",
            "nmpc-models",
            "egg",
            "prettyplease",
            // The certificates and their big-number arithmetic (nmpc-certify's).
            "nmpc-certify",
            "num-bigint",
            "num-rational",
        ] {
            assert_ne!(name, banned, "{banned} in the exported tree:\n{tree}");
        }
        if depth == 1 {
            direct.push(name.clone());
        }
        let compile_time = line.contains("(proc-macro)")
            || ["syn", "quote", "proc-macro2"].contains(&name.as_str());
        if compile_time {
            assert_eq!(ancestors[1], "nmpc-runtime", "{line}");
            assert_eq!(
                Some(ancestors[2].as_str()),
                through,
                "{name} comes through {ancestors:?}:\n{tree}"
            );
        }
    }
    direct.dedup();
    assert_eq!(direct, ["nmpc-runtime"]);
}

pub(crate) const THESIS_CONFIG: &str = r#"
horizon = 2
params = [0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1]

[bounds]
path_lower = [-12.0, -12.0, -12.0, -12.0]
path_upper = [12.0, 12.0, 12.0, 12.0]

[example]
x0 = [2.0, 2.0, 3.141592653589793]
steps = 20
"#;

/// The macro path of [`THESIS_CONFIG`]: N = 2, wheel speeds within ±12 rad/s, the same
/// parameters, the same (Riccati) backend; 20 steps from (2, 2, π).
pub(crate) fn thesis_reference() -> Vec<(Vec<f64>, Vec<f64>)> {
    let ocp = Ocp::new(holonomic::Model, 2)
        .unwrap()
        .path_bounds(&[-12.0; 4], &[12.0; 4])
        .unwrap()
        .params(&THESIS_PARAMS)
        .unwrap();
    let mut sqp =
        Sqp::<_, RiccatiQp>::with_qp_settings(ocp, SqpSettings::default(), Default::default())
            .unwrap();
    let mut x = [2.0, 2.0, std::f64::consts::PI];
    let mut reference = Vec::new();
    for _ in 0..20 {
        sqp.set_params(&THESIS_PARAMS).unwrap();
        let sol = sqp.solve(&x).unwrap();
        let u: [f64; 3] = sol.u(0).try_into().unwrap();
        reference.push((x.to_vec(), u.to_vec()));
        let mut next = [0.0; 3];
        holonomic::Model.dynamics(&x, &u, &THESIS_PARAMS, 0.1, &mut next);
        x = next;
    }
    reference
}

#[test]
fn the_thesis_holonomic_model_exports_and_matches_the_macro_path() {
    let (dir, lines) = export_build_run("thesis-holonomic", &model_file(), THESIS_CONFIG);
    // The default backend is the Riccati one, and with it not a single proc-macro crate is
    // in the exported crate's dependency tree.
    let cargo_toml = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    assert!(
        cargo_toml.contains("default-features = false"),
        "{cargo_toml}"
    );
    assert_runtime_only_tree(&dir, None);
    let reference = thesis_reference();
    assert_matches(&lines, &reference, "Solved");
    let target = dir.with_file_name("thesis-holonomic-target");
    let bench = run(Command::new(target.join("debug/examples/closed_loop")).args(["--bench", "2"]));
    assert_bench_line(&bench, "rust", 40);

    // The same closed loop through the C ABI: the C example, compiled by the system's C
    // compiler against the generated header and the static library, prints the same
    // states and controls.
    let c_lines: Vec<String> = build_and_run_c(
        &dir,
        "thesis-holonomic",
        Path::new("c/examples/closed_loop.c"),
        "holonomic_controller_c",
    )
    .lines()
    .map(str::to_string)
    .collect();
    assert_matches(&c_lines, &reference, "Solved");
    let c_example = dir.with_file_name("thesis-holonomic-closed_loop");
    assert_bench_line(
        &run(Command::new(c_example).args(["--bench", "2"])),
        "c",
        40,
    );
    // And its error paths.
    std::fs::write(dir.join("errors_test.c"), C_ERRORS_TEST).unwrap();
    let out = build_and_run_c(
        &dir,
        "thesis-holonomic",
        Path::new("errors_test.c"),
        "holonomic_controller_c",
    );
    assert_eq!(out.trim(), "ok");
    // And its heap use: allocations when it is built, none in a step.
    std::fs::write(dir.join("allocations_test.c"), C_ALLOCATIONS_TEST).unwrap();
    let out = build_and_run_c(
        &dir,
        "thesis-holonomic",
        Path::new("allocations_test.c"),
        "holonomic_controller_c",
    );
    let built: usize = out
        .strip_prefix("built with ")
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{out}"));
    assert!(built > 0, "the counting allocator sees the set-up: {out}");
    assert!(out.trim_end().ends_with(", then 0 in 40 steps"), "{out}");

    // And a controller from the configuration's text.
    let toml = std::fs::read_to_string(dir.join("controller.toml")).unwrap();
    let replaced = |from: &str, to: &str| {
        assert!(toml.contains(from), "{from} in {toml}");
        c_string_literal(&toml.replace(from, to))
    };
    let program = C_TOML_TEST
        .replace("@TOML@", &c_string_literal(&toml))
        .replace("@TOML3@", &replaced("horizon = 2\n", "horizon = 3\n"))
        .replace(
            "@WRONG_BACKEND@",
            &replaced("qp = \"riccati\"", "qp = \"clarabel\""),
        )
        .replace(
            "@SHORT_PARAMS@",
            &replaced(
                "params = [0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1]",
                "params = [1.0]",
            ),
        );
    std::fs::write(dir.join("toml_test.c"), program).unwrap();
    let out = build_and_run_c(
        &dir,
        "thesis-holonomic",
        Path::new("toml_test.c"),
        "holonomic_controller_c",
    );
    assert_eq!(out.trim(), "ok");
}

#[test]
fn exported_controller_builds_offline_and_matches_the_macro_path() {
    let base = Path::new(env!("CARGO_TARGET_TMPDIR")).join("export");
    std::fs::create_dir_all(&base).unwrap();
    let model = model_file_with_test_code(&base);
    let (dir, lines) = export_build_run("holonomic", &model, CONFIG);
    for file in [
        "Cargo.toml",
        "Cargo.lock",
        "README.md",
        "controller.toml",
        "src/lib.rs",
        "src/holonomic.rs",
        "src/controller.rs",
        "examples/closed_loop.rs",
        "c/Cargo.toml",
        "c/src/lib.rs",
        "c/include/holonomic_controller.h",
        "c/examples/closed_loop.c",
        "pyproject.toml",
        "python/Cargo.toml",
        "python/Cargo.lock",
        "python/src/lib.rs",
        "holonomic_controller.pyi",
        "examples/closed_loop.py",
    ] {
        assert!(dir.join(file).is_file(), "{file}");
    }
    let model_rs = std::fs::read_to_string(dir.join("src/holonomic.rs")).unwrap();
    // The model's doc comments, own functions and imports are there, its test code and the
    // macro's import are not.
    assert!(model_rs.contains("/// Wheel speeds `u_w = H u / r` (2.46)"));
    assert!(model_rs.contains("pub fn wheel_speeds("));
    assert!(model_rs.contains("use std::f64::consts::PI;"));
    assert!(model_rs.contains("pub const THETA_MAX: f64 = PI;"));
    assert!(!model_rs.contains("only_in_tests"));
    assert!(!model_rs.contains("prelude"));
    assert!(model_rs.contains("impl ::nmpc_runtime::Model for Model"));

    assert_eq!(lines.len(), 25);
    assert_matches(
        &lines,
        &macro_path_controls([2.0, 2.0, std::f64::consts::PI], 25),
        "Solved",
    );

    // With clarabel, its own derives are the only proc-macros in the tree.
    assert_runtime_only_tree(&dir, Some("clarabel"));

    // The generated sources are formatted as `cargo fmt` would (if rustfmt is installed).
    if Command::new("rustfmt").arg("--version").output().is_ok() {
        run(cargo().current_dir(&dir).args(["fmt", "--check"]));
        run(cargo()
            .current_dir(dir.join("python"))
            .args(["fmt", "--check"]));
    }
}
