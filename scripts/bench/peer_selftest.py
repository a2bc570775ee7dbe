#!/usr/bin/env python3
"""Cross-checks of the peers' right-hand sides, before any timing:

    python scripts/bench/peer_selftest.py

At random robots (M2/M1, L2/L1 in [0.2, 5]), gaits, times and states on the
constraints (rho random):

1. numba's and JAX's straight-line Schur-complement right-hand sides agree
   with the textbook one of scipy_full_model.py ("plain": the 5x5
   saddle-point system of eq. 13 assembled and solved with
   numpy.linalg.solve) to 1e-12 of the acceleration scale.
2. The accelerations keep the state on the constraints, checked without
   any of the formulas above: the constraint residual omega(q) q_dot of
   eq. 12 (peer_workload.constraint_residual, a direct transcription of the
   two rows) has zero time derivative along the flow, by a central
   difference of the residual at y +- h f(y). With 1 this checks the
   shared Schur-complement form and the textbook system alike.
3. The accelerations are those of the Euler-Lagrange equations derived
   here from scratch by automatic differentiation (JAX) of the link-by-link
   kinetic energy (link 1's wheel pair at p1, the joint at p1 + L1 e(alpha),
   link 2's wheel pair at the joint + L2 e(beta), the centre of mass at the
   origin of (x, y); T = sum M_i |p_i_dot|^2 / 2 + J_i (link rate)^2 / 2)
   and of the two wheel constraints e_perp(alpha_i) . p_i_dot = 0: the
   6x6 system for (x_ddot, y_ddot, theta_ddot, multipliers, joint torque)
   at the prescribed phi_ddot, solved with numpy. Nothing of eqs. 12-13's
   closed forms enters.

Exit status 1 with the worst case if any check fails.
"""

import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peer_workload as wl  # noqa: E402
import scipy_full_model  # noqa: E402


def random_state(rng, p, t, rho):
    """A state on the constraints with scaled momentum rho: the rest state
    plus rho times the unit-rho null velocity, found numerically as the
    null direction of the two reduced constraint rows."""
    m, mu1, mu2, l1, l2, ia, ib, ic, amp, omega = p
    ph, phd = amp * math.sin(omega * t), amp * omega * math.cos(omega * t)
    th = rng.uniform(-3, 3)
    s, c, c2 = math.sin(ph), math.cos(ph), math.cos(2 * ph)
    a = np.array([[s, c, -mu2 * (l1 + l2 * c2)], [-s, c, mu1 * (l1 * c2 + l2)]])
    b = np.array([mu2 * (l1 - l2 * c2), mu1 * (l2 - l1 * c2)])
    xi_p = np.linalg.lstsq(a, -b * phd, rcond=None)[0]
    n = np.cross(a[0], a[1])
    xi = xi_p + rho * n
    ct, st = math.cos(th), math.sin(th)
    return np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), th, ct * xi[0] - st * xi[1], st * xi[0] + ct * xi[1],
                     xi[2]])


def lagrange_terms(jax, jnp):
    """A jitted (p, t, y) -> (mass matrix, bias, constraint rows, their
    time derivative times q_dot, phi_ddot) of the link-by-link Lagrangian,
    by automatic differentiation (check 3)."""

    def terms(p, t, y):
        m, mu1, mu2, l1, l2, ia, ib, ic, amp, omega = (p[i] for i in range(10))
        m1, m2 = mu1 * m, mu2 * m
        j1, j2 = m1 * l1 * l1, m2 * l2 * l2
        ph, phd = amp * jnp.sin(omega * t), amp * omega * jnp.cos(omega * t)

        def e(a):
            return jnp.stack([jnp.cos(a), jnp.sin(a)])

        def wheels(q):
            x, yy, th, f = q[0], q[1], q[2], q[3]
            al, be = th - f, th + f
            d = l1 * e(al) + l2 * e(be)
            centre = jnp.stack([x, yy])
            return centre - mu2 * d, centre + mu1 * d, al, be

        def kinetic(q, qd):
            _, (v1, v2, ald, bed) = jax.jvp(wheels, (q,), (qd,))
            return 0.5 * (m1 * v1 @ v1 + m2 * v2 @ v2 + j1 * ald ** 2 + j2 * bed ** 2)

        def lateral(q, qd):
            (_, _, al, be), (v1, v2, _, _) = jax.jvp(wheels, (q,), (qd,))
            return jnp.stack([-jnp.sin(al) * v1[0] + jnp.cos(al) * v1[1], -jnp.sin(be) * v2[0] + jnp.cos(be) * v2[1]])

        q = jnp.stack([y[0], y[1], y[2], ph])
        qd = jnp.stack([y[3], y[4], y[5], phd])
        mass = jax.hessian(kinetic, argnums=1)(q, qd)
        # d/dt dT/dqd = mass qdd + (d/dq dT/dqd) qd; bias = that second term - dT/dq.
        bias = (jax.jvp(lambda qq: jax.grad(kinetic, argnums=1)(qq, qd), (q,), (qd,))[1]
                - jax.grad(kinetic, argnums=0)(q, qd))
        w = jax.jacfwd(lateral, argnums=1)(q, qd)
        wdot_qd = jax.jvp(lambda qq: lateral(qq, qd), (q,), (qd,))[1]
        return mass, bias, w, wdot_qd, -omega * omega * ph

    return jax.jit(terms)


def lagrange_accelerations(terms, p, t, y):
    """(x_ddot, y_ddot, theta_ddot) of mass qdd + bias + w^T lam = tau e_phi,
    w qdd + wdot_qd = 0 at the prescribed phi_ddot."""
    mass, bias, w, wdot_qd, phdd = (np.asarray(v) for v in terms(p, t, y))
    k = np.zeros((6, 6))
    rhs = np.zeros(6)
    k[:4, :3] = mass[:, :3]
    k[:4, 3:5] = w.T
    k[3, 5] = -1.0
    rhs[:4] = -mass[:, 3] * phdd - bias
    k[4:, :3] = w[:, :3]
    rhs[4:] = -w[:, 3] * phdd - wdot_qd
    return np.linalg.solve(k, rhs)[:3]


def main():
    import jax

    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_platforms", "cpu")
    import peer_jax
    import peer_numba

    import jax.numpy as jnp

    vf = jax.jit(peer_jax.vector_field)
    terms = lagrange_terms(jax, jnp)
    rng = np.random.default_rng(9)
    worst = {"numba vs textbook": 0.0, "jax vs textbook": 0.0, "scalar vs textbook": 0.0,
             "d/dt residual": 0.0, "Lagrangian by autodiff": 0.0}
    for _ in range(300):
        mu, ell = math.exp(rng.uniform(math.log(0.2), math.log(5))), math.exp(rng.uniform(math.log(0.2), math.log(5)))
        amp, omega = rng.uniform(0.1, 1.4), rng.uniform(0.5, 4)
        p = np.array(wl.robot_params(mu, ell, amp, omega))
        t = rng.uniform(0, 10)
        y = random_state(rng, p, t, rng.uniform(-2, 2))
        fs, _, _ = scipy_full_model.model(mu, ell, amp, omega)
        ref = np.array(fs["plain"](t, y))
        scale = (1 + ell) * (amp * omega) ** 2 + np.abs(ref[3:]).max()
        out = np.empty(6)
        peer_numba.rhs(t, y, p, out)
        worst["numba vs textbook"] = max(worst["numba vs textbook"], np.abs(out - ref).max() / scale)
        worst["jax vs textbook"] = max(worst["jax vs textbook"], float(np.abs(np.asarray(vf(t, y, p)) - ref).max()) / scale)
        worst["scalar vs textbook"] = max(worst["scalar vs textbook"],
                                          np.abs(np.array(fs["scalar"](t, y)) - ref).max() / scale)
        h = 1e-5
        rp = np.array(wl.constraint_residual(p, t + h, y + h * ref))
        rm = np.array(wl.constraint_residual(p, t - h, y - h * ref))
        worst["d/dt residual"] = max(worst["d/dt residual"], np.abs(rp - rm).max() / (2 * h) / scale)
        acc = lagrange_accelerations(terms, p, t, y)
        worst["Lagrangian by autodiff"] = max(worst["Lagrangian by autodiff"], np.abs(acc - out[3:]).max() / scale)
    limits = {"numba vs textbook": 1e-12, "jax vs textbook": 1e-12, "scalar vs textbook": 1e-12,
              "d/dt residual": 1e-8, "Lagrangian by autodiff": 1e-11}
    ok = True
    for k, v in worst.items():
        status = "ok" if v <= limits[k] else "FAIL"
        ok &= status == "ok"
        print(f"{status:4} {k:20} {v:.1e} (limit {limits[k]:.0e}, relative to the acceleration scale)")
    if not ok:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
