#!/usr/bin/env python3
"""Symbolic derivation of the Land-shark's reduced equations (sympy).

    python scripts/derive/derive_reduced.py

Builds the reduced Lagrangian and the reduced constraints from scratch, finds
the null direction, the nonholonomic momentum p (eq. 20), solves the
reconstruction (eq. 23), derives the momentum equation from Euler-Poincare,
and checks at random parameter points:

* p equals eq. 20 as printed;
* p_dot has no p^2 term;
* f = sqrt(m0 / I_n) / 2 is an integrating factor for any inertias, and for
  J_i = M_i L_i^2 it is eq. 22 (sin phi cos phi / sqrt D);
* rho_dot = K(phi) phi_dot^2 with K = eq. 24 as printed (J_i = M_i L_i^2);
* the rho column of eq. 23 needs m0^2 sqrt(D) (translational) and
  m0 sqrt(D) (rotational) denominators.

Needs sympy (pip install sympy). Not part of CI: the same facts are tested
numerically by `cargo test` (crates/landshark-dynamics/src/momentum.rs).
"""

import random

import sympy as sp

ph, phd, p, rho = sp.symbols("phi phidot p rho", real=True)
xx, xy, xt = sp.symbols("xi_x xi_y xi_theta", real=True)


def derive(M1, M2, L1, L2, J1, J2):
    """The reduced equations for numeric parameters, symbolic in phi."""
    m0 = M1 + M2
    mr, mu1, mu2 = M1 * M2 / m0, M1 / m0, M2 / m0
    c2 = sp.cos(2 * ph)
    ad, bd = xt - phd, xt + phd
    # Reduced Lagrangian (eq. 8 in the body frame) and constraints (eq. 18).
    l = m0 / 2 * (xx**2 + xy**2) + mr / 2 * (L1**2 * ad**2 + L2**2 * bd**2 + 2 * L1 * L2 * c2 * ad * bd) \
        + J1 / 2 * ad**2 + J2 / 2 * bd**2
    A = sp.Matrix([[sp.sin(ph), sp.cos(ph), -mu2 * (L1 + L2 * c2)],
                   [-sp.sin(ph), sp.cos(ph), mu1 * (L1 * c2 + L2)]])
    B = sp.Matrix([mu2 * (L1 - L2 * c2), mu1 * (L2 - L1 * c2)])
    n = A[0, :].cross(A[1, :]).T / (2 * sp.sin(ph) * sp.cos(ph))  # n_theta = 1
    xi = sp.Matrix([xx, xy, xt])
    mu = sp.Matrix([sp.diff(l, v) for v in (xx, xy, xt)])
    P = (n.T * mu)[0]
    # Reconstruction: the constraints and the momentum definition (linear in xi).
    sol = sp.solve(list(A * xi + B * phd) + [P - p], [xx, xy, xt], dict=True)[0]
    # Euler-Poincare: mu_dot = ad*_xi mu - a^T multipliers; n annihilates a^T multipliers.
    adstar = sp.Matrix([xt * mu[1], -xt * mu[0], xy * mu[0] - xx * mu[1]])
    pdot = sp.expand(((sp.diff(n, ph) * phd).T * mu + n.T * adstar)[0].subs(sol))
    s2 = sp.sin(2 * ph)
    E = (J1 + J2) * s2**2 + L1**2 * M1 * c2**2 + L1**2 * M2 + 2 * L1 * L2 * m0 * c2 + L2**2 * M1 + L2**2 * M2 * c2**2
    return dict(P=P, sol=sol, pdot=pdot, f=s2 / (2 * sp.sqrt(E / m0)), m0=m0, c2=c2)


def check(M1, M2, L1, L2, J1, J2, at, paper):
    d = derive(M1, M2, L1, L2, J1, J2)
    m0, c2 = d["m0"], d["c2"]
    D = L1**2 + L2**2 + 2 * L1 * L2 * c2
    out = {}
    ev = lambda e: float(e.subs(at))
    a_coef = d["pdot"].coeff(phd, 2).subs(p, 0)
    b_coef = d["pdot"].coeff(p, 1).coeff(phd, 1)
    out["no p^2 term in p_dot"] = ev(d["pdot"].coeff(p, 2))
    out["f = sqrt(m0/I_n)/2 is an integrating factor"] = ev(sp.diff(d["f"], ph) / d["f"] + b_coef)
    if paper:
        eq20 = (M1 * M2 / 2) / sp.sin(ph) * ((L2 / M1 + L1 / M2) * c2 + L1 / M1 + L2 / M2) * xx \
            + (M1 * M2 / 2) / sp.cos(ph) * ((L2 / M1 - L1 / M2) * c2 + L1 / M1 - L2 / M2) * xy \
            + (L1**2 * M1 * (M1 + 2 * M2) + L2**2 * M2 * (2 * M1 + M2) + 2 * L1 * L2 * M1 * M2 * c2) / m0 * xt \
            + (L2**2 * M2 * (2 * M1 + M2) - L1**2 * M1 * (M1 + 2 * M2)) / m0 * phd
        eq22 = sp.sin(ph) * sp.cos(ph) / sp.sqrt(D)
        eq24 = -2 * L1 * L2 * (L2 * L1 * (M1 - M2) * c2 + L1**2 * M1 - L2**2 * M2) / D**sp.Rational(3, 2)
        b23 = [2 * sp.cos(ph) * (L1 * (c2 * M1 + M2) + L2 * (M1 + c2 * M2)) / (m0**2 * sp.sqrt(D)),
               -2 * sp.sin(ph) * (L1 * (c2 * M1 - M2) + L2 * (M1 - c2 * M2)) / (m0**2 * sp.sqrt(D)),
               2 * sp.sin(2 * ph) / (m0 * sp.sqrt(D))]
        out["p == eq. 20"] = ev(d["P"] - eq20)
        out["f == eq. 22"] = ev(d["f"] - eq22)
        out["K == eq. 24"] = ev(d["f"] * a_coef - eq24)
        for i, comp in enumerate((xx, xy, xt)):
            per_rho = sp.diff(d["sol"][comp].subs(p, rho / eq22), rho)
            out[f"eq. 23 rho column, {comp}, corrected"] = ev(per_rho - b23[i])
    return out


random.seed(1)
worst = {}
for trial in range(6):
    r = lambda a, b: sp.Rational(round(random.uniform(a, b), 3))
    M1, M2, L1, L2 = r(.2, 3), r(.2, 3), r(.2, 3), r(.2, 3)
    at = {ph: random.uniform(-1.4, 1.4), phd: random.uniform(-2, 2), xx: random.uniform(-1, 1),
          xy: random.uniform(-1, 1), xt: random.uniform(-1, 1)}
    paper = trial % 2 == 0
    J1, J2 = (M1 * L1**2, M2 * L2**2) if paper else (r(.1, 3), r(.1, 3))
    for k, v in check(M1, M2, L1, L2, J1, J2, at, paper).items():
        worst[k] = max(worst.get(k, 0.0), abs(v))
for k, w in worst.items():
    print(f"{'ok  ' if w < 1e-9 else 'FAIL'} {k}: worst residual {w:.1e}")
