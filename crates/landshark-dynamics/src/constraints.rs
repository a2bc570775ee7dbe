//! The two no-sideslip wheel constraints (eqs. 9-12) and their reduced form
//! (eq. 18).
//!
//! Wheel pair `i` may not move along its axle: with `e_perp(a) = (-sin a,
//! cos a)`, `C1: e_perp(alpha) . v1 = 0`, `C2: e_perp(beta) . v2 = 0`. Written
//! in `q = (x, y, theta, phi)` these are the rows of `omega(q)` printed in
//! eq. 12 (checked in the tests below against the wheel velocities).

use crate::angles::PhiTrig;
use crate::params::Robot;

/// Configuration-independent constants of the constraints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constraints {
    /// Half-length of link 1, `L1` (m).
    pub l1: f64,
    /// Half-length of link 2, `L2` (m).
    pub l2: f64,
    /// Mass fraction `M1 / (M1 + M2)`.
    pub mu1: f64,
    /// Mass fraction `M2 / (M1 + M2)`.
    pub mu2: f64,
}

/// The constraint matrix `omega(q)` (2x4) and the velocity-dependent part of
/// the constraint acceleration `omega_dot(q, q_dot) q_dot`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstraintRows {
    /// The rows of `omega(q)`, one per wheel pair, on `(x_dot, y_dot, theta_dot, phi_dot)`.
    pub rows: [[f64; 4]; 2],
    /// `omega_dot(q, q_dot) q_dot`, one entry per row.
    pub rows_dot_qdot: [f64; 2],
}

/// The reduced constraint `omega~(phi)` (eq. 18), split into its action on
/// the body velocity (`a`, 2x3) and on `phi_dot` (`b`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedConstraint {
    /// Action on the body velocity `xi` (2x3).
    pub a: [[f64; 3]; 2],
    /// Action on `phi_dot`.
    pub b: [f64; 2],
}

impl Constraints {
    /// The constants of `robot`'s constraints.
    pub fn new(robot: &Robot) -> Self {
        Self {
            l1: robot.l1,
            l2: robot.l2,
            mu1: robot.mu1(),
            mu2: robot.mu2(),
        }
    }

    /// The `theta` and `phi` columns, which depend on `phi` only.
    #[inline]
    fn shape_columns(&self, c2: f64) -> [[f64; 2]; 2] {
        [
            [
                -self.mu2 * (self.l1 + self.l2 * c2),
                self.mu2 * (self.l1 - self.l2 * c2),
            ],
            [
                self.mu1 * (self.l1 * c2 + self.l2),
                self.mu1 * (self.l2 - self.l1 * c2),
            ],
        ]
    }

    /// `omega(q)` and `omega_dot q_dot` at heading `theta`, joint `phi`,
    /// group velocity `v = (x_dot, y_dot, theta_dot)` and `phi_dot`.
    #[inline]
    pub fn rows(&self, theta: f64, phi: f64, v: [f64; 3], phi_dot: f64) -> ConstraintRows {
        self.rows_at(&PhiTrig::new(phi), theta.sin_cos(), v, phi_dot)
    }

    /// [`Constraints::rows`] from precomputed trigonometry.
    #[inline]
    pub fn rows_at(
        &self,
        a: &PhiTrig,
        theta_sc: (f64, f64),
        v: [f64; 3],
        phi_dot: f64,
    ) -> ConstraintRows {
        let ((sa, ca), (sb, cb)) = a.link_headings(theta_sc);
        let (s2, c2) = (a.s2, a.c2);
        let sc = self.shape_columns(c2);
        let alpha_dot = v[2] - phi_dot;
        let beta_dot = v[2] + phi_dot;
        // d/dt of the shape columns: d(cos 2phi)/dt = -2 sin 2phi phi_dot.
        let k1 = 2.0 * self.mu2 * self.l2 * s2 * phi_dot;
        let k2 = 2.0 * self.mu1 * self.l1 * s2 * phi_dot;
        ConstraintRows {
            rows: [[-sa, ca, sc[0][0], sc[0][1]], [-sb, cb, sc[1][0], sc[1][1]]],
            rows_dot_qdot: [
                -alpha_dot * (ca * v[0] + sa * v[1]) + k1 * (v[2] + phi_dot),
                -beta_dot * (cb * v[0] + sb * v[1]) - k2 * v[2] + k2 * phi_dot,
            ],
        }
    }

    /// The constraint residual `omega(q) q_dot` (zero on the constraint).
    #[inline]
    pub fn residual(&self, theta: f64, phi: f64, v: [f64; 3], phi_dot: f64) -> [f64; 2] {
        let r = self.rows(theta, phi, v, phi_dot).rows;
        let q = [v[0], v[1], v[2], phi_dot];
        [dot4(&r[0], &q), dot4(&r[1], &q)]
    }

    /// The `theta` and `phi` columns of the rolling rows: the speed of
    /// wheel pair `i` along its own heading is `u_i = e(alpha_i) . X_dot +
    /// c_i0 theta_dot + c_i1 phi_dot`. From `v1 = X_dot - mu2 d_dot`, `v2 =
    /// X_dot + mu1 d_dot` and `e(alpha) . e_perp(beta) = -sin 2phi`,
    /// `e(beta) . e_perp(alpha) = sin 2phi`. They depend on `phi` only.
    #[inline]
    pub fn rolling_columns(&self, s2: f64) -> [[f64; 2]; 2] {
        let r1 = self.mu2 * self.l2 * s2;
        let r2 = self.mu1 * self.l1 * s2;
        [[r1, r1], [r2, -r2]]
    }

    /// The rolling speeds `(u1, u2)` of the two wheel pairs along their
    /// headings (the complement of [`Constraints::residual`], which gives
    /// the lateral speeds).
    #[inline]
    pub fn rolling(&self, theta: f64, phi: f64, v: [f64; 3], phi_dot: f64) -> [f64; 2] {
        let trig = PhiTrig::new(phi);
        let ((sa, ca), (sb, cb)) = trig.link_headings(theta.sin_cos());
        let rc = self.rolling_columns(trig.s2);
        [
            ca * v[0] + sa * v[1] + rc[0][0] * v[2] + rc[0][1] * phi_dot,
            cb * v[0] + sb * v[1] + rc[1][0] * v[2] + rc[1][1] * phi_dot,
        ]
    }

    /// The reduced constraint `omega~(phi)`: `a xi + b phi_dot = 0`.
    #[inline]
    pub fn reduced(&self, phi: f64) -> ReducedConstraint {
        self.reduced_at(&PhiTrig::new(phi))
    }

    /// [`Constraints::reduced`] from precomputed trigonometry.
    #[inline]
    pub fn reduced_at(&self, a: &PhiTrig) -> ReducedConstraint {
        let (s, c, c2) = (a.s, a.c, a.c2);
        let sc = self.shape_columns(c2);
        ReducedConstraint {
            a: [[s, c, sc[0][0]], [-s, c, sc[1][0]]],
            b: [sc[0][1], sc[1][1]],
        }
    }
}

#[inline]
fn dot4(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wheel positions straight from eqs. 1-7.
    fn wheels(r: &Robot, q: [f64; 4]) -> ([f64; 2], [f64; 2]) {
        let (al, be) = (q[2] - q[3], q[2] + q[3]);
        let dx = r.l1 * al.cos() + r.l2 * be.cos();
        let dy = r.l1 * al.sin() + r.l2 * be.sin();
        let (u, v) = (q[0] - r.mu2() * dx, q[1] - r.mu2() * dy);
        ([u, v], [u + dx, v + dy])
    }

    #[test]
    fn rows_are_the_lateral_wheel_velocities() {
        let r = Robot::new(1.4, 0.6, 1.1, 0.8, None, None).unwrap();
        let c = Constraints::new(&r);
        let q = [0.3, -0.2, 0.7, -0.45];
        let qd = [0.4, 0.9, -0.6, 1.3];
        let h = 1e-6;
        let at = |s: f64| std::array::from_fn::<f64, 4, _>(|i| q[i] + s * qd[i]);
        let (a1, a2) = wheels(&r, at(-h));
        let (b1, b2) = wheels(&r, at(h));
        let v1 = [(b1[0] - a1[0]) / (2.0 * h), (b1[1] - a1[1]) / (2.0 * h)];
        let v2 = [(b2[0] - a2[0]) / (2.0 * h), (b2[1] - a2[1]) / (2.0 * h)];
        let (al, be) = (q[2] - q[3], q[2] + q[3]);
        let lat1 = -al.sin() * v1[0] + al.cos() * v1[1];
        let lat2 = -be.sin() * v2[0] + be.cos() * v2[1];
        let res = c.residual(q[2], q[3], [qd[0], qd[1], qd[2]], qd[3]);
        assert!((res[0] - lat1).abs() < 1e-8, "{} vs {lat1}", res[0]);
        assert!((res[1] - lat2).abs() < 1e-8, "{} vs {lat2}", res[1]);
    }

    #[test]
    fn rolling_speeds_are_the_wheel_velocities_along_the_headings() {
        let r = Robot::new(1.4, 0.6, 1.1, 0.8, None, None).unwrap();
        let c = Constraints::new(&r);
        let q = [0.3, -0.2, 0.7, -0.45];
        let qd = [0.4, 0.9, -0.6, 1.3];
        let h = 1e-6;
        let at = |s: f64| std::array::from_fn::<f64, 4, _>(|i| q[i] + s * qd[i]);
        let (a1, a2) = wheels(&r, at(-h));
        let (b1, b2) = wheels(&r, at(h));
        let v1 = [(b1[0] - a1[0]) / (2.0 * h), (b1[1] - a1[1]) / (2.0 * h)];
        let v2 = [(b2[0] - a2[0]) / (2.0 * h), (b2[1] - a2[1]) / (2.0 * h)];
        let (al, be) = (q[2] - q[3], q[2] + q[3]);
        let u1 = al.cos() * v1[0] + al.sin() * v1[1];
        let u2 = be.cos() * v2[0] + be.sin() * v2[1];
        let got = c.rolling(q[2], q[3], [qd[0], qd[1], qd[2]], qd[3]);
        assert!((got[0] - u1).abs() < 1e-8, "{} vs {u1}", got[0]);
        assert!((got[1] - u2).abs() < 1e-8, "{} vs {u2}", got[1]);
    }

    #[test]
    fn rows_dot_matches_finite_difference() {
        let r = Robot::new(0.8, 1.7, 1.0, 1.9, None, None).unwrap();
        let c = Constraints::new(&r);
        let q = [0.0, 0.0, -0.3, 0.6];
        let qd = [0.7, -0.2, 0.5, -0.8];
        let h = 1e-6;
        let v = [qd[0], qd[1], qd[2]];
        let rows_at = |s: f64| c.rows(q[2] + s * qd[2], q[3] + s * qd[3], v, qd[3]).rows;
        let (ra, rb) = (rows_at(-h), rows_at(h));
        let got = c.rows(q[2], q[3], v, qd[3]).rows_dot_qdot;
        for j in 0..2 {
            let fd: f64 = (0..4)
                .map(|i| (rb[j][i] - ra[j][i]) / (2.0 * h) * qd[i])
                .sum();
            assert!((fd - got[j]).abs() < 1e-8, "row {j}: {fd} vs {}", got[j]);
        }
    }

    #[test]
    fn reduced_is_the_body_frame_of_the_full() {
        let r = Robot::paper(0.48, 2.0).unwrap();
        let c = Constraints::new(&r);
        let (theta, phi) = (1.1, 0.3);
        let xi = [0.4, -0.7, 0.2];
        let v = crate::se2::spatial_from_body(theta, xi);
        let full = c.residual(theta, phi, v, 0.9);
        let red = c.reduced(phi);
        for j in 0..2 {
            let rj =
                red.a[j][0] * xi[0] + red.a[j][1] * xi[1] + red.a[j][2] * xi[2] + red.b[j] * 0.9;
            assert!((rj - full[j]).abs() < 1e-14);
        }
    }
}
