#!/usr/bin/env bash
# The cost of calling an exported controller from C and from Python, over the Rust call
# (issue 15's targets: <= 1 us through C, <= 5 us through Python).
#
# For the holonomic robot of thesis ch. 3 (N = 2) and the path-following controller of
# ch. 5 (N = 28): export the controller (holonomic.toml, path_following.toml), build the
# Rust example, the C library and example (release, -O2) and the Python package (maturin,
# in a venv under $OUT), and run each example's closed loop with `--bench R`. Each prints
# the median and worst time of a step call and of the part of it outside the solver (the
# call's time minus the solve time the runtime measured inside it); the differences of the
# latter between the languages are the overheads, free of the solve's own variation.
#
# Usage: benches/deploy/overhead.sh [R]   (R runs of each closed loop, default 200)
# Needs: cargo, cc, python3 (3.9 or newer) with venv and network access to PyPI for
# maturin and numpy (or a pip cache). Prints one line per language and controller.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT=${OUT:-$ROOT/target/deploy-bench}
REPEATS=${1:-200}
PYTHON=${PYTHON:-python3}
mkdir -p "$OUT"

cargo build --quiet --release --locked -p nmpc-cli --manifest-path "$ROOT/Cargo.toml"
NMPC="$ROOT/target/release/nmpc"

if [ ! -x "$OUT/venv/bin/python" ]; then
    "$PYTHON" -m venv "$OUT/venv"
    "$OUT/venv/bin/pip" install --quiet --upgrade pip
    "$OUT/venv/bin/pip" install --quiet "maturin>=1.9,<2" numpy
fi

bench() {
    local name=$1 model=$2 module=$3
    local dir="$OUT/$name"
    "$NMPC" export --model "$ROOT/$model" --config "$ROOT/benches/deploy/$name.toml" \
        --out "$dir" >/dev/null
    local package="${module//_/-}-controller"
    (cd "$dir" && cargo build --quiet --release --offline --example closed_loop \
        && cargo build --quiet --release --offline -p "$package-c")
    cc -O2 -std=c99 -I"$dir/c/include" "$dir/c/examples/closed_loop.c" \
        "$dir/target/release/lib${module}_controller_c.a" -lm -lpthread -ldl -o "$dir/closed_loop_c"
    "$OUT/venv/bin/pip" install --quiet --force-reinstall --no-deps "$dir"
    echo "== $name"
    "$dir/target/release/examples/closed_loop" --bench "$REPEATS"
    "$dir/closed_loop_c" --bench "$REPEATS"
    "$OUT/venv/bin/python" "$dir/examples/closed_loop.py" --bench "$REPEATS"
}

bench holonomic models/src/point_stabilization/holonomic_model.rs holonomic
bench path_following models/src/path_following/augmented_model.rs augmented
