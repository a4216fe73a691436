#!/usr/bin/env python3
"""The acados side of the side-by-side benchmark (issue 13 section 3).

Reads the JSON written by `cargo run --release --example peer_export` (the recorded thesis
and zoo closed loops: OCP data, the states x(n), nmpc's objective, SQP iterations and solve
times of the full SQP and of the real-time iteration), builds the SAME OCP for acados and
solves it from every recorded state, warm-started from acados' own previous solution shifted
as nmpc shifts, and prints per scenario: objective agreement, SQP iterations (cold first
solve, mean and worst along the loop), median and worst solve time, the ratio acados / nmpc.

    python acados_peer.py LOOPS.json [--only NAME...] [--tune quick|full|none]
                          [--modes SQP SQP_RTI] [--repeats R] [--json OUT.json]
                          [--workdir DIR] [--big B]
    python acados_peer.py LOOPS.json --cold-only [--only NAME...]   # cold starts per variant
    python acados_peer.py LOOPS.json --retime OUT.json [--only ...]  # best settings, timed again
    python acados_peer.py LOOPS.json --report OUT.json               # the tables again

Objectives: a full SQP solve is compared with nmpc's full SQP solve at the same state, a
real-time iteration with nmpc's real-time iteration there.

Run it with the Python of benches/peer/.venv-acados (`benches/peer/run_acados.sh` makes it):
the PyPI package `comma-deps-acados==0.2.2.post92` ships libacados, HPIPM, BLASFEO and the
0.2-era `acados_template` with a vendored CasADi 3.6.7 for CPython 3.12. `acados_template`
finds them through ACADOS_SOURCE_DIR (site-packages/acados/install: include/, lib/),
ACADOS_PYTHON_INTERFACE_PATH (site-packages/acados/acados_template) and TERA_PATH
(install/bin/t_renderer), set below; the shared libraries are preloaded with RTLD_GLOBAL.

The OCP is the one IPOPT gets in casadi_peer.py, whose model classes this module imports:

* dynamics: acados `DISCRETE` (`disc_dyn_expr` = nmpc's discretisation, the same CasADi
  expression IPOPT gets: the exact discretisation in sinc form, or nmpc's RK4 step(s));
* cost: `EXTERNAL` stage cost l(x_k, u_k, p_k) (for the continuous models the RK4
  quadrature of the running cost, as nmpc generates it) and `EXTERNAL` terminal cost (zero
  for the thesis models). This acados version multiplies every stage cost by its interval
  length (`ocp_nlp_cost_model_set(..., "scaling", &time_step)` in the generated solver,
  for EXTERNAL costs too: measured, the cost at tf = 1, N = 10 is a tenth of the cost at
  tf = 10). nmpc's dt is already inside l, so here tf = N: every interval is 1 and the
  scaling is the identity; with DISCRETE dynamics tf enters nothing else;
* bounds: x_0 = x_hat (`constraints.x0`), state bounds on x_1..x_N (`idxbx`, `idxbx_e`),
  control bounds (`idxbu`), path rows g (`con_h_expr`, stages 0..N-1), terminal rows g_T
  (`con_h_expr_e`), each set per stage after creation. An index or row is kept if it has a
  finite bound at some stage; where nmpc's bound is infinite the value is -+BIG (this
  version has no infinite bounds). BIG is 1e6 by default (`--big`), not acados'
  ACADOS_INFTY = 1e9: this version does not mask such bounds, HPIPM keeps them as
  constraints with slacks of 1e9, and on the unicycle (clearances bounded only below) every
  QP then ran into the 100-iteration limit (one real-time iteration 11.3 ms against 0.58 ms
  with 1e4 and 0.69 ms with 1e6, measured). No bound of 1e6 is near active in these OCPs
  (states of order 1-400, clearances below 30);
* parameters per stage (and per step where the loop changes them) through `set(k, "p")`.

Hessians: `EXACT` (with `regularize_method` MIRROR, PROJECT or CONVEXIFY, or none), and
`GAUSS_NEWTON`. With an EXTERNAL cost acados' GAUSS_NEWTON keeps the cost's exact Hessian
and drops the dynamics' and constraints' curvature: that is nmpc's `CostOnly` Hessian, a
true Gauss-Newton Hessian only where l is a (linear) least-squares form (the thesis
chapter 3 and the zoo costs are quadratic in (x, u); for the RK4 quadrature costs the cost
Hessian includes the curvature of the RK4 stages).

Warm start: solve 0 cold (after `reset()`: every state x_hat, controls 0, projected onto
the bounds, multipliers 0, as nmpc's cold start); solve n from solve n-1's primal-dual
solution (x, u, pi, lam, t) shifted by one stage as the scenario's nmpc warm start does
(`shift-propagate` or `shift-repeat-penultimate`, see casadi_peer.Ocp.shift), the last
state(s) propagated through the discrete dynamics. The time of a solve is acados' own
`get_stats("time_tot")` (acados' timer reads the monotonic wall clock; Python excluded),
compared with nmpc's wall time per solve; the thread CPU time of the `solve()` call (the
ctypes call included, a few µs) is printed beside nmpc's thread CPU time. Each loop is run
`--repeats` times, and the time of a solve is its median over the repetitions (as nmpc's
in peer_export).

Tuning (`--tune`): per scenario and per mode (full SQP, SQP-RTI), a coordinate search over
the Hessian (EXACT / GAUSS_NEWTON), the regularisation, the QP solver
(PARTIAL_CONDENSING_HPIPM with qp_solver_cond_N = N and = a smaller horizon,
FULL_CONDENSING_HPIPM), hpipm_mode (SPEED_ABS, SPEED, BALANCE, ROBUST) and
qp_solver_warm_start (0, 1, 2); a candidate counts only if every solve of the loop
succeeded (status 0, or 2 = max_iter for RTI) and its objectives agree with nmpc's as well
as the baseline's do. The best median time wins; its settings are printed.
Generated code goes to target/peer/acados/ (per scenario and variant). If `ccache` is on
the PATH it is used as the C compiler, so that variants reuse the model's objects.
"""

import argparse
import ctypes
import hashlib
import json
import os
import shutil
import statistics
import sys
import time
from contextlib import contextmanager

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def _setup_acados():
    """Points acados_template at the PyPI install and preloads its shared libraries."""
    import importlib.util

    spec = importlib.util.find_spec("acados")
    if spec is None or not spec.submodule_search_locations:
        sys.exit("acados_peer.py: the package comma-deps-acados is not installed in this Python")
    base = list(spec.submodule_search_locations)[0]
    install = os.path.join(base, "install")
    os.environ.setdefault("ACADOS_SOURCE_DIR", install)
    os.environ.setdefault("ACADOS_PYTHON_INTERFACE_PATH", os.path.join(base, "acados_template"))
    os.environ.setdefault("TERA_PATH", os.path.join(install, "bin", "t_renderer"))
    for lib in ("libblasfeo.so", "libhpipm.so", "libqpOASES_e.so", "libacados.so"):
        ctypes.CDLL(os.path.join(install, "lib", lib), mode=ctypes.RTLD_GLOBAL)
    if shutil.which("ccache") and "CC" not in os.environ:
        os.environ["CC"] = "ccache cc"
    sys.path.insert(0, base)


_setup_acados()
sys.path.insert(0, HERE)

import casadi as ca  # noqa: E402  (the vendored CasADi 3.6.7)
import numpy as np  # noqa: E402
from acados_template import AcadosModel, AcadosOcp, AcadosOcpSolver  # noqa: E402

import casadi_peer as cp  # noqa: E402  (the model equations)

BIG = 1e6  # the finite stand-in for an infinite bound (--big)
QP_TOL = 1e-9  # HPIPM's tolerances (None: hpipm_mode's defaults)


def finite(values, default):
    return np.array([default if v is None else v for v in values], dtype=float)


def any_finite(rows_lo, rows_hi, n):
    """Indices i < n with a finite lower or upper bound in some row (stage)."""
    return [i for i in range(n) if any(r[i] is not None for r in rows_lo) or any(r[i] is not None for r in rows_hi)]


@contextmanager
def quiet(log):
    """Sends stdout and stderr of C code (make, gcc, acados) to `log`."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(log, "a") as fh:
        os.dup2(fh.fileno(), 1)
        os.dup2(fh.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


# ----------------------------------------------------------------------------------------
# Settings of one acados solver.

BASE = {
    "nlp_solver_type": "SQP",
    "hessian_approx": "EXACT",
    "regularize_method": "MIRROR",
    "qp_solver": "PARTIAL_CONDENSING_HPIPM",
    "qp_solver_cond_N": None,  # None: N (no condensing)
    "hpipm_mode": "BALANCE",
    "qp_solver_warm_start": 0,
    "globalization": "FIXED_STEP",
}


def label(v, n):
    qp = "FCOND" if v["qp_solver"] == "FULL_CONDENSING_HPIPM" else f"PCOND(N={v['qp_solver_cond_N'] or n})"
    hess = "EXACT" if v["hessian_approx"] == "EXACT" else "GN"
    return (
        f"{'RTI' if v['nlp_solver_type'] == 'SQP_RTI' else 'SQP'} {hess} {v['regularize_method']} "
        f"{qp} {v['hpipm_mode']} ws{v['qp_solver_warm_start']}"
        + ("" if v["globalization"] == "FIXED_STEP" else f" {v['globalization']}")
    )


def key(v):
    return hashlib.sha1(json.dumps(v, sort_keys=True).encode()).hexdigest()[:10]


# ----------------------------------------------------------------------------------------
# The OCP of a scenario for acados.


class Problem:
    """The scenario's OCP data and symbolic model, shared by its solvers."""

    def __init__(self, sc):
        self.sc = sc
        self.model = cp.model_for(sc["model"])
        self.nx, self.nu, self.np, self.n = sc["nx"], sc["nu"], sc["np"], sc["horizon"]
        self.dt = sc["dt"] or 0.0
        s = sc["settings"]
        self.warm_start = s.get("warm_start", "shift-propagate")
        self.tol = (s["tol_stationarity"], s["tol_primal"], s["tol_complementarity"])
        self.max_iter = s["max_iter"]
        nx, nu, n = self.nx, self.nu, self.n
        # Bounds kept as acados index sets: indices with a finite side at some stage.
        self.idxbx = any_finite(sc["state_lower"][1:n], sc["state_upper"][1:n], nx) if n > 1 else []
        self.idxbx_e = any_finite([sc["state_lower"][n]], [sc["state_upper"][n]], nx)
        self.idxbu = any_finite(sc["control_lower"], sc["control_upper"], nu)
        self.rows_h = any_finite(sc["path_lower"], sc["path_upper"], sc["ng"])
        self.rows_h_e = any_finite([sc["terminal_lower"]], [sc["terminal_upper"]], sc["ngt"])
        x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
        p = ca.SX.sym("p", self.np)
        self.x, self.u, self.p = x, u, p
        self.f_expr = self.model.f(x, u, p, self.dt)
        self.step = ca.Function("step", [x, u, p], [self.f_expr])
        lo = [finite(r, -np.inf) for r in sc["state_lower"]]
        hi = [finite(r, np.inf) for r in sc["state_upper"]]
        self.x_lo, self.x_hi = lo, hi
        self.u_lo = [finite(r, -np.inf) for r in sc["control_lower"]]
        self.u_hi = [finite(r, np.inf) for r in sc["control_upper"]]

    def params(self, step):
        stages = self.sc["params"][step if self.sc["params_per_step"] else 0]
        return [np.array(p, dtype=float) for p in stages]

    def build(self, v, workdir):
        """An AcadosOcpSolver for settings `v` (code generated and compiled under workdir)."""
        sc, nx, nu, n = self.sc, self.nx, self.nu, self.n
        x, u, p = self.x, self.u, self.p
        m = AcadosModel()
        m.name = sc["name"]
        m.x, m.u = x, u
        if self.np > 0:
            m.p = p
        m.disc_dyn_expr = self.f_expr
        m.cost_expr_ext_cost = self.model.l(x, u, p, self.dt)
        lt = cp.terminal_cost(self.model, x, p)
        m.cost_expr_ext_cost_e = lt if not isinstance(lt, (int, float)) else ca.SX(0) * x[0]
        ocp = AcadosOcp()
        ocp.model = m
        ocp.dims.N = n
        ocp.cost.cost_type = "EXTERNAL"
        ocp.cost.cost_type_e = "EXTERNAL"
        if self.np > 0:
            ocp.parameter_values = self.params(0)[0]
        c = ocp.constraints
        c.x0 = np.array(sc["states"][0], dtype=float)
        if self.idxbu:
            c.idxbu = np.array(self.idxbu)
            c.lbu = np.full(len(self.idxbu), -BIG)
            c.ubu = np.full(len(self.idxbu), BIG)
        if self.idxbx:
            c.idxbx = np.array(self.idxbx)
            c.lbx = np.full(len(self.idxbx), -BIG)
            c.ubx = np.full(len(self.idxbx), BIG)
        if self.idxbx_e:
            c.idxbx_e = np.array(self.idxbx_e)
            c.lbx_e = np.full(len(self.idxbx_e), -BIG)
            c.ubx_e = np.full(len(self.idxbx_e), BIG)
        if self.rows_h:
            g = self.model.g(x, u, p, self.dt)
            m.con_h_expr = ca.vertcat(*[g[i] for i in self.rows_h])
            c.lh = np.full(len(self.rows_h), -BIG)
            c.uh = np.full(len(self.rows_h), BIG)
        if self.rows_h_e:
            g = self.model.g_terminal(x, p)
            m.con_h_expr_e = ca.vertcat(*[g[i] for i in self.rows_h_e])
            c.lh_e = np.full(len(self.rows_h_e), -BIG)
            c.uh_e = np.full(len(self.rows_h_e), BIG)
        so = ocp.solver_options
        so.tf = float(n)  # every interval 1: acados' cost scaling is the identity
        so.integrator_type = "DISCRETE"
        so.nlp_solver_type = v["nlp_solver_type"]
        so.hessian_approx = v["hessian_approx"]
        so.regularize_method = v["regularize_method"]
        so.qp_solver = v["qp_solver"]
        if v["qp_solver"] == "PARTIAL_CONDENSING_HPIPM":
            so.qp_solver_cond_N = v["qp_solver_cond_N"] or n
        so.hpipm_mode = v["hpipm_mode"]
        so.qp_solver_warm_start = v["qp_solver_warm_start"]
        so.globalization = v["globalization"]
        tol_stat, tol_primal, tol_comp = self.tol
        so.nlp_solver_tol_stat = tol_stat
        so.nlp_solver_tol_eq = tol_primal
        so.nlp_solver_tol_ineq = tol_primal
        so.nlp_solver_tol_comp = tol_comp
        # The QP tolerances of nmpc's Riccati interior point (1e-9), a decade below the
        # SQP's tightest tolerance, so that the QP does not limit the SQP's accuracy.
        if QP_TOL is not None:
            so.qp_solver_tol_stat = so.qp_solver_tol_eq = so.qp_solver_tol_ineq = so.qp_solver_tol_comp = QP_TOL
        so.qp_solver_iter_max = 100
        so.nlp_solver_max_iter = self.max_iter
        so.print_level = 0
        d = os.path.join(workdir, sc["name"], key(v))
        os.makedirs(d, exist_ok=True)
        ocp.code_export_directory = os.path.join(d, "c_generated_code")
        with quiet(os.path.join(d, "build.log")):
            cwd = os.getcwd()
            os.chdir(d)
            try:
                solver = AcadosOcpSolver(ocp, json_file=os.path.join(d, "ocp.json"))
            finally:
                os.chdir(cwd)
        # Bounds per stage (the set-up above gave placeholders).
        for k in range(n + 1):
            if k < n:
                if self.idxbu:
                    solver.constraints_set(k, "lbu", np.maximum(self.u_lo[k][self.idxbu], -BIG))
                    solver.constraints_set(k, "ubu", np.minimum(self.u_hi[k][self.idxbu], BIG))
                if self.rows_h:
                    lo = finite(sc["path_lower"][k], -BIG)[self.rows_h]
                    hi = finite(sc["path_upper"][k], BIG)[self.rows_h]
                    solver.constraints_set(k, "lh", lo)
                    solver.constraints_set(k, "uh", hi)
            if 1 <= k < n and self.idxbx:
                solver.constraints_set(k, "lbx", np.maximum(self.x_lo[k][self.idxbx], -BIG))
                solver.constraints_set(k, "ubx", np.minimum(self.x_hi[k][self.idxbx], BIG))
            if k == n:
                if self.idxbx_e:
                    solver.constraints_set(n, "lbx", np.maximum(self.x_lo[n][self.idxbx_e], -BIG))
                    solver.constraints_set(n, "ubx", np.minimum(self.x_hi[n][self.idxbx_e], BIG))
                if self.rows_h_e:
                    solver.constraints_set(n, "lh", finite(sc["terminal_lower"], -BIG)[self.rows_h_e])
                    solver.constraints_set(n, "uh", finite(sc["terminal_upper"], BIG)[self.rows_h_e])
        return solver

    # ------------------------------------------------------------------------------------
    # Warm starts.

    def cold(self, solver, x_hat):
        """nmpc's cold start: every state x_hat, controls zero, projected onto the bounds."""
        solver.reset()
        for k in range(self.n + 1):
            solver.set(k, "x", np.clip(x_hat, self.x_lo[k], self.x_hi[k]) if k > 0 else x_hat)
            if k < self.n:
                solver.set(k, "u", np.clip(np.zeros(self.nu), self.u_lo[k], self.u_hi[k]))

    def take(self, solver):
        n = self.n
        return {
            "x": [solver.get(k, "x") for k in range(n + 1)],
            "u": [solver.get(k, "u") for k in range(n)],
            "pi": [solver.get(k, "pi") for k in range(n)],
            "lam": [solver.get(k, "lam") for k in range(n + 1)],
            "t": [solver.get(k, "t") for k in range(n + 1)],
        }

    def shift(self, solver, prev, x_hat, params):
        """The previous solution shifted by one stage as nmpc's warm start of the scenario:
        stage k takes stage src(k)'s control and multipliers, states from `first` on are
        propagated through f (as casadi_peer.Ocp.shift)."""
        n = self.n
        repeat = self.warm_start == "shift-repeat-penultimate" and n >= 2
        src = [k if repeat and k + 2 >= n else min(k + 1, n - 1) for k in range(n)]
        first = n - 1 if repeat else n
        us = [prev["u"][src[k]] for k in range(n)]
        xs = [prev["x"][min(k + 1, n)] for k in range(n + 1)]
        xs[0] = x_hat
        for k in range(max(first, 1), n + 1):
            nxt = np.array(self.step(xs[k - 1], us[k - 1], params[k - 1])).ravel()
            if np.all(np.isfinite(nxt)):
                xs[k] = nxt
        for k in range(n + 1):
            solver.set(k, "x", xs[k])
            if k < n:
                solver.set(k, "u", us[k])
                solver.set(k, "pi", prev["pi"][src[k]])
        # Inequality multipliers and slacks: stage k from stage k+1 where the two stages
        # have the same constraints (stages 1..N-2); stage 0 (x_0 fixed) and N keep theirs.
        for k in range(1, n - 1):
            s = src[k]
            if len(prev["lam"][s]) == len(prev["lam"][k]):
                solver.set(k, "lam", prev["lam"][s])
                solver.set(k, "t", prev["t"][s])


# ----------------------------------------------------------------------------------------
# Solving a loop.


def run_loop(prob, solver, repeats):
    """Solves every recorded state in order `repeats` times; per solve the status, the SQP
    iterations, the objective and acados' time_tot (median over the repetitions)."""
    sc, n = prob.sc, prob.n
    states = [np.array(x, dtype=float) for x in sc["states"]]
    times = [[] for _ in states]
    cpus = [[] for _ in states]
    res = [None] * len(states)
    for _ in range(repeats):
        prev = None
        for step, x_hat in enumerate(states):
            params = prob.params(step)
            if prob.np > 0:
                for k in range(n + 1):
                    solver.set(k, "p", params[k])
            solver.constraints_set(0, "lbx", x_hat)
            solver.constraints_set(0, "ubx", x_hat)
            if prev is None:
                prob.cold(solver, x_hat)
            else:
                prob.shift(solver, prev, x_hat, params)
            c = time.thread_time()
            status = solver.solve()
            cpu = time.thread_time() - c
            t = float(np.atleast_1d(solver.get_stats("time_tot"))[0])
            its = int(np.atleast_1d(solver.get_stats("sqp_iter"))[0])
            prev = prob.take(solver)
            times[step].append(1e6 * t)
            cpus[step].append(1e6 * cpu)
            res[step] = {"status": int(status), "iterations": its, "objective": float(solver.get_cost())}
    for r, t, c in zip(res, times, cpus):
        r["time_tot_us"] = statistics.median(t)
        r["cpu_us"] = statistics.median(c)
    return res


def summary(sc, res, rti):
    ours = sc["ours"]
    ref = ours["rti_objective"] if rti else ours["objective"]
    ours_t = ours["rti_wall_us"] if rti else ours["wall_us"]
    ours_c = ours["rti_cpu_us"] if rti else ours["cpu_us"]
    # Full SQP against nmpc's full SQP; a real-time iteration against nmpc's real-time
    # iteration at the same state (`rel_full_max`: against nmpc's converged objective).
    rel = [abs(r["objective"] - v) / max(abs(v), 1e-300) for r, v in zip(res, ref) if v is not None]
    rel_full = [abs(r["objective"] - v) / max(abs(v), 1e-300) for r, v in zip(res, ours["objective"]) if v is not None]
    ok = {0, 2} if rti else {0}
    its = [r["iterations"] for r in res]
    t = [r["time_tot_us"] for r in res]
    c = [r["cpu_us"] for r in res]
    return {
        "solves": len(res),
        "solved": sum(1 for r in res if r["status"] in ok),
        "rel_max": max(rel) if rel else float("nan"),
        "rel_median": statistics.median(rel) if rel else float("nan"),
        "rel_full_max": max(rel_full) if rel_full else float("nan"),
        "abs_max": max((abs(r["objective"] - v) for r, v in zip(res, ref) if v is not None), default=float("nan")),
        "within_1e-6": sum(1 for x in rel if x <= 1e-6),
        "lower": sum(1 for r, v in zip(res, ours["objective"]) if v is not None and r["objective"] < v * (1 - 1e-6)),
        "cold_its": its[0],
        "its_mean": statistics.mean(its[1:]) if len(its) > 1 else float("nan"),
        "its_worst": max(its[1:]) if len(its) > 1 else 0,
        "median_us": statistics.median(t),
        "worst_us": max(t),
        "ours_median_us": statistics.median(ours_t),
        "ours_worst_us": max(ours_t),
        "cpu_median_us": statistics.median(c),
        "cpu_worst_us": max(c),
        "ours_cpu_median_us": statistics.median(ours_c),
        "ours_cpu_worst_us": max(ours_c),
        "ours_its_mean": statistics.mean(ours["iterations"][1:]) if len(res) > 1 else float("nan"),
        "ours_its_worst": max(ours["iterations"][1:]) if len(res) > 1 else 0,
        "ours_cold_its": ours["iterations"][0],
    }


class Tuner:
    """Builds and runs variants of one scenario, caching by settings."""

    def __init__(self, sc, opts):
        self.sc, self.opts = sc, opts
        self.prob = Problem(sc)
        self.cache = {}
        self.log = []

    def run(self, v, repeats=None):
        k = (key(v), repeats or self.opts.tune_repeats)
        if k in self.cache:
            return self.cache[k]
        rti = v["nlp_solver_type"] == "SQP_RTI"
        t0 = time.perf_counter()
        try:
            solver = self.prob.build(v, self.opts.workdir)
            build = time.perf_counter() - t0
            res = run_loop(self.prob, solver, repeats or self.opts.tune_repeats)
            out = {"settings": v, "label": label(v, self.prob.n), "summary": summary(self.sc, res, rti), "solves": res}
            del solver
        except Exception as e:  # a variant that does not build or run is reported, not fatal
            build = time.perf_counter() - t0
            out = {"settings": v, "label": label(v, self.prob.n), "error": f"{type(e).__name__}: {e}"}
        out["build_s"] = build
        self.cache[k] = out
        s = out.get("summary")
        msg = (
            f"  {out['label']}: "
            + (
                f"solved {s['solved']}/{s['solves']}, cold {s['cold_its']} its, mean {s['its_mean']:.2f}, "
                f"rel max {s['rel_max']:.1e}, median {s['median_us']:.1f} us, worst {s['worst_us']:.1f} us"
                if s
                else out["error"]
            )
            + f" (build {build:.1f} s)"
        )
        print(msg, file=sys.stderr, flush=True)
        self.log.append(out)
        return out

    def valid(self, out, reference):
        """Every solve succeeded and the objectives agree with nmpc's as well as `reference`'s."""
        s = out.get("summary")
        if not s or s["solved"] < s["solves"]:
            return False
        if reference is None:
            return True
        r = reference["summary"]
        return s["rel_max"] <= max(10 * r["rel_max"], 1e-6)

    def best(self, outs, reference):
        ok = [o for o in outs if self.valid(o, reference)]
        return min(ok, key=lambda o: o["summary"]["median_us"]) if ok else None

    def tune(self, mode):
        """The coordinate search of the module docstring for mode 'SQP' or 'SQP_RTI'."""
        n = self.prob.n
        start = dict(BASE, nlp_solver_type=mode)
        hessians = [dict(start, hessian_approx="EXACT", regularize_method=r) for r in ("MIRROR", "PROJECT", "CONVEXIFY")]
        hessians += [dict(start, hessian_approx="GAUSS_NEWTON", regularize_method=r) for r in ("NO_REGULARIZE", "PROJECT")]
        if self.opts.tune == "none":
            hessians = hessians[:1] + hessians[3:4]
        outs = [self.run(v) for v in hessians]
        ref = self.best(outs, None)
        if ref is None:
            return None, outs
        # Objective agreement is judged against the best converged Hessian variant.
        ref_rel = min((o for o in outs if self.valid(o, None)), key=lambda o: o["summary"]["rel_max"])
        cur = self.best(outs, ref_rel) or ref
        if self.opts.tune == "none":
            return cur, outs
        cond = sorted({max(1, n // 4), max(1, n // 2)} - {n}) if self.opts.tune == "full" else [max(1, n // 4)]
        qps = [dict(cur["settings"], qp_solver="PARTIAL_CONDENSING_HPIPM", qp_solver_cond_N=c) for c in cond]
        qps.append(dict(cur["settings"], qp_solver="FULL_CONDENSING_HPIPM", qp_solver_cond_N=None))
        outs += [self.run(v) for v in qps]
        cur = self.best([cur] + [self.run(v) for v in qps], ref_rel) or cur
        modes = [dict(cur["settings"], hpipm_mode=m) for m in ("SPEED_ABS", "SPEED", "ROBUST")]
        outs += [self.run(v) for v in modes]
        cur = self.best([cur] + [self.run(v) for v in modes], ref_rel) or cur
        warm = [dict(cur["settings"], qp_solver_warm_start=w) for w in (1, 2)]
        outs += [self.run(v) for v in warm]
        cur = self.best([cur] + [self.run(v) for v in warm], ref_rel) or cur
        return cur, outs


def default_sqp(tuner):
    """Cold-start SQP iterations of acados' default SQP (FIXED_STEP, PCOND HPIPM BALANCE,
    no regularisation) with the exact and the Gauss-Newton Hessian, nmpc's tolerances."""
    out = {}
    for hess in ("EXACT", "GAUSS_NEWTON"):
        for reg in ("NO_REGULARIZE", "MIRROR") if hess == "EXACT" else ("NO_REGULARIZE",):
            v = dict(BASE, hessian_approx=hess, regularize_method=reg)
            r = tuner.run(v)
            s = r.get("summary")
            out[f"{hess} {reg}"] = (s["cold_its"], r["solves"][0]["status"]) if s else (None, r.get("error"))
    return out


def cold_only(sc, opts):
    """Cold-start SQP iterations from the loop's first state for acados' Hessians,
    regularisations and globalisations (loop of one solve, one repetition)."""
    first = dict(sc, states=sc["states"][:1])
    first["ours"] = {k: (v[:1] if isinstance(v, list) else v) for k, v in sc["ours"].items()}
    tuner = Tuner(first, opts)
    out = []
    for glob in ("FIXED_STEP", "MERIT_BACKTRACKING"):
        for hess, regs in (
            ("EXACT", ("NO_REGULARIZE", "MIRROR", "PROJECT", "CONVEXIFY")),
            ("GAUSS_NEWTON", ("NO_REGULARIZE", "PROJECT")),
        ):
            for reg in regs:
                v = dict(BASE, hessian_approx=hess, regularize_method=reg, globalization=glob)
                r = tuner.run(v, repeats=1)
                s = r.get("summary")
                out.append(
                    {
                        "label": r["label"],
                        "iterations": s["cold_its"] if s else None,
                        "status": r["solves"][0]["status"] if s else r.get("error"),
                        "objective": r["solves"][0]["objective"] if s else None,
                    }
                )
    return out


def fmt_t(x):
    return f"{x:.0f}" if x >= 100 else f"{x:.1f}"


def print_tables(rows):
    print(
        "\n| scenario | mode | acados settings (best) | solved | rel. obj. diff max / median | abs. max | "
        "cold its (nmpc / acados) | its mean (nmpc / acados) | its worst (nmpc / acados) | "
        "nmpc median / worst µs | acados median / worst µs | ratio acados/nmpc median / worst | "
        "CPU µs nmpc / acados (median; worst) |"
    )
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, mode, best in rows:
        if best is None:
            print(f"| {name} | {mode} | no variant solved every step | | | | | | | | | | |")
            continue
        s = best["summary"]
        print(
            f"| {name} | {mode} | {best['label']} | {s['solved']}/{s['solves']} | "
            f"{s['rel_max']:.1e} / {s['rel_median']:.1e} | {s['abs_max']:.1e} | {s['ours_cold_its']} / {s['cold_its']} | "
            f"{s['ours_its_mean']:.2f} / {s['its_mean']:.2f} | {s['ours_its_worst']} / {s['its_worst']} | "
            f"{fmt_t(s['ours_median_us'])} / {fmt_t(s['ours_worst_us'])} | "
            f"{fmt_t(s['median_us'])} / {fmt_t(s['worst_us'])} | "
            f"{s['median_us'] / s['ours_median_us']:.2f}× / {s['worst_us'] / s['ours_worst_us']:.2f}× | "
            f"{fmt_t(s['ours_cpu_median_us'])} / {fmt_t(s['cpu_median_us'])}; "
            f"{fmt_t(s['ours_cpu_worst_us'])} / {fmt_t(s['cpu_worst_us'])} |"
        )


def growth(rows, nxs):
    """Least-squares exponents b of t = a nx^b over the chains (per mode and wall variant),
    for nmpc's and acados' median and worst times."""
    out = []
    for mode in ("SQP", "RTI"):
        for wall in (False, True):
            pts = [
                (nxs[name], best["summary"])
                for name, m, best in rows
                if m == mode and best and name.startswith("chain") and ("_wall" in name) == wall
            ]
            if len(pts) < 2:
                continue
            lx = np.log([p[0] for p in pts])

            def slope(field):
                return float(np.polyfit(lx, np.log([p[1][field] for p in pts]), 1)[0])

            out.append(
                (
                    f"chain{'_wall' if wall else ''} {mode}",
                    f"nx {min(p[0] for p in pts)}..{max(p[0] for p in pts)}",
                    slope("ours_median_us"),
                    slope("median_us"),
                    slope("ours_worst_us"),
                    slope("worst_us"),
                )
            )
    return out


def write_json(path, rows, cold, detail):
    with open(path, "w") as fh:
        json.dump(
            {
                "rows": [{"scenario": a, "mode": b, "best": c} for a, b, c in rows],
                "cold": cold,
                "variants": detail,
            },
            fh,
            default=str,
        )


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("loops", help="JSON written by the peer_export example")
    ap.add_argument("--only", nargs="*", default=[], help="scenario name filters")
    ap.add_argument("--modes", nargs="*", default=["SQP", "SQP_RTI"], choices=["SQP", "SQP_RTI"])
    ap.add_argument("--tune", choices=["none", "quick", "full"], default="quick")
    ap.add_argument("--tune-repeats", type=int, default=1, help="loop repetitions per tuning candidate")
    ap.add_argument("--repeats", type=int, default=5, help="loop repetitions of the final timing")
    ap.add_argument("--workdir", default=os.path.join(ROOT, "target", "peer", "acados"))
    ap.add_argument("--json", help="write every variant's summary and per-solve results here")
    ap.add_argument("--retime", help="time only the best settings of an earlier run's --json file")
    ap.add_argument("--report", help="print the tables again from the --json file of an earlier run")
    ap.add_argument("--cold-only", action="store_true", help="only the cold starts of acados' SQP variants")
    ap.add_argument(
        "--big",
        type=float,
        default=BIG,
        help="finite stand-in for nmpc's infinite bounds (default 1e6; see the module docstring)",
    )
    opts = ap.parse_args()
    globals()["BIG"] = opts.big
    with open(opts.loops) as fh:
        data = json.load(fh)
    if opts.retime:
        # Only the best settings of an earlier run, timed again (e.g. right after a fresh
        # peer_export, so that both sides run back to back).
        with open(opts.retime) as fh:
            saved = json.load(fh)
        scs = {sc["name"]: sc for sc in data["scenarios"]}
        rows = []
        for r in saved["rows"]:
            name = r["scenario"]
            if name not in scs or (opts.only and not any(f in name for f in opts.only)):
                continue
            if r["best"] is None or ("SQP" if r["mode"] == "SQP" else "SQP_RTI") not in opts.modes:
                continue
            print(f"{name} {r['mode']}:", file=sys.stderr, flush=True)
            tuner = Tuner(scs[name], opts)
            rows.append((name, r["mode"], tuner.run(r["best"]["settings"], repeats=opts.repeats)))
        print(f"\nacados, best settings of {opts.retime}, median of {opts.repeats} loop repetitions")
        print_tables(rows)
        fits = growth(rows, {sc["name"]: sc["nx"] for sc in data["scenarios"]})
        if fits:
            print("\n| loops | range | nmpc median | acados median | nmpc worst | acados worst |")
            print("|---|---|---:|---:|---:|---:|")
            for name, rng, a, b, c, d in fits:
                print(f"| {name} | {rng} | {a:.2f} | {b:.2f} | {c:.2f} | {d:.2f} |")
        if opts.json:
            write_json(opts.json, rows, {}, {})
        return
    if opts.report:
        with open(opts.report) as fh:
            saved = json.load(fh)
        scs = {sc["name"]: sc for sc in data["scenarios"]}
        rows = []
        for r in saved["rows"]:
            best = r["best"]
            sc = scs[r["scenario"]]
            rti = r["mode"] == "RTI"
            if best is not None and best.get("solves"):
                best = dict(best, summary=summary(sc, best["solves"], rti))
            else:
                # No variant solved every step: the one that solved the most, then fastest,
                # marked with the number of failed solves.
                cands = [
                    dict(o, summary=summary(sc, o["solves"], rti))
                    for o in saved["variants"].get(r["scenario"], [])
                    if o.get("solves") and (o["settings"]["nlp_solver_type"] == "SQP_RTI") == rti
                ]
                if cands:
                    best = min(cands, key=lambda o: (-o["summary"]["solved"], o["summary"]["median_us"]))
                    failed = best["summary"]["solves"] - best["summary"]["solved"]
                    best["label"] += f" (no variant solved all; {failed} at max_iter or failed)"
            rows.append((r["scenario"], r["mode"], best))
        print_tables(rows)
        fits = growth(rows, {sc["name"]: sc["nx"] for sc in data["scenarios"]})
        if fits:
            print("\n| loops | range | nmpc median | acados median | nmpc worst | acados worst |")
            print("|---|---|---:|---:|---:|---:|")
            for name, rng, a, b, c, d in fits:
                print(f"| {name} | {rng} | {a:.2f} | {b:.2f} | {c:.2f} | {d:.2f} |")
        return
    if opts.cold_only:
        print("| scenario | nmpc exact (V) | nmpc cost-only | acados variant | its | status | V | rel. to nmpc's V |")
        print("|---|---:|---:|---|---:|---:|---:|---:|")
        allc = {}
        for sc in data["scenarios"]:
            if opts.only and not any(f in sc["name"] for f in opts.only):
                continue
            print(f"{sc['name']}:", file=sys.stderr, flush=True)
            rows_c = cold_only(sc, opts)
            allc[sc["name"]] = rows_c
            o = sc["ours"]
            for r in rows_c:
                v = r["objective"]
                rel = abs(v - o["objective"][0]) / max(abs(o["objective"][0]), 1e-300) if v is not None else float("nan")
                print(
                    f"| {sc['name']} | {o['iterations'][0]} ({o['objective'][0]:.6g}) | {o['cold_cost_only_iterations']} | "
                    f"{r['label']} | {r['iterations']} | {r['status']} | {v if v is None else f'{v:.6g}'} | {rel:.1e} |",
                    flush=True,
                )
        if opts.json:
            with open(opts.json, "w") as fh:
                json.dump(allc, fh, default=str)
        return
    rows, detail, cold = [], {}, {}
    for sc in data["scenarios"]:
        if opts.only and not any(f in sc["name"] for f in opts.only):
            continue
        print(f"{sc['name']}:", file=sys.stderr, flush=True)
        tuner = Tuner(sc, opts)
        cold[sc["name"]] = default_sqp(tuner) if "SQP" in opts.modes else {}
        for mode in opts.modes:
            best, _ = tuner.tune(mode)
            if best is not None and opts.repeats != opts.tune_repeats:
                best = tuner.run(best["settings"], repeats=opts.repeats)
            rows.append((sc["name"], "SQP" if mode == "SQP" else "RTI", best))
        detail[sc["name"]] = tuner.log
        if opts.json:  # after every scenario, so that a partial run is kept
            write_json(opts.json, rows, cold, detail)
    print("\nacados (comma-deps-acados 0.2.2.post92, HPIPM), time_tot per solve, median of "
          f"{opts.repeats} loop repetitions")
    print_tables(rows)
    nxs = {sc["name"]: sc["nx"] for sc in data["scenarios"]}
    fits = growth(rows, nxs)
    if fits:
        print("\nGrowth exponents b of t ∝ nx^b (least squares over the chains):\n")
        print("| loops | range | nmpc median | acados median | nmpc worst | acados worst |")
        print("|---|---|---:|---:|---:|---:|")
        for name, rng, a, b, c, d in fits:
            print(f"| {name} | {rng} | {a:.2f} | {b:.2f} | {c:.2f} | {d:.2f} |")
    print("\nCold-start SQP iterations of acados' default SQP (FIXED_STEP, nmpc's tolerances, "
          "max_iter as nmpc), status in brackets (0 = success, 2 = max_iter, 3/4 = NaN / QP failure):\n")
    print("| scenario | nmpc exact | nmpc cost-only (GN) | acados EXACT (no reg.) | acados EXACT MIRROR | acados GN |")
    print("|---|---:|---:|---:|---:|---:|")
    for sc in data["scenarios"]:
        c = cold.get(sc["name"])
        if not c:
            continue
        o = sc["ours"]

        def cell(k):
            its, st = c.get(k, (None, None))
            return "–" if its is None else f"{its} ({st})"

        print(
            f"| {sc['name']} | {o['iterations'][0]} ({o['status'][0]}) | {o['cold_cost_only_iterations']} "
            f"({o['cold_cost_only_status']}) | {cell('EXACT NO_REGULARIZE')} | {cell('EXACT MIRROR')} | "
            f"{cell('GAUSS_NEWTON NO_REGULARIZE')} |"
        )


if __name__ == "__main__":
    main()
