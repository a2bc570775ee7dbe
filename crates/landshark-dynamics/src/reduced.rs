//! The reduced model: the reconstruction equation (eq. 23) for the fibre
//! `(x, y, theta)` and the scaled-momentum evolution `rho_dot = K(phi)
//! phi_dot^2` (eq. 24): four first-order equations instead of the full
//! model's six.
//!
//! State layout: `[x, y, theta, rho]`.

use crate::full::FullModel;
use crate::gait::JointState;
use crate::integrate::{Dynamics, Scales};
use crate::momentum::Momentum;
use crate::params::Robot;
use crate::se2;

/// Dimension of the reduced-model state.
pub const REDUCED_DIM: usize = 4;

/// The reduced model of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedModel {
    pub momentum: Momentum,
    /// The full model at the same robot, used only to report the
    /// multipliers and torque that the reduced motion implies.
    pub full: FullModel,
}

impl ReducedModel {
    pub fn new(robot: &Robot) -> Self {
        Self {
            momentum: Momentum::new(robot),
            full: FullModel::new(robot),
        }
    }

    /// Body velocity from the reconstruction equation.
    #[inline]
    pub fn body_velocity(&self, state: &[f64; REDUCED_DIM], joint: &JointState) -> [f64; 3] {
        self.momentum
            .reconstruct(joint.phi, joint.phi_dot, state[3])
    }

    /// `rho_dot` of the reduced model (eq. 24, derived for general inertia).
    #[inline]
    pub fn rho_dot(&self, joint: &JointState) -> f64 {
        self.momentum.rho_dot_coefficient(joint.phi) * joint.phi_dot * joint.phi_dot
    }

    #[inline]
    pub fn rhs(&self, state: &[f64; REDUCED_DIM], joint: &JointState) -> [f64; REDUCED_DIM] {
        let xi = self.body_velocity(state, joint);
        let g_dot = se2::spatial_from_body(state[2], xi);
        [g_dot[0], g_dot[1], g_dot[2], self.rho_dot(joint)]
    }
}

impl Dynamics<REDUCED_DIM> for ReducedModel {
    #[inline]
    fn rhs(&self, state: &[f64; REDUCED_DIM], joint: &JointState) -> [f64; REDUCED_DIM] {
        ReducedModel::rhs(self, state, joint)
    }

    /// `rho` is continuous through an impulsive change of `phi_dot` (the
    /// momentum equation has no `phi_ddot` term), so nothing jumps: the
    /// reconstruction equation picks up the new rate by itself.
    fn on_switch(
        &self,
        state: &[f64; REDUCED_DIM],
        _before: &JointState,
        _after: &JointState,
    ) -> [f64; REDUCED_DIM] {
        *state
    }

    fn absolute_tolerance(&self, rtol: f64, s: &Scales) -> [f64; REDUCED_DIM] {
        let l = rtol * s.length;
        [l, l, rtol, rtol * s.mass * s.length * s.length * s.rate]
    }
}
