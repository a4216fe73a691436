#!/usr/bin/env bash
# Side-by-side benchmark: nmpc against CasADi + IPOPT on the same OCPs, from the same
# recorded closed-loop states (issue 7). A benchmark, not a test: it asserts nothing.
#
#   benches/peer/run.sh [--warm primal-dual|primal|none] [--only NAME...]
#
# 1. builds and runs the `peer_export` example (release): every thesis scenario's closed
#    loop is recorded, re-solved by nmpc 5 times (median time per solve), and written with
#    its OCP data to target/peer/loops.json (~15 s plus the build);
# 2. installs CasADi 3.8 and numpy from PyPI into benches/peer/.venv (first run only);
# 3. solves every recorded OCP with IPOPT (benches/peer/casadi_peer.py, ~10 s) and prints
#    the table: objective agreement, iterations, median solve time of each, ratio.
#    Per-solve results go to target/peer/ipopt.json.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="$root/target/peer"
mkdir -p "$out"

if [[ ! -x "$here/.venv/bin/python" ]] || ! "$here/.venv/bin/python" -c 'import casadi, numpy' 2>/dev/null; then
    echo "installing casadi and numpy into $here/.venv" >&2
    python3 -m venv "$here/.venv"
    "$here/.venv/bin/pip" install --quiet 'casadi==3.8.*' numpy
fi

filters=()
args=()
while [[ $# -gt 0 ]]; do
    case "$1" in
        --only) shift; while [[ $# -gt 0 && "$1" != --* ]]; do filters+=("$1"); shift; done ;;
        *) args+=("$1"); shift ;;
    esac
done

(cd "$root" && cargo run --quiet --release --example peer_export -- "$out/loops.json" "${filters[@]}")
only=()
if [[ ${#filters[@]} -gt 0 ]]; then only=(--only "${filters[@]}"); fi
"$here/.venv/bin/python" "$here/casadi_peer.py" "$out/loops.json" --json "$out/ipopt.json" "${args[@]}" "${only[@]}"
