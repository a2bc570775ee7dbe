#!/usr/bin/env python3
"""The full Land-shark model in plain Python, integrated with scipy's
solve_ivp(method="DOP853") at the same tolerances as landshark: the peer of
landshark's per-trajectory benchmark, and an independent implementation of
the Euler-Lagrange equations with the two wheel constraints.

    python scripts/bench/scipy_full_model.py [--repeat N] [--json]

Two right-hand sides are timed: "plain", the textbook form that builds the
5x5 saddle-point system of eq. 13 (mass matrix, constraint rows and their
multipliers) with numpy and solves it with numpy.linalg.solve at every call,
which is what a straightforward scipy script looks like; and "scalar", a
hand-tuned version that solves the same system through its 2x2 Schur
complement in scalar Python. Both give the same trajectory.

Trajectories: the four Table 1 robots (M2/M1, L2/L1) driven by
phi = 0.46 sin(2t) for two cycles (t_end = 2 pi) from rest (rho = 0),
rtol = 1e-8 and landshark's absolute tolerances. Prints the mean wall time
per trajectory and the final state, which landshark's
`cargo run --release -p landshark-dynamics --example trajectory_timing`
reproduces to about 1e-6.
"""

import argparse
import json
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

ROBOTS = [(2.0, 2.0), (1.0, 0.5), (2.1, 0.5), (0.48, 2.0)]
AMP, OMEGA = 0.46, 2.0
T_END = 2 * 2 * math.pi / OMEGA
RTOL = 1e-8


def model(mu, ell, amp=AMP, omega=OMEGA, rtol=RTOL):
    """The right-hand sides ("scalar", "plain"), the initial state at rest
    and the absolute tolerances of the robot (M2/M1, L2/L1) = (mu, ell)
    driven by phi = amp sin(omega t)."""
    m1, l1 = 1.0, 1.0
    m2, l2 = mu * m1, ell * l1
    j1, j2 = m1 * l1 * l1, m2 * l2 * l2
    m = m1 + m2
    mr = m1 * m2 / m
    mu1, mu2 = m1 / m, m2 / m
    ia, ib, ic = mr * l1 * l1 + j1, mr * l2 * l2 + j2, mr * l1 * l2

    def joint(t):
        s, c = math.sin(omega * t), math.cos(omega * t)
        return amp * s, amp * omega * c, -amp * omega * omega * s

    def accel(t, q):
        x, y, th, xd, yd, thd = q
        ph, phd, phdd = joint(t)
        s2, c2 = math.sin(2 * ph), math.cos(2 * ph)
        k11 = ia + ib + 2 * ic * c2
        k12 = ib - ia
        dk11 = -4 * ic * s2
        al, be = th - ph, th + ph
        sa, ca, sb, cb = math.sin(al), math.cos(al), math.sin(be), math.cos(be)
        # Constraint rows (eq. 12) on (x, y, theta) and phi.
        w = [[-sa, ca, -mu2 * (l1 + l2 * c2)], [-sb, cb, mu1 * (l1 * c2 + l2)]]
        wp = [mu2 * (l1 - l2 * c2), mu1 * (l2 - l1 * c2)]
        ad, bd = thd - phd, thd + phd
        k1 = 2 * mu2 * l2 * s2 * phd
        k2 = 2 * mu1 * l1 * s2 * phd
        wdq = [-ad * (ca * xd + sa * yd) + k1 * (thd + phd),
               -bd * (cb * xd + sb * yd) - k2 * thd + k2 * phd]
        g = [m, m, k11]
        h = [0.0, 0.0, -k12 * phdd - dk11 * phd * thd]
        # Schur complement of the saddle system G qdd + W^T lam = h, W qdd = -(w_phi phdd + wdq).
        s = [[sum(w[i][k] * w[j][k] / g[k] for k in range(3)) for j in range(2)] for i in range(2)]
        r = [sum(w[i][k] * h[k] / g[k] for k in range(3)) + wp[i] * phdd + wdq[i] for i in range(2)]
        det = s[0][0] * s[1][1] - s[0][1] * s[1][0]
        lam = [(s[1][1] * r[0] - s[0][1] * r[1]) / det, (s[0][0] * r[1] - s[1][0] * r[0]) / det]
        qdd = [(h[k] - w[0][k] * lam[0] - w[1][k] * lam[1]) / g[k] for k in range(3)]
        return [xd, yd, thd, qdd[0], qdd[1], qdd[2]]

    def accel_plain(t, q):
        x, y, th, xd, yd, thd = q
        ph, phd, phdd = joint(t)
        c2, s2 = math.cos(2 * ph), math.sin(2 * ph)
        k11 = ia + ib + 2 * ic * c2
        k12 = ib - ia
        dk11 = -4 * ic * s2
        al, be = th - ph, th + ph
        w = np.array([[-math.sin(al), math.cos(al), -mu2 * (l1 + l2 * c2)],
                      [-math.sin(be), math.cos(be), mu1 * (l1 * c2 + l2)]])
        wp = np.array([mu2 * (l1 - l2 * c2), mu1 * (l2 - l1 * c2)])
        ad, bd = thd - phd, thd + phd
        wdq = np.array([-ad * (math.cos(al) * xd + math.sin(al) * yd) + 2 * mu2 * l2 * s2 * phd * (thd + phd),
                        -bd * (math.cos(be) * xd + math.sin(be) * yd) - 2 * mu1 * l1 * s2 * phd * thd
                        + 2 * mu1 * l1 * s2 * phd * phd])
        kkt = np.zeros((5, 5))
        kkt[:3, :3] = np.diag([m, m, k11])
        kkt[:3, 3:] = w.T
        kkt[3:, :3] = w
        rhs = np.concatenate([[0.0, 0.0, -k12 * phdd - dk11 * phd * thd], -wp * phdd - wdq])
        sol = np.linalg.solve(kkt, rhs)
        return [xd, yd, thd, sol[0], sol[1], sol[2]]

    def initial():
        # Zero momentum: the body velocity is the minimum-norm solution of the
        # reduced constraints plus the null direction that makes p~ = 0.
        ph, phd, _ = joint(0.0)
        s, c = math.sin(ph), math.cos(ph)
        c2 = math.cos(2 * ph)
        a = [[s, c, -mu2 * (l1 + l2 * c2)], [-s, c, mu1 * (l1 * c2 + l2)]]
        b = [mu2 * (l1 - l2 * c2), mu1 * (l2 - l1 * c2)]
        g00 = sum(v * v for v in a[0]); g11 = sum(v * v for v in a[1]); g01 = sum(u * v for u, v in zip(*a))
        det = g00 * g11 - g01 * g01
        r0, r1 = -b[0] * phd, -b[1] * phd
        y0, y1 = (g11 * r0 - g01 * r1) / det, (g00 * r1 - g01 * r0) / det
        xi0 = [a[0][i] * y0 + a[1][i] * y1 for i in range(3)]
        aa, bb = a[0][2], a[1][2]
        n = [c * (bb - aa), -s * (aa + bb), 2 * s * c]
        k11 = ia + ib + 2 * ic * c2
        imat = [m, m, k11]
        mu0 = [m * xi0[0], m * xi0[1], k11 * xi0[2] + (ib - ia) * phd]
        e = sum(imat[i] * n[i] * n[i] for i in range(3))
        eta = -sum(n[i] * mu0[i] for i in range(3)) / e
        xi = [xi0[i] + eta * n[i] for i in range(3)]
        return [0.0, 0.0, 0.0, xi[0], xi[1], xi[2]]

    length, rate = l1 + l2, abs(amp * omega)
    atol = [rtol * length] * 2 + [rtol] + [rtol * length * rate] * 2 + [rtol * rate]
    return {"scalar": accel, "plain": accel_plain}, initial(), atol


def run(mu, ell, variant):
    fs, y0, atol = model(mu, ell)
    f = fs[variant]
    t0 = time.perf_counter()
    sol = solve_ivp(f, (0.0, T_END), y0, method="DOP853", rtol=RTOL, atol=atol)
    return time.perf_counter() - t0, sol


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out = {"robots": ROBOTS}
    for variant in ("plain", "scalar"):
        times, finals, nfev = [], [], []
        for mu, ell in ROBOTS:
            best = None
            for _ in range(args.repeat):
                dt, sol = run(mu, ell, variant)
                best = dt if best is None else min(best, dt)
            times.append(best)
            finals.append([float(v) for v in sol.y[:, -1]])
            nfev.append(int(sol.nfev))
        out[variant] = {
            "mean_seconds_per_trajectory": sum(times) / len(times),
            "seconds": times,
            "nfev": nfev,
            "final_states": finals,
        }
    if args.json:
        print(json.dumps(out))
        return
    for variant in ("plain", "scalar"):
        v = out[variant]
        print(f"scipy solve_ivp DOP853 ({variant} right-hand side), rtol {RTOL}: "
              f"{v['mean_seconds_per_trajectory'] * 1e3:.2f} ms per 2-cycle trajectory (best of {args.repeat})")
        for (mu, ell), t, y, n in zip(ROBOTS, v["seconds"], v["final_states"], v["nfev"]):
            print(f"  M2/M1 {mu:5}  L2/L1 {ell:4}: {t * 1e3:8.2f} ms, {n} evaluations, "
                  f"x = {y[0]:.9f}, y = {y[1]:.9f}, theta = {y[2]:.9f}")


if __name__ == "__main__":
    main()
