//! The stiff method (diffsol's BDF, `landshark_dynamics::stiff`) against
//! DOP853 at tight tolerance on the Table 1 robots: the same trajectories
//! for the ideal model and both slip laws, the slip invariants kept, and
//! `auto` choosing DOP853 for the ideal models (bit-identical output).

mod common;

use std::f64::consts::PI;

use landshark_dynamics::slip::{DEFAULT_G, DEFAULT_V_EPS_LINEAR, DEFAULT_V_EPS_PACEJKA};
use landshark_dynamics::{
    Gait, Initial, Method, ModelKind, Robot, Sample, Simulation, SlipLaw, Surface,
};

/// The four Table 1 robots with their gaits (the switch moved to 5 pi to
/// keep the runs short).
fn table1() -> Vec<(Robot, Gait)> {
    common::table1(5.0 * PI)
}

fn run(robot: Robot, gait: &Gait, model: ModelKind, method: Method, rtol: f64) -> Vec<Sample> {
    Simulation {
        robot,
        gait: gait.clone(),
        t_end: 6.0 * PI,
        model,
        output_dt: 0.1 * PI,
        rtol,
        initial: Initial::default(),
        method,
    }
    .samples()
    .unwrap()
}

fn models(robot: &Robot) -> [ModelKind; 4] {
    let ice = Surface::Ice.coefficients();
    let dry = Surface::Dry.coefficients();
    [
        ModelKind::Full,
        ModelKind::Slip(SlipLaw::linear_matched_to(
            robot,
            &ice,
            DEFAULT_G,
            DEFAULT_V_EPS_LINEAR,
        )),
        ModelKind::Slip(SlipLaw::Pacejka {
            tyre: ice,
            g: DEFAULT_G,
            v_eps: DEFAULT_V_EPS_PACEJKA,
        }),
        ModelKind::Slip(SlipLaw::Pacejka {
            tyre: dry,
            g: DEFAULT_G,
            v_eps: DEFAULT_V_EPS_PACEJKA,
        }),
    ]
}

/// Largest difference of x, y (relative to the motion's extent) and theta
/// (rad) between two runs on the same output grid.
fn distance(a: &[Sample], b: &[Sample]) -> f64 {
    let scale = a
        .iter()
        .map(|s| s.x.abs().max(s.y.abs()))
        .fold(0.0, f64::max)
        .max(1e-2);
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0, |worst: f64, (r, q)| {
        assert_eq!(r.t, q.t);
        worst
            .max((r.x - q.x).abs() / scale)
            .max((r.y - q.y).abs() / scale)
            .max((r.theta - q.theta).abs())
    })
}

#[test]
fn bdf_matches_dop853_at_tight_tolerance() {
    // DOP853 at rtol 1e-12 is the reference; BDF at 1e-10. Measured worst
    // differences: 3e-9 to 2.5e-7 (ideal, Pacejka ice and dry, linear on
    // rows 1-3) and 8.5e-6 (linear, row 4, whose wheels reverse through the
    // v_eps band most often).
    for (robot, gait) in table1() {
        for model in models(&robot) {
            let reference = run(robot, &gait, model, Method::Dop853, 1e-12);
            let bdf = run(robot, &gait, model, Method::Bdf, 1e-10);
            let d = distance(&reference, &bdf);
            assert!(d < 2e-5, "{robot:?} {model}: {d:e}");
            // And the difference is the method's error: it shrinks with the
            // tolerance.
            let loose = run(robot, &gait, model, Method::Bdf, 1e-7);
            assert!(distance(&reference, &loose) > d, "{robot:?} {model}");
        }
    }
}

#[test]
fn bdf_keeps_the_energy_balance_of_both_laws() {
    // Linear: workless, dKE = W; Pacejka: E_diss = W - dKE >= 0, both from
    // the integrated work and dissipation against the kinetic energy
    // computed from the velocities.
    for (robot, gait) in table1() {
        for model in &models(&robot)[1..] {
            let s = run(robot, &gait, *model, Method::Bdf, 1e-10);
            let (first, last) = (&s[0], s.last().unwrap());
            let slip = last.slip.unwrap();
            let dke = last.kinetic_energy - first.kinetic_energy;
            // The energy exchanged: int |tau phi_dot| dt on the output grid.
            let scale = s.iter().map(|x| (x.tau * x.phi_dot).abs()).sum::<f64>() * 0.1 * PI;
            let residual = dke - (slip.joint_work - slip.dissipated_energy);
            assert!(residual.abs() < 1e-7 * scale, "{model}: {residual:e}");
            if model.as_str() == "linear" {
                assert!(slip.dissipated_energy.abs() < 1e-9 * scale, "{model}");
            } else {
                assert!(slip.dissipated_energy > 0.0, "{model}");
            }
        }
    }
}

#[test]
fn auto_is_dop853_for_the_ideal_models_and_bdf_under_slip() {
    let (robot, gait) = table1().swap_remove(2);
    for model in [ModelKind::Full, ModelKind::Reduced] {
        assert_eq!(Method::Auto.for_model(&model), Method::Dop853);
        // Bit for bit the explicit method's output.
        let auto = run(robot, &gait, model, Method::Auto, 1e-10);
        let dop = run(robot, &gait, model, Method::Dop853, 1e-10);
        assert_eq!(auto, dop, "{model}");
    }
    for model in &models(&robot)[1..] {
        assert_eq!(Method::Auto.for_model(model), Method::Bdf);
        let auto = run(robot, &gait, *model, Method::Auto, 1e-8);
        let bdf = run(robot, &gait, *model, Method::Bdf, 1e-8);
        assert_eq!(auto, bdf, "{model}");
    }
    for m in Method::ALL {
        assert_eq!(m.as_str().parse::<Method>().unwrap(), m);
    }
    assert!("rk4".parse::<Method>().unwrap_err().contains("dop853"));
}

#[test]
fn bdf_stops_on_its_step_budget_with_a_clear_error() {
    use landshark_dynamics::integrate::{NoObserver, Scales, Tolerance};
    use landshark_dynamics::simulate::Probe;
    use landshark_dynamics::SlipModel;
    let (robot, gait) = table1().swap_remove(2);
    let [_, law, ..] = models(&robot);
    let model = SlipModel::new(&robot, *law.slip().unwrap());
    let mut tol = Tolerance::for_model(&model, 1e-8, &Scales::new(&robot, &gait)).unwrap();
    tol.max_steps = 10;
    let y0 = model.initial_state(&Initial::default(), &gait.eval(0.0));
    let e = Method::Bdf
        .integrate(&model, &gait, (0.0, y0), 6.0 * PI, &tol, &mut NoObserver)
        .unwrap_err();
    assert!(e.to_string().contains("too many steps"), "{e}");
}
