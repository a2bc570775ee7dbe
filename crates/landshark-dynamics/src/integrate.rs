//! Integration of a model along a gait, segment by segment.
//!
//! The problem (a [`Dynamics`] and a [`Gait`]) is kept apart from the method
//! (DOP853 in [`crate::dop853`]; `docs/design.md` says why it is not a
//! crate's). The driver stops exactly at every gait switch, lets the model apply
//! its jump condition there, and restarts the method; after every accepted
//! step it hands an [`Observer`] the step and its dense interpolant. Output
//! sampling, statistics and event location are observers, so they never
//! change the steps the integrator takes: the trajectory is the same whatever
//! is recorded from it.

use std::marker::PhantomData;

use crate::dop853::{Attempt, Dop853, Rhs, StepError};
use crate::error::SimError;
use crate::gait::{Gait, JointState, Waveform};

/// A model that can be integrated along a gait.
pub trait Dynamics<const N: usize>: Sync {
    /// What the right-hand side needs from the prescribed joint alone. The
    /// joint is a function of time, so the integrator computes these for all
    /// stages of a step ahead of the state-dependent work.
    type JointTerms: Copy;

    /// The joint-only terms at `joint`.
    fn joint_terms(&self, joint: &JointState) -> Self::JointTerms;

    /// Time derivative of the state, given the joint terms.
    fn rhs_terms(&self, state: &[f64; N], terms: &Self::JointTerms) -> [f64; N];

    /// The state right after the joint rate jumps at a gait switch.
    fn on_switch(&self, state: &[f64; N], before: &JointState, after: &JointState) -> [f64; N];

    /// Absolute tolerances per component for relative tolerance `rtol`,
    /// from the problem's natural scales (so that scaling the robot scales
    /// the error control with it).
    fn absolute_tolerance(&self, rtol: f64, scales: &Scales) -> [f64; N];
}

/// An integration method: steps one at a time towards an end, with a dense
/// interpolant on the last accepted step. The driver ([`integrate_with`])
/// owns segments, switches and observers; a method owns only its steps, so
/// a second method (a stiff one for the slip models, see `docs/design.md`)
/// plugs in here without touching models or observers.
pub trait Stepper<const N: usize>: Sized {
    /// A method positioned at `(t0, y0)`, heading for `t_end`.
    fn start(rhs: &impl Rhs<N>, t0: f64, y0: [f64; N], t_end: f64, tol: &Tolerance<N>) -> Self;
    /// Attempts one step, landing exactly on `t_end` when close.
    fn step(&mut self, rhs: &impl Rhs<N>, t_end: f64) -> Result<Attempt, StepError>;
    /// Time reached.
    fn t(&self) -> f64;
    /// Start of the last accepted step.
    fn t_prev(&self) -> f64;
    /// State at [`Stepper::t`].
    fn y(&self) -> &[f64; N];
    /// The state at `t` in `[t_prev, t]` of the last accepted step.
    fn dense(&mut self, rhs: &impl Rhs<N>, t: f64) -> [f64; N];
    /// [`Dense::hermite_at`] on the last accepted step.
    fn hermite(&self, t: f64) -> [f64; N];
    /// Work done so far.
    fn stats(&self) -> Stats;
}

impl<const N: usize> Stepper<N> for Dop853<N> {
    fn start(rhs: &impl Rhs<N>, t0: f64, y0: [f64; N], t_end: f64, tol: &Tolerance<N>) -> Self {
        Dop853::new(rhs, t0, y0, t_end, tol.rtol, tol.atol, tol.max_steps)
    }
    #[inline]
    fn step(&mut self, rhs: &impl Rhs<N>, t_end: f64) -> Result<Attempt, StepError> {
        Dop853::step(self, rhs, t_end)
    }
    #[inline]
    fn t(&self) -> f64 {
        Dop853::t(self)
    }
    #[inline]
    fn t_prev(&self) -> f64 {
        Dop853::t_prev(self)
    }
    #[inline]
    fn y(&self) -> &[f64; N] {
        Dop853::y(self)
    }
    #[inline]
    fn dense(&mut self, rhs: &impl Rhs<N>, t: f64) -> [f64; N] {
        Dop853::dense(self, rhs, t)
    }
    #[inline]
    fn hermite(&self, t: f64) -> [f64; N] {
        Dop853::hermite(self, t)
    }
    fn stats(&self) -> Stats {
        Stats {
            accepted: self.accepted,
            rejected: self.rejected,
            evaluations: self.evaluations,
        }
    }
}

/// Natural scales of a problem, used for absolute tolerances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    /// A length (m): `L1 + L2`.
    pub length: f64,
    /// A rate (1/s): the largest `|amplitude omega|` of the gait, or 1.
    pub rate: f64,
    /// A mass (kg): `M1 + M2`.
    pub mass: f64,
}

impl Scales {
    /// The scales of `robot` driven by `gait`.
    pub fn new(robot: &crate::params::Robot, gait: &Gait) -> Self {
        let rate = gait
            .segments()
            .iter()
            .map(|s| match s.waveform {
                Waveform::Sinusoid {
                    amplitude, omega, ..
                } => (amplitude * omega).abs(),
                Waveform::Hold { .. } => 0.0,
            })
            .fold(0.0, f64::max);
        Self {
            length: robot.l1 + robot.l2,
            rate: if rate > 0.0 { rate } else { 1.0 },
            mass: robot.total_mass(),
        }
    }
}

/// Error-control settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance<const N: usize> {
    /// Relative tolerance, within [`RTOL_RANGE`].
    pub rtol: f64,
    /// Absolute tolerance per state component.
    pub atol: [f64; N],
    /// Steps allowed per gait segment before giving up.
    pub max_steps: usize,
}

/// The relative tolerances the integrator honours, the one range every spec
/// accepts (the simulate spec, the sweep spec and [`Tolerance::for_model`]).
/// Measured (`dop853::tests::honours_the_tightest_accepted_tolerance`): on a
/// smooth test problem the global error stays at 0.9 rtol down to 1e-14 and
/// is 2.6 rtol at 1e-15, where f64 roundoff (2.2e-16) takes over.
pub const RTOL_RANGE: (f64, f64) = (1e-14, 1e-2);

/// Checks a relative tolerance against [`RTOL_RANGE`].
pub fn check_rtol(rtol: f64) -> Result<f64, SimError> {
    let (lo, hi) = RTOL_RANGE;
    if !rtol.is_finite() || !(lo..=hi).contains(&rtol) {
        return Err(SimError::Tolerance(format!(
            "rtol = {} is outside [{lo:e}, {hi:e}]; use e.g. 1e-8 for sweeps, 1e-10 for reference runs",
            crate::error::Num(rtol)
        )));
    }
    Ok(rtol)
}

impl<const N: usize> Tolerance<N> {
    /// `rtol` with the model's absolute tolerances for `scales`.
    pub fn for_model<D: Dynamics<N>>(
        model: &D,
        rtol: f64,
        scales: &Scales,
    ) -> Result<Self, SimError> {
        let rtol = check_rtol(rtol)?;
        Ok(Self {
            rtol,
            atol: model.absolute_tolerance(rtol, scales),
            max_steps: 5_000_000,
        })
    }
}

/// What an observer wants after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Flow {
    /// Go on integrating.
    Continue,
    /// End the integration at this time (inside the step just taken).
    StopAt(f64),
}

/// Dense output of the step just taken.
pub trait Dense<const N: usize> {
    /// The state at `t` in `[t_prev, t]` of the current step.
    fn at(&mut self, t: f64) -> [f64; N];

    /// The state at `t` in `[t_prev, t]` from the cubic Hermite interpolant
    /// of the step's two ends (states and derivatives): third order, so
    /// about `h^4 |y''''| / 384` from the trajectory, but free where the
    /// method has both derivatives at hand, as DOP853 has (its own dense
    /// output costs three more evaluations a step). For reads that do not
    /// need the method's accuracy. The default is [`Dense::at`].
    fn hermite_at(&mut self, t: f64) -> [f64; N] {
        self.at(t)
    }
}

/// The cubic Hermite interpolant at `s = (t - t_prev) / h` of a step of
/// length `h` from `(y0, f0)` to `(y1, f1)`, in the operations of DOP853's
/// dense output without its last term (so the scalar and the batched
/// integrators give the same bits).
#[inline(always)]
pub(crate) fn hermite<const N: usize>(
    s: f64,
    h: f64,
    (y0, f0): (&[f64; N], &[f64; N]),
    (y1, f1): (&[f64; N], &[f64; N]),
) -> [f64; N] {
    std::array::from_fn(|i| hermite_component(s, h, (y0[i], f0[i]), (y1[i], f1[i])))
}

/// Where `t` lies in the step `[t_prev, t_prev + h]`, as a fraction of it
/// (0 for a step of no length), for both dense outputs of the scalar and
/// the batched integrators.
#[inline(always)]
pub(crate) fn step_fraction(t: f64, t_prev: f64, h: f64) -> f64 {
    if h != 0.0 {
        (t - t_prev) / h
    } else {
        0.0
    }
}

/// One component of [`hermite`] (the batched integrator reads its lanes'
/// components in place with it).
#[inline(always)]
pub(crate) fn hermite_component(s: f64, h: f64, (y0, f0): (f64, f64), (y1, f1): (f64, f64)) -> f64 {
    let s1 = 1.0 - s;
    let ydiff = y1 - y0;
    let bspl = h * f0 - ydiff;
    let c3 = ydiff - h * f1 - bspl;
    y0 + s * (ydiff + s1 * (bspl + s * c3))
}

/// One accepted step.
pub struct Step<'a, const N: usize> {
    /// Index of the gait segment in force.
    pub segment: usize,
    /// Time at the start of the step.
    pub t_prev: f64,
    /// Time at the end of the step.
    pub t: f64,
    /// State at `t`.
    pub state: [f64; N],
    /// The state anywhere inside the step.
    pub dense: &'a mut dyn Dense<N>,
}

/// Receives the trajectory as it is computed.
pub trait Observer<const N: usize> {
    /// At the start and after every switch, with the post-jump state. The
    /// joint is that of segment `segment` at `t`.
    fn segment_start(&mut self, _t: f64, _state: &[f64; N], _segment: usize) -> Flow {
        Flow::Continue
    }

    /// After every accepted step.
    fn step(&mut self, step: &mut Step<'_, N>) -> Flow;

    /// Whether [`Observer::step`] will read the dense output of the step
    /// that ends at `t`. Only a hint, but a true one saves time: the
    /// batched integrator ([`crate::lanes`]) then prepares the dense output
    /// of all its lanes at once, in its vector code, instead of on the
    /// first read. The default says yes.
    fn wants_dense(&self, _t: f64) -> bool {
        true
    }
}

/// An observer that records nothing.
pub struct NoObserver;

impl<const N: usize> Observer<N> for NoObserver {
    fn step(&mut self, _step: &mut Step<'_, N>) -> Flow {
        Flow::Continue
    }

    fn wants_dense(&self, _t: f64) -> bool {
        false
    }
}

/// Work done by the integrator.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
}

/// Where the integration ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Integrated<const N: usize> {
    /// Time reached.
    pub t: f64,
    /// State at `t`.
    pub state: [f64; N],
    /// True when an observer asked to stop before `t_end`.
    pub stopped: bool,
    /// Work done.
    pub stats: Stats,
}

/// One gait segment's right-hand side: the joint (a function of time only)
/// is the auxiliary part.
struct SegmentRhs<'a, D> {
    model: &'a D,
    waveform: Waveform,
}

impl<const N: usize, D: Dynamics<N>> Rhs<N> for SegmentRhs<'_, D> {
    type Aux = D::JointTerms;

    #[inline(always)]
    fn aux(&self, t: f64) -> Self::Aux {
        self.model.joint_terms(&self.waveform.eval(t))
    }

    #[inline]
    fn eval(&self, aux: &Self::Aux, y: &[f64; N]) -> [f64; N] {
        self.model.rhs_terms(y, aux)
    }
}

struct MethodDense<'a, S, F> {
    method: &'a mut S,
    rhs: &'a F,
}

impl<const N: usize, S: Stepper<N>, F: Rhs<N>> Dense<N> for MethodDense<'_, S, F> {
    #[inline]
    fn at(&mut self, t: f64) -> [f64; N] {
        let t = t.clamp(self.method.t_prev(), self.method.t());
        self.method.dense(self.rhs, t)
    }

    #[inline]
    fn hermite_at(&mut self, t: f64) -> [f64; N] {
        let t = t.clamp(self.method.t_prev(), self.method.t());
        self.method.hermite(t)
    }
}

/// Integrates `model` along `gait` from `(t0, y0)` to `t_end` with DOP853.
pub fn integrate<const N: usize, D: Dynamics<N>, O: Observer<N>>(
    model: &D,
    gait: &Gait,
    start: (f64, [f64; N]),
    t_end: f64,
    tol: &Tolerance<N>,
    observer: &mut O,
) -> Result<Integrated<N>, SimError> {
    integrate_with::<Dop853<N>, N, D, O>(model, gait, start, t_end, tol, observer)
}

/// Integrates `model` along `gait` from `(t0, y0)` to `t_end` with the
/// stepper `S`.
pub fn integrate_with<S: Stepper<N>, const N: usize, D: Dynamics<N>, O: Observer<N>>(
    model: &D,
    gait: &Gait,
    start: (f64, [f64; N]),
    t_end: f64,
    tol: &Tolerance<N>,
    observer: &mut O,
) -> Result<Integrated<N>, SimError> {
    integrate_using(
        &Stepping::<S>(PhantomData),
        model,
        gait,
        start,
        t_end,
        tol,
        observer,
    )
}

/// A method that integrates one gait segment, handing the observer every
/// accepted step. This is the seam between the driver ([`integrate_using`]:
/// segments, switches) and a method. A [`Stepper`] is one through
/// [`Stepping`]; a method whose solver borrows its problem (diffsol's BDF,
/// [`crate::stiff::Bdf`]) cannot be an owned [`Stepper`] and implements
/// this directly, its solver living inside the call.
pub trait SegmentMethod<const N: usize> {
    /// Integrates `rhs` from `start` to `t1`, handing `observer` every
    /// accepted step of segment `segment`, and adds the work to `stats`.
    #[allow(clippy::too_many_arguments)]
    fn integrate_segment<R: Rhs<N>, O: Observer<N>>(
        &self,
        rhs: &R,
        start: (f64, [f64; N]),
        t1: f64,
        tol: &Tolerance<N>,
        segment: usize,
        observer: &mut O,
        stats: &mut Stats,
    ) -> Result<SegmentEnd<N>, SimError>;
}

/// The [`SegmentMethod`] of a [`Stepper`].
pub struct Stepping<S>(pub PhantomData<S>);

impl<S> Default for Stepping<S> {
    fn default() -> Self {
        Self(PhantomData)
    }
}

/// Integrates `model` along `gait` from `(t0, y0)` to `t_end` with the
/// segment method `method`.
pub fn integrate_using<M: SegmentMethod<N>, const N: usize, D: Dynamics<N>, O: Observer<N>>(
    method: &M,
    model: &D,
    gait: &Gait,
    (t0, y0): (f64, [f64; N]),
    t_end: f64,
    tol: &Tolerance<N>,
    observer: &mut O,
) -> Result<Integrated<N>, SimError> {
    if !t_end.is_finite() || t_end <= t0 {
        return Err(SimError::BadEnd(t_end));
    }
    let mut stats = Stats::default();
    let mut k = gait.segment_index(t0);
    let mut t = t0;
    let mut y = y0;
    if let Flow::StopAt(ts) = observer.segment_start(t, &y, k) {
        return Ok(Integrated {
            t: ts,
            state: y,
            stopped: true,
            stats,
        });
    }
    loop {
        let seg_end = gait.segment_end(k).min(t_end);
        let waveform = gait.segments()[k].waveform;
        let rhs = SegmentRhs { model, waveform };
        match method.integrate_segment(&rhs, (t, y), seg_end, tol, k, observer, &mut stats)? {
            SegmentEnd::Reached(yy) => y = yy,
            SegmentEnd::Stopped(ts, yy) => {
                return Ok(Integrated {
                    t: ts,
                    state: yy,
                    stopped: true,
                    stats,
                })
            }
        }
        t = seg_end;
        if t >= t_end {
            break;
        }
        let before = waveform.eval(t);
        let after = gait.segments()[k + 1].waveform.eval(t);
        y = model.on_switch(&y, &before, &after);
        k += 1;
        if let Flow::StopAt(ts) = observer.segment_start(t, &y, k) {
            return Ok(Integrated {
                t: ts,
                state: y,
                stopped: true,
                stats,
            });
        }
    }
    Ok(Integrated {
        t: t_end,
        state: y,
        stopped: false,
        stats,
    })
}

/// How a segment ended.
pub enum SegmentEnd<const N: usize> {
    /// At its end time, with this state.
    Reached([f64; N]),
    /// Where an observer asked to stop, with the state there.
    Stopped(f64, [f64; N]),
}

impl<const N: usize, S: Stepper<N>> SegmentMethod<N> for Stepping<S> {
    fn integrate_segment<R: Rhs<N>, O: Observer<N>>(
        &self,
        rhs: &R,
        (t0, y0): (f64, [f64; N]),
        t1: f64,
        tol: &Tolerance<N>,
        segment: usize,
        observer: &mut O,
        stats: &mut Stats,
    ) -> Result<SegmentEnd<N>, SimError> {
        if t1 <= t0 {
            return Ok(SegmentEnd::Reached(y0));
        }
        let mut method = S::start(rhs, t0, y0, t1, tol);
        let result = loop {
            if method.t() >= t1 {
                break Ok(SegmentEnd::Reached(*method.y()));
            }
            match method.step(rhs, t1) {
                Err(e) => break Err(describe(e)),
                Ok(Attempt::Rejected) => continue,
                Ok(Attempt::Accepted) => {}
            }
            let (t_prev, t_now, y_now) = (method.t_prev(), method.t(), *method.y());
            let mut dense = MethodDense {
                method: &mut method,
                rhs,
            };
            let mut step = Step {
                segment,
                t_prev,
                t: t_now,
                state: y_now,
                dense: &mut dense,
            };
            if let Flow::StopAt(ts) = observer.step(&mut step) {
                break Ok(SegmentEnd::Stopped(ts, step.dense.at(ts)));
            }
        };
        let s = method.stats();
        stats.accepted += s.accepted;
        stats.rejected += s.rejected;
        stats.evaluations += s.evaluations;
        result
    }
}

pub(crate) fn describe(e: StepError) -> SimError {
    match e {
        StepError::TooManySteps { t } => SimError::Integration {
            t,
            reason: "too many steps; loosen rtol or shorten the run".into(),
        },
        StepError::StepSizeTooSmall { t } => SimError::Integration {
            t,
            reason: "the step size collapsed (are the links close to folding?)".into(),
        },
        StepError::NonFinite { t } => SimError::Domain {
            t,
            reason: "the state became non-finite".into(),
        },
    }
}
