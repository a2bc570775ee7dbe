#!/usr/bin/env python3
"""Issue 9's peers side by side: landshark and every peer on the same
workload in one run, each peer's final states checked against landshark's,
one table. Run through scripts/bench/compare_peers.sh (which makes the venv
and builds landshark); by hand:

    python scripts/bench/compare_peers.py --landshark target/release/landshark \\
        [--harness target/release/examples/cell_timing] \\
        --spec sweeps/bench/cell-64.toml --work DIR [--repeat N] [--cpu C]

1. landshark: `landshark sweep SPEC --threads 1` into DIR/reference, N
   times (its cells.parquet is the reference; its best wall and CPU time
   per cell get a row), and the cell_timing example of landshark-sweep on
   SPEC, whose `landshark per cell: X us` line is landshark's per-cell
   figure and whose `bare trajectory` line (the integration alone) gets a
   row. Without that example (crates/landshark-sweep/examples/cell_timing.rs,
   before issue 9's perf work) the sweep process's figure stands in: an
   upper bound, as it includes starting the process, writing Parquet and
   drawing the map.
2. The peers, each pinned to CPU C with `taskset` and one thread: numba
   DOP853 over all cells (NUMBA_NUM_THREADS=1), JAX + diffrax Dopri8 (vmap
   over the 16 x 16 subset, XLA_FLAGS=--xla_cpu_multi_thread_eigen=false),
   scipy solve_ivp DOP853 on the subset ("plain" and "scalar" right-hand
   sides). Best of N for each.
3. Every peer's final net_dx, net_dy, net_dtheta, final_speed and
   delta_rho against landshark's, relative to max(|landshark's value|, the
   cell's natural scale): the run fails (exit 1) if any exceeds THRESHOLD,
   or if a final state is off the constraints by more than THRESHOLD of
   the cell's velocity scale, or if the numba DOP853 does not take scipy's
   steps on the cells it is checked on.
"""

import argparse
import json
import os
import re
import resource
import shlex
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peer_workload as wl  # noqa: E402

# 100 x rtol 1e-8: the peers and landshark run different step sequences
# (and diffrax a different 8th-order pair), so they agree to a few rtol of
# the motion's scale, not to rounding; measured 1e-8 to 6e-8.
THRESHOLD = 1e-6
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
HARNESS = os.path.join(ROOT, "crates", "landshark-sweep", "examples", "cell_timing.rs")
HARNESS_LINE = re.compile(r"landshark per cell:\s*([0-9.eE+-]+)\s*us(.*)")
BARE_LINE = re.compile(r"bare trajectory[^:]*:\s*([0-9.eE+-]+)\s*us(.*)")


def sh(cmd, env=None):
    """Runs cmd (a list), returns its stdout; stops the run with its stderr
    if it fails."""
    full_env = dict(os.environ, **(env or {}))
    proc = subprocess.run(cmd, env=full_env, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        raise SystemExit(f"compare_peers: `{shlex.join(cmd)}` failed with exit status {proc.returncode}")
    return proc.stdout


def shown(cmd, env=None, ref=None):
    """cmd as one shell line, the reference directory written $REF and the
    venv's python `python`."""
    words = [f"{k}={shlex.quote(v)}" for k, v in (env or {}).items()]
    for c in cmd:
        if c == sys.executable:
            words.append("python")
        elif ref and c == ref:
            words.append("$REF")
        else:
            words.append(shlex.quote(c))
    return " ".join(words)


def landshark_sweep(binary, spec, ref, repeat, cpu):
    cmd = ["taskset", "-c", cpu, binary, "sweep", spec, "--threads", "1", "--out", ref, "--force", "--quiet"]
    best, best_cpu = float("inf"), float("inf")
    for _ in range(repeat):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        sh(cmd)
        best = min(best, time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        best_cpu = min(best_cpu, r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
    return best, best_cpu, cmd


def harness_us(out, line=HARNESS_LINE):
    """X of the harness's `landshark per cell: X us (1 core)` line (the
    one-core line if it prints several), or None."""
    found = list(line.finditer(out))
    m = next((m for m in found if "1 core" in m.group(2)), found[0] if found else None)
    return float(m.group(1)) if m else None


def landshark_timings(binary, harness, spec, ref, repeat, cpu, cells):
    """landshark's per-cell figure and how it was measured: the cell_timing
    harness when it exists (its per-cell and bare-trajectory lines), else
    the 1-thread sweep process; the sweep process's figures in any case."""
    wall, wall_cpu, cmd = landshark_sweep(binary, spec, ref, repeat, cpu)
    t = {"sweep_wall": wall / cells, "sweep_cpu": wall_cpu / cells, "sweep_command": shown(cmd, ref=ref),
         "bare": None}
    if harness:
        if not os.path.isfile(harness):
            raise SystemExit(f"compare_peers: --harness {harness} does not exist; build it with `cargo build "
                             f"--release -p landshark-cli -p landshark-sweep --example cell_timing`")
        hcmd = ["taskset", "-c", cpu, harness, spec, str(repeat)]
        out = sh(hcmd)
        us = harness_us(out)
        if us is None:
            raise SystemExit(f"compare_peers: `{shown(hcmd)}` printed no `landshark per cell: X us` line:\n{out}")
        bare = harness_us(out, BARE_LINE)
        t.update(per_cell=us * 1e-6, per_cell_cpu=None, bare=None if bare is None else bare * 1e-6,
                 how=f"cell_timing example: best of {repeat} per batch of 16 cells, the figure for wall and CPU",
                 command=shown(hcmd), harness_output=out)
    else:
        t.update(per_cell=t["sweep_wall"], per_cell_cpu=t["sweep_cpu"], command=t["sweep_command"],
                 how=f"1-thread sweep wall time (CPU time) / {cells} cells, best of {repeat}")
    return t


def run_peer(script, ref, args, env, cpu):
    cmd = ["taskset", "-c", cpu, sys.executable, os.path.join("scripts", "bench", script), ref, *args]
    out = sh(cmd, env)
    return [json.loads(line) for line in out.splitlines() if line.strip()], shown(cmd, env, ref)


def loadavg():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def fmt_time(s):
    return f"{s * 1e6:.1f} us" if s < 1e-3 else f"{s * 1e3:.2f} ms"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--landshark", required=True, help="the landshark binary")
    ap.add_argument("--harness", help="landshark-sweep's cell_timing example binary (the per-cell figure)")
    ap.add_argument("--spec", default="sweeps/bench/cell-64.toml")
    ap.add_argument("--work", required=True, help="scratch directory (the reference sweep goes here)")
    ap.add_argument("--repeat", type=int, default=5, help="best of N for every timing")
    ap.add_argument("--cpu", default="0", help="the CPU every timed run is pinned to (taskset -c)")
    ap.add_argument("--json", help="also write every result here")
    args = ap.parse_args()

    load_before = loadavg()
    ref = os.path.join(args.work, "reference")
    sh([args.landshark, "sweep", args.spec, "--threads", "1", "--out", ref, "--force", "--quiet"])
    workload = wl.Workload(ref)
    n = len(workload.cells)
    if not args.harness and os.path.isfile(HARNESS):
        print(f"compare_peers: {HARNESS} exists but --harness was not given: landshark's per-cell figure is "
              f"the sweep process's", file=sys.stderr)
    lt = landshark_timings(args.landshark, args.harness, args.spec, ref, args.repeat, args.cpu, n)
    per_cell, per_cell_cpu, how, lcmd = lt["per_cell"], lt["per_cell_cpu"], lt["how"], lt["command"]
    workload = wl.Workload(ref)  # the last timed run's file

    results = []
    r, cmd = run_peer("peer_numba.py", ref, ["--repeat", str(args.repeat), "--check-scipy", "16"],
                      {"NUMBA_NUM_THREADS": "1"}, args.cpu)
    results += [(x, cmd) for x in r]
    r, cmd = run_peer("peer_jax.py", ref, ["--repeat", str(args.repeat)],
                      {"XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false"}, args.cpu)
    results += [(x, cmd) for x in r]
    r, cmd = run_peer("peer_scipy.py", ref, ["--repeat", str(args.repeat)], {}, args.cpu)
    results += [(x, cmd) for x in r]

    if per_cell_cpu is None:  # the harness gives one figure, for both
        per_cell_cpu = per_cell
        ls = fmt_time(per_cell)
    else:
        ls = f"{fmt_time(per_cell)} ({fmt_time(per_cell_cpu)})"
    failures = []
    rows = [("landshark (one cell: trajectory and rho_dot classification)", ls, ls,
             "1.00" if lt["bare"] is not None else "1.00 (1.00)", "(reference)",
             f"{n} cells", lcmd)]
    if lt["bare"] is not None:
        rows.append(("landshark bare trajectory (integration only)", fmt_time(lt["bare"]), ls,
                     f"{lt['bare'] / per_cell:.2f}", "(same trajectories)", f"{n} cells", lcmd))
        rows.append(("landshark sweep process, 1 thread (chunks, Parquet, map)",
                     f"{fmt_time(lt['sweep_wall'])} ({fmt_time(lt['sweep_cpu'])})", ls,
                     f"{lt['sweep_wall'] / per_cell:.2f} ({lt['sweep_cpu'] / per_cell_cpu:.2f})", "(reference)",
                     f"{n} cells", lt["sweep_command"]))
    for res, cmd in results:
        worst = wl.compare(workload, res)
        q, (d, cell) = max(worst.items(), key=lambda kv: kv[1][0])
        resid = max(f["residual"] for f in res["finals"])
        res["max_relative_difference"] = {k: v[0] for k, v in worst.items()}
        if not d <= THRESHOLD:
            failures.append(f"{res['peer']}: {q} differs from landshark's by {d:.1e} (relative) at cell {cell}, "
                            f"above the threshold {THRESHOLD:.0e}")
        if not resid <= THRESHOLD:
            failures.append(f"{res['peer']}: a final state is off the constraints by {resid:.1e} of the velocity "
                            f"scale, above {THRESHOLD:.0e}")
        chk = res.get("scipy_check")
        if chk and (chk["same_nfev"] != chk["cells"] or not chk["max_diff_in_natural_units"] <= 1e-10):
            failures.append(f"{res['peer']}: not scipy's DOP853 (same evaluations on {chk['same_nfev']} of "
                            f"{chk['cells']} cells, final states {chk['max_diff_in_natural_units']:.1e} apart)")
        t, tc = res["per_trajectory_seconds"], res["per_trajectory_cpu_seconds"]
        note = f"{res['cells']} cells"
        if "compile_seconds" in res:
            note += f", compile {res['compile_seconds']:.1f} s excluded"
        rows.append((res["peer"], f"{fmt_time(t)} ({fmt_time(tc)})", ls, f"{t / per_cell:.2f} ({tc / per_cell_cpu:.2f})",
                     f"{d:.1e} ({q})", note, cmd))

    head = ("peer", "per trajectory, 1 core: wall (CPU)",
            "landshark per cell, 1 core" + ("" if lt["bare"] is not None else ": wall (CPU)"),
            "ratio peer / landshark: wall (CPU)", "largest rel. difference", "cells", "command")
    print(f"workload: {args.spec} ({n} cells, {workload.name}), rtol {workload.rtol:g}; subset for JAX and scipy: "
          f"{workload.describe_subset()}")
    print(f"landshark per cell: {ls} ({how}): {lcmd}")
    print(f"every timing best of {args.repeat} (scipy: per cell), one thread pinned to CPU {args.cpu}; "
          f"load average (/proc/loadavg) before: {load_before}, after: {loadavg()}")
    print(f"$REF is the reference sweep directory ({ref}); python is {sys.executable}")
    print()
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for row in rows:
        print("| " + " | ".join(row[:-1]) + f" | `{row[-1]}` |")
    print()
    if lt["bare"] is not None:
        print("against landshark's bare trajectory (CPU time / " + fmt_time(lt["bare"]) + "): " + ", ".join(
            f"{res['peer']} {res['per_trajectory_cpu_seconds'] / lt['bare']:.2f}" for res, _ in results))
    numba = next((res for res, _ in results if "scipy_check" in res), None)
    if numba:
        chk = numba["scipy_check"]
        print(f"numba DOP853 against scipy's solve_ivp DOP853 with the textbook 5x5 right-hand side on "
              f"{chk['cells']} cells: same evaluations on {chk['same_nfev']}, final states "
              f"{chk['max_diff_in_natural_units']:.1e} apart (in units of the natural scales)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"landshark": lt, "landshark_per_cell_seconds": per_cell,
                       "landshark_per_cell_cpu_seconds": per_cell_cpu, "landshark_how": how, "landshark_command": lcmd,
                       "results": [res | {"command": cmd} for res, cmd in results]}, f)
    if failures:
        print()
        for msg in failures:
            print(f"FAIL: {msg}")
        raise SystemExit(1)
    print(f"all peers agree with landshark's final states within {THRESHOLD:.0e} (relative)")


if __name__ == "__main__":
    main()
