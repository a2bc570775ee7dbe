#!/usr/bin/env bash
# Issue 9's peers side by side with landshark, in one run, on the shipped
# per-cell workload sweeps/bench/cell-64.toml (64 x 64 log grid over
# [0.2, 5]^2, 0.5 sin(2t), two cycles, rtol 1e-8, full model, from rest):
# numba DOP853, JAX + diffrax Dopri8 and scipy solve_ivp DOP853, each
# checked against landshark's final states, one table (see
# compare_peers.py for what is measured and how).
#
#   bash scripts/bench/compare_peers.sh [--repeat N] [--cpu C] [--json FILE]
#
# Sets up .venv-peers (or $PEERS_VENV) from scripts/bench/requirements-peers.txt
# on first use and whenever that file changes; builds landshark. Exit status
# 1 if a peer disagrees with landshark.
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=${PEERS_VENV:-.venv-peers}
req=scripts/bench/requirements-peers.txt
stamp="$venv/.requirements.sha256"
want=$(sha256sum "$req" | cut -d' ' -f1)
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "== setting up $venv from $req" >&2
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$req"
  echo "$want" > "$stamp"
fi
echo "== building landshark and its cell_timing harness (release)" >&2
harness=()
if [ -f crates/landshark-sweep/examples/cell_timing.rs ]; then
  # One invocation for both, so that the two share one feature set (an
  # example pulls in its crate's dev-dependencies) and nothing is built twice.
  cargo build --release --quiet -p landshark-cli -p landshark-sweep --bin landshark --example cell_timing
  harness=(--harness ./target/release/examples/cell_timing)
else
  cargo build --release --quiet -p landshark-cli
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "== the peers' right-hand sides against the textbook 5x5 system and an autodiff Lagrangian" >&2
"$venv/bin/python" scripts/bench/peer_selftest.py >&2
echo "== running landshark and the peers (a few minutes)" >&2
"$venv/bin/python" scripts/bench/compare_peers.py --landshark ./target/release/landshark "${harness[@]}" \
  --spec sweeps/bench/cell-64.toml --work "$work" "$@"
