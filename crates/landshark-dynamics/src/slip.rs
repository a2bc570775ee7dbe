//! Wheel skid (paper section 4): the two no-sideslip constraints replaced by
//! a law for the force each wheel pair exerts, as a function of its own
//! velocity.
//!
//! * [`SlipLaw::Linear`] is the paper's *Linear Lagrange Multipliers* model
//!   (eqs. 26-29): the constraint of wheel pair `i` is rotated by its skid
//!   angle, `e_perp(alpha_i + delta_i) . v_i = 0`, and `delta_i = a_i
//!   lambda_i`. Solving the rotated constraint gives `tan delta_i = w_i /
//!   u_i` (rolling speed `u_i`, lateral speed `w_i`), so the multiplier is
//!   `delta_i / a_i` and the constraint force `-lambda_i e_perp(alpha_i +
//!   delta_i)` is a function of the wheel velocity alone: there is no
//!   algebraic constraint left to enforce. `docs/derivation.md` derives the
//!   law, shows that it is continuous across `u_i = 0` (where the principal
//!   skid angle jumps by pi) and workless, and gives the regularisation at
//!   `u_i = w_i = 0`, the one point where it is undefined.
//! * [`SlipLaw::Pacejka`] is the dissipative model of Sidek & Sarkar: a
//!   lateral Magic-Formula force along each axle, `F_i = -N_i D sin(C
//!   atan(B s_i - E (B s_i - atan(B s_i))))`, with the slip angle `s_i =
//!   atan(w_i / sqrt(u_i^2 + v_eps^2))`, and no constraint.
//!
//! Both keep the full model's state (the group velocity is no longer tied to
//! the joint rate) and add two integrals: the energy dissipated by the
//! wheels (from the power `-sum F_i . v_i`) and the work of the joint (from
//! `tau phi_dot`). The energy balance `KE(t) - KE(0) = W(t) - E_diss(t)`,
//! with the kinetic energy computed from the velocities, then checks the
//! equations of motion along a whole trajectory to the integration
//! tolerance. (Quadrature of sampled `tau phi_dot` cannot: the torque has
//! spikes of width `~ v_eps` where a wheel reverses.)
//!
//! State layout: `[x, y, theta, x_dot, y_dot, theta_dot, dissipated_energy,
//! joint_work]`.

use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt;
use std::str::FromStr;

use crate::angles::{sin_cos, PhiTrig};
use crate::constraints::Constraints;
use crate::error::{Num, SlipError};
use crate::gait::JointState;
use crate::integrate::{Dynamics, Scales};
use crate::lagrangian::{Inertia, ShapeInertia};
use crate::momentum::Momentum;
use crate::params::Robot;
use crate::se2;
use crate::simulate::{
    mechanical_sample, state_on_constraints, Initial, Mechanics, Probe, Sample, SlipSample,
};

/// Dimension of a slip-model state.
pub const SLIP_DIM: usize = 8;

/// Default regularisation speed `v_eps` (m/s) of the linear law. The
/// convergence measurement that chose it is in `docs/design.md` (`cargo run
/// --release -p landshark-dynamics --example slip_measurements veps`): on
/// the Table 1 robots the final x moves by at most 0.27 % from 1e-4 to 1e-5
/// (1.6 % from 1e-3 to 1e-5).
pub const DEFAULT_V_EPS_LINEAR: f64 = 1e-4;

/// Default regularisation speed `v_eps` (m/s) of the direction-aware
/// linear law, a hundred times finer than the paper's law's: its force
/// switches direction where a wheel's rolling speed `u` crosses zero, and
/// inside `|u| < v_eps` the smoothing weakens it, so a wheel that reverses
/// at a few `v_eps` (near rest, as every run starts) skids freely for a
/// moment. On a robot whose wheel reverses at 3.6e-4 m/s early on, the
/// final x moves by 13 % from 1e-4 to 1e-7 and by 0.3 % from 1e-6 to 1e-7;
/// on the Table 1 robots (a matched to ice) by at most 0.23 % and 0.005 %
/// (`cargo run --release -p landshark-dynamics --example slip_measurements
/// directional-veps`, `docs/design.md`). DOP853 pays for the narrow band
/// in steps: 1-15x those of 1e-4 on those robots.
pub const DEFAULT_V_EPS_LINEAR_DIRECTIONAL: f64 = 1e-6;

/// Default regularisation speed `v_eps` (m/s) of the Pacejka slip angle:
/// the final x moves by at most 3.2e-5 (relative) from 1e-3 to 1e-5 on the
/// Table 1 robots on ice (same measurement).
pub const DEFAULT_V_EPS_PACEJKA: f64 = 1e-3;

/// Default gravitational acceleration for the normal loads (m/s^2).
pub const DEFAULT_G: f64 = 9.81;

/// The Magic-Formula coefficients of a tyre on a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagicFormula {
    /// Stiffness factor.
    pub b: f64,
    /// Shape factor.
    pub c: f64,
    /// Peak factor (peak force / normal load).
    pub d: f64,
    /// Curvature factor.
    pub e: f64,
}

impl MagicFormula {
    /// `D sin(C atan(B s - E (B s - atan(B s))))`: lateral force per unit
    /// normal load at slip angle `s`.
    #[inline]
    pub fn force_per_load(&self, s: f64) -> f64 {
        let bs = self.b * s;
        self.d * (self.c * (bs - self.e * (bs - bs.atan())).atan()).sin()
    }

    /// Cornering stiffness per unit load at zero slip, `B C D` (1/rad).
    pub fn cornering_stiffness(&self) -> f64 {
        self.b * self.c * self.d
    }

    /// Checks the coefficients: B, C, D > 0 and finite, E finite, and the
    /// force opposing the slip at every slip angle in `(0, pi/2]` (else the
    /// tyre would feed energy into the robot).
    pub fn validate(&self) -> Result<(), SlipError> {
        for (field, v) in [("B", self.b), ("C", self.c), ("D", self.d)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SlipError::new(
                    field,
                    v,
                    "must be a finite number > 0; or give a surface preset (dry, wet, snow, ice)",
                ));
            }
        }
        if !self.e.is_finite() {
            return Err(SlipError::new("E", self.e, "must be a finite number"));
        }
        // The force must have the sign of the slip for every slip angle a
        // wheel can have; 4096 points resolve any sign change of this
        // smooth function of s for C up to about 100.
        let n = 4096;
        for k in 1..=n {
            let s = FRAC_PI_2 * k as f64 / n as f64;
            if self.force_per_load(s) <= 0.0 {
                return Err(SlipError::new(
                    "C",
                    self.c,
                    format!(
                        "with B = {}, C = {}, E = {} the Magic Formula changes sign at slip angle \
                         {s:.4} rad, so the tyre would push along the slip and create energy; \
                         use a smaller C or E (the presets have C <= 2.3, E <= 1)",
                        Num(self.b),
                        Num(self.c),
                        Num(self.e)
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Road surfaces with published Magic-Formula coefficients (B, C, D, E).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Surface {
    /// Dry asphalt: (10, 1.9, 1, 0.97).
    Dry,
    /// Wet asphalt: (12, 2.3, 0.82, 1).
    Wet,
    /// Snow: (5, 2, 0.3, 1).
    Snow,
    /// Ice: (4, 2, 0.1, 1).
    Ice,
}

impl Surface {
    /// Every preset.
    pub const ALL: [Surface; 4] = [Surface::Dry, Surface::Wet, Surface::Snow, Surface::Ice];

    /// The preset's (B, C, D, E).
    pub fn coefficients(&self) -> MagicFormula {
        let (b, c, d, e) = match self {
            Surface::Dry => (10.0, 1.9, 1.0, 0.97),
            Surface::Wet => (12.0, 2.3, 0.82, 1.0),
            Surface::Snow => (5.0, 2.0, 0.3, 1.0),
            Surface::Ice => (4.0, 2.0, 0.1, 1.0),
        };
        MagicFormula { b, c, d, e }
    }

    /// The name used in specs.
    pub fn as_str(&self) -> &'static str {
        match self {
            Surface::Dry => "dry",
            Surface::Wet => "wet",
            Surface::Snow => "snow",
            Surface::Ice => "ice",
        }
    }
}

impl fmt::Display for Surface {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Surface {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Surface::ALL
            .into_iter()
            .find(|x| x.as_str() == s)
            .ok_or_else(|| {
                format!(
                    "unknown surface \"{s}\"; use \"dry\", \"wet\", \"snow\" or \"ice\", or give B, C, D, E"
                )
            })
    }
}

/// The force law that replaces the ideal wheel constraints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SlipLaw {
    /// The paper's Linear Lagrange Multipliers model: skid angle `delta_i =
    /// a_i lambda_i` (`a` in rad/N per wheel pair). `v_eps` (m/s) is the
    /// wheel speed below which the skid compliance is raised so that the
    /// force vanishes continuously at zero wheel velocity.
    Linear {
        /// Skid compliance of wheel pairs 1 and 2 (rad/N).
        a: [f64; 2],
        /// Regularisation speed (m/s).
        v_eps: f64,
    },
    /// A direction-aware variant of the linear law (not the paper's):
    /// skid angle `delta_i = a_i lambda_i sign(u_i)`, so that the force
    /// opposes the lateral slip whichever way the wheel rolls
    /// ([`linear_directional_force`], `docs/derivation.md`). `v_eps` (m/s)
    /// smooths `sign(u)` and the rest point.
    LinearDirectional {
        /// Skid compliance of wheel pairs 1 and 2 (rad/N).
        a: [f64; 2],
        /// Regularisation speed (m/s).
        v_eps: f64,
    },
    /// Sidek & Sarkar's lateral tyre force with the Magic Formula, normal
    /// load `N_i = M_i g`; `v_eps` (m/s) regularises the slip angle at zero
    /// rolling speed.
    Pacejka {
        /// The tyre's Magic-Formula coefficients.
        tyre: MagicFormula,
        /// Gravitational acceleration for the normal loads (m/s^2).
        g: f64,
        /// Regularisation speed of the slip angle (m/s).
        v_eps: f64,
    },
}

impl SlipLaw {
    /// The name used in specs and file metadata.
    pub fn name(&self) -> &'static str {
        match self {
            SlipLaw::Linear { .. } => "linear",
            SlipLaw::LinearDirectional { .. } => "linear-directional",
            SlipLaw::Pacejka { .. } => "pacejka",
        }
    }

    /// Checks every parameter, naming the field.
    pub fn validate(&self) -> Result<(), SlipError> {
        let v_eps = match self {
            SlipLaw::Linear { a, v_eps } | SlipLaw::LinearDirectional { a, v_eps } => {
                for (field, v) in [("a1", a[0]), ("a2", a[1])] {
                    if !(v.is_finite() && v > 0.0) {
                        return Err(SlipError::new(
                            field,
                            v,
                            "the skid compliance must be a finite number > 0 (rad/N); \
                             the ideal constraints are `model = \"none\"`",
                        ));
                    }
                }
                *v_eps
            }
            SlipLaw::Pacejka { tyre, g, v_eps } => {
                tyre.validate()?;
                if !(g.is_finite() && *g > 0.0) {
                    return Err(SlipError::new(
                        "g",
                        *g,
                        "must be a finite number > 0 (m/s^2), e.g. 9.81",
                    ));
                }
                *v_eps
            }
        };
        if !(v_eps.is_finite() && v_eps > 0.0) {
            return Err(SlipError::new(
                "v_eps",
                v_eps,
                format!(
                    "the regularisation speed must be a finite number > 0 (m/s); the defaults are {DEFAULT_V_EPS_LINEAR:e} (linear), {DEFAULT_V_EPS_LINEAR_DIRECTIONAL:e} (linear-directional) and {DEFAULT_V_EPS_PACEJKA:e} (pacejka)"
                ),
            ));
        }
        Ok(())
    }

    /// The linear model with `a_i` matched to a tyre's cornering stiffness at
    /// zero slip: for small slip the Pacejka force is `-N_i B C D w/u` and
    /// the linear one `-(w/u)/a_i`, so `a_i = 1 / (B C D N_i)`.
    pub fn linear_matched_to(robot: &Robot, tyre: &MagicFormula, g: f64, v_eps: f64) -> Self {
        let k = tyre.cornering_stiffness() * g;
        SlipLaw::Linear {
            a: [1.0 / (k * robot.m1), 1.0 / (k * robot.m2)],
            v_eps,
        }
    }
}

/// The force on the robot at one wheel pair, in the wheel's frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WheelForce {
    /// Component along the wheel heading `e(alpha_i)` (N).
    pub rolling: f64,
    /// Component along the axle `e_perp(alpha_i)` (N).
    pub lateral: f64,
    /// The skid angle `delta_i` (linear: principal value in `[-pi/2,
    /// pi/2]`) or the slip angle `s_i` (Pacejka), rad.
    pub angle: f64,
    /// The multiplier in eq. 13's convention, the force being `-lambda`
    /// along the (rotated) axle normal: linear, `delta / a` (regularised);
    /// Pacejka, minus the lateral force.
    pub multiplier: f64,
}

/// The linear law at one wheel pair. With `psi = atan2(w, u)` the direction
/// of the wheel velocity, the paper's force is `(g(psi)/a) (sin psi, -cos
/// psi)` in (rolling, lateral) components, `g` the triangle wave equal to
/// `psi` on `|psi| <= pi/2` and to `+-pi - psi` beyond: continuous, and
/// perpendicular to the wheel velocity. The factor `r / sqrt(r^2 + v_eps^2)`
/// (`r` the wheel speed) takes it continuously to zero at rest.
#[inline]
pub fn linear_force(a: f64, v_eps: f64, u: f64, w: f64) -> WheelForce {
    let r2 = u * u + w * w;
    if r2 == 0.0 {
        return WheelForce::default();
    }
    let psi = w.atan2(u);
    let g = if psi.abs() <= FRAC_PI_2 {
        psi
    } else {
        PI.copysign(psi) - psi
    };
    // tan(delta) = w / u on the principal branch.
    let delta = if u >= 0.0 { g } else { -g };
    let reg = (r2 + v_eps * v_eps).sqrt();
    let c = g / (a * reg);
    WheelForce {
        rolling: c * w,
        lateral: -c * u,
        angle: delta,
        multiplier: delta / a * (r2.sqrt() / reg),
    }
}

/// The direction-aware linear law at one wheel pair: the rotated
/// constraint of the paper (`tan delta = w / u`, force `-lambda
/// e_perp(alpha + delta)`) with `delta = a lambda sign(u)`, so `lambda =
/// s / a` with `s = atan(w / |u|)` the slip angle of the velocity relative
/// to the rolling direction. The force is `(s / a) sign(u) (w, -u) / r` in
/// (rolling, lateral) components: perpendicular to the wheel velocity
/// (workless, like the paper's), opposing the lateral slip both ways. It
/// jumps at `u = 0` (`sign(u)`), so `sign(u)` is smoothed to `u /
/// sqrt(u^2 + v_eps^2)` and `1 / r` to `1 / sqrt(r^2 + v_eps^2)`; it stays
/// perpendicular to the velocity for every `v_eps`.
#[inline]
pub fn linear_directional_force(a: f64, v_eps: f64, u: f64, w: f64) -> WheelForce {
    let r2 = u * u + w * w;
    if r2 == 0.0 {
        return WheelForce::default();
    }
    let s = w.atan2(u.abs());
    let sign = u / (u * u + v_eps * v_eps).sqrt();
    let reg = (r2 + v_eps * v_eps).sqrt();
    let c = s * sign / (a * reg);
    // The principal skid angle, as for the paper's law.
    let delta = if u == 0.0 {
        FRAC_PI_2.copysign(w)
    } else {
        (w / u).atan()
    };
    WheelForce {
        rolling: c * w,
        lateral: -c * u,
        angle: delta,
        multiplier: s / a * (sign.abs() * r2.sqrt() / reg),
    }
}

/// The Pacejka law at one wheel pair with normal load `load`.
#[inline]
pub fn pacejka_force(tyre: &MagicFormula, load: f64, v_eps: f64, u: f64, w: f64) -> WheelForce {
    let s = (w / (u * u + v_eps * v_eps).sqrt()).atan();
    let f = load * tyre.force_per_load(s);
    WheelForce {
        rolling: 0.0,
        lateral: -f,
        angle: s,
        multiplier: f,
    }
}

/// The full model with a slip law in place of the wheel constraints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipModel {
    /// The Lagrangian's constants.
    pub inertia: Inertia,
    /// The wheel rows (lateral and rolling).
    pub constraints: Constraints,
    /// For reporting `rho` of slip states.
    pub momentum: Momentum,
    /// The force law at the wheels.
    pub law: SlipLaw,
    /// Normal loads `M_i g` (Pacejka only; zero for the linear law).
    load: [f64; 2],
    inv_m: f64,
}

/// The joint-only parts of the equations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipJointTerms {
    /// The joint state these terms are for.
    pub joint: JointState,
    trig: PhiTrig,
    k: ShapeInertia,
    inv_k11: f64,
    /// `(theta, phi)` columns of the lateral rows (eq. 12) and of the
    /// rolling rows.
    lateral: [[f64; 2]; 2],
    rolling: [[f64; 2]; 2],
}

/// Everything the slip model determines at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipSolution {
    /// `(x_ddot, y_ddot, theta_ddot)`.
    pub qdd: [f64; 3],
    /// Rolling speeds `u_i` of the wheel pairs (m/s).
    pub rolling_speed: [f64; 2],
    /// Lateral speeds `w_i` (m/s).
    pub lateral_speed: [f64; 2],
    /// The wheel forces.
    pub wheel: [WheelForce; 2],
    /// Joint torque realising the prescribed `phi_ddot`.
    pub tau: f64,
    /// Power dissipated by the wheel forces, `-sum F_i . v_i` (W).
    pub dissipation: f64,
}

impl SlipModel {
    /// The slip model of `robot` with `law`.
    pub fn new(robot: &Robot, law: SlipLaw) -> Self {
        let load = match law {
            SlipLaw::Pacejka { g, .. } => [robot.m1 * g, robot.m2 * g],
            SlipLaw::Linear { .. } | SlipLaw::LinearDirectional { .. } => [0.0, 0.0],
        };
        Self {
            inertia: Inertia::new(robot),
            constraints: Constraints::new(robot),
            momentum: Momentum::new(robot),
            law,
            load,
            inv_m: 1.0 / robot.total_mass(),
        }
    }

    /// The joint-only terms at `joint`.
    #[inline]
    pub fn joint_terms(&self, joint: &JointState) -> SlipJointTerms {
        let trig = PhiTrig::new(joint.phi);
        let k = self.inertia.shape_at(&trig);
        let red = self.constraints.reduced_at(&trig);
        SlipJointTerms {
            joint: *joint,
            trig,
            k,
            inv_k11: 1.0 / k.s11,
            lateral: [[red.a[0][2], red.b[0]], [red.a[1][2], red.b[1]]],
            rolling: self.constraints.rolling_columns(trig.s2),
        }
    }

    #[inline]
    fn wheel_force(&self, i: usize, u: f64, w: f64) -> WheelForce {
        match &self.law {
            SlipLaw::Linear { a, v_eps } => linear_force(a[i], *v_eps, u, w),
            SlipLaw::LinearDirectional { a, v_eps } => linear_directional_force(a[i], *v_eps, u, w),
            SlipLaw::Pacejka { tyre, v_eps, .. } => pacejka_force(tyre, self.load[i], *v_eps, u, w),
        }
    }

    /// Accelerations, wheel forces, torque and dissipation at `state`.
    #[inline]
    pub fn solve_terms(&self, state: &[f64; SLIP_DIM], j: &SlipJointTerms) -> SlipSolution {
        let ((sa, ca), (sb, cb)) = j.trig.link_headings(sin_cos(state[2]));
        let (xd, yd, thd) = (state[3], state[4], state[5]);
        let (pd, pdd) = (j.joint.phi_dot, j.joint.phi_ddot);
        let heading = [(sa, ca), (sb, cb)];
        let mut u = [0.0; 2];
        let mut w = [0.0; 2];
        let mut f = [WheelForce::default(); 2];
        let mut q = [0.0; 4];
        let mut power = 0.0;
        for i in 0..2 {
            let (s, c) = heading[i];
            let (rl, lt) = (j.rolling[i], j.lateral[i]);
            u[i] = c * xd + s * yd + rl[0] * thd + rl[1] * pd;
            w[i] = -s * xd + c * yd + lt[0] * thd + lt[1] * pd;
            f[i] = self.wheel_force(i, u[i], w[i]);
            let (fr, fl) = (f[i].rolling, f[i].lateral);
            // Generalised force: the transpose of the velocity map.
            q[0] += fr * c - fl * s;
            q[1] += fr * s + fl * c;
            q[2] += fr * rl[0] + fl * lt[0];
            q[3] += fr * rl[1] + fl * lt[1];
            power += fr * u[i] + fl * w[i];
        }
        let k = &j.k;
        let qdd = [
            q[0] * self.inv_m,
            q[1] * self.inv_m,
            (q[2] - k.s12 * pdd - k.ds11 * pd * thd) * j.inv_k11,
        ];
        let tau =
            k.s12 * qdd[2] + k.s22 * pdd + 0.5 * k.ds22 * pd * pd - 0.5 * k.ds11 * thd * thd - q[3];
        SlipSolution {
            qdd,
            rolling_speed: u,
            lateral_speed: w,
            wheel: f,
            tau,
            dissipation: -power,
        }
    }

    /// [`SlipModel::solve_terms`] at `joint`.
    pub fn solve(&self, state: &[f64; SLIP_DIM], joint: &JointState) -> SlipSolution {
        self.solve_terms(state, &self.joint_terms(joint))
    }

    /// Kinetic energy of a state.
    pub fn kinetic_energy(&self, state: &[f64; SLIP_DIM], joint: &JointState) -> f64 {
        self.inertia
            .kinetic_energy(joint.phi, [state[3], state[4], state[5]], joint.phi_dot)
    }
}

impl Dynamics<SLIP_DIM> for SlipModel {
    type JointTerms = SlipJointTerms;

    #[inline]
    fn joint_terms(&self, joint: &JointState) -> SlipJointTerms {
        SlipModel::joint_terms(self, joint)
    }

    #[inline]
    fn rhs_terms(&self, state: &[f64; SLIP_DIM], terms: &SlipJointTerms) -> [f64; SLIP_DIM] {
        let s = self.solve_terms(state, terms);
        [
            state[3],
            state[4],
            state[5],
            s.qdd[0],
            s.qdd[1],
            s.qdd[2],
            s.dissipation,
            s.tau * terms.joint.phi_dot,
        ]
    }

    /// The wheel forces are bounded (linear: by `pi / (2 a_i)`; Pacejka: by
    /// `N_i D`), so a jump of the joint rate meets no impulse from the
    /// wheels: the translational momentum is unchanged and the joint impulse
    /// turns the heading rate through `K12`. The impulse's work is the jump
    /// of kinetic energy.
    fn on_switch(
        &self,
        state: &[f64; SLIP_DIM],
        before: &JointState,
        after: &JointState,
    ) -> [f64; SLIP_DIM] {
        let k = self.inertia.shape(after.phi);
        let mut y = *state;
        y[5] -= k.s12 * (after.phi_dot - before.phi_dot) / k.s11;
        y[7] += self.kinetic_energy(&y, after) - self.kinetic_energy(state, before);
        y
    }

    fn absolute_tolerance(&self, rtol: f64, s: &Scales) -> [f64; SLIP_DIM] {
        let (l, v) = (rtol * s.length, rtol * s.length * s.rate);
        let e = rtol * s.mass * (s.length * s.rate).powi(2);
        [l, l, rtol, v, v, rtol * s.rate, e, e]
    }
}

impl Probe<SLIP_DIM> for SlipModel {
    /// The state the ideal model would have (on the constraints, with
    /// scaled momentum `init.rho`) and nothing dissipated yet.
    fn initial_state(&self, init: &Initial, joint: &JointState) -> [f64; SLIP_DIM] {
        let [x, y, theta, vx, vy, w] = state_on_constraints(&self.momentum, init, joint);
        [x, y, theta, vx, vy, w, 0.0, 0.0]
    }

    fn sample(&self, t: f64, st: &[f64; SLIP_DIM], joint: &JointState) -> Sample {
        let sol = self.solve(st, joint);
        let mut sample = mechanical_sample(
            &self.momentum,
            &self.constraints,
            t,
            st,
            joint,
            Mechanics {
                qdd: sol.qdd,
                multipliers: [sol.wheel[0].multiplier, sol.wheel[1].multiplier],
                tau: sol.tau,
                kinetic_energy: self.kinetic_energy(st, joint),
            },
        );
        sample.slip = Some(SlipSample {
            angle: [sol.wheel[0].angle, sol.wheel[1].angle],
            slip_speed: sol.lateral_speed,
            dissipated_energy: st[6],
            joint_work: st[7],
        });
        sample
    }

    fn rho(&self, st: &[f64; SLIP_DIM], joint: &JointState) -> f64 {
        let xi = se2::body_from_spatial(st[2], [st[3], st[4], st[5]]);
        self.momentum.rho(joint.phi, xi, joint.phi_dot)
    }

    fn rho_and_rate(&self, st: &[f64; SLIP_DIM], joint: &JointState) -> (f64, f64) {
        let qdd = self.solve(st, joint).qdd;
        self.momentum.rho_and_rate_from_full(
            st[2],
            [st[3], st[4], st[5]],
            qdd,
            joint.phi,
            joint.phi_dot,
            joint.phi_ddot,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAW: SlipLaw = SlipLaw::Linear {
        a: [0.05, 0.08],
        v_eps: 1e-9,
    };

    #[test]
    fn linear_force_is_the_rotated_constraint_force() {
        // Away from rest and with v_eps negligible, the force is -lambda
        // e_perp(alpha + delta) with tan delta = w/u and lambda = delta/a,
        // in the wheel frame where e(alpha) = (1, 0).
        let a = 0.05;
        for &(u, w) in &[
            (0.7, 0.2),
            (0.7, -0.3),
            (-0.4, 0.25),
            (-0.4, -0.1),
            (1e-3, 0.5),
        ] {
            let f = linear_force(a, 1e-12, u, w);
            let delta = (w / u).atan();
            assert!((f.angle - delta).abs() < 1e-14);
            let lambda = delta / a;
            // e_perp(delta) = (-sin delta, cos delta).
            let want = [lambda * delta.sin(), -lambda * delta.cos()];
            assert!((f.rolling - want[0]).abs() < 1e-9, "{u} {w}: {f:?}");
            assert!((f.lateral - want[1]).abs() < 1e-9, "{u} {w}: {f:?}");
            // The rotated constraint holds: e_perp(delta) . (u, w) = 0, and
            // the force is normal to the wheel velocity.
            assert!((-delta.sin() * u + delta.cos() * w).abs() < 1e-15);
            assert!((f.rolling * u + f.lateral * w).abs() < 1e-12);
        }
    }

    #[test]
    fn linear_force_is_continuous_where_the_skid_angle_jumps() {
        // At u = 0 the principal skid angle jumps from +pi/2 to -pi/2; the
        // force does not.
        let (a, w) = (0.1, 0.3);
        let left = linear_force(a, 1e-6, -1e-12, w);
        let right = linear_force(a, 1e-6, 1e-12, w);
        assert!((left.angle - right.angle).abs() > 3.0);
        assert!((left.rolling - right.rolling).abs() < 1e-9);
        assert!((left.lateral - right.lateral).abs() < 1e-9);
        assert!((right.rolling - FRAC_PI_2 / a).abs() < 1e-4);
        // And it goes to zero continuously at rest.
        let tiny = linear_force(a, 1e-3, 1e-9, -1e-9);
        assert!(tiny.rolling.hypot(tiny.lateral) < 1e-4);
    }

    #[test]
    fn linear_force_aids_slip_when_rolling_backwards() {
        // Rolling forwards the force opposes the lateral slip like a tyre;
        // rolling backwards the rotated line gives a force along it.
        let f = linear_force(0.05, 1e-9, 0.5, 0.1);
        assert!(f.lateral < 0.0);
        let b = linear_force(0.05, 1e-9, -0.5, 0.1);
        assert!(b.lateral > 0.0);
    }

    #[test]
    fn directional_law_is_the_rotated_constraint_with_delta_a_lambda_sign_u() {
        let a = 0.05;
        for &(u, w) in &[(0.7, 0.2), (0.7, -0.3), (-0.4, 0.25), (-0.4, -0.1)] {
            let f = linear_directional_force(a, 1e-12, u, w);
            let delta = (w / u).atan();
            // lambda from delta = a lambda sign(u); force -lambda e_perp(delta).
            let lambda = delta * u.signum() / a;
            assert!((f.multiplier - lambda).abs() < 1e-9, "{u} {w}: {f:?}");
            assert!((f.rolling - lambda * delta.sin()).abs() < 1e-9, "{u} {w}");
            assert!((f.lateral + lambda * delta.cos()).abs() < 1e-9, "{u} {w}");
            // Workless, and opposing the slip whichever way the wheel rolls.
            assert!((f.rolling * u + f.lateral * w).abs() < 1e-12);
            assert!(f.lateral * w < 0.0, "{u} {w}");
            // Rolling forwards it is the paper's law.
            if u > 0.0 {
                let p = linear_force(a, 1e-12, u, w);
                assert!((p.rolling - f.rolling).abs() < 1e-12);
                assert!((p.lateral - f.lateral).abs() < 1e-12);
            }
        }
        // Regularised: continuous through u = 0 and at rest, still workless.
        let (l, r) = (
            linear_directional_force(a, 1e-3, -1e-12, 0.3),
            linear_directional_force(a, 1e-3, 1e-12, 0.3),
        );
        assert!((l.rolling - r.rolling).abs() < 1e-6 && (l.lateral - r.lateral).abs() < 1e-6);
        let tiny = linear_directional_force(a, 1e-3, 1e-9, -1e-9);
        assert!(tiny.rolling.hypot(tiny.lateral) < 1e-4);
        for &(u, w) in &[(1e-4, 3e-4), (-2e-3, 1e-3), (0.0, 0.2)] {
            let f = linear_directional_force(a, 1e-3, u, w);
            assert!((f.rolling * u + f.lateral * w).abs() < 1e-12);
        }
    }

    #[test]
    fn pacejka_opposes_slip_both_ways_and_matches_its_stiffness() {
        let tyre = Surface::Dry.coefficients();
        let n = 9.81;
        for &(u, w) in &[
            (0.5, 0.01),
            (-0.5, 0.01),
            (0.5, -0.2),
            (-0.01, 0.3),
            (0.0, -0.1),
        ] {
            let f = pacejka_force(&tyre, n, 1e-3, u, w);
            assert!(f.lateral * w < 0.0, "{u} {w}");
            assert_eq!(f.rolling, 0.0);
        }
        // Small slip: -N B C D w/|u|.
        let f = pacejka_force(&tyre, n, 1e-9, 2.0, 1e-6);
        let lin = -n * tyre.cornering_stiffness() * 1e-6 / 2.0;
        assert!((f.lateral / lin - 1.0).abs() < 1e-6);
    }

    #[test]
    fn presets_are_valid_and_bad_coefficients_are_refused() {
        for s in Surface::ALL {
            s.coefficients().validate().unwrap();
            assert_eq!(s.as_str().parse::<Surface>().unwrap(), s);
        }
        assert!("gravel".parse::<Surface>().is_err());
        let mut t = Surface::Ice.coefficients();
        t.c = 3.5;
        assert_eq!(t.validate().unwrap_err().field, "C");
        t.c = 0.0;
        assert_eq!(t.validate().unwrap_err().field, "C");
        let bad = SlipLaw::Linear {
            a: [0.1, -1.0],
            v_eps: 1e-3,
        };
        assert_eq!(bad.validate().unwrap_err().field, "a2");
        let bad = SlipLaw::Linear {
            a: [0.1, 0.1],
            v_eps: 0.0,
        };
        assert_eq!(bad.validate().unwrap_err().field, "v_eps");
        let bad = SlipLaw::Pacejka {
            tyre: Surface::Dry.coefficients(),
            g: f64::NAN,
            v_eps: 1e-3,
        };
        assert_eq!(bad.validate().unwrap_err().field, "g");
    }

    #[test]
    fn accelerations_satisfy_the_lagrange_equations_with_the_wheel_forces() {
        // The generalised force of a wheel force F is J^T F with J the
        // wheel's velocity map: check against finite differences of the
        // wheel positions through the power F . v_i = Q . q_dot.
        let robot = Robot::new(1.2, 2.5, 0.7, 1.3, Some(0.3), Some(1.1)).unwrap();
        let model = SlipModel::new(&robot, LAW);
        let j = JointState {
            phi: 0.37,
            phi_dot: -0.8,
            phi_ddot: 1.9,
        };
        let st = [0.1, 0.2, 0.6, 0.3, -0.5, 0.4, 0.0, 0.0];
        let sol = model.solve(&st, &j);
        // Energy rate: d KE/dt = tau phi_dot - dissipation, evaluated from
        // the accelerations through the mass matrix.
        let k = model.inertia.shape(j.phi);
        let m = model.inertia.m;
        let (thd, pd) = (st[5], j.phi_dot);
        let dke = m * (st[3] * sol.qdd[0] + st[4] * sol.qdd[1])
            + k.s11 * thd * sol.qdd[2]
            + k.s12 * (sol.qdd[2] * pd + thd * j.phi_ddot)
            + k.s22 * pd * j.phi_ddot
            + 0.5 * pd * (k.ds11 * thd * thd + k.ds22 * pd * pd);
        assert!((dke - (sol.tau * pd - sol.dissipation)).abs() < 1e-12);
        assert!(sol.dissipation.abs() < 1e-12, "linear law is workless");
        // The wheel speeds are those of the constraint module.
        let lat = model
            .constraints
            .residual(st[2], j.phi, [st[3], st[4], st[5]], j.phi_dot);
        let roll = model
            .constraints
            .rolling(st[2], j.phi, [st[3], st[4], st[5]], j.phi_dot);
        for i in 0..2 {
            assert!((sol.lateral_speed[i] - lat[i]).abs() < 1e-14);
            assert!((sol.rolling_speed[i] - roll[i]).abs() < 1e-14);
        }
    }
}
