//! Bringing the robot to rest (section 3.4): halt the joint at the first
//! instant after the start at which the scaled momentum returns to zero.
//!
//! With `rho = 0` and `phi_dot = 0` the reconstruction equation gives zero
//! body velocity, so the robot stays where it is. The instant is located on
//! the integrator's dense output by Brent's method (to 1e-12 s), not by
//! sampling, and does not depend on any output grid: the trajectory up to
//! the stop is computed without one.

use crate::error::SimError;
use crate::gait::Gait;
use crate::integrate::{Flow, Observer, Scales, Step, Tolerance};
use crate::roots::brent;
use crate::simulate::{ModelTask, Probe, Sample, Simulation};

/// Sub-samples of `rho` per integrator step when looking for its zero: a
/// zero crossed twice within one step would be missed, so steps are probed
/// inside too.
const PROBES_PER_STEP: usize = 8;

/// Where the momentum first returns to zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopEvent {
    /// The instant (s).
    pub t: f64,
    /// The state just before the joint is halted.
    pub sample: Sample,
}

/// The outcome of [`plan_stop`].
#[derive(Debug, Clone, PartialEq)]
pub enum StopPlan {
    /// `rho` returns to zero at `event.t`; `halted` is the simulation with
    /// the joint held from then on, running at least `rest` seconds past
    /// the stop.
    Stops {
        /// Where and when `rho` returns to zero.
        event: StopEvent,
        /// The simulation with the joint held from `event.t` on.
        halted: Simulation,
    },
    /// `rho` does not return to zero before `t_end`; `last` is the state at
    /// `t_end`.
    NeverReturns {
        /// The state at `t_end`.
        last: Sample,
    },
}

struct ZeroReturn<'a, P> {
    probe: &'a P,
    gait: &'a Gait,
    /// Sign of `rho` once it has left zero.
    sign: Option<f64>,
    /// `|rho|` below this has not "left zero".
    eps: f64,
    last: (f64, f64),
}

impl<const N: usize, P: Probe<N>> Observer<N> for ZeroReturn<'_, P> {
    fn segment_start(&mut self, t: f64, state: &[f64; N], segment: usize) -> Flow {
        let rho = self
            .probe
            .rho(state, &self.gait.segments()[segment].waveform.eval(t));
        if self.sign.is_none() && rho.abs() > self.eps {
            self.sign = Some(rho.signum());
        }
        self.last = (t, rho);
        Flow::Continue
    }

    fn step(&mut self, step: &mut Step<'_, N>) -> Flow {
        let waveform = self.gait.segments()[step.segment].waveform;
        let (t0, t1) = (step.t_prev, step.t);
        for i in 1..=PROBES_PER_STEP {
            let t = t0 + (t1 - t0) * i as f64 / PROBES_PER_STEP as f64;
            let rho = self.probe.rho(&step.dense.at(t), &waveform.eval(t));
            match self.sign {
                None if rho.abs() > self.eps => self.sign = Some(rho.signum()),
                Some(s) if rho * s <= 0.0 => {
                    let (ta, _) = self.last;
                    let dense = &mut step.dense;
                    let probe = self.probe;
                    let f = |tt: f64| probe.rho(&dense.at(tt), &waveform.eval(tt));
                    if let Some(root) = brent(f, ta, t, 1e-12) {
                        return Flow::StopAt(root);
                    }
                }
                _ => {}
            }
            self.last = (t, rho);
        }
        Flow::Continue
    }
}

/// Finds where `rho` first returns to zero in `sim` and builds the halted
/// simulation. After the stop the output runs on for `rest` seconds at least
/// (to `max(t_end, t_stop + rest)`), to show the robot at rest.
pub fn plan_stop(sim: &Simulation, rest: f64) -> Result<StopPlan, SimError> {
    sim.validate()?;
    struct Plan<'a> {
        sim: &'a Simulation,
        rest: f64,
    }
    impl ModelTask for Plan<'_> {
        type Output = Result<StopPlan, SimError>;
        fn run<const N: usize, P: Probe<N>>(self, model: &P) -> Self::Output {
            plan_with(model, self.sim, self.rest)
        }
    }
    sim.model.with_model(&sim.robot, Plan { sim, rest })
}

fn plan_with<const N: usize, P: Probe<N>>(
    probe: &P,
    sim: &Simulation,
    rest: f64,
) -> Result<StopPlan, SimError> {
    let scales = Scales::new(&sim.robot, &sim.gait);
    let tol = Tolerance::for_model(probe, sim.rtol, &scales)?;
    let y0 = probe.initial_state(&sim.initial, &sim.gait.eval(0.0));
    // "Left zero": beyond a thousand times the integration noise of rho.
    let rho_scale = scales.mass * scales.length * scales.length * scales.rate;
    let mut obs = ZeroReturn {
        probe,
        gait: &sim.gait,
        sign: None,
        eps: 1e3 * sim.rtol * rho_scale,
        last: (0.0, 0.0),
    };
    let end = sim.method.for_model(&sim.model).integrate(
        probe,
        &sim.gait,
        (0.0, y0),
        sim.t_end,
        &tol,
        &mut obs,
    )?;
    let seg = sim.gait.segment_index(end.t.min(sim.t_end));
    let joint = sim.gait.segments()[seg].waveform.eval(end.t);
    let sample = probe.sample(end.t, &end.state, &joint);
    if !end.stopped {
        return Ok(StopPlan::NeverReturns { last: sample });
    }
    let t = end.t;
    let mut halted = sim.clone();
    halted.gait = sim.gait.halted_at(t);
    halted.t_end = sim.t_end.max(t + rest);
    Ok(StopPlan::Stops {
        event: StopEvent { t, sample },
        halted,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::{Segment, Waveform};
    use crate::params::Robot;
    use crate::simulate::{Initial, ModelKind};

    /// Table 1 row 3 with a second gait past the critical amplitude.
    fn reversing(model: ModelKind, dt: f64) -> Simulation {
        let ts = 10.0 * std::f64::consts::PI;
        Simulation {
            robot: Robot::paper(2.1, 0.5).unwrap(),
            gait: Gait::new(vec![
                Segment {
                    waveform: Waveform::sine(0.1, 9.2),
                    until: Some(ts),
                },
                Segment {
                    waveform: Waveform::sine(0.8, 2.0),
                    until: None,
                },
            ])
            .unwrap(),
            t_end: 30.0 * std::f64::consts::PI,
            model,
            output_dt: dt,
            rtol: 1e-10,
            initial: Initial::default(),
            method: crate::stiff::Method::Auto,
        }
    }

    #[test]
    fn stops_and_stays_at_rest() {
        let sim = reversing(ModelKind::Full, 0.05);
        let StopPlan::Stops { event, halted } = plan_stop(&sim, 5.0).unwrap() else {
            panic!("expected a stop");
        };
        assert!(event.t > 10.0 * std::f64::consts::PI);
        assert!(event.sample.rho.abs() < 1e-9);
        let after: Vec<Sample> = halted
            .samples()
            .unwrap()
            .into_iter()
            .filter(|s| s.t > event.t)
            .collect();
        assert!(!after.is_empty());
        for s in &after {
            let v = s.velocity();
            assert!(
                v[0].hypot(v[1]) < 1e-9 && s.xi[2].abs() < 1e-9,
                "moving at {}: {v:?}",
                s.t
            );
            assert!((s.x - event.sample.x).abs() < 1e-8 && (s.y - event.sample.y).abs() < 1e-8);
        }
    }

    #[test]
    fn stopping_instant_does_not_depend_on_output_dt() {
        let a = plan_stop(&reversing(ModelKind::Full, 0.01), 1.0).unwrap();
        let b = plan_stop(&reversing(ModelKind::Full, 0.37), 1.0).unwrap();
        match (a, b) {
            (StopPlan::Stops { event: x, .. }, StopPlan::Stops { event: y, .. }) => {
                assert_eq!(x.t, y.t);
            }
            _ => panic!("expected stops"),
        }
    }

    #[test]
    fn full_and_reduced_stop_at_the_same_instant() {
        let a = plan_stop(&reversing(ModelKind::Full, 0.1), 1.0).unwrap();
        let b = plan_stop(&reversing(ModelKind::Reduced, 0.1), 1.0).unwrap();
        match (a, b) {
            (StopPlan::Stops { event: x, .. }, StopPlan::Stops { event: y, .. }) => {
                assert!((x.t - y.t).abs() < 1e-7, "{} vs {}", x.t, y.t);
            }
            _ => panic!("expected stops"),
        }
    }
}
