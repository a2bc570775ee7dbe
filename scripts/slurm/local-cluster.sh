#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for testing `landshark slurm`
# for real (CI runs it; see docs/cluster.md). Needs root and apt-get.
#
#   scripts/slurm/local-cluster.sh up   [STATE_DIR]   # install, configure, start
#   scripts/slurm/local-cluster.sh down [STATE_DIR]   # stop what `up` started
#   scripts/slurm/local-cluster.sh logs [STATE_DIR]   # print the daemons' logs
#
# STATE_DIR (default $LANDSHARK_SLURM_STATE or /tmp/landshark-slurm) holds
# the munge key and socket, slurm.conf, the controller state, the spool,
# the logs, the pids of the daemons it started and `env`, which sets
# SLURM_CONF for the client commands:
#
#   source /tmp/landshark-slurm/env && sinfo
#
# Nothing is written outside STATE_DIR except by apt-get. `down` stops
# only the daemons whose pids `up` recorded, by pid.
#
# Exit status of `up`: 0 when the node is idle and accepts jobs, 3 when
# apt-get cannot install Slurm (callers may skip on 3 only), 1 otherwise.
set -euo pipefail

cmd=${1:-up}
state=${2:-${LANDSHARK_SLURM_STATE:-/tmp/landshark-slurm}}
# Bounded waits: daemons that are not up by then will not come up.
start_timeout=60

log() { echo "local-cluster: $*" >&2; }

install_packages() {
    if command -v slurmctld >/dev/null && command -v slurmd >/dev/null &&
        command -v munged >/dev/null && command -v sbatch >/dev/null; then
        return 0
    fi
    if ! command -v apt-get >/dev/null; then
        log "apt-get is not available: cannot install slurm-wlm and munge"
        return 3
    fi
    if [ "$(id -u)" -ne 0 ]; then
        log "must run as root to install slurm-wlm and munge with apt-get"
        return 3
    fi
    log "installing slurm-wlm and munge with apt-get"
    local t0=$SECONDS
    if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
        --no-install-recommends slurm-wlm slurm-client munge >/dev/null; }; then
        log "apt-get could not install slurm-wlm and munge"
        return 3
    fi
    log "installed in $((SECONDS - t0)) s"
}

# Waits up to $start_timeout s for "$@" to succeed.
wait_for() {
    local what=$1
    shift
    local t0=$SECONDS
    until "$@" >/dev/null 2>&1; do
        if ((SECONDS - t0 > start_timeout)); then
            log "$what did not come up within ${start_timeout} s"
            return 1
        fi
        sleep 0.5
    done
}

print_logs() {
    for f in "$state"/log/*.log; do
        [ -f "$f" ] || continue
        echo "----- $f (last 60 lines)"
        tail -n 60 "$f"
    done
}

# Pid from a pid file, if that process is alive.
live_pid() {
    local f=$1 pid
    [ -f "$f" ] || return 1
    pid=$(cat "$f")
    [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null && echo "$pid"
}

up() {
    if [ "$(id -u)" -ne 0 ]; then
        log "run as root (the daemons run as root: SlurmUser=root)"
        exit 1
    fi
    local rc=0
    install_packages || rc=$?
    [ "$rc" -eq 0 ] || exit "$rc"
    if live_pid "$state/pids/slurmctld" >/dev/null; then
        log "already running from $state; '$0 down $state' first"
        exit 1
    fi
    mkdir -p "$state"/{munge,ctld,spool,log,pids}
    chmod 0700 "$state" "$state/munge"

    # munge: a fresh key and a private socket, so that a munged the machine
    # may already run is left alone.
    local sock="$state/munge/munge.socket"
    if [ ! -f "$state/munge/munge.key" ]; then
        dd if=/dev/urandom of="$state/munge/munge.key" bs=1024 count=1 status=none
        chmod 0400 "$state/munge/munge.key"
    fi
    munged --force --key-file="$state/munge/munge.key" --socket="$sock" \
        --pid-file="$state/pids/munged" --log-file="$state/log/munged.log" \
        --seed-file="$state/munge/munge.seed"
    wait_for munged munge --socket="$sock" -n || { print_logs; exit 1; }

    # The node as slurmd sees it: real cores and memory.
    local node conf="$state/slurm.conf"
    node=$(slurmd -C | head -n 1)
    local name=${node%% *}
    name=${name#NodeName=}
    cat >"$conf" <<EOF
# Written by scripts/slurm/local-cluster.sh: one node, one partition.
ClusterName=landshark-local
SlurmctldHost=$name
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$state/log/jobcomp.txt
# Finished jobs stay visible to squeue/scontrol for 10 minutes.
MinJobAge=600
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/pids/slurmctld
SlurmdPidFile=$state/pids/slurmd
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
$node State=UNKNOWN
PartitionName=local Nodes=$name Default=YES MaxTime=INFINITE State=UP
EOF
    echo "export SLURM_CONF=$conf" >"$state/env"
    export SLURM_CONF=$conf
    # -c: start from a clean controller state (no jobs of an earlier cluster).
    slurmctld -c -f "$conf"
    wait_for slurmctld scontrol ping || { print_logs; exit 1; }
    slurmd -f "$conf"
    wait_for "slurmd (node $name idle)" \
        sh -c "sinfo -h -n '$name' -o %T | grep -qx idle" || {
        sinfo -N -l || true
        print_logs
        exit 1
    }
    log "up: node $name ($(sinfo -h -n "$name" -o '%c CPUs, %m MB'))," \
        "partition local; source $state/env to use it"
}

down() {
    local stopped=0
    # Jobs of this cluster first, so that no job step outlives its daemon.
    if [ -f "$state/env" ] && live_pid "$state/pids/slurmctld" >/dev/null; then
        # shellcheck disable=SC1091
        . "$state/env"
        local jobs
        jobs=$(squeue -h -o %A 2>/dev/null | sort -u | tr '\n' ' ')
        if [ -n "${jobs// /}" ]; then
            log "cancelling jobs $jobs"
            # shellcheck disable=SC2086
            scancel $jobs || true
            local t0=$SECONDS
            while [ -n "$(squeue -h -t R,CG -o %A 2>/dev/null)" ] && ((SECONDS - t0 < 30)); do
                sleep 0.5
            done
        fi
    fi
    # slurmd first (it reports to the controller), munged last.
    for d in slurmd slurmctld munged; do
        local pid
        if pid=$(live_pid "$state/pids/$d"); then
            kill "$pid"
            local t0=$SECONDS
            while kill -0 "$pid" 2>/dev/null; do
                if ((SECONDS - t0 > 20)); then
                    log "$d (pid $pid) ignored SIGTERM for 20 s; sending SIGKILL"
                    kill -9 "$pid" 2>/dev/null || true
                fi
                sleep 0.2
            done
            stopped=$((stopped + 1))
            log "stopped $d (pid $pid)"
        fi
        rm -f "$state/pids/$d"
    done
    [ "$stopped" -gt 0 ] || log "nothing running from $state"
}

case "$cmd" in
up) up ;;
down) down ;;
logs) print_logs ;;
*)
    echo "usage: $0 up|down|logs [STATE_DIR]" >&2
    exit 2
    ;;
esac
