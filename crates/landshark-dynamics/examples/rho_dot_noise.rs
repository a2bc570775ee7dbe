//! How far the full model's measured rho_dot strays from eq. 24 along a
//! trajectory, relative to the natural scale K0 (a omega)^2: the noise the
//! sweep's sign classification must stay above.
//!
//! The last column reads the states as the sweep does (the step's cubic
//! Hermite interpolant, far less accurate than the dense output) and
//! measures on the projected state: the noise must not grow.
//!
//!   cargo run --release -p landshark-dynamics --example rho_dot_noise
use landshark_dynamics::integrate::{integrate, Flow, Observer, Scales, Step, Tolerance};
use landshark_dynamics::momentum::Momentum;
use landshark_dynamics::simulate::Probe;
use landshark_dynamics::*;

/// The states at `k dt`, read by the cubic Hermite interpolant of each step.
struct HermiteReads {
    dt: f64,
    next: usize,
    states: Vec<(f64, [f64; 6])>,
}

impl Observer<6> for HermiteReads {
    fn step(&mut self, step: &mut Step<'_, 6>) -> Flow {
        loop {
            let t = self.next as f64 * self.dt;
            if t > step.t {
                return Flow::Continue;
            }
            self.states.push((t, step.dense.hermite_at(t)));
            self.next += 1;
        }
    }

    fn wants_dense(&self, _t: f64) -> bool {
        false
    }
}

fn main() {
    for rtol in [1e-6, 1e-8, 1e-10] {
        let mut worst: f64 = 0.0;
        let mut worst_p: f64 = 0.0;
        let mut worst_h: f64 = 0.0;
        for (mu, ell) in [
            (2.1, 0.5),
            (0.48, 2.0),
            (5.0, 1.05),
            (0.2, 0.95),
            (9.0, 9.0),
        ] {
            for amp in [0.05, 0.8, 1.45] {
                let robot = Robot::paper(mu, ell).unwrap();
                let sim = Simulation {
                    robot,
                    gait: Gait::single(Waveform::sine(amp, 2.0)).unwrap(),
                    t_end: 3.0 * std::f64::consts::PI,
                    model: ModelKind::Full,
                    output_dt: 0.01,
                    rtol,
                    initial: Initial::default(),
                    method: landshark_dynamics::Method::Auto,
                };
                let m = Momentum::new(&robot);
                let (l1, l2, m1, m2) = (robot.l1, robot.l2, robot.m1, robot.m2);
                let k0 = 2.0 * l1 * l2 * (l1 * l2 * (m1 + m2) + l1 * l1 * m1 + l2 * l2 * m2)
                    / (l1 + l2).powi(3);
                let scale = k0 * (amp * 2.0f64).powi(2);
                for s in sim.samples().unwrap() {
                    let exact = m.paper_rho_dot_coefficient(s.phi) * s.phi_dot * s.phi_dot;
                    worst = worst.max((s.rho_dot - exact).abs() / scale);
                    // The same state projected onto the constraints first.
                    let full = FullModel::new(&robot);
                    let v = landshark_dynamics::se2::spatial_from_body(s.theta, s.xi);
                    let st = [s.x, s.y, s.theta, v[0], v[1], v[2]];
                    let j = sim.gait.eval(s.t);
                    // What the sweep measures: the projection and the rate
                    // in one pass.
                    let (_, rd) = full.rho_and_rate_on_constraints(&st, &j);
                    worst_p = worst_p.max((rd - exact).abs() / scale);
                }
                let full = FullModel::new(&robot);
                let tol =
                    Tolerance::for_model(&full, rtol, &Scales::new(&robot, &sim.gait)).unwrap();
                let y0 = full.initial_state(&Initial::default(), &sim.gait.eval(0.0));
                let mut reads = HermiteReads {
                    dt: sim.output_dt,
                    next: 1,
                    states: Vec::new(),
                };
                integrate(&full, &sim.gait, (0.0, y0), sim.t_end, &tol, &mut reads).unwrap();
                for (t, st) in &reads.states {
                    let j = sim.gait.eval(*t);
                    let exact = m.paper_rho_dot_coefficient(j.phi) * j.phi_dot * j.phi_dot;
                    let (_, rd) = full.rho_and_rate_on_constraints(st, &j);
                    worst_h = worst_h.max((rd - exact).abs() / scale);
                }
            }
        }
        println!("rtol {rtol:e}: worst |rho_dot(full) - eq. 24| = {worst:.2e} of K0 (a omega)^2; on the projected state {worst_p:.2e}; on the projected Hermite read {worst_h:.2e}");
    }
}
