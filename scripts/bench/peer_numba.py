#!/usr/bin/env python3
"""Peer of issue 9: a numba-compiled DOP853 over the cells of a landshark
sweep, what a performance-minded Python user writes in an afternoon.

    NUMBA_NUM_THREADS=1 python scripts/bench/peer_numba.py REFERENCE_DIR [--repeat N] [--cells all|subset]

scipy's DOP853 exactly: its tableau (imported from scipy's
dop853_coefficients), its initial step (select_initial_step) and its step
control (SAFETY 0.9, factors in [0.2, 10], error exponent -1/8, the 5th/3rd
order blended error norm), so on every cell it takes the same steps as
scipy's solve_ivp (checked with --check-scipy). The right-hand side is the
full model as straight-line scalar code: the 5x5 saddle-point system of
eq. 13 solved through its 2x2 Schur complement (docs/derivation.md), the
form of scripts/bench/scipy_full_model.py's scalar variant. Cells run in a
`prange` loop; the per-trajectory time is the best of N repeats of the
whole loop divided by the cells (wall clock, and CPU time), on
NUMBA_NUM_THREADS threads (1 for the per-core figure). Compile time is measured on a first call and excluded.
"""

import argparse
import math
import os
import sys
import time

import numpy as np
from numba import config, njit, prange
from scipy.integrate._ivp import dop853_coefficients as dop

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peer_workload as wl  # noqa: E402

N_STAGES = dop.N_STAGES  # 12; K has one more row, the derivative at the step's end
A = np.ascontiguousarray(dop.A[:N_STAGES, :N_STAGES])
B = np.ascontiguousarray(dop.B)
C = np.ascontiguousarray(dop.C[:N_STAGES])
E3 = np.ascontiguousarray(dop.E3)
E5 = np.ascontiguousarray(dop.E5)
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / 8.0  # -1 / (error estimator order 7 + 1)
MAX_STEPS = 100_000


@njit(cache=False, inline="always")
def rhs(t, y, p, out):
    """The full model's first-order right-hand side, straight-line code.

    G qdd + W^T lam = h,  W qdd = -(w_phi phdd + Wdot qdot), G = diag(m, m, S11),
    solved as S lam = W G^-1 h + w_phi phdd + Wdot qdot with S = W G^-1 W^T."""
    m, mu1, mu2, l1, l2, ia, ib, ic, amp, omega = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9]
    th, xd, yd, thd = y[2], y[3], y[4], y[5]
    sw, cw = math.sin(omega * t), math.cos(omega * t)
    ph = amp * sw
    phd = amp * omega * cw
    phdd = -omega * omega * ph
    s2, c2 = math.sin(2.0 * ph), math.cos(2.0 * ph)
    k11 = ia + ib + 2.0 * ic * c2
    k12 = ib - ia
    dk11 = -4.0 * ic * s2
    sa, ca = math.sin(th - ph), math.cos(th - ph)
    sb, cb = math.sin(th + ph), math.cos(th + ph)
    # Constraint rows (eq. 12): translational parts (-sin, cos) of the link
    # headings, theta parts w02, w12, phi parts wp0, wp1.
    w02 = -mu2 * (l1 + l2 * c2)
    w12 = mu1 * (l1 * c2 + l2)
    wp0 = mu2 * (l1 - l2 * c2)
    wp1 = mu1 * (l2 - l1 * c2)
    # d/dt of the rows times q_dot.
    k1 = 2.0 * mu2 * l2 * s2 * phd
    k2 = 2.0 * mu1 * l1 * s2 * phd
    wdq0 = -(thd - phd) * (ca * xd + sa * yd) + k1 * (thd + phd)
    wdq1 = -(thd + phd) * (cb * xd + sb * yd) - k2 * thd + k2 * phd
    h2 = -k12 * phdd - dk11 * phd * thd
    ik = 1.0 / k11
    im = 1.0 / m
    # S = W G^-1 W^T: the translational parts are unit vectors at headings
    # 2 phi apart.
    s00 = im + w02 * w02 * ik
    s11 = im + w12 * w12 * ik
    s01 = (sa * sb + ca * cb) * im + w02 * w12 * ik
    r0 = w02 * h2 * ik + wp0 * phdd + wdq0
    r1 = w12 * h2 * ik + wp1 * phdd + wdq1
    det = s00 * s11 - s01 * s01
    lam0 = (s11 * r0 - s01 * r1) / det
    lam1 = (s00 * r1 - s01 * r0) / det
    out[0] = xd
    out[1] = yd
    out[2] = thd
    out[3] = (sa * lam0 + sb * lam1) * im
    out[4] = -(ca * lam0 + cb * lam1) * im
    out[5] = (h2 - w02 * lam0 - w12 * lam1) * ik


@njit(cache=False)
def rms(x):
    s = 0.0
    for v in x:
        s += v * v
    return math.sqrt(s / x.size)


@njit(cache=False)
def integrate(p, y0, t_end, rtol, atol, a, b, c, e3, e5):
    """scipy's DOP853 from 0 to t_end; returns (y, number of evaluations),
    nfev < 0 on failure."""
    n = 6
    y = y0.copy()
    y_new = np.empty(n)
    ytmp = np.empty(n)
    k = np.empty((N_STAGES + 1, n))
    f = np.empty(n)
    scale = np.empty(n)
    rhs(0.0, y, p, f)
    nfev = 1
    # select_initial_step (scipy common.py), order 7.
    for i in range(n):
        scale[i] = atol[i] + abs(y[i]) * rtol
    d0, d1 = 0.0, 0.0
    for i in range(n):
        d0 += (y[i] / scale[i]) ** 2
        d1 += (f[i] / scale[i]) ** 2
    d0, d1 = math.sqrt(d0 / n), math.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_end)
    for i in range(n):
        ytmp[i] = y[i] + h0 * f[i]
    rhs(h0, ytmp, p, y_new)
    nfev += 1
    d2 = 0.0
    for i in range(n):
        d2 += ((y_new[i] - f[i]) / scale[i]) ** 2
    d2 = math.sqrt(d2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h_abs = min(100.0 * h0, h1, t_end)

    t = 0.0
    steps = 0
    while t < t_end:
        steps += 1
        if steps > MAX_STEPS:
            return y, -nfev
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                return y, -nfev
            t_new = t + h_abs
            if t_new - t_end > 0.0:
                t_new = t_end
            h = t_new - t
            h_abs = abs(h)
            # rk_step: stages 1..11, then the solution and its derivative.
            for i in range(n):
                k[0, i] = f[i]
            for s in range(1, N_STAGES):
                for i in range(n):
                    acc = 0.0
                    for j in range(s):
                        acc += a[s, j] * k[j, i]
                    ytmp[i] = y[i] + h * acc
                rhs(t + c[s] * h, ytmp, p, k[s])
            for i in range(n):
                acc = 0.0
                for j in range(N_STAGES):
                    acc += b[j] * k[j, i]
                y_new[i] = y[i] + h * acc
            rhs(t + h, y_new, p, k[N_STAGES])
            nfev += N_STAGES
            # The blended error norm of scipy's DOP853._estimate_error_norm.
            err5, err3 = 0.0, 0.0
            for i in range(n):
                sc = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
                x5, x3 = 0.0, 0.0
                for j in range(N_STAGES + 1):
                    x5 += k[j, i] * e5[j]
                    x3 += k[j, i] * e3[j]
                err5 += (x5 / sc) ** 2
                err3 += (x3 / sc) ** 2
            if err5 == 0.0 and err3 == 0.0:
                err = 0.0
            else:
                err = h_abs * err5 / math.sqrt((err5 + 0.01 * err3) * n)
            if err < 1.0:
                factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err ** ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(MIN_FACTOR, SAFETY * err ** ERROR_EXPONENT)
            rejected = True
        t = t_new
        for i in range(n):
            y[i] = y_new[i]
            f[i] = k[N_STAGES, i]
    return y, nfev


@njit(parallel=True, cache=False)
def integrate_cells(params, y0s, t_ends, atols, rtol, finals, nfevs, a, b, c, e3, e5):
    for i in prange(params.shape[0]):
        y, nf = integrate(params[i], y0s[i], t_ends[i], rtol, atols[i], a, b, c, e3, e5)
        finals[i, :] = y
        nfevs[i] = nf


def run(workload, cells, repeat):
    p = workload.params(cells)
    y0s = np.array([wl.initial_state(row) for row in p])
    atols = np.array([wl.atol(row, workload.rtol) for row in p])
    t_ends = np.array([c["t_end"] for c in cells], dtype=np.float64)
    finals = np.empty((len(cells), 6))
    nfevs = np.empty(len(cells), dtype=np.int64)
    args = (A, B, C, E3, E5)
    t0 = time.perf_counter()
    integrate_cells(p[:1], y0s[:1], t_ends[:1], atols[:1], workload.rtol, finals[:1], nfevs[:1], *args)
    compile_s = time.perf_counter() - t0
    best = wl.Best()
    for _ in range(repeat):
        with best:
            integrate_cells(p, y0s, t_ends, atols, workload.rtol, finals, nfevs, *args)
    if (nfevs <= 0).any():
        bad = [cells[i]["cell"] for i in np.nonzero(nfevs <= 0)[0][:5]]
        raise SystemExit(f"numba DOP853: {int((nfevs <= 0).sum())} cells failed (step too small or "
                         f"more than {MAX_STEPS} steps), e.g. cells {bad}")
    return p, finals, nfevs, best, compile_s


def check_scipy(workload, cells, finals, nfevs):
    """The same cells through scipy's solve_ivp with the independent
    textbook right-hand side of scipy_full_model.py ("plain": the 5x5
    saddle-point system assembled and solved by numpy.linalg.solve): the
    same algorithm, so the same number of evaluations, and the same final
    state to rounding."""
    from scipy.integrate import solve_ivp

    import scipy_full_model

    worst, same = 0.0, 0
    for c, y, nf in zip(cells, finals, nfevs):
        fs, y0, atol = scipy_full_model.model(c["mass_ratio"], c["length_ratio"], c["amplitude"], c["omega"],
                                              workload.rtol)
        sol = solve_ivp(fs["plain"], (0.0, c["t_end"]), y0, method="DOP853", rtol=workload.rtol, atol=atol)
        scale = np.array(atol) / workload.rtol
        worst = max(worst, float(np.max(np.abs(sol.y[:, -1] - y) / scale)))
        same += int(sol.nfev == nf)
    return {"cells": len(cells), "same_nfev": same, "max_diff_in_natural_units": worst}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("reference", help="directory of a finished landshark sweep (sweep.toml, cells.parquet)")
    ap.add_argument("--repeat", type=int, default=5, help="best of this many runs over the cells")
    ap.add_argument("--cells", choices=("all", "subset"), default="all")
    ap.add_argument("--check-scipy", type=int, default=0, metavar="N",
                    help="also run the first N cells through scipy's solve_ivp and compare")
    args = ap.parse_args()
    try:
        workload = wl.Workload(args.reference)
    except wl.WorkloadError as e:
        raise SystemExit(f"peer_numba: {e}")
    cells = workload.cells if args.cells == "all" else workload.subset()
    p, finals, nfevs, best, compile_s = run(workload, cells, args.repeat)
    import numba

    extra = {
        "repeats": args.repeat,
        "compile_seconds": compile_s,
        "threads": config.NUMBA_NUM_THREADS,
        "nfev_mean": float(nfevs.mean()),
        "versions": {"numba": numba.__version__, "numpy": np.__version__},
        "cells_described": "all cells" if args.cells == "all" else workload.describe_subset(),
    }
    if args.check_scipy:
        n = min(args.check_scipy, len(cells))
        extra["scipy_check"] = check_scipy(workload, cells[:n], finals[:n], nfevs[:n])
    wl.emit(wl.peer_result("numba DOP853", cells, finals.tolist(), p, best.wall / len(cells), best.cpu / len(cells),
                           extra))


if __name__ == "__main__":
    main()
