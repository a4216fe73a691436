#!/usr/bin/env bash
# Where a solve's time goes (issue 7), from callgrind's instruction counts (deterministic,
# unlike timers on a shared machine): one pass of warm-started solves along each recorded
# thesis loop (the `profile` example), only that loop collected, and the inclusive counts
# of the solver's phases summed into a table.
#
#   benches/profile.sh [SCENARIO:BACKEND ...]     # default: every scenario, ~3 min
#
# Phases (runtime function whose inclusive instruction count is taken):
#   kernels (linearisation)  sqp::evaluation::Linearization::evaluate (fused stage and
#                            terminal derivative kernels)
#   KKT check                sqp::kkt::residuals
#   QP assembly              Sqp::load_qp (convexification + right-hand sides + backend update)
#     of which convexify     sqp::convexify
#   QP solve                 <backend as QpSolver>::solve
#   globalisation            sqp::line_search::backtrack (merit line search; its model
#                            values evaluations are the "of which kernels" column)
#   rest                     everything else in Sqp::solve (warm-start shift, bounds
#                            clamp, step update, bookkeeping)
# Output files: target/profile/<scenario>-<backend>.callgrind.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="$root/target/profile"
mkdir -p "$out"
cargo build --quiet --release --example profile
runs=("$@")
if [[ ${#runs[@]} -eq 0 ]]; then
    runs=(ch3_holonomic_n2:riccati ch3_holonomic_n2:clarabel ch4_reduced_n25:riccati
          ch4_robot6_n25:riccati ch4_robot6_n25:clarabel ch4_robot6_free_n25:riccati ch5_sinusoid_n28:riccati
          ch5_sinusoid_n28:clarabel ch5_square_n35:riccati ch6_newton_euler_n20:riccati
          ch6_lagrangian_n20:riccati ch6_lagrangian_n20:clarabel)
fi
for run in "${runs[@]}"; do
    scenario="${run%%:*}"
    backend="${run##*:}"
    file="$out/$scenario-$backend.callgrind"
    valgrind --tool=callgrind --toggle-collect='*profile_loop*' --callgrind-out-file="$file" \
        target/release/examples/profile "$scenario" "$backend" > "$file.stdout" 2> "$file.log"
    callgrind_annotate --inclusive=yes --threshold=100 "$file" > "$file.txt" 2> /dev/null
done
python3 - "$out" "${runs[@]}" <<'PY'
import re, sys
out, runs = sys.argv[1], sys.argv[2:]
line = re.compile(r"^\s*([0-9,]+) \(\s*[0-9.]+%\)\s+(.*?):(.*?)( \[.*\])?$")

def inclusive(path):
    """The largest inclusive count listed for each function (inlined copies of a function
    are listed once per source file; the entry of its own file is the largest)."""
    costs = {}
    for text in open(path):
        m = line.match(text.rstrip("\n"))
        if m:
            ir, fn = int(m.group(1).replace(",", "")), m.group(3)
            costs[fn] = max(costs.get(fn, 0), ir)
    return costs

def find(costs, pattern):
    return max((v for k, v in costs.items() if re.search(pattern, k)), default=0)

print("| scenario | backend | solves | Minstr/solve | kernels (linearisation) | KKT check | QP assembly (convexify) | QP solve | globalisation (kernels) | rest |")
print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
for run in runs:
    scenario, backend = run.split(":")
    base = f"{out}/{scenario}-{backend}.callgrind"
    costs = inclusive(base + ".txt")
    # The example prints "<name>: <solves> solves, ...".
    solves = int(re.search(r": (\d+) solves", open(base + ".stdout").read()).group(1))
    total = find(costs, r"^profile::profile_loop$")
    lin = find(costs, r"Linearization::evaluate$")
    kkt = find(costs, r"sqp::kkt::residuals$")
    load = find(costs, r"Sqp<M,Q>::load_qp$")
    conv = find(costs, r"^nmpc_runtime::sqp::convexify$")
    qp = find(costs, r"as nmpc_runtime::qp::QpSolver>::solve$")
    ls = find(costs, r"line_search::backtrack$")
    values = find(costs, r"Values::evaluate$")
    rest = total - lin - kkt - load - qp - ls
    pct = lambda v: f"{100 * v / total:.1f}%"
    print(
        f"| {scenario} | {backend} | {solves} | {total / solves / 1e6:.2f} | {pct(lin)} | {pct(kkt)} | {pct(load)} ({pct(conv)}) | "
        f"{pct(qp)} | {pct(ls)} ({pct(values)}) | {pct(rest)} |"
    )
PY
