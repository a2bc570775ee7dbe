#!/usr/bin/env python3
"""Peer of issue 9: JAX + diffrax, `diffrax.Dopri8` under `jax.vmap` over a
16 x 16 subset of the cells of a landshark sweep (256 cells of the 64 x 64
grid; which ones: peer_workload.Workload.subset), float64.

    XLA_FLAGS="--xla_cpu_multi_thread_eigen=false" taskset -c 0 \\
        python scripts/bench/peer_jax.py REFERENCE_DIR [--repeat N]

The right-hand side is the full model as straight-line jnp code (the same
Schur-complement form as peer_numba.py and scipy_full_model.py's scalar
variant); Dopri8 (Dormand-Prince 8(7), 13 stages) with diffrax's
PIDController at landshark's rtol and per-component absolute tolerances,
its own initial step (dt0=None). Under vmap the batch steps until its last
cell is done, each cell with its own step size: that is what a vmap user
gets. The per-trajectory time is the best of N calls of the jitted batch,
after a first call that compiles (its time less one run's is reported
separately), divided by the cells (wall clock, and CPU time of the process).
"""

import argparse
import os
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_platforms", "cpu")

import diffrax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peer_workload as wl  # noqa: E402

MAX_STEPS = 4096


def vector_field(t, y, p):
    """The full model's first-order right-hand side (see peer_numba.rhs)."""
    m, mu1, mu2, l1, l2, ia, ib, ic, amp, omega = (p[i] for i in range(10))
    th, xd, yd, thd = y[2], y[3], y[4], y[5]
    ph = amp * jnp.sin(omega * t)
    phd = amp * omega * jnp.cos(omega * t)
    phdd = -omega * omega * ph
    s2, c2 = jnp.sin(2.0 * ph), jnp.cos(2.0 * ph)
    k11 = ia + ib + 2.0 * ic * c2
    k12 = ib - ia
    dk11 = -4.0 * ic * s2
    sa, ca = jnp.sin(th - ph), jnp.cos(th - ph)
    sb, cb = jnp.sin(th + ph), jnp.cos(th + ph)
    w02 = -mu2 * (l1 + l2 * c2)
    w12 = mu1 * (l1 * c2 + l2)
    wp0 = mu2 * (l1 - l2 * c2)
    wp1 = mu1 * (l2 - l1 * c2)
    k1 = 2.0 * mu2 * l2 * s2 * phd
    k2 = 2.0 * mu1 * l1 * s2 * phd
    wdq0 = -(thd - phd) * (ca * xd + sa * yd) + k1 * (thd + phd)
    wdq1 = -(thd + phd) * (cb * xd + sb * yd) - k2 * thd + k2 * phd
    h2 = -k12 * phdd - dk11 * phd * thd
    ik, im = 1.0 / k11, 1.0 / m
    s00 = im + w02 * w02 * ik
    s11 = im + w12 * w12 * ik
    s01 = (sa * sb + ca * cb) * im + w02 * w12 * ik
    r0 = w02 * h2 * ik + wp0 * phdd + wdq0
    r1 = w12 * h2 * ik + wp1 * phdd + wdq1
    det = s00 * s11 - s01 * s01
    lam0 = (s11 * r0 - s01 * r1) / det
    lam1 = (s00 * r1 - s01 * r0) / det
    return jnp.stack([xd, yd, thd, (sa * lam0 + sb * lam1) * im, -(ca * lam0 + cb * lam1) * im,
                      (h2 - w02 * lam0 - w12 * lam1) * ik])


def solve_one(p, y0, t_end, atol, rtol):
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field), diffrax.Dopri8(), t0=0.0, t1=t_end, dt0=None, y0=y0, args=p,
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
        saveat=diffrax.SaveAt(t1=True), max_steps=MAX_STEPS, throw=False)
    return sol.ys[-1], sol.stats["num_accepted_steps"], sol.stats["num_rejected_steps"], sol.result


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("reference", help="directory of a finished landshark sweep (sweep.toml, cells.parquet)")
    ap.add_argument("--repeat", type=int, default=5, help="best of this many calls of the compiled batch")
    args = ap.parse_args()
    try:
        workload = wl.Workload(args.reference)
    except wl.WorkloadError as e:
        raise SystemExit(f"peer_jax: {e}")
    cells = workload.subset()
    p = workload.params(cells)
    y0 = jnp.array([wl.initial_state(row) for row in p])
    atol = jnp.array([wl.atol(row, workload.rtol) for row in p])
    t_end = jnp.array([c["t_end"] for c in cells])
    pj = jnp.array(p)
    batch = jax.jit(jax.vmap(lambda a, b, c, d: solve_one(a, b, c, d, workload.rtol)))

    t0 = time.perf_counter()
    out = batch(pj, y0, t_end, atol)
    jax.block_until_ready(out)
    compile_s = time.perf_counter() - t0
    best = wl.Best()
    for _ in range(args.repeat):
        with best:
            out = batch(pj, y0, t_end, atol)
            jax.block_until_ready(out)
    finals, accepted, rejected, result = out
    ok = np.asarray(result._value if hasattr(result, "_value") else result) == 0
    if not ok.all():
        bad = [cells[i]["cell"] for i in np.nonzero(~ok)[0][:5]]
        raise SystemExit(f"diffrax: {int((~ok).sum())} cells did not finish (e.g. {bad}); "
                         f"max_steps is {MAX_STEPS}")
    accepted, rejected = np.asarray(accepted), np.asarray(rejected)
    extra = {
        "repeats": args.repeat,
        "compile_seconds": compile_s - best.wall,
        "first_call_seconds": compile_s,
        "accepted_steps_mean": float(accepted.mean()),
        "rejected_steps_mean": float(rejected.mean()),
        "batch_steps": int((accepted + rejected).max()),
        "versions": {"jax": jax.__version__, "diffrax": diffrax.__version__},
        "devices": [str(d) for d in jax.devices()],
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "cells_described": workload.describe_subset(),
    }
    wl.emit(wl.peer_result("JAX + diffrax Dopri8 (vmap)", cells, np.asarray(finals).tolist(), p,
                           best.wall / len(cells), best.cpu / len(cells), extra))


if __name__ == "__main__":
    main()
