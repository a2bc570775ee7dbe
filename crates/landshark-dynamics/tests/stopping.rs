//! The stopping instant against an independent evaluation of rho(t): the
//! time integral of the full-model rho_dot (measured from accelerations),
//! not the momentum definition the stop search uses.

use landshark_dynamics::stop::{plan_stop, StopPlan};
use landshark_dynamics::{Gait, Initial, ModelKind, Robot, Simulation, Waveform};
use std::f64::consts::PI;

/// A robot coasting with momentum `rho0` and a gait that drains it (one
/// segment, so that rho_dot is smooth and the quadrature needs no care at
/// a switch).
fn sim(robot: Robot, a: f64, rho0: f64, dt: f64, t_end: f64) -> Simulation {
    Simulation {
        robot,
        gait: Gait::single(Waveform::sine(a, 2.0)).unwrap(),
        t_end,
        model: ModelKind::Full,
        output_dt: dt,
        rtol: 1e-11,
        initial: Initial {
            rho: rho0,
            ..Initial::default()
        },
        method: landshark_dynamics::Method::Auto,
    }
}

#[test]
fn stopping_instant_matches_quadrature_of_rho_dot() {
    for (mu, ell, a, rho0) in [(2.1, 0.5, 0.8, 0.3), (0.48, 2.0, 0.7, -0.2)] {
        let robot = Robot::paper(mu, ell).unwrap();
        let StopPlan::Stops { event, .. } =
            plan_stop(&sim(robot, a, rho0, 0.1, 40.0 * PI), 1.0).unwrap()
        else {
            panic!("mu {mu}: expected a stop");
        };
        // rho(t) = int_0^t rho_dot, trapezoidal on a fine grid, up to just past the stop.
        let dt = 2e-4;
        let samples = sim(robot, a, rho0, dt, event.t + 0.5).samples().unwrap();
        let mut rho_q = rho0;
        let mut crossing = None;
        let mut left_zero = true;
        let scale = samples.iter().map(|s| s.rho.abs()).fold(0.0, f64::max);
        for w in samples.windows(2) {
            let h = w[1].t - w[0].t;
            let next = rho_q + 0.5 * h * (w[0].rho_dot + w[1].rho_dot);
            // The quadrature tracks the momentum definition all along.
            assert!(
                (next - w[1].rho).abs() < 1e-7 * scale,
                "t {}: {next} vs {}",
                w[1].t,
                w[1].rho
            );
            left_zero |= next.abs() > 1e-6 * scale;
            if left_zero && crossing.is_none() && next * rho_q <= 0.0 {
                crossing = Some(w[0].t + h * rho_q / (rho_q - next));
            }
            rho_q = next;
        }
        let t_q = crossing.expect("the quadrature crosses zero");
        eprintln!(
            "mu {mu}: stop {} quadrature {t_q} ({} samples)",
            event.t,
            samples.len()
        );
        assert!(
            (t_q - event.t).abs() < 1e-6,
            "mu {mu}: stop at {} vs quadrature {t_q}",
            event.t
        );
    }
}
