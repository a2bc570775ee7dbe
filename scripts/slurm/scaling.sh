#!/usr/bin/env bash
# Scaling of `landshark slurm` on the local single-node cluster: the same
# sweep as 1, 2 and 4 array tasks of one core, and as 1 task of 2 cores;
# wall time from submission to the end of the merge job (docs/cluster.md).
#
#   scripts/slurm/scaling.sh [SPEC] [STATE_DIR]
#
# Brings the cluster up (scripts/slurm/local-cluster.sh) unless it runs.
set -euo pipefail
cd "$(dirname "$0")/../.."
spec=$(realpath "${1:-sweeps/ci-slurm.toml}")
state=${2:-/tmp/landshark-slurm}
bin=$PWD/target/release/landshark
cargo build --release --quiet -p landshark-cli
if ! [ -f "$state/env" ] || ! (source "$state/env" && scontrol ping >/dev/null 2>&1); then
    bash scripts/slurm/local-cluster.sh up "$state"
    trap 'bash scripts/slurm/local-cluster.sh down "$state"' EXIT
fi
# shellcheck disable=SC1091
source "$state/env"
work=$(mktemp -d /tmp/landshark-scaling.XXXXXX)
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores"
echo "| tasks x cpus | wall time, submission to merged (s) |"
echo "|---|---|"
for cfg in "1 1" "2 1" "4 1" "1 2" "8 1"; do
    set -- $cfg
    out=$work/t$1c$2
    t0=$(date +%s.%N)
    "$bin" slurm "$spec" --tasks "$1" --cpus-per-task "$2" --out "$out" >/dev/null
    # The merge job, or the single task's job when there is no merge.
    merge=$(python3 -c "import json,sys; p=json.load(open(sys.argv[1])); print((p['merge_jobs'] or p['array_jobs'])[-1])" "$out/slurm/plan.json")
    until scontrol show job -o "$merge" | grep -qE 'JobState=(COMPLETED|FAILED|CANCELLED|TIMEOUT)' &&
        ! scontrol show job -o "$merge" | grep -qE 'JobState=(PENDING|RUNNING)'; do sleep 0.2; done
    t1=$(date +%s.%N)
    scontrol show job -o "$merge" | grep -q JobState=COMPLETED || { echo "merge $merge failed" >&2; exit 1; }
    python3 -c "import sys; print(f'| {sys.argv[1]} x {sys.argv[2]} | {float(sys.argv[4]) - float(sys.argv[3]):.1f} |')" "$1" "$2" "$t0" "$t1"
done
rm -rf "$work"
