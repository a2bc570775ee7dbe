#!/usr/bin/env bash
# CI on a real Slurm: brings up a single-node cluster on this machine
# (scripts/slurm/local-cluster.sh, which installs slurm-wlm and munge with
# apt-get), then
#   1. runs sweeps/ci-slurm.toml through `landshark slurm --tasks 4` and
#      checks that cells.parquet and map.parquet are byte-identical to a
#      single-machine run;
#   2. runs it again, cancels one array task while it runs, checks that
#      `landshark status` names the missing shard and `landshark merge`
#      refuses, resubmits with --resubmit-missing and checks the bytes again.
# Every wait is bounded; on failure it prints squeue/sacct/scontrol output,
# the job logs and the daemons' logs. It skips (loudly) only when apt-get
# cannot install Slurm. Needs root (CI machines run as root).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
bin=$root/target/release/landshark
spec=$root/sweeps/ci-slurm.toml
work=$(mktemp -d /tmp/landshark-slurm-ci.XXXXXX)
state=$work/cluster
wait_limit=${LANDSHARK_SLURM_WAIT:-300}

say() { echo "slurm-test: $*"; }

cargo build --release --quiet -p landshark-cli

rc=0
LANDSHARK_SLURM_STATE=$state bash scripts/slurm/local-cluster.sh up "$state" || rc=$?
if [ "$rc" -eq 3 ]; then
    echo "################################################################"
    echo "## SKIPPED: the Slurm test: apt-get could not install slurm-wlm"
    echo "## and munge on this machine (see the messages above)."
    echo "################################################################"
    exit 0
fi
teardown() {
    bash "$root/scripts/slurm/local-cluster.sh" down "$state" || true
}
trap teardown EXIT
if [ "$rc" -ne 0 ]; then
    say "the local cluster did not come up (status $rc)"
    exit 1
fi
# shellcheck disable=SC1091
source "$state/env"

diagnose() {
    echo "================ diagnostics"
    echo "---- squeue"
    squeue -t all -r -o '%.18i %.10T %.10M %.20R %j' || true
    echo "---- sacct (job completion records)"
    sacct --completion 2>/dev/null || true
    for id in "$@"; do
        echo "---- scontrol show job $id"
        scontrol show job "$id" || true
    done
    for d in "$work"/run-*/slurm/logs; do
        for f in "$d"/*; do
            [ -f "$f" ] || continue
            echo "---- $f"
            tail -n 40 "$f"
        done
    done
    echo "---- cluster logs"
    bash "$root/scripts/slurm/local-cluster.sh" logs "$state" || true
}

fail() {
    say "FAILED: $1"
    shift
    diagnose "$@"
    exit 1
}

# State of a (non-array) job, or of every task of an array job.
job_states() { scontrol show job -o "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2 | sort | uniq -c | tr '\n' ' '; }

# Waits until job $1 has ended; prints its final state.
wait_job() {
    local id=$1 t0=$SECONDS s
    while :; do
        s=$(scontrol show job -o "$id" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2 | sort -u | tr '\n' ' ')
        case "$s" in
        *PENDING* | *RUNNING* | *CONFIGURING* | *COMPLETING* | *REQUEUED* | *SUSPENDED* | "") ;;
        *)
            echo "$s"
            return 0
            ;;
        esac
        if ((SECONDS - t0 > wait_limit)); then
            echo "TIMEOUT($s)"
            return 0
        fi
        sleep 1
    done
}

ids_from() { grep -o '"[0-9]*"' <<<"$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2")" | tr -d '"'; }
last_job() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]][-1])" "$1/slurm/plan.json" "$2"; }

same_bytes() {
    local dir=$1 f
    for f in cells.parquet map.parquet; do
        cmp "$work/ref/$f" "$dir/$f" || fail "$dir/$f differs from the single-machine run" "$(last_job "$dir" array_jobs)" "$(last_job "$dir" merge_jobs)"
    done
    say "$dir: cells.parquet and map.parquet are byte-identical to the single-machine run"
}

say "single-machine reference run"
t0=$SECONDS
"$bin" sweep "$spec" --out "$work/ref" --quiet >/dev/null
say "reference done in $((SECONDS - t0)) s"

# ---- 1. a whole job array
say "scenario 1: landshark slurm --tasks 4"
run1=$work/run-1
t0=$SECONDS
"$bin" slurm "$spec" --tasks 4 --out "$run1" --cpus-per-task 1 --time 10:00
a1=$(last_job "$run1" array_jobs)
m1=$(last_job "$run1" merge_jobs)
s=$(wait_job "$m1")
[ "$s" = "COMPLETED " ] || fail "merge job $m1 ended as '$s' (array: $(job_states "$a1"))" "$a1" "$m1"
say "array $a1 + merge $m1 done in $((SECONDS - t0)) s"
"$bin" status "$run1" || fail "status does not call $run1 complete" "$a1" "$m1"
same_bytes "$run1"

# ---- 2. cancel a running task, then resubmit what is missing
say "scenario 2: cancel a running task, --resubmit-missing"
run2=$work/run-2
"$bin" slurm "$spec" --tasks 4 --out "$run2" --cpus-per-task 1 --time 10:00 >/dev/null
a2=$(last_job "$run2" array_jobs)
m2=$(last_job "$run2" merge_jobs)
k=1
t0=$SECONDS
until [ "$(squeue -h -r -j "${a2}_$k" -o %T 2>/dev/null)" = RUNNING ]; do
    ((SECONDS - t0 < wait_limit)) || fail "task ${a2}_$k never ran" "$a2"
    sleep 0.1
done
# Cancel at once: a task computes for about 2.5 s on one core, so waiting
# here would race its completion.
scancel "${a2}_$k"
say "cancelled task ${a2}_$k while it ran"
s=$(wait_job "$a2")
case "$s" in *CANCELLED*) ;; *) fail "array $a2 ended as '$s', task $k was not cancelled in time" "$a2" "$m2" ;; esac
# The merge job cannot run any more (--kill-on-invalid-dep=yes removes it).
s=$(wait_job "$m2")
case "$s" in *COMPLETED*) fail "merge job $m2 ran although task $k was cancelled" "$a2" "$m2" ;; esac
set +e
st=$("$bin" status "$run2" --json)
st_rc=$?
"$bin" status "$run2"
merge_out=$("$bin" merge "$run2" 2>&1)
merge_rc=$?
set -e
[ "$st_rc" -eq 5 ] || fail "status exited $st_rc on an incomplete sweep" "$a2"
missing=$(python3 -c 'import json,sys; print(",".join(map(str, json.loads(sys.argv[1])["missing"])))' "$st")
[ "$missing" = "$k" ] || fail "status names missing shards '$missing', expected '$k'" "$a2"
[ "$merge_rc" -eq 2 ] && grep -q "$k/4" <<<"$merge_out" || fail "merge did not refuse naming shard $k/4: $merge_out" "$a2"
say "status names shard $k as missing; merge refuses: $merge_out"
t0=$SECONDS
"$bin" slurm "$spec" --tasks 4 --out "$run2" --cpus-per-task 1 --time 10:00 --resubmit-missing
a3=$(last_job "$run2" array_jobs)
m3=$(last_job "$run2" merge_jobs)
s=$(wait_job "$m3")
[ "$s" = "COMPLETED " ] || fail "merge job $m3 after the resubmission ended as '$s'" "$a3" "$m3"
say "resubmitted task $k as job $a3, merged by $m3 in $((SECONDS - t0)) s"
"$bin" status "$run2" >/dev/null || fail "status does not call $run2 complete" "$a3" "$m3"
same_bytes "$run2"
rm -rf "$work/ref" "$work"/run-*
say "passed"
