#!/usr/bin/env python3
"""Peer of issue 9: scipy's solve_ivp(method="DOP853") over a 16 x 16 subset
of the cells of a landshark sweep (256 cells of the 64 x 64 grid; which
ones: peer_workload.Workload.subset), with the two right-hand sides of
scripts/bench/scipy_full_model.py: "plain" (the 5x5 saddle-point system of
eq. 13 assembled and solved with numpy.linalg.solve at every call) and
"scalar" (the same system through its 2x2 Schur complement in scalar
Python).

    taskset -c 0 python scripts/bench/peer_scipy.py REFERENCE_DIR [--repeat N] [--variant plain|scalar]

The per-trajectory time (wall clock, and CPU time) is the mean over the
cells of each cell's best of N runs (a pass over the cells takes seconds, long enough on a shared
machine to catch other jobs; one trajectory mostly does not). Prints one JSON object per variant, one a line.
"""

import argparse
import os
import sys

import numpy as np
import scipy
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peer_workload as wl  # noqa: E402
import scipy_full_model  # noqa: E402


def run(workload, cells, variant, repeat):
    problems = []
    for c in cells:
        fs, y0, atol = scipy_full_model.model(c["mass_ratio"], c["length_ratio"], c["amplitude"], c["omega"],
                                              workload.rtol)
        problems.append((fs[variant], y0, atol, c["t_end"]))
    total, total_cpu, finals, nfev = 0.0, 0.0, [], []
    for f, y0, atol, t_end in problems:
        best = wl.Best()
        for _ in range(repeat):
            with best:
                sol = solve_ivp(f, (0.0, t_end), y0, method="DOP853", rtol=workload.rtol, atol=atol)
            if sol.status != 0:
                raise SystemExit(f"scipy DOP853 ({variant}): {sol.message}")
        total += best.wall
        total_cpu += best.cpu
        finals.append(sol.y[:, -1].tolist())
        nfev.append(sol.nfev)
    return finals, nfev, total / len(cells), total_cpu / len(cells)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("reference", help="directory of a finished landshark sweep (sweep.toml, cells.parquet)")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs of each cell")
    ap.add_argument("--variant", choices=("plain", "scalar"), action="append",
                    help="right-hand side(s) to time (default: both)")
    args = ap.parse_args()
    try:
        workload = wl.Workload(args.reference)
    except wl.WorkloadError as e:
        raise SystemExit(f"peer_scipy: {e}")
    cells = workload.subset()
    p = workload.params(cells)
    for variant in args.variant or ("plain", "scalar"):
        finals, nfev, per_traj, per_traj_cpu = run(workload, cells, variant, args.repeat)
        extra = {
            "repeats": args.repeat,
            "nfev_mean": float(np.mean(nfev)),
            "versions": {"scipy": scipy.__version__, "numpy": np.__version__},
            "cells_described": workload.describe_subset(),
        }
        wl.emit(wl.peer_result(f"scipy solve_ivp DOP853 ({variant})", cells, finals, p, per_traj, per_traj_cpu,
                               extra))


if __name__ == "__main__":
    main()
