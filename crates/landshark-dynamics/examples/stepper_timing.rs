//! Cost of one DOP853 step of the hand-written stepper (a timing example).
use landshark_dynamics::dop853::{Attempt, Dop853};
use std::time::Instant;
fn main() {
    let f = |_t: f64, y: &[f64; 6]| [y[1], -y[0], y[3], -y[2], y[5], -y[4]];
    let reps = 2000;
    let mut steps = 0;
    let t0 = Instant::now();
    for _ in 0..reps {
        let mut m = Dop853::new(
            &f,
            0.0,
            [1.0, 0.0, 0.5, 0.1, 0.2, 0.3],
            100.0,
            1e-8,
            [1e-8; 6],
            100000,
        );
        while m.t() < 100.0 {
            if m.step(&f, 100.0).unwrap() == Attempt::Accepted {
                steps += 1;
            }
        }
        std::hint::black_box(m.y());
    }
    let el = t0.elapsed().as_nanos() as f64;
    println!(
        "{} steps per run; {:.1} ns per step with a trivial rhs",
        steps / reps,
        el / steps as f64
    );
}
