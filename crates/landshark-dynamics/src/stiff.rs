//! The stiff method of the slip models: diffsol's variable-order BDF
//! (NDF formulas, after ode15s and scipy's BDF) on nalgebra's dense LU,
//! behind the driver's [`SegmentMethod`] seam, and the choice of method
//! ([`Method`]) that `simulate`, `stop` and sweep cells share.
//!
//! Why a second method: the slip laws are stiff (a lateral damper of rate
//! `~1/(a m |u|)` for the linear law, `~N B C D / (m |u|)` for the tyres, up
//! to `1/(a m v_eps)` where a wheel reverses), and DOP853's step count grows
//! about linearly with the friction stiffness; an implicit method's does
//! not. The measurements are in `docs/design.md` and `docs/BENCHMARKS.md`.
//!
//! The Jacobian is a forward difference of the right-hand side, column by
//! column (diffsol assembles the dense Jacobian from Jacobian-vector
//! products; the unperturbed evaluation is shared by the columns): it only
//! steers Newton's iteration, so its error changes the iteration count, not
//! the solution, which the error control judges.

use std::cell::{Cell, RefCell};
use std::fmt;
use std::str::FromStr;

use diffsol::{NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod, OdeSolverStopReason, Vector};

use crate::dop853::Rhs;
use crate::error::SimError;
use crate::gait::Gait;
use crate::integrate::{
    integrate, integrate_using, Dense, Dynamics, Flow, Integrated, Observer, SegmentEnd,
    SegmentMethod, Stats, Step, Tolerance,
};
use crate::simulate::ModelKind;
use crate::slip::SlipLaw;

/// The integration method of a simulation or a sweep cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Method {
    /// DOP853 for the ideal models and the direction-aware slip law, BDF
    /// for the other slip laws ([`Method::for_model`]).
    #[default]
    Auto,
    /// The explicit Dormand-Prince 8(5,3) method ([`crate::dop853`]).
    Dop853,
    /// diffsol's variable-order BDF ([`Bdf`]).
    Bdf,
}

impl Method {
    /// Every method, by name.
    pub const ALL: [Method; 3] = [Method::Auto, Method::Dop853, Method::Bdf];

    /// The name used in specs.
    pub fn as_str(&self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Dop853 => "dop853",
            Method::Bdf => "bdf",
        }
    }

    /// The method that runs `model`: [`Method::Auto`] is DOP853 for the
    /// ideal models (their output stays bit-identical) and BDF for the
    /// paper's linear law and the Pacejka tyres (faster on every Table 1
    /// robot and preset, see `docs/BENCHMARKS.md`), but DOP853 for the
    /// direction-aware law: its force switches direction across a band of
    /// width `v_eps` around zero rolling speed, and BDF's implicit steps
    /// across that band can settle on another solution (measured in
    /// `docs/design.md`: a final x off by 4-37 %, or of the wrong sign,
    /// where DOP853 at any rtol, and an independent Radau integration,
    /// agree). The others are themselves.
    pub fn for_model(self, model: &ModelKind) -> Method {
        match (self, model) {
            (Method::Auto, ModelKind::Slip(SlipLaw::LinearDirectional { .. })) => Method::Dop853,
            (Method::Auto, ModelKind::Slip(_)) => Method::Bdf,
            (Method::Auto, _) => Method::Dop853,
            (m, _) => m,
        }
    }

    /// Integrates `model` along `gait` with this method ([`Method::Auto`],
    /// unresolved, is DOP853: resolve it with [`Method::for_model`] first).
    pub fn integrate<const N: usize, D: Dynamics<N>, O: Observer<N>>(
        self,
        model: &D,
        gait: &Gait,
        start: (f64, [f64; N]),
        t_end: f64,
        tol: &Tolerance<N>,
        observer: &mut O,
    ) -> Result<Integrated<N>, SimError> {
        match self {
            Method::Auto | Method::Dop853 => integrate(model, gait, start, t_end, tol, observer),
            Method::Bdf => integrate_using(&Bdf, model, gait, start, t_end, tol, observer),
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| {
                format!(
                    "unknown method \"{s}\"; use \"auto\" (DOP853 for the ideal models and linear-directional, BDF under the other slip laws), \
                     \"dop853\" (explicit, for non-stiff runs) or \"bdf\" (implicit, for stiff slip)"
                )
            })
    }
}

/// diffsol's BDF as a [`SegmentMethod`]: one solver per gait segment (the
/// right-hand side changes at a switch), stopping exactly at the segment's
/// end, its dense output read through diffsol's interpolation.
#[derive(Debug, Clone, Copy, Default)]
pub struct Bdf;

/// sqrt of the machine epsilon: the relative step of the difference
/// quotient.
const FD_STEP: f64 = 1.4901161193847656e-8;

/// One evaluation `(t, x, f(t, x))`.
type Evaluation<const N: usize> = (f64, [f64; N], [f64; N]);

/// `f(t, x)` and the forward-difference Jacobian-vector products, counting
/// evaluations.
struct Problem<'a, R, const N: usize> {
    rhs: &'a R,
    /// The size of each component below which it counts as zero (the
    /// absolute tolerance over the relative one: the problem's scale).
    scale: [f64; N],
    evaluations: Cell<usize>,
    /// The last unperturbed evaluation, shared by the Jacobian's columns.
    base: RefCell<Option<Evaluation<N>>>,
}

impl<R: Rhs<N>, const N: usize> Problem<'_, R, N> {
    fn eval(&self, t: f64, x: &[f64; N]) -> [f64; N] {
        self.evaluations.set(self.evaluations.get() + 1);
        self.rhs.call(t, x)
    }

    fn rhs_into(&self, x: &[f64], t: f64, y: &mut [f64]) {
        y.copy_from_slice(&self.eval(t, &array(x)));
    }

    fn jac_mul_into(&self, x: &[f64], t: f64, v: &[f64], y: &mut [f64]) {
        let x = array(x);
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..N {
            num += v[i].abs() * x[i].abs().max(self.scale[i]);
            den += v[i] * v[i];
        }
        if den == 0.0 {
            y.fill(0.0);
            return;
        }
        let h = FD_STEP * num / den;
        let f0 = {
            let mut base = self.base.borrow_mut();
            match *base {
                Some((tb, ref xb, fb)) if tb == t && xb == &x => fb,
                _ => {
                    let f = self.eval(t, &x);
                    *base = Some((t, x, f));
                    f
                }
            }
        };
        let mut xp = x;
        for i in 0..N {
            xp[i] += h * v[i];
        }
        let f1 = self.eval(t, &xp);
        for i in 0..N {
            y[i] = (f1[i] - f0[i]) / h;
        }
    }
}

fn array<const N: usize>(x: &[f64]) -> [f64; N] {
    let mut a = [0.0; N];
    a.copy_from_slice(x);
    a
}

fn vector<const N: usize>(v: &impl Vector<T = f64>) -> [f64; N] {
    let mut a = [0.0; N];
    for (i, x) in a.iter_mut().enumerate() {
        *x = v.get_index(i);
    }
    a
}

/// The dense output of the solver's last step, through a closure (the
/// solver's type, built from closures, cannot be named).
struct FnDense<F>(F);

impl<const N: usize, F: FnMut(f64) -> [f64; N]> Dense<N> for FnDense<F> {
    fn at(&mut self, t: f64) -> [f64; N] {
        (self.0)(t)
    }
}

impl<const N: usize> SegmentMethod<N> for Bdf {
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
        let mut scale = [0.0; N];
        for (s, a) in scale.iter_mut().zip(&tol.atol) {
            *s = a / tol.rtol;
        }
        let problem = Problem {
            rhs,
            scale,
            evaluations: Cell::new(0),
            base: RefCell::new(None),
        };
        let ode = OdeBuilder::<NalgebraMat<f64>>::new()
            .t0(t0)
            .rtol(tol.rtol)
            .atol(tol.atol)
            .use_coloring(false)
            .rhs_implicit(
                |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| problem.rhs_into(x, t, y),
                |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
                    problem.jac_mul_into(x, t, v, y);
                },
            )
            .init(
                |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&y0),
                N,
            )
            .build()
            .map_err(|e| failure(t0, e))?;
        let mut solver = ode.bdf::<NalgebraLU<f64>>().map_err(|e| failure(t0, e))?;
        solver.set_stop_time(t1).map_err(|e| failure(t0, e))?;
        // The step budget is the driver's (`tol.max_steps`), not diffsol's
        // default of 5000 per solve.
        solver.config_mut().maximum_number_timesteps = tol.max_steps.saturating_add(1);
        let mut accepted = 0usize;
        let mut t_prev = t0;
        let result = loop {
            if accepted >= tol.max_steps {
                break Err(crate::integrate::describe(
                    crate::dop853::StepError::TooManySteps { t: t_prev },
                ));
            }
            let reason = match solver.step() {
                Ok(r) => r,
                Err(e) => break Err(failure(t_prev, e)),
            };
            accepted += 1;
            let (t_now, y_now) = {
                let st = solver.state();
                (st.t, vector::<N>(st.y))
            };
            if !y_now.iter().all(|v| v.is_finite()) {
                break Err(crate::integrate::describe(
                    crate::dop853::StepError::NonFinite { t: t_now },
                ));
            }
            let start = t_prev;
            let interpolate = |t: f64| -> [f64; N] {
                let t = t.clamp(start, t_now);
                match solver.interpolate(t) {
                    Ok(y) => vector(&y),
                    // Inside the last step interpolation does not fail;
                    // the step's end is the safe answer if it ever did.
                    Err(_) => y_now,
                }
            };
            let mut dense = FnDense(interpolate);
            let mut step = Step {
                segment,
                t_prev: start,
                t: t_now,
                state: y_now,
                dense: &mut dense,
            };
            if let Flow::StopAt(ts) = observer.step(&mut step) {
                break Ok(SegmentEnd::Stopped(ts, step.dense.at(ts)));
            }
            t_prev = t_now;
            if reason == OdeSolverStopReason::TstopReached || t_now >= t1 {
                break Ok(SegmentEnd::Reached(y_now));
            }
        };
        let s = solver.get_statistics();
        stats.accepted += accepted;
        stats.rejected += s.number_of_error_test_failures + s.number_of_nonlinear_solver_fails;
        stats.evaluations += problem.evaluations.get();
        result
    }
}

fn failure(t: f64, e: impl fmt::Display) -> SimError {
    SimError::Integration {
        t,
        reason: format!(
            "the BDF method failed ({e}); tighten or loosen rtol, or try method = \"dop853\""
        ),
    }
}
