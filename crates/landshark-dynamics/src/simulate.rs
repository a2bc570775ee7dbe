//! A whole simulation: robot, gait, model choice and output grid, producing
//! one [`Sample`] per output instant.
//!
//! Output instants are `t = k output_dt` (computed as `k * dt`, never by
//! accumulation) and a final row at exactly `t_end`. Samples are read off
//! the integrator's dense output, so the output grid never changes the
//! trajectory. At a gait switch the sample shows the state just after the
//! switch (right-continuous), like the gait itself.

use std::fmt;
use std::str::FromStr;

use crate::constraints::Constraints;
use crate::error::SimError;
use crate::full::{FullModel, FULL_DIM};
use crate::gait::{Gait, JointState};
use crate::integrate::{check_rtol, Dynamics, Flow, Observer, Scales, Stats, Step, Tolerance};
use crate::momentum::Momentum;
use crate::params::Robot;
use crate::reduced::{ReducedModel, REDUCED_DIM};
use crate::se2;
use crate::slip::{SlipLaw, SlipModel};
use crate::stiff::Method;

/// Which equations to integrate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelKind {
    /// Euler-Lagrange equations with Lagrange multipliers (6 states).
    Full,
    /// Reconstruction equation and scaled momentum (4 states).
    Reduced,
    /// Euler-Lagrange equations with a wheel slip law in place of the
    /// ideal constraints (7 states, see [`crate::slip`]).
    Slip(SlipLaw),
}

// Validated slip parameters are finite and positive, so `==` is an
// equivalence on them and equal values have equal bits to hash.
impl Eq for ModelKind {}

impl std::hash::Hash for ModelKind {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        self.as_str().hash(h);
        if let ModelKind::Slip(law) = self {
            let bits: Vec<u64> = match law {
                SlipLaw::Linear { a, v_eps } | SlipLaw::LinearDirectional { a, v_eps } => {
                    vec![a[0].to_bits(), a[1].to_bits(), v_eps.to_bits()]
                }
                SlipLaw::Pacejka { tyre, g, v_eps } => [tyre.b, tyre.c, tyre.d, tyre.e, *g, *v_eps]
                    .iter()
                    .map(|v| v.to_bits())
                    .collect(),
            };
            bits.hash(h);
        }
    }
}

/// Something to do with whichever model a [`ModelKind`] names. This is the
/// one place where a kind becomes a concrete model
/// ([`ModelKind::with_model`]); simulation, stopping and the sweep's cells
/// all go through it.
pub trait ModelTask {
    /// What the task gives.
    type Output;
    /// The task on one concrete model.
    fn run<const N: usize, P: Probe<N>>(self, model: &P) -> Self::Output;
}

impl ModelKind {
    /// The name used in specs and output files (`full`, `reduced`).
    pub fn as_str(&self) -> &'static str {
        match self {
            ModelKind::Full => "full",
            ModelKind::Reduced => "reduced",
            ModelKind::Slip(law) => law.name(),
        }
    }

    /// Runs `task` with this kind's model of `robot`.
    pub fn with_model<T: ModelTask>(&self, robot: &Robot, task: T) -> T::Output {
        match self {
            ModelKind::Full => task.run(&FullModel::new(robot)),
            ModelKind::Reduced => task.run(&ReducedModel::new(robot)),
            ModelKind::Slip(law) => task.run(&SlipModel::new(robot, *law)),
        }
    }

    /// The slip law, if any.
    pub fn slip(&self) -> Option<&SlipLaw> {
        match self {
            ModelKind::Slip(law) => Some(law),
            _ => None,
        }
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for ModelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "full" => Ok(ModelKind::Full),
            "reduced" => Ok(ModelKind::Reduced),
            other => Err(format!(
                "unknown model \"{other}\"; use \"full\" (Euler-Lagrange with multipliers) or \"reduced\" (scaled momentum)"
            )),
        }
    }
}

/// Initial pose and scaled momentum. The group velocity follows from the
/// constraints, `phi_dot(0)` and `rho`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Initial {
    /// x of the centre of mass (m).
    pub x: f64,
    /// y of the centre of mass (m).
    pub y: f64,
    /// Heading of the links' bisector (rad).
    pub theta: f64,
    /// Scaled nonholonomic momentum (kg m/s).
    pub rho: f64,
}

/// Everything needed to run one trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// The robot.
    pub robot: Robot,
    /// The joint's schedule.
    pub gait: Gait,
    /// End time (s).
    pub t_end: f64,
    /// Which model to integrate.
    pub model: ModelKind,
    /// Interval between output samples (s).
    pub output_dt: f64,
    /// Relative tolerance, within [`crate::integrate::RTOL_RANGE`].
    pub rtol: f64,
    /// The state at `t = 0`.
    pub initial: Initial,
    /// The integration method ([`Method::Auto`]: DOP853 for the ideal
    /// models and the direction-aware law, BDF under the other slip laws).
    pub method: Method,
}

/// What a slip model reports besides the ideal model's columns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SlipSample {
    /// Skid angles (linear law) or slip angles (Pacejka) of the wheel pairs
    /// of link 1 (`delta`) and link 2 (`gamma`), rad.
    pub angle: [f64; 2],
    /// Lateral speeds of the wheel pairs along their axles (m/s).
    pub slip_speed: [f64; 2],
    /// Energy dissipated by the wheels since the start (J).
    pub dissipated_energy: f64,
    /// Work done by the joint since the start, `int tau phi_dot dt` (J).
    pub joint_work: f64,
}

/// One output row (its columns: `landshark_store::trajectory::TRAJECTORY`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// x of the centre of mass (m).
    pub x: f64,
    /// y of the centre of mass (m).
    pub y: f64,
    /// Heading of the links' bisector (rad).
    pub theta: f64,
    /// Joint angle: half the angle between the links (rad).
    pub phi: f64,
    /// Joint rate (rad/s).
    pub phi_dot: f64,
    /// Body velocity (eq. 17).
    pub xi: [f64; 3],
    /// Scaled nonholonomic momentum (kg m/s).
    pub rho: f64,
    /// Its rate (kg m/s^2): measured from the full model's accelerations, or eq. 24 for the reduced model.
    pub rho_dot: f64,
    /// The Lagrange multipliers of the two wheel constraints (N).
    pub multipliers: [f64; 2],
    /// Joint torque (N m).
    pub tau: f64,
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Position of the revolute joint (the paper's "linkage point").
    pub joint: [f64; 2],
    /// Slip models only.
    pub slip: Option<SlipSample>,
}

impl Sample {
    /// Centre-of-mass velocity in the plane.
    pub fn velocity(&self) -> [f64; 2] {
        let v = se2::spatial_from_body(self.theta, self.xi);
        [v[0], v[1]]
    }
}

/// A model whose states can be started and reported as [`Sample`]s.
pub trait Probe<const N: usize>: Dynamics<N> {
    /// The state at rest in the fibre with the given pose and momentum.
    fn initial_state(&self, init: &Initial, joint: &JointState) -> [f64; N];
    /// The full report of one state.
    fn sample(&self, t: f64, state: &[f64; N], joint: &JointState) -> Sample;
    /// `rho` of a state (cheaper than a full sample).
    fn rho(&self, state: &[f64; N], joint: &JointState) -> f64;
    /// `(rho, rho_dot)` of a state: for the full model `rho_dot` is measured
    /// from its accelerations, for the reduced model it is eq. 24.
    fn rho_and_rate(&self, state: &[f64; N], joint: &JointState) -> (f64, f64);

    /// `(rho, rho_dot)` at the state moved onto the constraints first. The
    /// integrated state drifts off them by the integration error, and
    /// rho_dot, a difference of large terms, amplifies that drift about a
    /// thousandfold (measured: 8.6e-6 of its natural scale at rtol 1e-8,
    /// 1.6e-14 after the projection). The sweep's sign classification uses
    /// this.
    fn rho_and_rate_on_constraints(&self, state: &[f64; N], joint: &JointState) -> (f64, f64) {
        self.rho_and_rate(state, joint)
    }
}

/// Position of the joint: `X + mu1 L1 e(alpha) - mu2 L2 e(beta)`.
pub(crate) fn joint_position(
    c: &crate::constraints::Constraints,
    x: f64,
    y: f64,
    theta: f64,
    phi: f64,
) -> [f64; 2] {
    let (sa, ca) = (theta - phi).sin_cos();
    let (sb, cb) = (theta + phi).sin_cos();
    [
        x + c.mu1 * c.l1 * ca - c.mu2 * c.l2 * cb,
        y + c.mu1 * c.l1 * sa - c.mu2 * c.l2 * sb,
    ]
}

/// What a model whose state begins with `(x, y, theta, x_dot, y_dot,
/// theta_dot)` contributes to a [`Sample`] beyond its state: the full and
/// the slip model share the rest of the sample.
pub(crate) struct Mechanics {
    /// `(x_ddot, y_ddot, theta_ddot)`.
    pub qdd: [f64; 3],
    /// The wheel pairs' multipliers (or lateral forces under slip).
    pub multipliers: [f64; 2],
    /// Joint torque.
    pub tau: f64,
    /// Kinetic energy.
    pub kinetic_energy: f64,
}

/// The [`Sample`] of a state `st` whose first six components are
/// `(x, y, theta, x_dot, y_dot, theta_dot)`; rho and rho_dot are measured
/// from the state and `m.qdd` with the ideal definition of rho.
pub(crate) fn mechanical_sample(
    momentum: &Momentum,
    constraints: &Constraints,
    t: f64,
    st: &[f64],
    joint: &JointState,
    m: Mechanics,
) -> Sample {
    let v = [st[3], st[4], st[5]];
    let (rho, rho_dot) =
        momentum.rho_and_rate_from_full(st[2], v, m.qdd, joint.phi, joint.phi_dot, joint.phi_ddot);
    Sample {
        t,
        x: st[0],
        y: st[1],
        theta: st[2],
        phi: joint.phi,
        phi_dot: joint.phi_dot,
        xi: se2::body_from_spatial(st[2], v),
        rho,
        rho_dot,
        multipliers: m.multipliers,
        tau: m.tau,
        kinetic_energy: m.kinetic_energy,
        joint: joint_position(constraints, st[0], st[1], st[2], joint.phi),
        slip: None,
    }
}

/// `(x, y, theta, x_dot, y_dot, theta_dot)` on the ideal constraints with
/// scaled momentum `init.rho`: where the full and the slip model start.
pub(crate) fn state_on_constraints(
    momentum: &Momentum,
    init: &Initial,
    joint: &JointState,
) -> [f64; 6] {
    let xi = momentum.reconstruct(joint.phi, joint.phi_dot, init.rho);
    let v = se2::spatial_from_body(init.theta, xi);
    [init.x, init.y, init.theta, v[0], v[1], v[2]]
}

fn sample_from_full(
    full: &FullModel,
    t: f64,
    st: &[f64; FULL_DIM],
    joint: &JointState,
    rho_dot_override: Option<f64>,
) -> Sample {
    let sol = full.solve(st, joint);
    let mut sample = mechanical_sample(
        &full.momentum,
        &full.constraints,
        t,
        st,
        joint,
        Mechanics {
            qdd: sol.qdd,
            multipliers: sol.multipliers,
            tau: sol.tau,
            kinetic_energy: full.kinetic_energy(st, joint),
        },
    );
    if let Some(r) = rho_dot_override {
        sample.rho_dot = r;
    }
    sample
}

impl Probe<FULL_DIM> for FullModel {
    fn initial_state(&self, init: &Initial, joint: &JointState) -> [f64; FULL_DIM] {
        state_on_constraints(&self.momentum, init, joint)
    }

    fn sample(&self, t: f64, st: &[f64; FULL_DIM], joint: &JointState) -> Sample {
        sample_from_full(self, t, st, joint, None)
    }

    fn rho(&self, st: &[f64; FULL_DIM], joint: &JointState) -> f64 {
        let xi = se2::body_from_spatial(st[2], [st[3], st[4], st[5]]);
        self.momentum.rho(joint.phi, xi, joint.phi_dot)
    }

    fn rho_and_rate_on_constraints(&self, st: &[f64; FULL_DIM], joint: &JointState) -> (f64, f64) {
        // The kinetic-energy-metric projection (the impulse balance with no
        // change of the joint rate), then rho_and_rate, in one pass.
        FullModel::rho_and_rate_on_constraints(self, st, joint)
    }

    fn rho_and_rate(&self, st: &[f64; FULL_DIM], joint: &JointState) -> (f64, f64) {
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

impl ReducedModel {
    /// The full-model state with the same configuration and velocity.
    pub fn to_full(&self, st: &[f64; REDUCED_DIM], joint: &JointState) -> [f64; FULL_DIM] {
        let xi = self.body_velocity(st, joint);
        let v = se2::spatial_from_body(st[2], xi);
        [st[0], st[1], st[2], v[0], v[1], v[2]]
    }
}

impl Probe<REDUCED_DIM> for ReducedModel {
    fn initial_state(&self, init: &Initial, _joint: &JointState) -> [f64; REDUCED_DIM] {
        [init.x, init.y, init.theta, init.rho]
    }

    /// `rho` is the state itself and `rho_dot` is the reduced model's own
    /// (eq. 24); multipliers and torque are those the full model needs to
    /// follow the same motion.
    fn sample(&self, t: f64, st: &[f64; REDUCED_DIM], joint: &JointState) -> Sample {
        let full = self.to_full(st, joint);
        let mut s = sample_from_full(&self.full, t, &full, joint, Some(self.rho_dot(joint)));
        s.rho = st[3];
        s
    }

    fn rho(&self, st: &[f64; REDUCED_DIM], _joint: &JointState) -> f64 {
        st[3]
    }

    fn rho_and_rate(&self, st: &[f64; REDUCED_DIM], joint: &JointState) -> (f64, f64) {
        (st[3], self.rho_dot(joint))
    }
}

/// Most output rows of one simulation: 10^7 rows of 17 f64 columns are
/// about 1.4 GB before compression, the most a trajectory file should be.
pub const MAX_OUTPUT_ROWS: u64 = 10_000_000;

/// Longest simulated time (s): about 12 days of motion, far beyond any
/// gait's transient, and a bound on the integrator's work.
pub const MAX_T_END: f64 = 1e6;

/// The output grid: `k dt` for `k dt < t_end` (up to a sliver), then `t_end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputGrid {
    /// Interval between instants (s).
    pub dt: f64,
    /// The last instant (s).
    pub t_end: f64,
    /// Number of regular instants `k dt` before `t_end`.
    regular: u64,
}

impl OutputGrid {
    /// The grid for `dt` and `t_end`, both checked.
    pub fn new(dt: f64, t_end: f64) -> Result<Self, SimError> {
        if !(t_end.is_finite() && t_end > 0.0) {
            return Err(SimError::BadEnd(t_end));
        }
        if t_end > MAX_T_END {
            return Err(SimError::EndTooLate {
                t_end,
                max: MAX_T_END,
            });
        }
        if !(dt.is_finite() && dt > 0.0 && dt <= t_end) {
            return Err(SimError::BadOutputDt { dt, t_end });
        }
        // An instant within 1e-9 dt of t_end is t_end itself. In f64 first:
        // the count of a tiny dt does not fit a u64.
        let regular = (t_end / dt - 1e-9).ceil().max(1.0);
        if regular + 1.0 > MAX_OUTPUT_ROWS as f64 {
            return Err(SimError::TooManyRows {
                dt,
                t_end,
                rows: regular + 1.0,
                max: MAX_OUTPUT_ROWS,
                min_dt: t_end / (MAX_OUTPUT_ROWS - 1) as f64,
            });
        }
        let regular = regular as u64;
        Ok(Self { dt, t_end, regular })
    }

    /// Total number of rows.
    pub fn len(&self) -> u64 {
        self.regular + 1
    }

    /// Never: the grid always holds `t_end`.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The `k`-th output instant.
    pub fn time(&self, k: u64) -> f64 {
        if k >= self.regular {
            self.t_end
        } else {
            k as f64 * self.dt
        }
    }
}

/// Observer that emits samples on the output grid.
struct Sampler<'a, P, F> {
    probe: &'a P,
    gait: &'a Gait,
    grid: OutputGrid,
    next: u64,
    segment: usize,
    sink: F,
}

impl<const N: usize, P: Probe<N>, F: FnMut(&Sample)> Observer<N> for Sampler<'_, P, F> {
    fn segment_start(&mut self, t: f64, state: &[f64; N], segment: usize) -> Flow {
        self.segment = segment;
        while self.next < self.grid.len() && self.grid.time(self.next) <= t {
            let tk = self.grid.time(self.next);
            let joint = self.gait.segments()[segment].waveform.eval(tk);
            (self.sink)(&self.probe.sample(tk, state, &joint));
            self.next += 1;
        }
        Flow::Continue
    }

    fn step(&mut self, step: &mut Step<'_, N>) -> Flow {
        let waveform = self.gait.segments()[step.segment].waveform;
        // Strictly before the step end: an instant on the end belongs to the
        // next step, segment start, or the final row.
        while self.next < self.grid.len() && self.grid.time(self.next) < step.t {
            let tk = self.grid.time(self.next);
            let y = step.dense.at(tk);
            (self.sink)(&self.probe.sample(tk, &y, &waveform.eval(tk)));
            self.next += 1;
        }
        Flow::Continue
    }
}

/// Summary of a finished simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// Samples written.
    pub rows: u64,
    /// Work done by the integrator.
    pub stats: Stats,
    /// The last sample (at `t_end`).
    pub last: Sample,
}

impl Simulation {
    /// Checks the parts that the constructors of robot and gait do not.
    pub fn validate(&self) -> Result<OutputGrid, SimError> {
        let grid = OutputGrid::new(self.output_dt, self.t_end)?;
        check_rtol(self.rtol)?;
        if let Some(law) = self.model.slip() {
            law.validate()?;
        }
        Ok(grid)
    }

    /// Runs the simulation, handing every sample to `sink` in time order.
    pub fn run(&self, sink: impl FnMut(&Sample)) -> Result<RunSummary, SimError> {
        struct Run<'a, F> {
            sim: &'a Simulation,
            sink: F,
        }
        impl<F: FnMut(&Sample)> ModelTask for Run<'_, F> {
            type Output = Result<RunSummary, SimError>;
            fn run<const N: usize, P: Probe<N>>(self, model: &P) -> Self::Output {
                self.sim.run_with(model, self.sink)
            }
        }
        self.model.with_model(&self.robot, Run { sim: self, sink })
    }

    /// Runs and collects all samples.
    pub fn samples(&self) -> Result<Vec<Sample>, SimError> {
        let mut out = Vec::new();
        self.run(|s| out.push(*s))?;
        Ok(out)
    }

    fn run_with<const N: usize, P: Probe<N>>(
        &self,
        probe: &P,
        mut sink: impl FnMut(&Sample),
    ) -> Result<RunSummary, SimError> {
        let grid = self.validate()?;
        let tol = Tolerance::for_model(probe, self.rtol, &Scales::new(&self.robot, &self.gait))?;
        let joint0 = self.gait.eval(0.0);
        let y0 = probe.initial_state(&self.initial, &joint0);
        let mut rows = 0u64;
        let mut last = Sample::default();
        let mut counting = |s: &Sample| {
            rows += 1;
            last = *s;
            sink(s);
        };
        let mut sampler = Sampler {
            probe,
            gait: &self.gait,
            grid,
            next: 0,
            segment: 0,
            sink: &mut counting,
        };
        let end = self.method.for_model(&self.model).integrate(
            probe,
            &self.gait,
            (0.0, y0),
            self.t_end,
            &tol,
            &mut sampler,
        )?;
        // The final row(s) at t_end, from the exact end state.
        let seg = sampler.segment;
        while sampler.next < grid.len() {
            let tk = grid.time(sampler.next);
            let joint = self.gait.segments()[seg].waveform.eval(tk);
            (sampler.sink)(&probe.sample(tk, &end.state, &joint));
            sampler.next += 1;
        }
        Ok(RunSummary {
            rows,
            stats: end.stats,
            last,
        })
    }
}

#[cfg(test)]
mod output_grid_tests {
    use super::*;

    #[test]
    fn a_count_just_past_the_limit_is_told_whole() {
        let e = OutputGrid::new(6.0 / MAX_OUTPUT_ROWS as f64, 6.0).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains(&format!("{} output rows", MAX_OUTPUT_ROWS + 1)),
            "{text}"
        );
        let huge = OutputGrid::new(1e-300, 6.0).unwrap_err().to_string();
        assert!(huge.contains("6.000e300 output rows"), "{huge}");
    }

    #[test]
    fn rows_are_bounded_and_never_wrap() {
        // Tiny steps used to saturate the u64 count and wrap to 0 rows.
        for dt in [1e-17, 1e-19, 1e-20, 1e-300, 5e-324] {
            match OutputGrid::new(dt, 6.0) {
                Err(SimError::TooManyRows {
                    rows, max, min_dt, ..
                }) => {
                    assert!(rows > max as f64 && min_dt > 0.0, "{dt}");
                    let g = OutputGrid::new(min_dt, 6.0).unwrap();
                    assert!(g.len() <= max, "the suggested output_dt is accepted");
                }
                other => panic!("output_dt {dt}: {other:?}"),
            }
        }
        let g = OutputGrid::new(0.01, 6.0).unwrap();
        assert_eq!(g.len(), 601);
        assert_eq!(g.time(g.len() - 1), 6.0);
        assert!(matches!(
            OutputGrid::new(1.0, 1e9),
            Err(SimError::EndTooLate { .. })
        ));
        assert!(matches!(
            OutputGrid::new(1.0, 1e308),
            Err(SimError::EndTooLate { .. })
        ));
    }
}
