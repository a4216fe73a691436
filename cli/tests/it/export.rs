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
use nmpc::{BoundKind, Controller, ControllerConfig, Side};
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

/// The C test programs' allocation counter (in place of their `@ALLOCATION_COUNTER@`):
/// the program's own `malloc`, `calloc`, `realloc` and `posix_memalign`/`aligned_alloc`
/// (which take precedence over glibc's when linked into the executable, and forward to
/// glibc's `__libc_*` functions) count every allocation in `allocations`.
const C_ALLOCATION_COUNTER: &str = r#"extern void *__libc_malloc(size_t);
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
"#;

/// Heap use of the C ABI, counted by [`C_ALLOCATION_COUNTER`]: a controller is built (it
/// allocates), then 40 steps and bound changes allocate nothing.
const C_ALLOCATIONS_TEST: &str = r#"
#define _GNU_SOURCE
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "holonomic_controller.h"

@ALLOCATION_COUNTER@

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

/// The configuration of [`THESIS_CONFIG`] (Riccati backend) with the corridor
/// `|x₁|, |x₂| ≤ 1.5` as state bounds: `@SOFT@` is replaced by the `[soft.state]` table of
/// [`SOFT_CONFIG`] or by nothing for [`HARD_CONFIG`]. With τ = 0.025 s and wheel speeds of
/// at most 12 rad/s the robot moves at most 12·0.127·0.025 ≈ 0.038 m per interval, so from
/// [`DISTURBED`] (x₁ = 2, 0.5 outside) neither x_1 nor x_2 can be back inside.
const CORRIDOR_CONFIG: &str = r#"
horizon = 2
dt = 0.1
params = [0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1]

[bounds]
state_lower = [-1.5, -1.5, -inf]
state_upper = [1.5, 1.5, inf]
path_lower = [-12.0, -12.0, -12.0, -12.0]
path_upper = [12.0, 12.0, 12.0, 12.0]
@SOFT@"#;

/// The soft corridor: ℓ1 weight 100, quadratic weight 10 on both sides of x₁ and x₂.
pub(crate) fn soft_config() -> String {
    CORRIDOR_CONFIG.replace(
        "@SOFT@",
        "\n[soft.state]\nl1_lower = [100.0, 100.0, inf]\nl1_upper = [100.0, 100.0, inf]\n\
         l2_lower = [10.0, 10.0, inf]\nl2_upper = [10.0, 10.0, inf]\n",
    )
}

/// The hard corridor.
pub(crate) fn hard_config() -> String {
    CORRIDOR_CONFIG.replace("@SOFT@", "")
}

/// A state 0.5 outside the corridor of [`CORRIDOR_CONFIG`].
pub(crate) const DISTURBED: [f64; 3] = [2.0, 0.5, 0.3];
/// A state inside it.
pub(crate) const INSIDE: [f64; 3] = [1.0, -0.5, 0.3];

/// The steps whose reports and violations the C and Python tests print, in this order:
/// `(label, soft configuration?, state)`. The soft controller steps twice (out, then in),
/// the hard one once.
pub(crate) const VIOLATION_STEPS: [(&str, bool, [f64; 3]); 3] = [
    ("soft 0", true, DISTURBED),
    ("soft 1", true, INSIDE),
    ("hard 0", false, DISTURBED),
];

/// The oracle of the exported reports of [`VIOLATION_STEPS`]: the runtime's `Controller` over
/// the macro path's model, from the same configuration texts, printed as the C and Python
/// tests print them: `<label>: status=s max_violation=m violations=n soft_violations=k`,
/// then per violated side `<label> violation: kind=c stage=k index=i side=s amount=a soft=b`
/// (kinds and sides by their C codes). Checks first what the runtime itself must report:
/// the soft step from outside solves with soft violations only, the step inside violates
/// nothing, the hard step is infeasible and has no soft violation.
pub(crate) fn violations_reference() -> Vec<String> {
    let config = |text: &str| -> ControllerConfig { toml::from_str(text).unwrap() };
    let mut soft =
        Controller::<_, RiccatiQp>::new(holonomic::Model, &config(&soft_config())).unwrap();
    let mut hard =
        Controller::<_, RiccatiQp>::new(holonomic::Model, &config(&hard_config())).unwrap();
    let mut lines = Vec::new();
    for (label, is_soft, x) in VIOLATION_STEPS {
        let c = if is_soft { &mut soft } else { &mut hard };
        let mut u = [0.0; 3];
        let r = c.step(&x, &THESIS_PARAMS, &mut u).unwrap();
        let violated = c.violations();
        match (is_soft, x == DISTURBED) {
            (true, true) => {
                assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
                // x_1 is at least 0.5 − 0.038 outside.
                assert!(r.max_violation > 0.45, "{r:?}");
                assert!(r.soft_violations > 0 && r.soft_violations == r.violations);
            }
            (true, false) => {
                assert_eq!(r.status, SolveStatus::Solved, "{r:?}");
                assert_eq!((r.violations, r.soft_violations), (0, 0), "{r:?}");
            }
            (false, _) => {
                assert_eq!(r.status, SolveStatus::Infeasible, "{r:?}");
                assert_eq!(r.soft_violations, 0, "{r:?}");
            }
        }
        assert_eq!(r.violations, violated.len());
        lines.push(format!(
            "{label}: status={} max_violation={:?} violations={} soft_violations={}",
            r.status.code(),
            r.max_violation,
            r.violations,
            r.soft_violations
        ));
        for v in violated {
            let kind = [
                BoundKind::State,
                BoundKind::Control,
                BoundKind::Path,
                BoundKind::Terminal,
            ]
            .iter()
            .position(|&k| k == v.kind)
            .unwrap();
            let side = match v.side {
                Side::Lower => 0,
                Side::Upper => 1,
            };
            lines.push(format!(
                "{label} violation: kind={kind} stage={} index={} side={side} amount={:?} soft={}",
                v.stage,
                v.index,
                v.amount,
                u8::from(v.soft)
            ));
        }
    }
    lines
}

/// Asserts that the lines of `output` that start with a label of [`VIOLATION_STEPS`] are the
/// `reference` lines: the same labels and keys, the same integers, numbers within 1e-12.
pub(crate) fn assert_violations_match(output: &str, reference: &[String]) {
    let parse = |line: &str| -> (String, Vec<(String, f64)>) {
        let (label, fields) = line.split_once(": ").unwrap_or_else(|| panic!("{line}"));
        let fields = fields
            .split(' ')
            .map(|f| {
                let (k, v) = f.split_once('=').unwrap_or_else(|| panic!("{line}"));
                (
                    k.to_string(),
                    v.parse().unwrap_or_else(|_| panic!("{line}")),
                )
            })
            .collect();
        (label.to_string(), fields)
    };
    let lines: Vec<&str> = output
        .lines()
        .filter(|l| {
            VIOLATION_STEPS
                .iter()
                .any(|(label, _, _)| l.starts_with(label))
        })
        .collect();
    assert_eq!(
        lines.len(),
        reference.len(),
        "{output}\nexpected:\n{}",
        reference.join("\n")
    );
    for (line, want) in lines.iter().zip(reference) {
        let ((label, got), (want_label, want)) = (parse(line), parse(want));
        assert_eq!(label, want_label, "{line} vs {want_label}");
        let keys = |v: &[(String, f64)]| v.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>();
        assert_eq!(keys(&got), keys(&want), "{line}");
        for ((key, a), (_, b)) in got.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-12, "{key}: {line} vs {want:?}");
        }
    }
}

/// The violations of soft and hard state bounds through the C ABI (`@SOFT@`, `@HARD@`: the
/// configuration texts of [`soft_config`] and [`hard_config`]): prints the report and every
/// violated side of each step of [`VIOLATION_STEPS`] (for [`violations_reference`]), checks
/// `_get_violation`'s error paths and that reading a violation agrees with the report, and
/// counts the allocations of the steps and reads ([`C_ALLOCATION_COUNTER`]), printed as
/// `allocations in steps: n`.
const C_VIOLATIONS_TEST: &str = r#"
#define _GNU_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "holonomic_controller.h"

@ALLOCATION_COUNTER@

#define CHECK(cond) do { if (!(cond)) { printf("FAILED: %s (line %d)\n", #cond, __LINE__); return 1; } } while (0)

static const char *SOFT = @SOFT@;
static const char *HARD = @HARD@;
static const double P[7] = {0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1};
static unsigned long step_allocations = 0;

/* A step of c from x and its violations, printed after the allocation count is taken. */
static int step(holonomic_controller *c, const char *label, const double *x) {
    double u[3];
    holonomic_controller_step_report r;
    holonomic_controller_violation v[64];
    unsigned long before = allocations;
    CHECK(holonomic_controller_step(c, x, P, u, &r) == HOLONOMIC_CONTROLLER_OK);
    CHECK(r.violations <= 64);
    unsigned int soft = 0;
    for (uint32_t i = 0; i < r.violations; i++) {
        CHECK(holonomic_controller_get_violation(c, i, &v[i]) == HOLONOMIC_CONTROLLER_OK);
        soft += v[i].soft == 1;
    }
    holonomic_controller_violation past;
    CHECK(holonomic_controller_get_violation(c, r.violations, &past)
          == HOLONOMIC_CONTROLLER_OUT_OF_RANGE);
    CHECK(holonomic_controller_get_violation(c, UINT32_MAX, &past)
          == HOLONOMIC_CONTROLLER_OUT_OF_RANGE);
    step_allocations += allocations - before;
    CHECK(soft == r.soft_violations);
    printf("%s: status=%d max_violation=%.17g violations=%u soft_violations=%u\n", label,
           (int)r.status, r.max_violation, (unsigned)r.violations, (unsigned)r.soft_violations);
    for (uint32_t i = 0; i < r.violations; i++) {
        CHECK(v[i].amount > 0.0 && v[i].amount <= r.max_violation);
        CHECK(v[i].side == HOLONOMIC_CONTROLLER_LOWER || v[i].side == HOLONOMIC_CONTROLLER_UPPER);
        printf("%s violation: kind=%d stage=%u index=%u side=%d amount=%.17g soft=%d\n", label,
               (int)v[i].kind, (unsigned)v[i].stage, (unsigned)v[i].index, (int)v[i].side,
               v[i].amount, (int)v[i].soft);
    }
    return 0;
}

int main(void) {
    int32_t error = -1;
    char message[512] = "";
    holonomic_controller *soft = holonomic_controller_new_from_toml(SOFT, message, sizeof message, &error);
    if (soft == NULL) { printf("FAILED: soft: %s\n", message); return 1; }
    holonomic_controller *hard = holonomic_controller_new_from_toml(HARD, message, sizeof message, &error);
    if (hard == NULL) { printf("FAILED: hard: %s\n", message); return 1; }
    holonomic_controller_violation v;
    /* Nothing to read before the first step; NULL pointers. */
    CHECK(holonomic_controller_get_violation(soft, 0, &v) == HOLONOMIC_CONTROLLER_OUT_OF_RANGE);
    CHECK(holonomic_controller_get_violation(NULL, 0, &v) == HOLONOMIC_CONTROLLER_NULL_POINTER);
    CHECK(holonomic_controller_get_violation(soft, 0, NULL) == HOLONOMIC_CONTROLLER_NULL_POINTER);
    double disturbed[3] = {2.0, 0.5, 0.3}, inside[3] = {1.0, -0.5, 0.3};
    if (step(soft, "soft 0", disturbed) != 0) return 1;
    /* A failed step (a NaN state) leaves the previous step's list. */
    holonomic_controller_violation first, again;
    CHECK(holonomic_controller_get_violation(soft, 0, &first) == HOLONOMIC_CONTROLLER_OK);
    CHECK(first.kind == HOLONOMIC_CONTROLLER_STATE_BOUNDS && first.soft == 1);
    double bad[3] = {NAN, 0.5, 0.3}, u[3];
    CHECK(holonomic_controller_step(soft, bad, P, u, NULL) == HOLONOMIC_CONTROLLER_INVALID_INPUT);
    CHECK(holonomic_controller_get_violation(soft, 0, &again) == HOLONOMIC_CONTROLLER_OK);
    CHECK(first.kind == again.kind && first.stage == again.stage && first.index == again.index
          && first.side == again.side && first.amount == again.amount && first.soft == again.soft);
    if (step(soft, "soft 1", inside) != 0) return 1;
    if (step(hard, "hard 0", disturbed) != 0) return 1;
    /* A reset forgets the list. */
    CHECK(holonomic_controller_step(soft, disturbed, P, u, NULL) == HOLONOMIC_CONTROLLER_OK);
    CHECK(holonomic_controller_get_violation(soft, 0, &v) == HOLONOMIC_CONTROLLER_OK);
    CHECK(holonomic_controller_reset(soft) == HOLONOMIC_CONTROLLER_OK);
    CHECK(holonomic_controller_get_violation(soft, 0, &v) == HOLONOMIC_CONTROLLER_OUT_OF_RANGE);
    holonomic_controller_free(soft);
    holonomic_controller_free(hard);
    printf("allocations in steps: %lu\n", step_allocations);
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
    std::fs::write(
        dir.join("allocations_test.c"),
        C_ALLOCATIONS_TEST.replace("@ALLOCATION_COUNTER@", C_ALLOCATION_COUNTER),
    )
    .unwrap();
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

    // And the violations of soft and hard state bounds, reported as the runtime's
    // `Controller` reports them for the same configurations and states, without allocating.
    let program = C_VIOLATIONS_TEST
        .replace("@ALLOCATION_COUNTER@", C_ALLOCATION_COUNTER)
        .replace("@SOFT@", &c_string_literal(&soft_config()))
        .replace("@HARD@", &c_string_literal(&hard_config()));
    std::fs::write(dir.join("violations_test.c"), program).unwrap();
    let out = build_and_run_c(
        &dir,
        "thesis-holonomic",
        Path::new("violations_test.c"),
        "holonomic_controller_c",
    );
    assert!(
        out.trim_end().ends_with("allocations in steps: 0\nok"),
        "{out}"
    );
    assert_violations_match(&out, &violations_reference());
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
