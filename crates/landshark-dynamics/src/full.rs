//! The full model: Euler-Lagrange equations with the two no-sideslip
//! constraints and their Lagrange multipliers (eqs. 8-14).
//!
//! With the sign convention of eq. 13 the constraint forces are
//! `-omega(q)^T lambda`. The joint is a kinematic input, so at each instant
//! the unknowns are `(x_ddot, y_ddot, theta_ddot, lambda1, lambda2)` and the
//! joint torque `tau_phi` follows from the `phi` row. The mass matrix is
//! `diag(m0, m0, K(phi))` (see [`crate::lagrangian`]), so the 5x5 saddle
//! system is solved through its 2x2 Schur complement `W G^-1 W^T`.
//!
//! State layout: `[x, y, theta, x_dot, y_dot, theta_dot]`.

use crate::constraints::{ConstraintRows, Constraints};
use crate::gait::JointState;
use crate::integrate::{Dynamics, Scales};
use crate::lagrangian::{Inertia, ShapeInertia};
use crate::momentum::Momentum;
use crate::params::Robot;

/// Dimension of the full-model state.
pub const FULL_DIM: usize = 6;

/// The full constrained model of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullModel {
    pub inertia: Inertia,
    pub constraints: Constraints,
    /// Momentum bookkeeping, for reporting `rho` of full-model states.
    pub momentum: Momentum,
}

/// Everything the full model determines at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullSolution {
    /// `(x_ddot, y_ddot, theta_ddot)`.
    pub qdd: [f64; 3],
    /// The Lagrange multipliers `(lambda1, lambda2)` of eq. 13.
    pub lambda: [f64; 2],
    /// The joint torque `tau_phi` that realises the prescribed `phi_ddot`.
    pub tau: f64,
}

/// The Schur complement pieces shared by the smooth and impulsive solves.
struct Saddle {
    rows: ConstraintRows,
    g: [f64; 3],
    s: [[f64; 2]; 2],
    det: f64,
}

impl Saddle {
    #[inline]
    fn solve(&self, r: [f64; 2]) -> [f64; 2] {
        [
            (self.s[1][1] * r[0] - self.s[0][1] * r[1]) / self.det,
            (self.s[0][0] * r[1] - self.s[0][1] * r[0]) / self.det,
        ]
    }

    /// `W G^-1 x` for a group-space vector `x`.
    #[inline]
    fn w_ginv(&self, x: [f64; 3]) -> [f64; 2] {
        let w = &self.rows.rows;
        let y = [x[0] / self.g[0], x[1] / self.g[1], x[2] / self.g[2]];
        [
            w[0][0] * y[0] + w[0][1] * y[1] + w[0][2] * y[2],
            w[1][0] * y[0] + w[1][1] * y[1] + w[1][2] * y[2],
        ]
    }

    /// `G^-1 (x - W^T lambda)`.
    #[inline]
    fn ginv_minus_wt(&self, x: [f64; 3], lambda: [f64; 2]) -> [f64; 3] {
        let w = &self.rows.rows;
        std::array::from_fn(|i| (x[i] - w[0][i] * lambda[0] - w[1][i] * lambda[1]) / self.g[i])
    }
}

impl FullModel {
    pub fn new(robot: &Robot) -> Self {
        Self {
            inertia: Inertia::new(robot),
            constraints: Constraints::new(robot),
            momentum: Momentum::new(robot),
        }
    }

    #[inline]
    fn saddle(&self, theta: f64, joint: &JointState, v: [f64; 3], k: &ShapeInertia) -> Saddle {
        let rows = self.constraints.rows(theta, joint.phi, v, joint.phi_dot);
        let m = self.inertia.m;
        let g = [m, m, k.k11];
        let w = &rows.rows;
        let sij = |i: usize, j: usize| {
            w[i][0] * w[j][0] / g[0] + w[i][1] * w[j][1] / g[1] + w[i][2] * w[j][2] / g[2]
        };
        let s = [[sij(0, 0), sij(0, 1)], [sij(0, 1), sij(1, 1)]];
        let det = s[0][0] * s[1][1] - s[0][1] * s[0][1];
        Saddle { rows, g, s, det }
    }

    /// Accelerations, multipliers and joint torque at `state` with the joint
    /// in `joint`.
    #[inline]
    pub fn solve(&self, state: &[f64; FULL_DIM], joint: &JointState) -> FullSolution {
        let theta = state[2];
        let v = [state[3], state[4], state[5]];
        let k = self.inertia.shape(joint.phi);
        let sd = self.saddle(theta, joint, v, &k);
        let (pd, pdd) = (joint.phi_dot, joint.phi_ddot);
        // Group rows of eq. 13 without the constraint forces: G qdd = h.
        let h = [0.0, 0.0, -k.k12 * pdd - k.dk11 * pd * v[2]];
        let wh = sd.w_ginv(h);
        let w = &sd.rows.rows;
        // Differentiated constraints: W qdd + w_phi phi_ddot + omega_dot q_dot = 0.
        let rhs = [
            wh[0] + w[0][3] * pdd + sd.rows.rows_dot_qdot[0],
            wh[1] + w[1][3] * pdd + sd.rows.rows_dot_qdot[1],
        ];
        let lambda = sd.solve(rhs);
        let qdd = sd.ginv_minus_wt(h, lambda);
        let tau = k.k12 * qdd[2] + k.k22 * pdd + 0.5 * k.dk22 * pd * pd
            - 0.5 * k.dk11 * v[2] * v[2]
            + lambda[0] * w[0][3]
            + lambda[1] * w[1][3];
        FullSolution { qdd, lambda, tau }
    }

    /// Right-hand side of the first-order system.
    #[inline]
    pub fn rhs(&self, state: &[f64; FULL_DIM], joint: &JointState) -> [f64; FULL_DIM] {
        let a = self.solve(state, joint).qdd;
        [state[3], state[4], state[5], a[0], a[1], a[2]]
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
        let theta = state[2];
        let v = [state[3], state[4], state[5]];
        let k = self.inertia.shape(after.phi);
        let sd = self.saddle(theta, after, v, &k);
        let dpd = after.phi_dot - before.phi_dot;
        let kick = [0.0, 0.0, k.k12 * dpd];
        let w = &sd.rows.rows;
        let wv = [
            w[0][0] * v[0] + w[0][1] * v[1] + w[0][2] * v[2],
            w[1][0] * v[0] + w[1][1] * v[1] + w[1][2] * v[2],
        ];
        let wk = sd.w_ginv(kick);
        let rhs = [
            wv[0] - wk[0] + w[0][3] * after.phi_dot,
            wv[1] - wk[1] + w[1][3] * after.phi_dot,
        ];
        let big_lambda = sd.solve(rhs);
        let dv = sd.ginv_minus_wt([-kick[0], -kick[1], -kick[2]], big_lambda);
        [
            state[0],
            state[1],
            state[2],
            v[0] + dv[0],
            v[1] + dv[1],
            v[2] + dv[2],
        ]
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
    #[inline]
    fn rhs(&self, state: &[f64; FULL_DIM], joint: &JointState) -> [f64; FULL_DIM] {
        FullModel::rhs(self, state, joint)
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
        let force = |i: usize| -(rows.rows[0][i] * sol.lambda[0] + rows.rows[1][i] * sol.lambda[1]);
        assert!((m * sol.qdd[0] - force(0)).abs() < 1e-12);
        assert!((m * sol.qdd[1] - force(1)).abs() < 1e-12);
        let th_row = k.k11 * sol.qdd[2] + k.k12 * j.phi_ddot + k.dk11 * j.phi_dot * st[5];
        assert!((th_row - force(2)).abs() < 1e-12);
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
