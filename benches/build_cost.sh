#!/usr/bin/env bash
# Compile cost of the thesis models (issue 7), part 2: the wall time of `cargo build -p
# nmpc-models` after touching each model file, in the dev and the release profile. Part 1,
# the macro expansion alone, is `cargo bench --bench expand`.
#
#   benches/build_cost.sh [REPEATS]        # default 3 repeats; ~1 min (dev) + ~3 min (release)
#
# Every model lives in the one crate nmpc-models, so touching any model file rebuilds the
# whole crate: all six #[nmpc_model] expansions plus rustc on their generated kernels and the
# scenario code. The per-file rows therefore measure the same crate rebuild (they differ by
# noise only); the expansion benchmark says how much of it each model's macro takes.
# Dependencies are built first (not timed). Prints a markdown table (best and median of the
# repeats, seconds). On a machine shared with other builds, take the best.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
repeats="${1:-3}"
models=(models/src/*/*_model.rs)

echo "| model file | profile | best (s) | median (s) |"
echo "|---|---|---:|---:|"
for profile in dev release; do
    flag=()
    if [[ $profile == release ]]; then flag=(--release); fi
    cargo build --quiet -p nmpc-models "${flag[@]}"
    for file in "${models[@]}"; do
        times=()
        for _ in $(seq "$repeats"); do
            touch "$file"
            start=$(date +%s.%N)
            cargo build --quiet -p nmpc-models "${flag[@]}"
            end=$(date +%s.%N)
            times+=("$(echo "$end - $start" | bc -l)")
        done
        sorted=($(printf '%s\n' "${times[@]}" | sort -g))
        best=${sorted[0]}
        median=${sorted[$(( ${#sorted[@]} / 2 ))]}
        printf '| %s | %s | %.2f | %.2f |\n' "${file#models/src/}" "$profile" "$best" "$median"
    done
done
