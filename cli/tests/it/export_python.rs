//! The Python target of `nmpc export`, end to end: export the thesis' holonomic controller
//! (the configuration of `export::the_thesis_holonomic_model_exports_and_matches_the_macro_path`),
//! install it with `pip install <crate>` (maturin builds its PyO3 package) into a virtual
//! environment, run its Python closed-loop example and compare the states and controls with
//! the macro path to 1e-12; then exercise the module's API and error paths from Python and
//! check its type stubs with mypy.
//!
//! The virtual environment (`target/tmp/export/python-venv`, with maturin, NumPy and mypy
//! from PyPI) and the build directory (`target/tmp/export/thesis-holonomic-python-target`) are
//! kept between runs: the first run downloads and compiles, later ones rebuild only the
//! bindings. The test is skipped, with a message, only when `python3` is not installed.

use std::path::{Path, PathBuf};
use std::process::Command;

use nmpc::prelude::*;

use super::export::{
    assert_bench_line, assert_matches, assert_violations_match, export_only, hard_config,
    model_file, run, soft_config, step_lines, thesis_reference, violations_reference,
    THESIS_CONFIG, VIOLATION_STEPS,
};

/// What the virtual environment gets from PyPI: the build backend (in the range that
/// `pyproject.toml` asks for), NumPy, and mypy (whose `stubtest` checks the type stubs
/// against the module), pinned so that runs are repeatable.
const REQUIREMENTS: [&str; 3] = ["maturin==1.16.0", "numpy==2.4.6", "mypy==2.5.0"];

/// The scripts' check that a call raises (in place of their `@RAISES@`): `f(*args)` raises
/// `exc` with `message` in its text.
const PY_RAISES: &str = r#"def raises(exc, message, f, *args):
    try:
        f(*args)
    except exc as e:
        assert message in str(e), f"{e!r} does not say {message!r}"
    else:
        raise AssertionError(f"{f.__name__}{args} did not raise {exc.__name__}")
"#;

/// The API and error paths of the module, from Python; argv holds `Name:code` for each
/// runtime status, in the order of `SolveStatus::ALL`. Prints `ok` at the end.
const API_TEST: &str = r#"
import ast
import enum
import math
import pathlib
import sys
import threading

import numpy as np

import holonomic_controller as hc

# The statuses: an IntEnum whose members are the runtime's, with the runtime's codes.
expected = [(name, int(code)) for name, code in (a.split(":") for a in sys.argv[1:])]
assert issubclass(hc.Status, enum.IntEnum)
assert [(m.name.replace("_", "").lower(), m.value) for m in hc.Status] == [
    (name.lower(), code) for name, code in expected
], list(hc.Status)
assert hc.Status.SOLVED == 0 and hc.Status(2) is hc.Status.MAX_ITERATIONS

assert (hc.NX, hc.NU, hc.NP, hc.NG, hc.NGT, hc.HORIZON) == (3, 3, 7, 4, 0, 2)
assert hc.PARAMS == (0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1) and hc.DT == 0.1

# A step: NumPy out, whatever sequence in; a fresh controller and a reset one agree.
c = hc.Controller()
x = np.array([1.0, -0.5, 0.3])
u, r = c.step(x)
assert isinstance(u, np.ndarray) and u.dtype == np.float64 and u.shape == (3,), u
assert r.status is hc.Status.SOLVED, r
assert r.iterations > 0 and r.qp_iterations > 0 and r.solve_time > 0.0
assert math.isfinite(r.objective) and r.stationarity <= 1e-6
assert r.primal_feasibility <= 1e-6 and r.complementarity <= 1e-6
assert "status=<Status.SOLVED: 0>" in repr(r), repr(r)
assert abs(u[0]) > 1e-3
c.reset()
u2, _ = c.step([1.0, -0.5, 0.3], list(hc.PARAMS))
u3, _ = hc.Controller().step((1, -0.5, 0.3), np.array(hc.PARAMS))
assert u2.tolist() == u.tolist() == u3.tolist(), (u, u2, u3)

@RAISES@

# Bad input: ValueError (wrong length, non-finite), TypeError (not numbers); nothing solved.
raises(ValueError, "x must have 3 entries, got 2", c.step, [1.0, 2.0])
raises(ValueError, "x must be a 1-D array of 3 entries, got shape (1, 3)", c.step, np.zeros((1, 3)))
raises(ValueError, "x must be a 1-D array of 3 entries, got shape (3, 1)", c.step, np.zeros((3, 1)))
raises(ValueError, "x must be a 1-D array of 3 entries, got shape ()", c.step, np.float64(1.0))
raises(ValueError, "x[1] is NaN: every entry must be finite", c.step, [1.0, math.nan, 0.0])
raises(ValueError, "params must have 7 entries, got 6", c.step, x, [1.0] * 6)
raises(ValueError, "params[0] is inf", c.step, x, [math.inf] + [1.0] * 6)
raises(TypeError, "x must be a sequence of 3 numbers", c.step, "abc")
raises(TypeError, "x must be a sequence of 3 numbers", c.step, [1.0, "a", 2.0])
raises(TypeError, "x must be a sequence of 3 numbers", c.step, 3.0)
raises(ValueError, "u must have 3 entries, got 4", hc.model_dynamics, x, [0.0] * 4)
raises(ValueError, "dt is -0.1: it must be finite and positive", hc.model_dynamics, x, u, None, -0.1)
c.reset()
assert c.step(x)[0].tolist() == u.tolist()

# Parameters per stage: equal stages step as one vector; other ones differently; bad ones
# are a ValueError that changes nothing.
c.reset()
stages = np.tile(np.array(hc.PARAMS), hc.HORIZON + 1)
assert c.step_stages(x, stages)[0].tolist() == u.tolist()
slow = stages.copy()
slow[0::7] = 0.05  # a longer sampling time tau on every stage
c.reset()
assert c.step_stages(x, list(slow))[0].tolist() != u.tolist()
raises(ValueError, "stage parameters need (N + 1)·NP = 21 entries, got 20", c.step_stages, x, stages[1:])
raises(ValueError, "stage parameters: entry 0 is NaN", c.step_stages, x, np.full(21, math.nan))
raises(TypeError, "stage_params must be a sequence", c.step_stages, x, "abc")
c.reset()
assert c.step(x)[0].tolist() == u.tolist()

# Bounds at run time: the wheel speeds limited to 0.5 rad/s make the control small; the
# finiteness pattern is fixed, and a failed update changes nothing.
raises(ValueError, "kind must be", c.set_bounds, "wheels", [0.0] * 4, [0.0] * 4)
raises(ValueError, "lower must have 4 entries, got 3", c.set_bounds, "path", [0.0] * 3, [0.0] * 4)
raises(ValueError, "would change between finite and infinite", c.set_bounds, "path",
       [-0.5, -0.5, -math.inf, -0.5], [0.5] * 4)
raises(ValueError, "would change between finite and infinite", c.set_bounds, "state",
       [-1.0] * 3, [1.0] * 3)
raises(ValueError, "lower bound 1 above upper bound 0.5", c.set_bounds, "path", [1.0] * 4, [0.5] * 4)
c.set_bounds("path", np.full(4, -0.5), [0.5] * 4)
small = c.step(x)[0]
assert sum(abs(small)) < 0.5 and sum(abs(u)) > 0.5, (small, u)
c.set_bounds("path", [-12.0] * 4, [12.0] * 4)
c.reset()
assert c.step(x)[0].tolist() == u.tolist()

# The plant: params default to PARAMS (and dt to DT, which this discrete-time model, whose
# sampling time is its parameter tau, ignores).
nxt = hc.model_dynamics(x, u)
assert isinstance(nxt, np.ndarray) and nxt.shape == (3,)
assert nxt.tolist() == hc.model_dynamics(x, u, hc.PARAMS, 0.1).tolist()
assert nxt.tolist() != hc.model_dynamics(x, u, (0.05,) + hc.PARAMS[1:]).tolist()

# One controller, stepped from several threads (the solves run without the GIL, one at a
# time): every step solves.
errors, statuses = [], []
def worker():
    try:
        for _ in range(20):
            statuses.append(c.step(x)[1].status)
    except Exception as e:
        errors.append(e)
threads = [threading.Thread(target=worker) for _ in range(4)]
for t in threads:
    t.start()
for t in threads:
    t.join()
assert not errors and statuses == [hc.Status.SOLVED] * 80, (errors, set(statuses))

# The installed stubs declare the module's public names (and no others), and the methods
# and properties of its classes.
package = pathlib.Path(hc.__file__).parent
assert (package / "py.typed").is_file()
stub = ast.parse((package / "__init__.pyi").read_text())
declared = {}
for node in stub.body:
    if isinstance(node, ast.ClassDef):
        declared[node.name] = {
            n.name if isinstance(n, ast.FunctionDef) else n.targets[0].id
            for n in node.body
            if isinstance(n, (ast.FunctionDef, ast.Assign))
        }
    elif isinstance(node, ast.FunctionDef):
        declared[node.name] = None
    elif isinstance(node, ast.AnnAssign):
        declared[node.target.id] = None
    elif isinstance(node, ast.Assign):
        declared[node.targets[0].id] = ast.literal_eval(node.value) if node.targets[0].id == "__all__" else None
public = {n for n in dir(hc) if not n.startswith("_") and n != "holonomic_controller"}
assert public == {n for n in declared if not n.startswith("_")}, (public, set(declared))
assert declared["__all__"] == hc.__all__, (declared["__all__"], hc.__all__)
assert set(hc.__all__) == public
assert declared["Status"] == {m.name for m in hc.Status}
for cls in ("Controller", "StepReport", "Violation"):
    members = {n for n in dir(getattr(hc, cls)) if not n.startswith("_")}
    assert members == declared[cls] - {"__init__"}, (cls, members, declared[cls])
print("ok")
"#;

/// Soft and hard state bounds from Python: argv holds the soft and the hard configuration
/// texts' files and then, per step of `VIOLATION_STEPS`, `label:soft:x1,x2,x3` (`soft` 1 or
/// 0). Prints each step's report and violated sides as the C test does (kinds and sides by
/// their C codes, for `violations_reference`), checks `Controller.from_toml`'s errors, and
/// prints `ok` at the end.
const VIOLATIONS_TEST: &str = r#"
import math
import pathlib
import sys

import holonomic_controller as hc

KINDS = ["state", "control", "path", "terminal"]
SIDES = ["lower", "upper"]

soft_text, hard_text = (pathlib.Path(p).read_text() for p in sys.argv[1:3])
controllers = {"1": hc.Controller.from_toml(soft_text), "0": hc.Controller.from_toml(hard_text)}
for arg in sys.argv[3:]:
    label, soft, x = arg.split(":")
    u, r = controllers[soft].step([float(v) for v in x.split(",")])
    assert isinstance(r.violations, tuple) and all(isinstance(v, hc.Violation) for v in r.violations)
    assert r.soft_violations == sum(v.soft for v in r.violations), r
    assert f"max_violation={r.max_violation!r}" in repr(r), repr(r)
    print(
        f"{label}: status={int(r.status)} max_violation={r.max_violation!r} "
        f"violations={len(r.violations)} soft_violations={r.soft_violations}"
    )
    for v in r.violations:
        assert isinstance(v.soft, bool) and 0.0 < v.amount <= r.max_violation, v
        assert repr(v).startswith(f"Violation(kind={v.kind!r}, stage={v.stage}, "), repr(v)
        print(
            f"{label} violation: kind={KINDS.index(v.kind)} stage={v.stage} index={v.index} "
            f"side={SIDES.index(v.side)} amount={v.amount!r} soft={int(v.soft)}"
        )

@RAISES@

# Texts that are no configuration of this controller, or do not fit the model.
raises(ValueError, "not a configuration of this controller", hc.Controller.from_toml, "horizon = [")
raises(ValueError, "speed", hc.Controller.from_toml, "horizon = 2\ndt = 0.1\nspeed = 1\n")
raises(ValueError, "riccati", hc.Controller.from_toml, 'qp = "clarabel"\n' + soft_text)
raises(ValueError, "invalid problem", hc.Controller.from_toml,
       soft_text.replace("params = [0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1]", "params = [1.0]"))
# The built-in configuration has no soft constraint, and the thesis' start violates nothing.
_, r = hc.Controller().step(hc.EXAMPLE_X0)
assert r.status is hc.Status.SOLVED and r.violations == () and r.soft_violations == 0, r
assert r.max_violation <= 1e-6, r
print("ok")
"#;

/// A virtual environment with [`REQUIREMENTS`] under `base`, made (or completed) if
/// needed; returns its Python.
fn venv(base: &Path) -> PathBuf {
    let dir = base.join("python-venv");
    let python = dir.join("bin/python");
    let marker = dir.join("nmpc-requirements.txt");
    let wanted = REQUIREMENTS.join("\n");
    if std::fs::read_to_string(&marker).ok().as_deref() != Some(wanted.as_str()) {
        run(Command::new("python3")
            .args(["-m", "venv", "--clear"])
            .arg(&dir));
        run(Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .args(REQUIREMENTS));
        std::fs::write(&marker, wanted).unwrap();
    }
    python
}

/// `PATH` as an activated environment of `python` has it (the build backend runs the
/// `maturin` executable), with the directory of the cargo that runs the tests next, so that
/// maturin builds with the same toolchain.
fn activated_path(python: &Path) -> std::ffi::OsString {
    let cargo = PathBuf::from(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    let mut dirs: Vec<PathBuf> = [python.parent(), cargo.parent()]
        .into_iter()
        .flatten()
        .map(Path::to_path_buf)
        .collect();
    dirs.extend(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    ));
    std::env::join_paths(dirs).unwrap()
}

#[test]
fn the_thesis_holonomic_model_runs_from_python_and_matches_the_macro_path() {
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!("skipped: python3 is not installed, so the Python target cannot be tested");
        return;
    }
    let name = "thesis-holonomic-python";
    let dir = export_only(name, &model_file(), THESIS_CONFIG);
    let base = dir.parent().unwrap().to_path_buf();
    let python = venv(&base);
    // `pip install <crate>`, as a user types it, with the build backend of the environment
    // (no download) and an unoptimised build with line tables only (as the Rust crate's
    // test builds: the results are the same at every optimisation level).
    run(Command::new(&python)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ])
        .args(["--no-build-isolation", "--no-deps", "--force-reinstall"])
        .arg(&dir)
        .env("PATH", activated_path(&python))
        .env("CARGO_TARGET_DIR", base.join(format!("{name}-target")))
        .env("CARGO_PROFILE_DEV_DEBUG", "line-tables-only")
        .env("MATURIN_PEP517_ARGS", "--profile dev"));

    // The closed loop, from Python: the macro path's states and controls to 1e-12.
    let output = run(Command::new(&python)
        .current_dir(&dir)
        .arg("examples/closed_loop.py"));
    assert!(output.contains("final: x = ["), "{output}");
    assert_matches(&step_lines(&output), &thesis_reference(), "SOLVED");
    let bench = run(Command::new(&python).current_dir(&dir).args([
        "examples/closed_loop.py",
        "--bench",
        "2",
    ]));
    assert_bench_line(&bench, "python", 40);

    // The API and its error paths.
    let script = base.join(format!("{name}-api.py"));
    std::fs::write(&script, API_TEST.replace("@RAISES@", PY_RAISES)).unwrap();
    let statuses = SolveStatus::ALL.map(|s| format!("{s}:{}", s.code()));
    let out = run(Command::new(&python).arg(&script).args(statuses));
    assert_eq!(out.trim(), "ok");

    // Soft and hard state bounds: the reports and violations of the runtime's `Controller`
    // for the same configuration texts and states.
    let script = base.join(format!("{name}-violations.py"));
    std::fs::write(&script, VIOLATIONS_TEST.replace("@RAISES@", PY_RAISES)).unwrap();
    let (soft, hard) = (
        base.join(format!("{name}-soft.toml")),
        base.join(format!("{name}-hard.toml")),
    );
    std::fs::write(&soft, soft_config()).unwrap();
    std::fs::write(&hard, hard_config()).unwrap();
    let steps = VIOLATION_STEPS.map(|(label, is_soft, x)| {
        let x: Vec<String> = x.iter().map(|v| format!("{v:?}")).collect();
        format!("{label}:{}:{}", u8::from(is_soft), x.join(","))
    });
    let out = run(Command::new(&python)
        .arg(&script)
        .arg(&soft)
        .arg(&hard)
        .args(steps));
    assert!(out.trim_end().ends_with("\nok"), "{out}");
    assert_violations_match(&out, &violations_reference());

    // The type stubs against the module (mypy's stubtest: every name, signature and
    // property), and the example against the stubs. Allowed: the extension module inside
    // the package, which maturin's `__init__.py` re-exports (the stubs describe the
    // package), and PEP 800's `@disjoint_base`, which needs `typing_extensions`.
    let allowlist = base.join(format!("{name}-stubtest-allowlist.txt"));
    std::fs::write(&allowlist, "holonomic_controller.holonomic_controller\n").unwrap();
    let cache = base.join("mypy-cache");
    run(Command::new(&python)
        .current_dir(&base)
        .env("MYPY_CACHE_DIR", &cache)
        .args(["-m", "mypy.stubtest", "--ignore-disjoint-bases"])
        .arg("--allowlist")
        .arg(&allowlist)
        .arg("holonomic_controller"));
    run(Command::new(&python)
        .current_dir(&dir)
        .env("MYPY_CACHE_DIR", &cache)
        .args(["-m", "mypy", "--strict", "examples/closed_loop.py"]));
}
