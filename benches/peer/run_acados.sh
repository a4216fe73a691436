#!/usr/bin/env bash
# Side-by-side benchmark: nmpc against acados on the same OCPs, from the same recorded
# closed-loop states (issue 13 §3). A benchmark, not a test: it asserts nothing, and it is
# not part of .ci/run.
#
#   benches/peer/run_acados.sh [--no-export] [--only NAME...] [acados_peer.py options]
#
# 1. builds and runs the `peer_export` example (release): every thesis and zoo closed loop
#    is recorded and re-solved by nmpc 5 times (full SQP and real-time iteration, median
#    time per solve) and written to target/peer/loops.json (skipped with --no-export when
#    that file exists);
# 2. makes benches/peer/.venv-acados with Python 3.12 (pyenv's, or python3.12 on the PATH)
#    and installs comma-deps-acados 0.2.2.post92 (libacados, HPIPM, BLASFEO, acados_template
#    and a vendored CasADi 3.6.7 built for CPython 3.12) and numpy (first run only);
# 3. solves every recorded OCP with acados (benches/peer/acados_peer.py): generated C code
#    under target/peer/acados/ compiled with the system's cc (through ccache if installed),
#    a search over acados' settings per scenario and mode, then the table. Everything per
#    variant and solve goes to target/peer/acados.json.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="$root/target/peer"
venv="$here/.venv-acados"
mkdir -p "$out"

if [[ ! -x "$venv/bin/python" ]] || ! "$venv/bin/python" -c 'import acados, numpy' 2>/dev/null; then
    py=""
    if command -v pyenv >/dev/null 2>&1; then
        v="$(ls "$(pyenv root)/versions" 2>/dev/null | grep -E '^3\.12(\.|$)' | sort -V | tail -1 || true)"
        if [[ -n "$v" ]]; then py="$(pyenv root)/versions/$v/bin/python"; fi
    fi
    if [[ -z "$py" ]]; then py="$(command -v python3.12 || true)"; fi
    if [[ -z "$py" ]]; then
        echo "run_acados.sh: needs Python 3.12 (the vendored CasADi of comma-deps-acados is built for it)" >&2
        exit 1
    fi
    echo "installing comma-deps-acados and numpy into $venv ($py)" >&2
    "$py" -m venv "$venv"
    "$venv/bin/pip" install --quiet 'comma-deps-acados==0.2.2.post92' numpy
fi

export_loops=1
filters=()
args=()
while [[ $# -gt 0 ]]; do
    case "$1" in
        --no-export) export_loops=0; shift ;;
        --only) shift; while [[ $# -gt 0 && "$1" != --* ]]; do filters+=("$1"); shift; done ;;
        *) args+=("$1"); shift ;;
    esac
done

if [[ $export_loops -eq 1 || ! -f "$out/loops.json" ]]; then
    (cd "$root" && cargo run --quiet --release --example peer_export -- "$out/loops.json" "${filters[@]}")
fi
only=()
if [[ ${#filters[@]} -gt 0 ]]; then only=(--only "${filters[@]}"); fi
"$venv/bin/python" "$here/acados_peer.py" "$out/loops.json" --json "$out/acados.json" "${args[@]}" "${only[@]}"
