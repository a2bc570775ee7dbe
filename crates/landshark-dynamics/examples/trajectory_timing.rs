//! Per-trajectory cost of the full and the reduced model on the trajectories
//! of scripts/bench/scipy_full_model.py (the four Table 1 robots, phi = 0.46
//! sin(2t), two cycles, rtol 1e-8, from rest), with final states to compare.
//!
//!   cargo run --release -p landshark-dynamics --example trajectory_timing [-- --json]

use std::time::Instant;

use landshark_dynamics::integrate::{integrate, Dynamics, NoObserver, Scales, Tolerance};
use landshark_dynamics::simulate::Probe;
use landshark_dynamics::{FullModel, Gait, Initial, ReducedModel, Robot, Waveform};

const ROBOTS: [(f64, f64); 4] = [(2.0, 2.0), (1.0, 0.5), (2.1, 0.5), (0.48, 2.0)];

fn time_one<const N: usize, P: Probe<N> + Dynamics<N>>(
    p: &P,
    robot: &Robot,
    gait: &Gait,
) -> (f64, [f64; N], usize) {
    let t_end = 2.0 * std::f64::consts::TAU / 2.0;
    let tol = Tolerance::for_model(p, 1e-8, &Scales::new(robot, gait)).unwrap();
    let y0 = p.initial_state(&Initial::default(), &gait.eval(0.0));
    let run = || integrate(p, gait, (0.0, y0), t_end, &tol, &mut NoObserver).unwrap();
    let first = run();
    // The best of 20 batches: robust to other load on the machine.
    let reps = 200;
    let best = (0..20)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..reps {
                std::hint::black_box(run());
            }
            t.elapsed().as_secs_f64() / reps as f64
        })
        .fold(f64::INFINITY, f64::min);
    (best, first.state, first.stats.evaluations)
}

fn main() {
    let json = std::env::args().any(|a| a == "--json");
    let gait = Gait::single(Waveform::sine(0.46, 2.0)).unwrap();
    let (mut full_t, mut red_t) = (Vec::new(), Vec::new());
    let mut finals = Vec::new();
    for (mu, ell) in ROBOTS {
        let robot = Robot::paper(mu, ell).unwrap();
        let (tf, yf, nf) = time_one(&FullModel::new(&robot), &robot, &gait);
        let (tr, yr, nr) = time_one(&ReducedModel::new(&robot), &robot, &gait);
        if !json {
            println!(
                "M2/M1 {mu:5} L2/L1 {ell:4}: full {:7.2} us ({nf} evals)  reduced {:7.2} us ({nr} evals)  x = {:.9} y = {:.9} theta = {:.9} (reduced x = {:.9})",
                tf * 1e6, tr * 1e6, yf[0], yf[1], yf[2], yr[0]
            );
        }
        full_t.push(tf);
        red_t.push(tr);
        finals.push(yf);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    if json {
        println!(
            "{{\"full_seconds\": {}, \"reduced_seconds\": {}, \"final_states\": {:?}}}",
            mean(&full_t),
            mean(&red_t),
            finals
        );
    } else {
        println!(
            "mean per 2-cycle trajectory: full {:.2} us, reduced {:.2} us",
            mean(&full_t) * 1e6,
            mean(&red_t) * 1e6
        );
    }
}
