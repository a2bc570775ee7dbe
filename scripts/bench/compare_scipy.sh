#!/usr/bin/env bash
# landshark against scipy on the same full-model trajectories, in one run:
# the four Table 1 robots, phi = 0.46 sin(2t), two cycles, rtol 1e-8.
#
#   bash scripts/bench/compare_scipy.sh
#
# Sets up a venv with scipy (scripts/bench/requirements.txt) on first use.
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=${BENCH_VENV:-.venv-bench}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r scripts/bench/requirements.txt
fi
cargo build --release --quiet -p landshark-dynamics --example trajectory_timing
rust=$(./target/release/examples/trajectory_timing --json)
py=$("$venv/bin/python" scripts/bench/scipy_full_model.py --repeat 5 --json)
"$venv/bin/python" - "$rust" "$py" <<'PY'
import json, sys
rust, py = json.loads(sys.argv[1]), json.loads(sys.argv[2])
full, reduced = rust["full_seconds"], rust["reduced_seconds"]
print(f"landshark full model    {full * 1e6:8.2f} us per trajectory")
print(f"landshark reduced model {reduced * 1e6:8.2f} us per trajectory")
for variant in ("plain", "scalar"):
    t = py[variant]["mean_seconds_per_trajectory"]
    print(f"scipy DOP853 ({variant:6})   {t * 1e3:8.2f} ms per trajectory -> landshark full is {t / full:6.0f}x faster")
worst = max(abs(a - b) for r, s in zip(rust["final_states"], py["plain"]["final_states"]) for a, b in zip(r, s))
print(f"largest difference of the final states (x, y, theta, velocities): {worst:.1e}")
PY
