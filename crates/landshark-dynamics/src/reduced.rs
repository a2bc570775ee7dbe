//! The reduced model: the reconstruction equation (eq. 23) for the fibre
//! `(x, y, theta)` and the scaled-momentum evolution `rho_dot = K(phi)
//! phi_dot^2` (eq. 24): four first-order equations instead of the full
//! model's six.
//!
//! State layout: `[x, y, theta, rho]`.

use crate::angles::PhiTrig;
use crate::full::FullModel;
use crate::gait::JointState;
use crate::integrate::{Dynamics, Scales};
use crate::momentum::Momentum;
use crate::params::Robot;

/// Dimension of the reduced-model state.
pub const REDUCED_DIM: usize = 4;

/// The reduced model of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedModel {
    /// The momentum bookkeeping (reconstruction and eq. 24).
    pub momentum: Momentum,
    /// The full model at the same robot, used only to report the
    /// multipliers and torque that the reduced motion implies.
    pub full: FullModel,
}

impl ReducedModel {
    /// The reduced model of `robot`.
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
        self.momentum
            .rho_dot_coefficient_fast(&PhiTrig::new(joint.phi))
            * joint.phi_dot
            * joint.phi_dot
    }

    /// Time derivative of `(x, y, theta, rho)` with the joint at `joint`.
    #[inline]
    pub fn rhs(&self, state: &[f64; REDUCED_DIM], joint: &JointState) -> [f64; REDUCED_DIM] {
        self.rhs_terms(state, &Dynamics::joint_terms(self, joint))
    }
}

/// The reduced model's joint-only terms: everything but the pose and `rho`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedTerms {
    /// Body velocity at zero momentum.
    xi0: [f64; 3],
    /// Change of body velocity per unit `rho`.
    per_rho: [f64; 3],
    rho_dot: f64,
}

impl Dynamics<REDUCED_DIM> for ReducedModel {
    type JointTerms = ReducedTerms;

    #[inline]
    fn joint_terms(&self, joint: &JointState) -> ReducedTerms {
        let t = PhiTrig::new(joint.phi);
        let (xi0, per_rho) = self.momentum.reconstruction_terms(&t, joint.phi_dot);
        ReducedTerms {
            xi0,
            per_rho,
            rho_dot: self.momentum.rho_dot_coefficient_fast(&t) * joint.phi_dot * joint.phi_dot,
        }
    }

    #[inline]
    fn rhs_terms(&self, state: &[f64; REDUCED_DIM], j: &ReducedTerms) -> [f64; REDUCED_DIM] {
        let xi: [f64; 3] = std::array::from_fn(|i| j.xi0[i] + state[3] * j.per_rho[i]);
        let (s, c) = crate::angles::sin_cos(state[2]);
        [
            c * xi[0] - s * xi[1],
            s * xi[0] + c * xi[1],
            xi[2],
            j.rho_dot,
        ]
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
