//! Per-trajectory cost of the ideal full model and the two slip models on
//! the benchmark trajectories of `trajectory_timing` (the four Table 1
//! robots, phi = 0.46 sin(2t), two cycles, rtol 1e-8, from rest), with the
//! linear law matched to the tyres (a_i = 1/(B C D M_i g)), each with
//! DOP853 and with diffsol's BDF (`landshark_dynamics::stiff`).
//!
//!   cargo run --release -p landshark-dynamics --example slip_timing [dop853|bdf]

use std::time::Instant;

use landshark_dynamics::integrate::{Dynamics, NoObserver, Scales, Tolerance};
use landshark_dynamics::simulate::Probe;
use landshark_dynamics::slip::{DEFAULT_G, DEFAULT_V_EPS_LINEAR, DEFAULT_V_EPS_PACEJKA};
use landshark_dynamics::{
    FullModel, Gait, Initial, Method, Robot, SlipLaw, SlipModel, Surface, Waveform,
};

const ROBOTS: [(f64, f64); 4] = [(2.0, 2.0), (1.0, 0.5), (2.1, 0.5), (0.48, 2.0)];

fn time_one<const N: usize, P: Probe<N> + Dynamics<N>>(
    p: &P,
    robot: &Robot,
    gait: &Gait,
    method: Method,
) -> (f64, usize) {
    let t_end = std::f64::consts::TAU;
    let tol = Tolerance::for_model(p, 1e-8, &Scales::new(robot, gait)).unwrap();
    let y0 = p.initial_state(&Initial::default(), &gait.eval(0.0));
    let run = || {
        method
            .integrate(p, gait, (0.0, y0), t_end, &tol, &mut NoObserver)
            .unwrap()
    };
    let t = Instant::now();
    let steps = run().stats.accepted;
    // Best of 7 batches of 5, or of 3 single runs for runs over 50 ms.
    let (batches, per) = if t.elapsed().as_secs_f64() > 0.05 {
        (3, 1)
    } else {
        (7, 5)
    };
    let best = (0..batches)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..per {
                std::hint::black_box(run());
            }
            t.elapsed().as_secs_f64() / per as f64
        })
        .fold(f64::INFINITY, f64::min);
    (best, steps)
}

fn main() {
    let method: Method = std::env::args()
        .nth(1)
        .map_or(Ok(Method::Dop853), |m| m.parse())
        .unwrap();
    println!("method: {method}");
    let gait = Gait::single(Waveform::sine(0.46, 2.0)).unwrap();
    println!(
        "{:<16} {:>14} {:>14} {:>14} {:>14} {:>14}",
        "robot", "ideal", "linear ice", "pacejka ice", "linear dry", "pacejka dry"
    );
    let mut sums = [0.0; 5];
    for (mu, ell) in ROBOTS {
        let robot = Robot::paper(mu, ell).unwrap();
        let mut cells = vec![time_one(&FullModel::new(&robot), &robot, &gait, method)];
        for s in [Surface::Ice, Surface::Dry] {
            let tyre = s.coefficients();
            let lin = SlipLaw::linear_matched_to(&robot, &tyre, DEFAULT_G, DEFAULT_V_EPS_LINEAR);
            let pac = SlipLaw::Pacejka {
                tyre,
                g: DEFAULT_G,
                v_eps: DEFAULT_V_EPS_PACEJKA,
            };
            cells.push(time_one(
                &SlipModel::new(&robot, lin),
                &robot,
                &gait,
                method,
            ));
            cells.push(time_one(
                &SlipModel::new(&robot, pac),
                &robot,
                &gait,
                method,
            ));
        }
        let order = [0, 1, 2, 3, 4];
        let text: Vec<String> = order
            .iter()
            .map(|&i| format!("{:>8.1} us/{:>5}", cells[i].0 * 1e6, cells[i].1))
            .collect();
        for (k, &i) in order.iter().enumerate() {
            sums[k] += cells[i].0;
        }
        println!("({mu}, {ell}){:<8} {}", "", text.join(" "));
    }
    println!(
        "mean (us)        {}",
        sums.iter()
            .map(|s| format!("{:>14.1}", s / 4.0 * 1e6))
            .collect::<Vec<_>>()
            .join(" ")
    );
}
