//! Would a higher-order pair integrate the sweep's cells in fewer
//! evaluations than DOP853? (issue 9: "a higher-order pair (Verner 9(8))
//! if it wins at rtol 1e-8".) A work-precision measurement on cells of
//! `sweeps/fig2.toml`: for each method and tolerance, the right-hand-side
//! evaluations summed over the cells and the median and worst end-state
//! errors against a reference at rtol 1e-13.
//!
//! Run: `cargo run --release -p landshark-peers --example higher_order_pairs`
//!
//! The methods are differential-equations' DOP853 and Verner's 7(6), 8(7)
//! and 9(8) pairs (the efficient "e" tableaus with the lower-order
//! interpolant), stepped by the same crate's controller, so that the
//! comparison is of the tableaus. landshark's own DOP853, the sweep's
//! integrator, is printed beside them: the same tableau under its own
//! controller, which takes fewer evaluations than the crate's.

use differential_equations::ode::{solve_ode, ODE};
use differential_equations::prelude::ExplicitRungeKutta;
use differential_equations::solout::DefaultSolout;

use landshark_dynamics::integrate::{integrate, Dynamics, NoObserver, Scales, Tolerance};
use landshark_dynamics::simulate::Probe;
use landshark_dynamics::{FullModel, Gait, Initial, Robot, Waveform};
use landshark_sweep::{Grid, SweepSpec};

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

/// One cell of fig2: a robot, its sinusoid and its run.
struct Cell {
    robot: Robot,
    model: FullModel,
    waveform: Waveform,
    gait: Gait,
    y0: [f64; 6],
    t_end: f64,
}

/// Grid values of each axis kept: every 32nd of fig2's 129, ends included.
const SUBGRID_STRIDE: usize = 32;

/// The cells of `sweeps/fig2.toml` on a 5 x 5 subgrid of its (M2/M1, L2/L1)
/// grid, every gait of its family, set up as the sweep sets them up.
fn cells() -> Vec<Cell> {
    let spec = SweepSpec::parse(include_str!("../../../sweeps/fig2.toml")).expect("shipped spec");
    let grid = Grid::new(&spec);
    let kept = |i: usize| i.is_multiple_of(SUBGRID_STRIDE);
    (0..grid.cells())
        .map(|c| grid.cell(c))
        .filter(|c| {
            let n_l = grid.length_ratio.len();
            kept(c.point / n_l) && kept(c.point % n_l)
        })
        .map(|c| {
            let robot = Robot::paper(c.mass_ratio, c.length_ratio).unwrap();
            let model = FullModel::new(&robot);
            let waveform = c.gait.waveform();
            let gait = Gait::single(waveform).unwrap();
            let y0 = model.initial_state(&Initial::default(), &gait.eval(0.0));
            Cell {
                robot,
                model,
                waveform,
                gait,
                y0,
                t_end: c.gait.t_end(spec.family.duration),
            }
        })
        .collect()
}

/// One cell integrated at one rtol: its end state and its evaluations.
type Run = dyn Fn(&Cell, f64) -> ([f64; 6], usize);

/// The crate's methods differ in type (their stage counts are type
/// parameters); one boxed closure per method keeps the loop generic.
type Method = fn() -> Box<Run>;

macro_rules! method {
    ($ctor:ident) => {{
        fn make() -> Box<Run> {
            Box::new(|c: &Cell, rtol: f64| {
                let atol =
                    Dynamics::absolute_tolerance(&c.model, rtol, &Scales::new(&c.robot, &c.gait));
                let mut m = ExplicitRungeKutta::$ctor()
                    .rtol(rtol)
                    .atol(atol)
                    .max_steps(10_000_000);
                let peer = Peer {
                    model: &c.model,
                    waveform: c.waveform,
                };
                let mut out = DefaultSolout::new();
                let sol = solve_ode(&mut m, &peer, 0.0, c.t_end, &c.y0, &mut out).unwrap();
                (*sol.y.last().unwrap(), sol.evals.function)
            })
        }
        make as Method
    }};
}

fn landshark(c: &Cell, rtol: f64) -> ([f64; 6], usize) {
    let tol = Tolerance::for_model(&c.model, rtol, &Scales::new(&c.robot, &c.gait)).unwrap();
    let r = integrate(
        &c.model,
        &c.gait,
        (0.0, c.y0),
        c.t_end,
        &tol,
        &mut NoObserver,
    )
    .unwrap();
    (r.state, r.stats.evaluations)
}

/// Largest error of `y` against `reference`, in units of the cell's
/// tolerance scale (`atol + rtol |y|` at rtol 1e-8), over the components.
fn scaled_error(c: &Cell, y: &[f64; 6], reference: &[f64; 6]) -> f64 {
    let atol = Dynamics::absolute_tolerance(&c.model, 1e-8, &Scales::new(&c.robot, &c.gait));
    (0..6)
        .map(|i| (y[i] - reference[i]).abs() / (atol[i] + 1e-8 * reference[i].abs()))
        .fold(0.0, f64::max)
}

fn main() {
    let cells = cells();
    let reference: Vec<[f64; 6]> = cells
        .iter()
        .map(|c| (method!(rkv989e)())(c, 1e-13).0)
        .collect();
    println!(
        "{} cells of sweeps/fig2.toml (5 x 5 of its grid, every gait); error: \
         the end state's against rkv989e at rtol 1e-13, in units of the \
         rtol-1e-8 scale",
        cells.len()
    );
    println!(
        "{:<34} {:>7} {:>12} {:>14} {:>14}",
        "method", "rtol", "evaluations", "median error", "worst error"
    );
    let report = |name: &str, rtol: f64, run: &Run| {
        let mut evals = 0usize;
        let mut errors: Vec<f64> = cells
            .iter()
            .zip(&reference)
            .map(|(c, r)| {
                let (y, n) = run(c, rtol);
                evals += n;
                scaled_error(c, &y, r)
            })
            .collect();
        errors.sort_by(f64::total_cmp);
        let (median, worst) = (errors[errors.len() / 2], errors[errors.len() - 1]);
        println!("{name:<34} {rtol:>7.0e} {evals:>12} {median:>14.3} {worst:>14.3}");
    };
    for rtol in [1e-8, 3e-8] {
        report("landshark DOP853", rtol, &landshark);
    }
    let methods: [(&str, Method); 4] = [
        ("differential-equations DOP853", method!(dop853)),
        ("Verner 7(6) rkv766e", method!(rkv766e)),
        ("Verner 8(7) rkv877e", method!(rkv877e)),
        ("Verner 9(8) rkv988e", method!(rkv988e)),
    ];
    for (name, make) in methods {
        let run = make();
        for rtol in [1e-7, 3e-8, 1e-8, 3e-9, 1e-9] {
            report(name, rtol, &*run);
        }
    }
}
