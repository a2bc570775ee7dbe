//! The Lagrangian (eq. 8) in the coordinates `q = (x, y, theta, phi)`.
//!
//! Because `(x, y)` is the centre of mass, the kinetic energy splits into the
//! translation of the total mass and the motion of the wheel-to-wheel vector
//! `d = L1 e(alpha) + L2 e(beta)` with the two-body reduced mass
//! `mr = M1 M2 / (M1 + M2)`:
//!
//! `T = m0/2 |v|^2 + mr/2 |d_dot|^2 + J1/2 alpha_dot^2 + J2/2 beta_dot^2`.
//!
//! With `alpha = theta - phi`, `beta = theta + phi` the shape part is a 2x2
//! inertia `S(phi)` acting on `(theta_dot, phi_dot)`; the mass matrix of the
//! full model is `diag(m0, m0, S(phi))`.

use crate::angles::PhiTrig;
use crate::params::Robot;

/// Constants of the Lagrangian that do not depend on the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// Total mass `m0`.
    pub m: f64,
    /// `mr L1^2 + J1`: inertia of the `alpha` motion.
    pub i_alpha: f64,
    /// `mr L2^2 + J2`: inertia of the `beta` motion.
    pub i_beta: f64,
    /// `mr L1 L2`: coupling, multiplied by `cos 2phi`.
    pub i_cross: f64,
}

/// The shape inertia `S(phi)` on `(theta_dot, phi_dot)` and its derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeInertia {
    /// `S11`: on `theta_dot^2`.
    pub s11: f64,
    /// `S12`: the `theta_dot phi_dot` coupling.
    pub s12: f64,
    /// `S22`: on `phi_dot^2`.
    pub s22: f64,
    /// `d s11 / d phi` (`d s12 / d phi` is zero).
    pub ds11: f64,
    /// `d s22 / d phi`.
    pub ds22: f64,
}

impl Inertia {
    /// The constants of `robot`'s Lagrangian.
    pub fn new(robot: &Robot) -> Self {
        let mr = robot.reduced_mass();
        Self {
            m: robot.total_mass(),
            i_alpha: mr * robot.l1 * robot.l1 + robot.j1,
            i_beta: mr * robot.l2 * robot.l2 + robot.j2,
            i_cross: mr * robot.l1 * robot.l2,
        }
    }

    /// `S(phi)`. `alpha_dot = theta_dot - phi_dot`, `beta_dot = theta_dot +
    /// phi_dot` turn the `(alpha, beta)` inertia
    /// `[[i_alpha, i_cross c], [i_cross c, i_beta]]` into this.
    #[inline]
    pub fn shape(&self, phi: f64) -> ShapeInertia {
        self.shape_at(&PhiTrig::new(phi))
    }

    /// `S(phi)` from precomputed trigonometry.
    #[inline]
    pub fn shape_at(&self, a: &PhiTrig) -> ShapeInertia {
        let (s2, c2) = (a.s2, a.c2);
        let cross = self.i_cross * c2;
        let dcross = -2.0 * self.i_cross * s2;
        ShapeInertia {
            s11: self.i_alpha + self.i_beta + 2.0 * cross,
            s12: self.i_beta - self.i_alpha,
            s22: self.i_alpha + self.i_beta - 2.0 * cross,
            ds11: 2.0 * dcross,
            ds22: -2.0 * dcross,
        }
    }

    /// Kinetic energy of the state `(x_dot, y_dot, theta_dot)` with joint
    /// rate `phi_dot` at angle `phi`.
    #[inline]
    pub fn kinetic_energy(&self, phi: f64, v: [f64; 3], phi_dot: f64) -> f64 {
        let k = self.shape(phi);
        0.5 * self.m * (v[0] * v[0] + v[1] * v[1])
            + 0.5 * (k.s11 * v[2] * v[2] + 2.0 * k.s12 * v[2] * phi_dot + k.s22 * phi_dot * phi_dot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Kinetic energy summed link by link, straight from eq. 8 with the wheel
    /// positions of eqs. 1-7: an independent check of the closed form.
    fn kinetic_energy_from_links(r: &Robot, q: [f64; 4], qd: [f64; 4]) -> f64 {
        let (x, y, th, ph) = (q[0], q[1], q[2], q[3]);
        let pos = |q: [f64; 4]| {
            let (al, be) = (q[2] - q[3], q[2] + q[3]);
            let dx = r.l1 * al.cos() + r.l2 * be.cos();
            let dy = r.l1 * al.sin() + r.l2 * be.sin();
            let mu2 = r.mu2();
            let (u, v) = (q[0] - mu2 * dx, q[1] - mu2 * dy);
            ([u, v], [u + dx, v + dy])
        };
        let h = 1e-6;
        let shift = |s: f64| [x + s * qd[0], y + s * qd[1], th + s * qd[2], ph + s * qd[3]];
        let (p1a, p2a) = pos(shift(-h));
        let (p1b, p2b) = pos(shift(h));
        let v1 = [(p1b[0] - p1a[0]) / (2.0 * h), (p1b[1] - p1a[1]) / (2.0 * h)];
        let v2 = [(p2b[0] - p2a[0]) / (2.0 * h), (p2b[1] - p2a[1]) / (2.0 * h)];
        let (ad, bd) = (qd[2] - qd[3], qd[2] + qd[3]);
        0.5 * r.m1 * (v1[0] * v1[0] + v1[1] * v1[1])
            + 0.5 * r.m2 * (v2[0] * v2[0] + v2[1] * v2[1])
            + 0.5 * r.j1 * ad * ad
            + 0.5 * r.j2 * bd * bd
    }

    #[test]
    fn closed_form_matches_link_sum() {
        let r = Robot::new(1.3, 0.7, 0.9, 1.6, Some(0.4), None).unwrap();
        let inertia = Inertia::new(&r);
        let q = [0.2, -0.4, 0.8, 0.35];
        let qd = [0.5, -0.3, 0.9, -1.1];
        let a = inertia.kinetic_energy(q[3], [qd[0], qd[1], qd[2]], qd[3]);
        let b = kinetic_energy_from_links(&r, q, qd);
        assert!((a - b).abs() < 1e-8 * a.abs(), "{a} vs {b}");
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let r = Robot::paper(2.1, 0.5).unwrap();
        let inertia = Inertia::new(&r);
        let (phi, h) = (0.3, 1e-6);
        let (a, b, k) = (
            inertia.shape(phi - h),
            inertia.shape(phi + h),
            inertia.shape(phi),
        );
        assert!(((b.s11 - a.s11) / (2.0 * h) - k.ds11).abs() < 1e-8);
        assert!(((b.s22 - a.s22) / (2.0 * h) - k.ds22).abs() < 1e-8);
        assert!((b.s12 - a.s12).abs() < 1e-15);
    }
}
