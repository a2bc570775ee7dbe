"""The workload every peer of issue 9 integrates, read from a landshark sweep,
and the check of a peer's final states against that sweep's cells.

A peer gets the directory of a finished `landshark sweep` of a full-model
spec with one sinusoidal gait (sweeps/bench/cell-64.toml): its sweep.toml
gives rtol, its cells.parquet every cell's robot, gait and t_end, and the
final state landshark reached (net_dx, net_dy, net_dtheta, final_speed,
delta_rho; docs/SCHEMA.md). So the peers integrate exactly the cells
landshark did, and are judged against them.

The model is the full Euler-Lagrange model with the two no-sideslip
constraints (docs/derivation.md, eqs. 12-13), for the robot of a grid point
(M1 = L1 = 1, M2 = mass_ratio, L2 = length_ratio, J_i = M_i L_i^2), driven by
phi = a sin(omega t) from rest (rho = 0) at the origin, with landshark's
absolute tolerances: rtol times the length L1 + L2, 1 rad, the velocity
(L1 + L2) a omega and the rate a omega.

Each peer script is importable and runnable; it prints one JSON object
(`peer_result`) that compare_peers.py checks and tabulates.
"""

import json
import math
import os
import sys
import time
import tomllib

import numpy as np

# Parameters of one cell, in this order, as a row of a float64 array (what
# the compiled peers take): total mass, mu1 = M1/m0, mu2 = M2/m0, L1, L2,
# I_a, I_b, I_c (docs/derivation.md: I_a = mr L1^2 + J1, I_b = mr L2^2 + J2,
# I_c = mr L1 L2), amplitude, omega.
PARAMS = ("m", "mu1", "mu2", "l1", "l2", "ia", "ib", "ic", "amp", "omega")

# The 16 x 16 subset of a 64 x 64 grid that the per-cell-expensive peers
# (JAX + diffrax, scipy) integrate: grid indices round(k 63 / 15), k = 0..15,
# along both axes (corners included: 0, 4, 8, 13, ..., 59, 63).
SUBSET_SIDE = 16


class WorkloadError(Exception):
    """The reference sweep is not a workload the peers can integrate."""


def robot_params(mass_ratio, length_ratio, amp, omega):
    """The PARAMS row of the paper's robot (M1 = L1 = 1, J_i = M_i L_i^2)."""
    m1, l1 = 1.0, 1.0
    m2, l2 = mass_ratio * m1, length_ratio * l1
    j1, j2 = m1 * l1 * l1, m2 * l2 * l2
    m = m1 + m2
    mr = m1 * m2 / m
    return (m, m1 / m, m2 / m, l1, l2, mr * l1 * l1 + j1, mr * l2 * l2 + j2, mr * l1 * l2, amp, omega)


def initial_state(p):
    """Rest (rho = 0) on the constraints at t = 0, x = y = theta = 0: the
    minimum-norm body velocity that satisfies the two reduced constraints
    plus the multiple of their null direction n~ that zeroes n~ . dl/dxi
    (what landshark's `state_on_constraints` does with rho = 0)."""
    m, mu1, mu2, l1, l2, ia, ib, ic, amp, omega = p
    ph, phd = 0.0, amp * omega
    s, c, c2 = math.sin(ph), math.cos(ph), math.cos(2 * ph)
    a = [[s, c, -mu2 * (l1 + l2 * c2)], [-s, c, mu1 * (l1 * c2 + l2)]]
    b = [mu2 * (l1 - l2 * c2), mu1 * (l2 - l1 * c2)]
    g00 = sum(v * v for v in a[0])
    g11 = sum(v * v for v in a[1])
    g01 = sum(u * v for u, v in zip(*a))
    det = g00 * g11 - g01 * g01
    r0, r1 = -b[0] * phd, -b[1] * phd
    y0, y1 = (g11 * r0 - g01 * r1) / det, (g00 * r1 - g01 * r0) / det
    xi0 = [a[0][i] * y0 + a[1][i] * y1 for i in range(3)]
    aa, bb = a[0][2], a[1][2]
    n = [c * (bb - aa), -s * (aa + bb), 2 * s * c]
    k11 = ia + ib + 2 * ic * c2
    inertia = [m, m, k11]
    mu0 = [m * xi0[0], m * xi0[1], k11 * xi0[2] + (ib - ia) * phd]
    e = sum(inertia[i] * n[i] * n[i] for i in range(3))
    eta = -sum(n[i] * mu0[i] for i in range(3)) / e
    xi = [xi0[i] + eta * n[i] for i in range(3)]
    # theta = 0: the spatial velocity is the body velocity.
    return [0.0, 0.0, 0.0, xi[0], xi[1], xi[2]]


def atol(p, rtol):
    """landshark's absolute tolerances (FullModel::absolute_tolerance)."""
    _, _, _, l1, l2, _, _, _, amp, omega = p
    length, rate = l1 + l2, abs(amp * omega)
    return [rtol * length] * 2 + [rtol] + [rtol * length * rate] * 2 + [rtol * rate]


def rho(p, t, y):
    """The scaled momentum of a full state (landshark's Momentum::rho):
    sqrt(m0) n~ . dl/dxi / (2 sqrt(n~^T I n~))."""
    m, mu1, mu2, l1, l2, ia, ib, ic, amp, omega = p
    ph, phd = amp * math.sin(omega * t), amp * omega * math.cos(omega * t)
    th, xd, yd, thd = y[2], y[3], y[4], y[5]
    s, c = math.sin(ph), math.cos(ph)
    s2, c2 = math.sin(2 * ph), math.cos(2 * ph)
    a = -mu2 * (l1 + l2 * c2)
    b = mu1 * (l1 * c2 + l2)
    n = (c * (b - a), -s * (a + b), s2)
    xi = (math.cos(th) * xd + math.sin(th) * yd, -math.sin(th) * xd + math.cos(th) * yd, thd)
    k11 = ia + ib + 2 * ic * c2
    mu = (m * xi[0], m * xi[1], k11 * xi[2] + (ib - ia) * phd)
    e = m * (n[0] ** 2 + n[1] ** 2) + k11 * n[2] ** 2
    return math.sqrt(m) * (n[0] * mu[0] + n[1] * mu[1] + n[2] * mu[2]) / (2 * math.sqrt(e))


def constraint_residual(p, t, y):
    """omega(q) q_dot of eq. 12 (both rows), to check a final state lies on
    the constraints to the integration tolerance."""
    m, mu1, mu2, l1, l2, ia, ib, ic, amp, omega = p
    ph, phd = amp * math.sin(omega * t), amp * omega * math.cos(omega * t)
    th, xd, yd, thd = y[2], y[3], y[4], y[5]
    c2 = math.cos(2 * ph)
    al, be = th - ph, th + ph
    r1 = -math.sin(al) * xd + math.cos(al) * yd - mu2 * (l1 + l2 * c2) * thd + mu2 * (l1 - l2 * c2) * phd
    r2 = -math.sin(be) * xd + math.cos(be) * yd + mu1 * (l1 * c2 + l2) * thd + mu1 * (l2 - l1 * c2) * phd
    return r1, r2


# What is compared, and the natural scale of each quantity for a cell (the
# scales landshark's absolute tolerances use; rho: total mass times length
# times rate).
QUANTITIES = ("net_dx", "net_dy", "net_dtheta", "final_speed", "delta_rho")


def natural_scales(p):
    m, _, _, l1, l2, _, _, _, amp, omega = p
    length, rate = l1 + l2, abs(amp * omega)
    return {"net_dx": length, "net_dy": length, "net_dtheta": 1.0,
            "final_speed": length * rate, "delta_rho": m * length * rate}


def final_quantities(p, t_end, y):
    """The reference's columns from a peer's final state."""
    return {"net_dx": y[0], "net_dy": y[1], "net_dtheta": y[2],
            "final_speed": math.hypot(y[3], y[4]), "delta_rho": rho(p, t_end, y)}


class Workload:
    """The cells of a landshark sweep directory, in cell order."""

    def __init__(self, directory):
        import pyarrow.parquet as pq

        spec_path = os.path.join(directory, "sweep.toml")
        cells_path = os.path.join(directory, "cells.parquet")
        for path in (spec_path, cells_path):
            if not os.path.isfile(path):
                raise WorkloadError(f"{path} is missing: run `landshark sweep SPEC --out {directory}` first")
        with open(spec_path, "rb") as f:
            spec = tomllib.load(f)
        if spec.get("model", "reduced") != "full":
            raise WorkloadError(f"{spec_path}: model is {spec.get('model')!r}; the peers integrate the full model only")
        if "slip" in spec:
            raise WorkloadError(f"{spec_path}: has [slip]; the peers integrate the ideal constraints only")
        if "rtol" not in spec:
            raise WorkloadError(f"{spec_path}: no rtol; state it in the spec (e.g. rtol = 1e-8)")
        self.rtol = float(spec["rtol"])
        self.name = spec.get("name", "?")
        cols = ["cell", "mass_ratio", "length_ratio", "amplitude", "omega", "phase", "offset", "t_end", "status",
                *QUANTITIES]
        table = pq.read_table(cells_path, columns=cols).to_pydict()
        order = sorted(range(len(table["cell"])), key=lambda i: table["cell"][i])
        self.cells = []
        for i in order:
            row = {k: table[k][i] for k in cols}
            if row["status"] != "ok":
                raise WorkloadError(f"{cells_path}: cell {row['cell']} failed ({row['status']}); rerun the sweep")
            if row["phase"] != 0.0 or row["offset"] != 0.0:
                raise WorkloadError(f"{cells_path}: cell {row['cell']} has phase/offset; the peers take a sin(omega t)")
            self.cells.append(row)
        self.mass_ratios = sorted({c["mass_ratio"] for c in self.cells})
        self.length_ratios = sorted({c["length_ratio"] for c in self.cells})

    def params(self, cells):
        """PARAMS rows (n x 10, float64) of the given cell rows."""
        return np.array([robot_params(c["mass_ratio"], c["length_ratio"], c["amplitude"], c["omega"]) for c in cells],
                        dtype=np.float64)

    def subset(self, side=SUBSET_SIDE):
        """The side x side subset: grid indices round(k (n - 1) / (side - 1))
        on both axes, for every gait."""
        def pick(values):
            n = len(values)
            if n <= side:
                return set(values)
            return {values[round(k * (n - 1) / (side - 1))] for k in range(side)}
        mus, ells = pick(self.mass_ratios), pick(self.length_ratios)
        return [c for c in self.cells if c["mass_ratio"] in mus and c["length_ratio"] in ells]

    def describe_subset(self, side=SUBSET_SIDE):
        n = len(self.mass_ratios)
        idx = sorted({round(k * (n - 1) / (side - 1)) for k in range(side)}) if n > side else list(range(n))
        return f"{side}x{side} subset, grid indices {idx} on both axes"


class Best:
    """Best of N wall-clock and CPU times (time.process_time: every thread
    of this process), one `with` block per run. On a shared machine the
    CPU time is the steadier figure: it does not count time the process
    waited for a core."""

    def __init__(self):
        self.wall = self.cpu = math.inf

    def __enter__(self):
        self._wall, self._cpu = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall = min(self.wall, time.perf_counter() - self._wall)
        self.cpu = min(self.cpu, time.process_time() - self._cpu)


def peer_result(name, cells, finals, p, per_trajectory, per_trajectory_cpu, extra):
    """The JSON a peer prints: its per-trajectory time and, per cell, the
    reference's quantities from its final state (and the constraint
    residual there, relative to the cell's velocity scale)."""
    out = []
    for c, y, row in zip(cells, finals, p):
        q = final_quantities(row, c["t_end"], y)
        r = constraint_residual(row, c["t_end"], y)
        scale = natural_scales(row)["final_speed"]
        out.append({"cell": c["cell"], **q, "residual": max(abs(r[0]), abs(r[1])) / scale})
    return {"peer": name, "cells": len(cells), "per_trajectory_seconds": per_trajectory,
            "per_trajectory_cpu_seconds": per_trajectory_cpu, "finals": out, **extra}


def compare(workload, result):
    """Largest difference of a peer's final quantities from landshark's,
    relative to max(|landshark's value|, the cell's natural scale), per
    quantity, and the cell where it is largest."""
    by_cell = {c["cell"]: c for c in workload.cells}
    worst = {q: (0.0, None) for q in QUANTITIES}
    for f in result["finals"]:
        ref = by_cell[f["cell"]]
        scales = natural_scales(robot_params(ref["mass_ratio"], ref["length_ratio"], ref["amplitude"], ref["omega"]))
        for q in QUANTITIES:
            d = abs(f[q] - ref[q]) / max(abs(ref[q]), scales[q])
            if math.isnan(d):
                d = math.inf  # a NaN final state is the worst disagreement
            if d > worst[q][0] or worst[q][1] is None:
                worst[q] = (d, f["cell"])
    return worst


def emit(result):
    json.dump(result, sys.stdout)
    sys.stdout.write("\n")
