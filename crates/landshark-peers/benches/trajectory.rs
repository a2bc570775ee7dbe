//! Per-trajectory cost of the full and the reduced model, against the same
//! full model stepped by a real peer (differential-equations' DOP853).
//!
//!   cargo bench -p landshark-peers --bench trajectory
//!
//! Trajectory: Table 1 row 3 (M2/M1 = 2.1, L2/L1 = 0.5), phi = 0.46 sin(2t),
//! two cycles from rest, rtol 1e-8 (the problem of scripts/bench/).

use criterion::{criterion_group, criterion_main, Criterion};
use differential_equations::ode::{solve_ode, ODE};
use differential_equations::prelude::ExplicitRungeKutta;
use differential_equations::solout::DefaultSolout;

use landshark_dynamics::integrate::{integrate, Dynamics, NoObserver, Scales, Tolerance};
use landshark_dynamics::simulate::Probe;
use landshark_dynamics::{FullModel, Gait, Initial, ReducedModel, Robot, Waveform};

const T_END: f64 = std::f64::consts::TAU;

fn setup<const N: usize, P: Probe<N>>(
    p: &P,
    robot: &Robot,
    gait: &Gait,
) -> (Tolerance<N>, [f64; N]) {
    let tol = Tolerance::for_model(p, 1e-8, &Scales::new(robot, gait)).unwrap();
    (tol, p.initial_state(&Initial::default(), &gait.eval(0.0)))
}

/// The full model as a differential-equations ODE.
struct Peer<'a> {
    model: &'a FullModel,
    waveform: Waveform,
}

impl ODE<f64, [f64; 6]> for Peer<'_> {
    fn diff(&self, t: f64, y: &[f64; 6], dydt: &mut [f64; 6]) {
        *dydt = self.model.rhs(y, &self.waveform.eval(t));
    }
}

fn bench(c: &mut Criterion) {
    let robot = Robot::paper(2.1, 0.5).unwrap();
    let waveform = Waveform::sine(0.46, 2.0);
    let gait = Gait::single(waveform).unwrap();
    let full = FullModel::new(&robot);
    let reduced = ReducedModel::new(&robot);
    let mut g = c.benchmark_group("two-cycle trajectory, rtol 1e-8");
    let (tol, y0) = setup(&full, &robot, &gait);
    g.bench_function("landshark full model", |b| {
        b.iter(|| {
            integrate(&full, &gait, (0.0, y0), T_END, &tol, &mut NoObserver)
                .unwrap()
                .state
        });
    });
    let (tol_r, y0_r) = setup(&reduced, &robot, &gait);
    g.bench_function("landshark reduced model", |b| {
        b.iter(|| {
            integrate(&reduced, &gait, (0.0, y0_r), T_END, &tol_r, &mut NoObserver)
                .unwrap()
                .state
        });
    });
    let peer = Peer {
        model: &full,
        waveform,
    };
    let atol = Dynamics::absolute_tolerance(&full, 1e-8, &Scales::new(&robot, &gait));
    g.bench_function("differential-equations DOP853, same full model", |b| {
        b.iter(|| {
            let mut method = ExplicitRungeKutta::dop853().rtol(1e-8).atol(atol);
            let mut out = DefaultSolout::new();
            let sol = solve_ode(&mut method, &peer, 0.0, T_END, &y0, &mut out).unwrap();
            *sol.y.last().unwrap()
        });
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(60).measurement_time(std::time::Duration::from_secs(4));
    targets = bench
}
criterion_main!(benches);
