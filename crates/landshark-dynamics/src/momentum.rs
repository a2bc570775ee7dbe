//! The nonholonomic momentum `p` (eqs. 19-20), the scaled momentum `rho`
//! (eqs. 21-22), the reconstruction equation (eq. 23) and the momentum
//! evolution (eq. 24), derived for general inertias.
//!
//! Derivation (full version in `docs/derivation.md`):
//!
//! * The two reduced constraint rows act on the body velocity through
//!   `a(phi)` (2x3); their cross product `n~ = a_1 x a_2 = (cos phi (b - a),
//!   -sin phi (a + b), sin 2phi)` spans the direction along which they do
//!   not act. The paper normalises the null vector to `n_theta = 1`, i.e.
//!   `n = n~ / sin 2phi`; then `p = n . dl/dxi` is exactly eq. 20.
//! * The locked inertia along the null direction is `I_n = E / sin^2 2phi`
//!   with `E = n~^T I n~`. The momentum equation has the form
//!   `p_dot = A(phi) phi_dot^2 + B(phi) p phi_dot` with no `p^2` term, and
//!   `f = sqrt(m0 / I_n) / 2` is an integrating factor (`f'/f = -B`). For
//!   the paper's inertias `J_i = M_i L_i^2`, `E = m0 D` with
//!   `D = L1^2 + L2^2 + 2 L1 L2 cos 2phi`, so `f = sin phi cos phi / sqrt D`:
//!   eq. 22 exactly. Hence `rho = sqrt(m0) p~ / (2 sqrt E)` with
//!   `p~ = n~ . dl/dxi`, which is regular at `phi = 0`.
//! * `rho_dot = K(phi) phi_dot^2`, with `K` computed here from the
//!   Euler-Poincare equations `mu_dot = ad*_xi mu - a^T multipliers` (the
//!   constraint forces drop out against `n~`). For `J_i = M_i L_i^2` it
//!   equals eq. 24 as printed ([`Momentum::paper_rho_dot_coefficient`]).

use crate::angles::PhiTrig;
use crate::constraints::Constraints;
use crate::lagrangian::Inertia;
use crate::params::Robot;

/// Momentum bookkeeping for one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Momentum {
    /// The Lagrangian's constants.
    pub inertia: Inertia,
    /// The constraints' constants.
    pub constraints: Constraints,
    sqrt_m: f64,
    paper: PaperCoefficients,
    /// `J_i = M_i L_i^2`: eq. 24's closed form holds (and is cheaper).
    paper_inertia: bool,
}

/// Constants of the printed closed forms (eqs. 20, 22, 24), valid for
/// `J_i = M_i L_i^2`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PaperCoefficients {
    m1: f64,
    m2: f64,
    l1: f64,
    l2: f64,
}

/// The null vector `n~(phi)` and its `phi`-derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NullDirection {
    /// `n~` on `xi`.
    pub n: [f64; 3],
    /// `d n~ / d phi`.
    pub dn: [f64; 3],
}

impl Momentum {
    /// The momentum bookkeeping of `robot`.
    pub fn new(robot: &Robot) -> Self {
        let inertia = Inertia::new(robot);
        Self {
            inertia,
            constraints: Constraints::new(robot),
            sqrt_m: inertia.m.sqrt(),
            paper_inertia: robot.has_paper_inertia(),
            paper: PaperCoefficients {
                m1: robot.m1,
                m2: robot.m2,
                l1: robot.l1,
                l2: robot.l2,
            },
        }
    }

    /// `n~ = a_1 x a_2` (rows of the reduced constraint) and `d n~ / d phi`.
    #[inline]
    pub fn null_direction(&self, phi: f64) -> NullDirection {
        self.null_direction_at(&PhiTrig::new(phi))
    }

    #[inline]
    fn null_direction_at(&self, t: &PhiTrig) -> NullDirection {
        let c = &self.constraints;
        let (s, co, s2, c2) = (t.s, t.c, t.s2, t.c2);
        let a = -c.mu2 * (c.l1 + c.l2 * c2);
        let b = c.mu1 * (c.l1 * c2 + c.l2);
        let da = 2.0 * c.mu2 * c.l2 * s2;
        let db = -2.0 * c.mu1 * c.l1 * s2;
        NullDirection {
            n: [co * (b - a), -s * (a + b), s2],
            dn: [
                -s * (b - a) + co * (db - da),
                -co * (a + b) - s * (da + db),
                2.0 * c2,
            ],
        }
    }

    /// Locked body momentum `mu = dl/dxi = I(phi) xi + I_phi phi_dot`.
    #[inline]
    pub fn body_momentum(&self, phi: f64, xi: [f64; 3], phi_dot: f64) -> [f64; 3] {
        self.body_momentum_at(&PhiTrig::new(phi), xi, phi_dot)
    }

    #[inline]
    fn body_momentum_at(&self, t: &PhiTrig, xi: [f64; 3], phi_dot: f64) -> [f64; 3] {
        let k = self.inertia.shape_at(t);
        let m = self.inertia.m;
        [m * xi[0], m * xi[1], k.s11 * xi[2] + k.s12 * phi_dot]
    }

    /// `E = n~^T I n~` and `dE/dphi`.
    #[inline]
    fn locked_inertia(&self, t: &PhiTrig, nd: &NullDirection) -> (f64, f64) {
        let k = self.inertia.shape_at(t);
        let m = self.inertia.m;
        let n = nd.n;
        let e = m * (n[0] * n[0] + n[1] * n[1]) + k.s11 * n[2] * n[2];
        let de = 2.0 * (m * (n[0] * nd.dn[0] + n[1] * nd.dn[1]) + k.s11 * n[2] * nd.dn[2])
            + k.ds11 * n[2] * n[2];
        (e, de)
    }

    /// The scaled momentum `rho` of a body velocity (eqs. 19-22).
    #[inline]
    pub fn rho(&self, phi: f64, xi: [f64; 3], phi_dot: f64) -> f64 {
        let t = PhiTrig::new(phi);
        let nd = self.null_direction_at(&t);
        let mu = self.body_momentum_at(&t, xi, phi_dot);
        let (e, _) = self.locked_inertia(&t, &nd);
        self.sqrt_m * dot3(&nd.n, &mu) / (2.0 * e.sqrt())
    }

    /// The nonholonomic momentum `p` normalised as eq. 20 prints it
    /// (`n_theta = 1`). Singular at `phi = 0`, where `rho` is not.
    pub fn p(&self, phi: f64, xi: [f64; 3], phi_dot: f64) -> f64 {
        let nd = self.null_direction(phi);
        dot3(&nd.n, &self.body_momentum(phi, xi, phi_dot)) / (2.0 * phi).sin()
    }

    /// The integrating factor `f(phi)` of eq. 21, `rho = f p`.
    pub fn integrating_factor(&self, phi: f64) -> f64 {
        let t = PhiTrig::new(phi);
        let nd = self.null_direction_at(&t);
        let (e, _) = self.locked_inertia(&t, &nd);
        self.sqrt_m * (2.0 * phi).sin() / (2.0 * e.sqrt())
    }

    /// The reconstruction equation (eq. 23): the body velocity that satisfies
    /// both constraints with joint rate `phi_dot` and scaled momentum `rho`.
    #[inline]
    pub fn reconstruct(&self, phi: f64, phi_dot: f64, rho: f64) -> [f64; 3] {
        self.reconstruct_at(&PhiTrig::new(phi), phi_dot, rho)
    }

    /// [`Momentum::reconstruct`] from precomputed trigonometry.
    #[inline]
    pub fn reconstruct_at(&self, t: &PhiTrig, phi_dot: f64, rho: f64) -> [f64; 3] {
        let (xi0, per_rho) = self.reconstruction_terms(t, phi_dot);
        std::array::from_fn(|i| xi0[i] + rho * per_rho[i])
    }

    /// The reconstruction equation is affine in `rho`: `xi = xi0 + rho
    /// per_rho`, with `xi0` the body velocity at zero momentum and `per_rho =
    /// 2 n~ / sqrt(m0 E)` (from `p~ = 2 sqrt(E) rho / sqrt(m0)`). Returns
    /// `(xi0, per_rho)`.
    #[inline]
    pub fn reconstruction_terms(&self, t: &PhiTrig, phi_dot: f64) -> ([f64; 3], [f64; 3]) {
        let red = self.constraints.reduced_at(t);
        let (a0, a1) = (red.a[0], red.a[1]);
        // Minimum-norm particular solution xi0 = a^T (a a^T)^-1 (-b phi_dot).
        let g00 = dot3(&a0, &a0);
        let g01 = dot3(&a0, &a1);
        let g11 = dot3(&a1, &a1);
        let det = g00 * g11 - g01 * g01;
        let (r0, r1) = (-red.b[0] * phi_dot, -red.b[1] * phi_dot);
        let inv_det = 1.0 / det;
        let y0 = (g11 * r0 - g01 * r1) * inv_det;
        let y1 = (g00 * r1 - g01 * r0) * inv_det;
        let xi_min: [f64; 3] = std::array::from_fn(|i| a0[i] * y0 + a1[i] * y1);
        // Add the null direction: zero momentum, then rho per unit.
        let nd = self.null_direction_at(t);
        let (e, _) = self.locked_inertia(t, &nd);
        let mu0 = self.body_momentum_at(t, xi_min, phi_dot);
        let eta0 = -dot3(&nd.n, &mu0) / e;
        let per = 2.0 / (self.sqrt_m * e.sqrt());
        (
            std::array::from_fn(|i| xi_min[i] + eta0 * nd.n[i]),
            std::array::from_fn(|i| per * nd.n[i]),
        )
    }

    /// `K(phi)` in `rho_dot = K(phi) phi_dot^2`, from the Euler-Poincare
    /// equations. Valid for any inertias.
    #[inline]
    pub fn rho_dot_coefficient(&self, phi: f64) -> f64 {
        self.rho_dot_coefficient_at(&PhiTrig::new(phi))
    }

    /// [`Momentum::rho_dot_coefficient`] from precomputed trigonometry.
    #[inline]
    pub fn rho_dot_coefficient_at(&self, t: &PhiTrig) -> f64 {
        let xi = self.reconstruct_at(t, 1.0, 0.0);
        let mu = self.body_momentum_at(t, xi, 1.0);
        let nd = self.null_direction_at(t);
        let (e, _) = self.locked_inertia(t, &nd);
        // p~ = 0 here, so the d(1/sqrt E)/dt term vanishes.
        let ad = ad_star(xi, mu);
        self.sqrt_m * (dot3(&nd.dn, &mu) + dot3(&nd.n, &ad)) / (2.0 * e.sqrt())
    }

    /// `K(phi)` by the cheapest exact route: eq. 24 for the paper's
    /// inertias (equal to the derived form, see the tests), the derived form
    /// otherwise.
    #[inline]
    pub fn rho_dot_coefficient_fast(&self, t: &PhiTrig) -> f64 {
        if self.paper_inertia {
            self.paper_rho_dot_coefficient_at(t)
        } else {
            self.rho_dot_coefficient_at(t)
        }
    }

    /// Eq. 24 as printed: `K(phi) = -2 L1 L2 (L1 L2 (M1 - M2) cos 2phi +
    /// L1^2 M1 - L2^2 M2) / D^(3/2)`. Holds for `J_i = M_i L_i^2` only.
    pub fn paper_rho_dot_coefficient(&self, phi: f64) -> f64 {
        self.paper_rho_dot_coefficient_at(&PhiTrig::new(phi))
    }

    /// Eq. 24 from precomputed trigonometry.
    #[inline]
    pub fn paper_rho_dot_coefficient_at(&self, t: &PhiTrig) -> f64 {
        let PaperCoefficients { m1, m2, l1, l2 } = self.paper;
        let c2 = t.c2;
        let d = l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * c2;
        -2.0 * l1 * l2 * (l1 * l2 * (m1 - m2) * c2 + l1 * l1 * m1 - l2 * l2 * m2) / (d * d.sqrt())
    }

    /// Eq. 20 as printed (for `J_i = M_i L_i^2`).
    pub fn paper_p(&self, phi: f64, xi: [f64; 3], phi_dot: f64) -> f64 {
        let PaperCoefficients { m1, m2, l1, l2 } = self.paper;
        let (s, c) = phi.sin_cos();
        let c2 = (2.0 * phi).cos();
        let m0 = m1 + m2;
        let l0 = 2.0 * l1 * l2 * m1 * m2 * c2;
        let mm1 = l1 * l1 * m1 * (m1 + 2.0 * m2);
        let mm2 = l2 * l2 * m2 * (2.0 * m1 + m2);
        0.5 * m1 * m2 / s * ((l2 / m1 + l1 / m2) * c2 + l1 / m1 + l2 / m2) * xi[0]
            + 0.5 * m1 * m2 / c * ((l2 / m1 - l1 / m2) * c2 + l1 / m1 - l2 / m2) * xi[1]
            + (mm1 + mm2 + l0) / m0 * xi[2]
            + (mm2 - mm1) / m0 * phi_dot
    }

    /// Eq. 22 as printed: `f = sin phi cos phi / sqrt(D)`.
    pub fn paper_integrating_factor(&self, phi: f64) -> f64 {
        let PaperCoefficients { l1, l2, .. } = self.paper;
        let d = l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * (2.0 * phi).cos();
        phi.sin() * phi.cos() / d.sqrt()
    }

    /// `rho` and `rho_dot` measured from a full-model state and its
    /// accelerations: `rho` from the momentum definition, `rho_dot` by
    /// differentiating that definition along the full-model motion. Eq. 24
    /// is not used, so this judges it.
    #[inline]
    pub fn rho_and_rate_from_full(
        &self,
        theta: f64,
        v: [f64; 3],
        qdd: [f64; 3],
        phi: f64,
        phi_dot: f64,
        phi_ddot: f64,
    ) -> (f64, f64) {
        self.rho_and_rate_from_full_at(
            crate::angles::sin_cos(theta),
            &PhiTrig::new(phi),
            v,
            qdd,
            phi_dot,
            phi_ddot,
        )
    }

    /// [`Momentum::rho_and_rate_from_full`] from `(sin theta, cos theta)`
    /// and the trigonometry of `phi`, already at hand in the full model's
    /// joint terms (the same operations, so the same bits).
    #[inline]
    pub fn rho_and_rate_from_full_at(
        &self,
        (s, c): (f64, f64),
        trig: &PhiTrig,
        v: [f64; 3],
        qdd: [f64; 3],
        phi_dot: f64,
        phi_ddot: f64,
    ) -> (f64, f64) {
        // se2::body_from_spatial and se2::body_acceleration with the
        // heading's trigonometry given.
        let xi = [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]];
        let (a0, a1) = (c * qdd[0] + s * qdd[1], -s * qdd[0] + c * qdd[1]);
        let xi_dot = [a0 + v[2] * xi[1], a1 - v[2] * xi[0], qdd[2]];
        let trig = *trig;
        let k = self.inertia.shape_at(&trig);
        let m = self.inertia.m;
        let mu = [m * xi[0], m * xi[1], k.s11 * xi[2] + k.s12 * phi_dot];
        let mu_dot = [
            m * xi_dot[0],
            m * xi_dot[1],
            k.s11 * xi_dot[2] + k.ds11 * phi_dot * xi[2] + k.s12 * phi_ddot,
        ];
        let nd = self.null_direction_at(&trig);
        let (e, de) = self.locked_inertia(&trig, &nd);
        let p = dot3(&nd.n, &mu);
        let p_dot = phi_dot * dot3(&nd.dn, &mu) + dot3(&nd.n, &mu_dot);
        let se = e.sqrt();
        let rho = self.sqrt_m * p / (2.0 * se);
        let rho_dot = self.sqrt_m / (2.0 * se) * (p_dot - 0.5 * p * de * phi_dot / e);
        (rho, rho_dot)
    }
}

/// `ad*_xi mu` on se(2)*: the body momentum of a free rigid body turns with
/// the body (`mu_x' = xi_theta mu_y`, `mu_y' = -xi_theta mu_x`) and the
/// angular part picks up `xi_y mu_x - xi_x mu_y`.
#[inline]
fn ad_star(xi: [f64; 3], mu: [f64; 3]) -> [f64; 3] {
    [xi[2] * mu[1], -xi[2] * mu[0], xi[1] * mu[0] - xi[0] * mu[1]]
}

#[inline]
pub(crate) fn dot3(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robots() -> Vec<Robot> {
        vec![
            Robot::paper(2.0, 2.0).unwrap(),
            Robot::paper(2.1, 0.5).unwrap(),
            Robot::paper(0.48, 2.0).unwrap(),
            Robot::paper(0.1, 7.3).unwrap(),
            Robot::new(1.3, 0.4, 0.8, 1.9, None, None).unwrap(),
        ]
    }

    #[test]
    fn null_direction_is_annihilated_and_derivative_is_right() {
        for r in robots() {
            let m = Momentum::new(&r);
            for &phi in &[-1.2, -0.3, 0.0, 0.2, 0.9, 1.4] {
                let nd = m.null_direction(phi);
                let red = m.constraints.reduced(phi);
                assert!(dot3(&red.a[0], &nd.n).abs() < 1e-14);
                assert!(dot3(&red.a[1], &nd.n).abs() < 1e-14);
                let h = 1e-6;
                let (a, b) = (m.null_direction(phi - h), m.null_direction(phi + h));
                for i in 0..3 {
                    assert!(((b.n[i] - a.n[i]) / (2.0 * h) - nd.dn[i]).abs() < 1e-8);
                }
            }
        }
    }

    #[test]
    fn momentum_matches_eq_20_and_eq_22() {
        for r in robots() {
            let m = Momentum::new(&r);
            for &phi in &[-1.1, -0.4, 0.15, 0.7, 1.3] {
                let xi = [0.3, -0.8, 0.45];
                let pd = -0.6;
                let p = m.p(phi, xi, pd);
                let printed = m.paper_p(phi, xi, pd);
                assert!(
                    (p - printed).abs() < 1e-12 * (1.0 + p.abs()),
                    "{p} vs {printed}"
                );
                let f = m.integrating_factor(phi);
                let fp = m.paper_integrating_factor(phi);
                assert!((f - fp).abs() < 1e-14, "{f} vs {fp}");
                assert!((m.rho(phi, xi, pd) - f * p).abs() < 1e-12 * (1.0 + p.abs()));
            }
        }
    }

    #[test]
    fn rho_dot_coefficient_matches_eq_24_for_paper_inertia() {
        for r in robots() {
            let m = Momentum::new(&r);
            for i in 0..=30 {
                let phi = -1.5 + 3.0 * i as f64 / 30.0;
                let k = m.rho_dot_coefficient(phi);
                let kp = m.paper_rho_dot_coefficient(phi);
                assert!(
                    (k - kp).abs() < 1e-11 * (1.0 + kp.abs()),
                    "phi {phi}: {k} vs {kp}"
                );
            }
        }
    }

    #[test]
    fn reconstruction_satisfies_constraints_and_momentum() {
        let r = Robot::new(0.9, 1.6, 1.2, 0.7, Some(0.2), Some(2.0)).unwrap();
        let m = Momentum::new(&r);
        for &phi in &[-1.0, 0.0, 0.4, 1.2] {
            let (pd, rho) = (0.8, -1.7);
            let xi = m.reconstruct(phi, pd, rho);
            let red = m.constraints.reduced(phi);
            for j in 0..2 {
                assert!((dot3(&red.a[j], &xi) + red.b[j] * pd).abs() < 1e-13);
            }
            assert!((m.rho(phi, xi, pd) - rho).abs() < 1e-13);
        }
    }

    #[test]
    fn integrating_factor_removes_the_rho_term_for_general_inertia() {
        // K(phi) is computed at rho = 0; the momentum rate at rho != 0 must be
        // the same (no rho phi_dot term), which holds only for the right f.
        let r = Robot::new(0.9, 1.6, 1.2, 0.7, Some(0.2), Some(2.0)).unwrap();
        let m = Momentum::new(&r);
        for &phi in &[-0.9, 0.3, 1.1] {
            for &rho in &[0.0, 0.7, -2.5] {
                let pd = 1.3;
                let xi = m.reconstruct(phi, pd, rho);
                let mu = m.body_momentum(phi, xi, pd);
                let nd = m.null_direction(phi);
                let (e, de) = m.locked_inertia(&PhiTrig::new(phi), &nd);
                let p = dot3(&nd.n, &mu);
                let p_dot = pd * dot3(&nd.dn, &mu) + dot3(&nd.n, &ad_star(xi, mu));
                let rho_dot = m.sqrt_m / (2.0 * e.sqrt()) * (p_dot - 0.5 * p * de * pd / e);
                let expected = m.rho_dot_coefficient(phi) * pd * pd;
                assert!((rho_dot - expected).abs() < 1e-12 * (1.0 + expected.abs()));
            }
        }
    }
}
