//! The measurement behind hand-writing DOP853 (docs/design.md): dense-output
//! error of three DOP853 implementations on `y1' = cos t`, `y2' = t - y2`
//! (exact solution known) at rtol = atol = 1e-11.
//!
//! Run: `cargo run --release -p landshark-peers --example dense_output_peers`

use differential_equations::ode::OrdinaryNumericalMethod;
use differential_equations::prelude::{ExplicitRungeKutta, Interpolation, ODE};
use landshark_dynamics::dop853::{Attempt, Dop853};

fn exact(t: f64) -> [f64; 2] {
    [t.sin(), t - 1.0 + 2.0 * (-t).exp()]
}

fn rhs(t: f64, y: &[f64; 2]) -> [f64; 2] {
    [t.cos(), t - y[1]]
}

struct Problem;
impl ODE<f64, [f64; 2]> for Problem {
    fn diff(&self, t: f64, y: &[f64; 2], d: &mut [f64; 2]) {
        *d = rhs(t, y);
    }
}

struct OdeSolversProblem;
impl ode_solvers::System<f64, ode_solvers::SVector<f64, 2>> for OdeSolversProblem {
    fn system(
        &self,
        t: f64,
        y: &ode_solvers::SVector<f64, 2>,
        dy: &mut ode_solvers::SVector<f64, 2>,
    ) {
        let d = rhs(t, &[y[0], y[1]]);
        dy[0] = d[0];
        dy[1] = d[1];
    }
}

fn err(t: f64, y: [f64; 2]) -> f64 {
    let e = exact(t);
    (y[0] - e[0]).abs().max((y[1] - e[1]).abs())
}

fn main() {
    for tol in [1e-8, 1e-11] {
        run(tol);
    }
}

fn run(tol: f64) {
    let t1 = 10.0;
    // landshark's DOP853: max error at quarter points of every step.
    let mut m = Dop853::new(&rhs, 0.0, [0.0, 1.0], t1, tol, [tol; 2], 100_000);
    let (mut worst_ours, mut ends_ours) = (0.0f64, 0.0f64);
    while m.t() < t1 {
        if m.step(&rhs, t1).unwrap() == Attempt::Accepted {
            ends_ours = ends_ours.max(err(m.t(), *m.y()));
            for q in 1..4 {
                let t = m.t_prev() + (m.t() - m.t_prev()) * q as f64 / 4.0;
                worst_ours = worst_ours.max(err(t, m.dense(&rhs, t)));
            }
        }
    }
    // differential-equations 0.7: same probe points.
    let mut de = ExplicitRungeKutta::dop853().rtol(tol).atol(tol);
    de.init(&Problem, 0.0, t1, &[0.0, 1.0]).unwrap();
    let (mut worst_de, mut ends_de) = (0.0f64, 0.0f64);
    while de.t() < t1 - 1e-12 {
        if de.t() + de.h() > t1 {
            de.set_h(t1 - de.t());
        }
        de.step(&Problem).unwrap();
        if let differential_equations::status::Status::RejectedStep = de.status() {
            continue;
        }
        ends_de = ends_de.max(err(de.t(), *de.y()));
        let (a, b) = (de.t_prev(), de.t());
        for q in 1..4 {
            let t = a + (b - a) * q as f64 / 4.0;
            worst_de = worst_de.max(err(t, de.interpolate(t).unwrap()));
        }
    }
    // ode_solvers 0.6: dense output only on a fixed grid.
    // Its default stiffness test stops this non-stiff problem at t = 0.02,
    // so it is switched off (n_stiff = u32::MAX).
    let default = ode_solvers::Dop853::new(
        OdeSolversProblem,
        0.0,
        t1,
        0.01,
        ode_solvers::SVector::<f64, 2>::new(0.0, 1.0),
        tol,
        tol,
    )
    .integrate();
    let mut os = ode_solvers::Dop853::from_param(
        OdeSolversProblem,
        0.0,
        t1,
        0.01,
        ode_solvers::SVector::<f64, 2>::new(0.0, 1.0),
        tol,
        tol,
        0.9,
        0.0,
        0.333,
        6.0,
        t1,
        0.0,
        100_000,
        u32::MAX,
        ode_solvers::dop_shared::OutputType::Dense,
    );
    let os_result = os.integrate();
    let worst_os = os
        .x_out()
        .iter()
        .zip(os.y_out())
        .map(|(t, y)| err(*t, [y[0], y[1]]))
        .fold(0.0f64, f64::max);
    println!("rtol = atol = {tol:e}, t in [0, {t1}]");
    println!("landshark dop853         step ends {ends_ours:.2e}  dense (quarter points) {worst_ours:.2e}");
    println!(
        "differential-equations   step ends {ends_de:.2e}  dense (quarter points) {worst_de:.2e}"
    );
    println!(
        "ode_solvers (grid 0.01)  dense on its output grid {worst_os:.2e} up to t = {:.3}; {:?}",
        os.x_out().last().copied().unwrap_or(0.0),
        os_result.map(|s| s.accepted_steps)
    );
    println!(
        "landshark dop853: {} accepted steps; differential-equations: similar step ends",
        m.accepted
    );
    println!(
        "ode_solvers with its default stiffness test: {:?}",
        default.err()
    );
}
