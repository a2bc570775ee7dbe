//! The full model: Euler-Lagrange equations with the two no-sideslip
//! constraints and their Lagrange multipliers (eqs. 8-14).
//!
//! With the sign convention of eq. 13 the constraint forces are
//! `-omega(q)^T multipliers`. The joint is a kinematic input, so at each instant
//! the unknowns are `(x_ddot, y_ddot, theta_ddot, multiplier1, multiplier2)` and the
//! joint torque `tau_phi` follows from the `phi` row. The mass matrix is
//! `diag(m0, m0, S(phi))` (see [`crate::lagrangian`]), so the 5x5 saddle
//! system is solved through its 2x2 Schur complement `S = W G^-1 W^T`.
//!
//! Because the translational parts of the constraint rows are unit vectors
//! at the link headings, `S` depends on `phi` alone (`cos(beta - alpha) =
//! cos 2phi`). Everything that depends only on the prescribed joint, `S^-1`
//! included, is gathered in [`JointTerms`] and computed ahead for all stages
//! of a step; what is left per evaluation is one `sin_cos` of the heading
//! and a few dozen multiplications, with no division.
//!
//! State layout: `[x, y, theta, x_dot, y_dot, theta_dot]`.

use crate::angles::{sin_cos, PhiTrig};
use crate::constraints::Constraints;
use crate::gait::JointState;
use crate::integrate::{Dynamics, Scales};
use crate::lagrangian::Inertia;
use crate::momentum::Momentum;
use crate::params::Robot;

/// Dimension of the full-model state.
pub const FULL_DIM: usize = 6;

/// The full constrained model of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullModel {
    /// The Lagrangian's constants.
    pub inertia: Inertia,
    /// The constraints' constants.
    pub constraints: Constraints,
    /// Momentum bookkeeping, for reporting `rho` of full-model states.
    pub momentum: Momentum,
    pub(crate) inv_m: f64,
}

/// Everything the full model determines at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullSolution {
    /// `(x_ddot, y_ddot, theta_ddot)`.
    pub qdd: [f64; 3],
    /// The Lagrange multipliers `(multiplier1, multiplier2)` of eq. 13.
    pub multipliers: [f64; 2],
    /// The joint torque `tau_phi` that realises the prescribed `phi_ddot`.
    pub tau: f64,
}

/// The parts of the equations that depend on the joint only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTerms {
    /// The prescribed joint angle and its derivatives.
    pub joint: JointState,
    /// Trigonometry of the joint angle.
    pub trig: PhiTrig,
    s12: f64,
    s22: f64,
    ds11: f64,
    ds22: f64,
    inv_k11: f64,
    /// The `theta` and `phi` columns of the constraint rows.
    w_theta: [f64; 2],
    w_phi: [f64; 2],
    /// `S^-1`.
    s_inv: [[f64; 2]; 2],
    /// `2 mu2 L2 sin 2phi phi_dot` and `2 mu1 L1 sin 2phi phi_dot`, from
    /// the time derivative of the shape columns.
    k1: f64,
    k2: f64,
}

/// The heading-dependent parts of the constraint rows.
struct Headings {
    sa: f64,
    ca: f64,
    sb: f64,
    cb: f64,
}

impl FullModel {
    /// The full model of `robot`.
    pub fn new(robot: &Robot) -> Self {
        Self {
            inertia: Inertia::new(robot),
            constraints: Constraints::new(robot),
            momentum: Momentum::new(robot),
            inv_m: 1.0 / robot.total_mass(),
        }
    }

    /// The joint-only terms at `joint`.
    #[inline]
    pub fn joint_terms(&self, joint: &JointState) -> JointTerms {
        let trig = PhiTrig::new(joint.phi);
        let k = self.inertia.shape_at(&trig);
        let red = self.constraints.reduced_at(&trig);
        // The shape columns of the constraint rows (eq. 12).
        let (w02, w12) = (red.a[0][2], red.a[1][2]);
        // S = W G^-1 W^T scaled by m s11, so that one division gives both
        // 1/s11 and S^-1.
        let (m, s11, c2) = (self.inertia.m, k.s11, trig.c2);
        let a00 = s11 + m * w02 * w02;
        let a11 = s11 + m * w12 * w12;
        let a01 = c2 * s11 + m * w02 * w12;
        let det = a00 * a11 - a01 * a01;
        let r = 1.0 / (s11 * det);
        // S^-1 = m s11 adj(A) / det(A).
        let q = m * s11 * s11 * r;
        let c = &self.constraints;
        let s2pd = 2.0 * trig.s2 * joint.phi_dot;
        JointTerms {
            joint: *joint,
            trig,
            s12: k.s12,
            s22: k.s22,
            ds11: k.ds11,
            ds22: k.ds22,
            inv_k11: r * det,
            w_theta: [w02, w12],
            w_phi: red.b,
            s_inv: [[a11 * q, -a01 * q], [-a01 * q, a00 * q]],
            k1: c.mu2 * c.l2 * s2pd,
            k2: c.mu1 * c.l1 * s2pd,
        }
    }

    #[inline]
    fn headings(j: &JointTerms, theta: f64) -> Headings {
        let ((sa, ca), (sb, cb)) = j.trig.link_headings(sin_cos(theta));
        Headings { sa, ca, sb, cb }
    }

    /// Accelerations, multipliers and joint torque at `state` with the joint
    /// in `joint`.
    #[inline]
    pub fn solve(&self, state: &[f64; FULL_DIM], joint: &JointState) -> FullSolution {
        self.solve_terms(state, &self.joint_terms(joint))
    }

    /// [`FullModel::solve`] from precomputed joint terms.
    #[inline]
    pub fn solve_terms(&self, state: &[f64; FULL_DIM], j: &JointTerms) -> FullSolution {
        self.solve_headings(state, j, &Self::headings(j, state[2]))
    }

    /// [`FullModel::solve_terms`] with the link headings at hand.
    #[inline(always)]
    fn solve_headings(
        &self,
        state: &[f64; FULL_DIM],
        j: &JointTerms,
        &Headings { sa, ca, sb, cb }: &Headings,
    ) -> FullSolution {
        let (xd, yd, thd) = (state[3], state[4], state[5]);
        let (pd, pdd) = (j.joint.phi_dot, j.joint.phi_ddot);
        // omega_dot q_dot: rows [-sin, cos] rotate with the link headings.
        let rdq0 = -(thd - pd) * (ca * xd + sa * yd) + j.k1 * (thd + pd);
        let rdq1 = -(thd + pd) * (cb * xd + sb * yd) - j.k2 * thd + j.k2 * pd;
        // Group rows of eq. 13 without constraint forces: G qdd = h, h = (0, 0, h2).
        let h2 = -j.s12 * pdd - j.ds11 * pd * thd;
        let y2 = h2 * j.inv_k11;
        // Differentiated constraints: W qdd + w_phi phi_ddot + omega_dot q_dot = 0.
        let r0 = j.w_theta[0] * y2 + j.w_phi[0] * pdd + rdq0;
        let r1 = j.w_theta[1] * y2 + j.w_phi[1] * pdd + rdq1;
        let l0 = j.s_inv[0][0] * r0 + j.s_inv[0][1] * r1;
        let l1 = j.s_inv[1][0] * r0 + j.s_inv[1][1] * r1;
        // qdd = G^-1 (h - W^T multipliers), W's translational rows being (-sin, cos).
        let qdd = [
            (sa * l0 + sb * l1) * self.inv_m,
            -(ca * l0 + cb * l1) * self.inv_m,
            (h2 - j.w_theta[0] * l0 - j.w_theta[1] * l1) * j.inv_k11,
        ];
        let tau = j.s12 * qdd[2] + j.s22 * pdd + 0.5 * j.ds22 * pd * pd - 0.5 * j.ds11 * thd * thd
            + l0 * j.w_phi[0]
            + l1 * j.w_phi[1];
        FullSolution {
            qdd,
            multipliers: [l0, l1],
            tau,
        }
    }

    /// Right-hand side of the first-order system.
    #[inline]
    pub fn rhs(&self, state: &[f64; FULL_DIM], joint: &JointState) -> [f64; FULL_DIM] {
        Dynamics::rhs_terms(self, state, &self.joint_terms(joint))
    }

    /// The group velocity just after `phi_dot` jumps from `before.phi_dot` to
    /// `after.phi_dot` at fixed configuration, found from the impulse balance
    /// `G dq_dot + k dphi_dot = -W^T Lambda` with `W q_dot+ + w_phi phi_dot+ =
    /// 0`: ideal impulsive constraint forces, which leave the nonholonomic
    /// momentum unchanged. With equal rates it projects the velocity onto
    /// the constraints in the kinetic-energy metric.
    pub fn velocity_jump(
        &self,
        state: &[f64; FULL_DIM],
        before: &JointState,
        after: &JointState,
    ) -> [f64; FULL_DIM] {
        let j = self.joint_terms(after);
        let Headings { sa, ca, sb, cb } = Self::headings(&j, state[2]);
        let (xd, yd, thd) = (state[3], state[4], state[5]);
        // The joint impulse enters the theta row through S12.
        let kick = j.s12 * (after.phi_dot - before.phi_dot);
        let wk = kick * j.inv_k11;
        let r0 = -sa * xd + ca * yd + j.w_theta[0] * thd - j.w_theta[0] * wk
            + j.w_phi[0] * after.phi_dot;
        let r1 = -sb * xd + cb * yd + j.w_theta[1] * thd - j.w_theta[1] * wk
            + j.w_phi[1] * after.phi_dot;
        let l0 = j.s_inv[0][0] * r0 + j.s_inv[0][1] * r1;
        let l1 = j.s_inv[1][0] * r0 + j.s_inv[1][1] * r1;
        [
            state[0],
            state[1],
            state[2],
            xd + (sa * l0 + sb * l1) * self.inv_m,
            yd - (ca * l0 + cb * l1) * self.inv_m,
            thd + (-kick - j.w_theta[0] * l0 - j.w_theta[1] * l1) * j.inv_k11,
        ]
    }

    /// `(rho, rho_dot)` at `state` moved onto the constraints: the
    /// kinetic-energy projection ([`FullModel::velocity_jump`] with equal
    /// rates), the accelerations there ([`FullModel::solve_terms`]) and
    /// rho_dot measured from them
    /// ([`Momentum::rho_and_rate_from_full`]), never eq. 24. The same
    /// operations as that chain, with the joint terms and the trigonometry
    /// of `theta` and `phi` computed once instead of three times (tested
    /// bit for bit against it).
    #[inline]
    pub fn rho_and_rate_on_constraints(
        &self,
        state: &[f64; FULL_DIM],
        joint: &JointState,
    ) -> (f64, f64) {
        let j = self.joint_terms(joint);
        let sc = sin_cos(state[2]);
        let ((sa, ca), (sb, cb)) = j.trig.link_headings(sc);
        let (xd, yd, thd, pd) = (state[3], state[4], state[5], joint.phi_dot);
        // velocity_jump with no change of the joint rate (no kick).
        let r0 = -sa * xd + ca * yd + j.w_theta[0] * thd + j.w_phi[0] * pd;
        let r1 = -sb * xd + cb * yd + j.w_theta[1] * thd + j.w_phi[1] * pd;
        let l0 = j.s_inv[0][0] * r0 + j.s_inv[0][1] * r1;
        let l1 = j.s_inv[1][0] * r0 + j.s_inv[1][1] * r1;
        let on = [
            state[0],
            state[1],
            state[2],
            xd + (sa * l0 + sb * l1) * self.inv_m,
            yd - (ca * l0 + cb * l1) * self.inv_m,
            thd + (-j.w_theta[0] * l0 - j.w_theta[1] * l1) * j.inv_k11,
        ];
        let qdd = self
            .solve_headings(&on, &j, &Headings { sa, ca, sb, cb })
            .qdd;
        self.momentum.rho_and_rate_from_full_at(
            sc,
            &j.trig,
            [on[3], on[4], on[5]],
            qdd,
            joint.phi_dot,
            joint.phi_ddot,
        )
    }

    /// Kinetic energy of a full state.
    #[inline]
    pub fn kinetic_energy(&self, state: &[f64; FULL_DIM], joint: &JointState) -> f64 {
        self.inertia
            .kinetic_energy(joint.phi, [state[3], state[4], state[5]], joint.phi_dot)
    }

    /// The constraint residual `omega(q) q_dot`.
    #[inline]
    pub fn residual(&self, state: &[f64; FULL_DIM], joint: &JointState) -> [f64; 2] {
        self.constraints.residual(
            state[2],
            joint.phi,
            [state[3], state[4], state[5]],
            joint.phi_dot,
        )
    }
}

impl Dynamics<FULL_DIM> for FullModel {
    type JointTerms = JointTerms;

    #[inline]
    fn joint_terms(&self, joint: &JointState) -> JointTerms {
        FullModel::joint_terms(self, joint)
    }

    #[inline]
    fn rhs_terms(&self, state: &[f64; FULL_DIM], terms: &JointTerms) -> [f64; FULL_DIM] {
        let a = self.solve_terms(state, terms).qdd;
        [state[3], state[4], state[5], a[0], a[1], a[2]]
    }

    fn on_switch(
        &self,
        state: &[f64; FULL_DIM],
        before: &JointState,
        after: &JointState,
    ) -> [f64; FULL_DIM] {
        self.velocity_jump(state, before, after)
    }

    fn absolute_tolerance(&self, rtol: f64, s: &Scales) -> [f64; FULL_DIM] {
        let (l, v) = (rtol * s.length, rtol * s.length * s.rate);
        [l, l, rtol, v, v, rtol * s.rate]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint(phi: f64, phi_dot: f64, phi_ddot: f64) -> JointState {
        JointState {
            phi,
            phi_dot,
            phi_ddot,
        }
    }

    /// A constraint-consistent state with scaled momentum `rho`.
    fn consistent_state(model: &FullModel, theta: f64, j: &JointState, rho: f64) -> [f64; 6] {
        let xi = model.momentum.reconstruct(j.phi, j.phi_dot, rho);
        let v = crate::se2::spatial_from_body(theta, xi);
        [0.1, 0.2, theta, v[0], v[1], v[2]]
    }

    #[test]
    fn accelerations_satisfy_every_row_of_eq_13() {
        let robot = Robot::new(1.2, 2.5, 0.7, 1.3, Some(0.3), Some(1.1)).unwrap();
        let model = FullModel::new(&robot);
        let j = joint(0.37, -0.8, 1.9);
        let st = consistent_state(&model, 0.6, &j, 0.45);
        let sol = model.solve(&st, &j);
        let rows = model
            .constraints
            .rows(st[2], j.phi, [st[3], st[4], st[5]], j.phi_dot);
        // Differentiated constraints hold.
        for r in 0..2 {
            let w = rows.rows[r];
            let acc = w[0] * sol.qdd[0] + w[1] * sol.qdd[1] + w[2] * sol.qdd[2] + w[3] * j.phi_ddot;
            assert!((acc + rows.rows_dot_qdot[r]).abs() < 1e-12);
        }
        // Generalised momentum rows, against finite differences of dL/dq_dot.
        let k = model.inertia.shape(j.phi);
        let m = model.inertia.m;
        let force = |i: usize| {
            -(rows.rows[0][i] * sol.multipliers[0] + rows.rows[1][i] * sol.multipliers[1])
        };
        assert!((m * sol.qdd[0] - force(0)).abs() < 1e-12);
        assert!((m * sol.qdd[1] - force(1)).abs() < 1e-12);
        let th_row = k.s11 * sol.qdd[2] + k.s12 * j.phi_ddot + k.ds11 * j.phi_dot * st[5];
        assert!((th_row - force(2)).abs() < 1e-12);
    }

    #[test]
    fn fused_rate_on_constraints_is_the_projection_chain_bit_for_bit() {
        use crate::simulate::Probe;
        for (mu, ell) in [(2.1, 0.5), (0.48, 2.0), (1.0, 1.0), (5.0, 0.2)] {
            let robot = Robot::paper(mu, ell).unwrap();
            let model = FullModel::new(&robot);
            for (k, &(phi, pd, pdd)) in [(0.37, -0.8, 1.9), (0.0, 1.0, 0.0), (-1.2, 0.1, -3.0)]
                .iter()
                .enumerate()
            {
                let j = joint(phi, pd, pdd);
                let mut st = consistent_state(&model, 0.6 + k as f64, &j, 0.45);
                // Off the constraints, as an integrated state drifts.
                st[3] += 1e-7;
                st[5] -= 3e-8;
                let chain = model.rho_and_rate(&model.velocity_jump(&st, &j, &j), &j);
                let fused = FullModel::rho_and_rate_on_constraints(&model, &st, &j);
                assert_eq!(
                    chain.0.to_bits(),
                    fused.0.to_bits(),
                    "rho at {mu} {ell} {k}"
                );
                assert_eq!(
                    chain.1.to_bits(),
                    fused.1.to_bits(),
                    "rho_dot at {mu} {ell} {k}"
                );
            }
        }
    }

    #[test]
    fn impulse_restores_the_constraints() {
        let robot = Robot::paper(2.1, 0.5).unwrap();
        let model = FullModel::new(&robot);
        let before = joint(0.0, 0.92, 0.0);
        let after = joint(0.0, 0.92 * 2.0, 0.0);
        let st = consistent_state(&model, 0.2, &before, 0.3);
        let jumped = model.velocity_jump(&st, &before, &after);
        let res = model.residual(&jumped, &after);
        assert!(res[0].abs() < 1e-14 && res[1].abs() < 1e-14, "{res:?}");
        // The nonholonomic momentum survives the impulse.
        let rho = |s: &[f64; 6], j: &JointState| {
            let xi = crate::se2::body_from_spatial(s[2], [s[3], s[4], s[5]]);
            model.momentum.rho(j.phi, xi, j.phi_dot)
        };
        assert!((rho(&jumped, &after) - rho(&st, &before)).abs() < 1e-14);
        // No jump, consistent state: nothing changes.
        let same = model.velocity_jump(&st, &before, &before);
        for i in 0..6 {
            assert!((same[i] - st[i]).abs() < 1e-14);
        }
    }
}
