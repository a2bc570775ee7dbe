//! Physical invariants of the slip models, on the Table 1 robots: the linear
//! law is workless, the Pacejka law dissipates exactly what the energy
//! balance says, stiff tyres tend to the ideal constraints, the mirror
//! symmetry survives slip, the regularisation converges, and the measured
//! limit a -> 0 of the linear law (which is *not* the ideal model).

mod common;

use std::f64::consts::PI;

use landshark_dynamics::constraints::Constraints;
use landshark_dynamics::slip::{SlipModel, DEFAULT_G, DEFAULT_V_EPS_LINEAR, DEFAULT_V_EPS_PACEJKA};
use landshark_dynamics::{
    Gait, Initial, MagicFormula, ModelKind, Robot, Sample, Simulation, SlipLaw, Surface,
};

/// The four Table 1 robots with their gaits.
fn table1() -> Vec<(Robot, Gait)> {
    common::table1(10.0 * PI)
}

fn sim(robot: Robot, gait: Gait, model: ModelKind, t_end: f64, dt: f64, rtol: f64) -> Simulation {
    Simulation {
        robot,
        gait,
        t_end,
        model,
        output_dt: dt,
        rtol,
        initial: Initial::default(),
        // The measurements these tests pin down were made with DOP853; the
        // BDF method is checked against it in tests/stiff.rs.
        method: landshark_dynamics::Method::Dop853,
    }
}

/// x at `t_end` of a run from rest at rtol 1e-9.
fn final_x(robot: Robot, gait: &Gait, model: ModelKind, t_end: f64) -> f64 {
    sim(robot, gait.clone(), model, t_end, t_end, 1e-9)
        .samples()
        .unwrap()
        .last()
        .unwrap()
        .x
}

fn linear(a: f64) -> ModelKind {
    ModelKind::Slip(SlipLaw::Linear {
        a: [a, a],
        v_eps: DEFAULT_V_EPS_LINEAR,
    })
}

fn pacejka(tyre: MagicFormula) -> ModelKind {
    ModelKind::Slip(SlipLaw::Pacejka {
        tyre,
        g: DEFAULT_G,
        v_eps: DEFAULT_V_EPS_PACEJKA,
    })
}

/// `int tau phi_dot dt` by Simpson's rule on a uniform grid with an even
/// number of intervals: an independent but rougher check of the integrated
/// joint work (the torque spikes where a wheel reverses).
fn joint_work_by_quadrature(s: &[Sample]) -> f64 {
    assert!(
        s.len() % 2 == 1,
        "Simpson needs an even number of intervals"
    );
    let h = s[1].t - s[0].t;
    let p = |i: usize| s[i].tau * s[i].phi_dot;
    let mut sum = p(0) + p(s.len() - 1);
    for i in 1..s.len() - 1 {
        sum += if i % 2 == 1 { 4.0 } else { 2.0 } * p(i);
    }
    sum * h / 3.0
}

/// `|tau phi_dot|` integrated: the scale of the energy exchanged.
fn work_scale(s: &[Sample]) -> f64 {
    s.iter().map(|x| (x.tau * x.phi_dot).abs()).sum::<f64>() * (s[1].t - s[0].t)
}

/// Rolling speeds of the two wheel pairs at a sample.
fn rolling(c: &Constraints, s: &Sample) -> [f64; 2] {
    let v = s.velocity();
    c.rolling(s.theta, s.phi, [v[0], v[1], s.xi[2]], s.phi_dot)
}

#[test]
fn linear_law_is_workless_through_wheel_reversals() {
    // d KE/dt = tau phi_dot, as for the ideal constraints: the change of
    // kinetic energy equals the joint's work, over the whole Table 1 runs.
    // The wheel velocities swing past the axles (where the principal skid
    // angle jumps by pi) 99 times over the four runs (measured).
    let mut reversals = 0;
    for (robot, gait) in table1() {
        let tyre = Surface::Ice.coefficients();
        let law = SlipLaw::linear_matched_to(&robot, &tyre, DEFAULT_G, DEFAULT_V_EPS_LINEAR);
        let s = sim(
            robot,
            gait,
            ModelKind::Slip(law),
            20.0 * PI,
            1e-3 * PI,
            1e-10,
        )
        .samples()
        .unwrap();
        // A reversal: the wheel velocity swings past the axle, |skid angle|
        // beyond pi/4 (|w| > |u|), where the principal skid angle jumps.
        let mut past = [false; 2];
        for x in &s {
            let angle = x.slip.unwrap().angle;
            for i in 0..2 {
                let now = angle[i].abs() > std::f64::consts::FRAC_PI_4;
                if now && !past[i] {
                    reversals += 1;
                }
                past[i] = now;
            }
        }
        let last = s.last().unwrap();
        let slip = last.slip.unwrap();
        let scale = work_scale(&s);
        let dke = last.kinetic_energy - s[0].kinetic_energy;
        assert!(
            (dke - slip.joint_work).abs() < 1e-8 * scale,
            "{robot:?}: dKE = {dke}, work = {} (scale {scale})",
            slip.joint_work
        );
        // The same within the quadrature error of the sampled torque.
        let quad = joint_work_by_quadrature(&s);
        assert!((dke - quad).abs() < 3e-5 * scale, "{dke} vs {quad}");
        assert!(slip.dissipated_energy.abs() < 1e-12 * scale);
    }
    assert!(reversals >= 50, "only {reversals} wheel reversals");
}

#[test]
fn pacejka_dissipates_what_the_energy_balance_says() {
    for (robot, gait) in table1() {
        let s = sim(
            robot,
            gait,
            pacejka(Surface::Snow.coefficients()),
            4.0 * PI,
            1e-3 * PI,
            1e-10,
        )
        .samples()
        .unwrap();
        let model = SlipModel::new(
            &robot,
            *ModelKind::slip(&pacejka(Surface::Snow.coefficients())).unwrap(),
        );
        // P_diss >= 0 at every sample, evaluated from the model at the
        // sample's state.
        for x in &s {
            let v = x.velocity();
            let st = [x.x, x.y, x.theta, v[0], v[1], x.xi[2], 0.0, 0.0];
            let joint = landshark_dynamics::JointState {
                phi: x.phi,
                phi_dot: x.phi_dot,
                phi_ddot: 0.0,
            };
            assert!(model.solve(&st, &joint).dissipation >= 0.0, "t = {}", x.t);
        }
        // The integrated dissipation equals the joint's work minus the gain
        // of kinetic energy, and grows monotonically.
        let last = s.last().unwrap();
        let slip = last.slip.unwrap();
        let e = slip.dissipated_energy;
        let dke = last.kinetic_energy - s[0].kinetic_energy;
        let scale = work_scale(&s);
        assert!(e > 0.0, "{e}");
        let balance = slip.joint_work - dke;
        assert!(
            (e - balance).abs() < 1e-8 * scale,
            "{robot:?}: E_diss = {e}, work - dKE = {balance}"
        );
        let quad = joint_work_by_quadrature(&s) - dke;
        assert!((e - quad).abs() < 3e-5 * scale, "{e} vs {quad}");
        for w in s.windows(2) {
            let (a, b) = (w[0].slip.unwrap(), w[1].slip.unwrap());
            assert!(b.dissipated_energy >= a.dissipated_energy - 1e-12 * scale);
        }
    }
}

#[test]
fn stiff_tyres_tend_to_the_ideal_model() {
    // Scaling the peak factor D scales the cornering stiffness and the
    // saturation force: the lateral slip and the distance from the ideal
    // trajectory shrink like 1/D.
    let (robot, gait) = table1().swap_remove(2);
    let t_end = 4.0 * PI;
    let ideal = sim(robot, gait.clone(), ModelKind::Full, t_end, t_end, 1e-10)
        .samples()
        .unwrap();
    let xi = ideal.last().unwrap();
    let mut errors = Vec::new();
    for scale in [1.0, 10.0, 100.0] {
        let mut tyre = Surface::Ice.coefficients();
        tyre.d *= scale;
        let s = sim(robot, gait.clone(), pacejka(tyre), t_end, t_end, 1e-10)
            .samples()
            .unwrap();
        let last = s.last().unwrap();
        errors.push((last.x - xi.x).hypot(last.y - xi.y) + (last.rho - xi.rho).abs());
    }
    assert!(errors[0] > 1e-3, "{errors:?}");
    assert!(errors[1] < errors[0] / 5.0, "{errors:?}");
    assert!(errors[2] < errors[1] / 5.0, "{errors:?}");
    assert!(errors[2] < 2e-3, "{errors:?}");
}

#[test]
fn mirror_symmetry_survives_slip() {
    // phi -> -phi mirrors the motion: y and theta change sign, x stays.
    let tyre = Surface::Wet.coefficients();
    for (robot, gait) in table1() {
        for model in [
            ModelKind::Slip(SlipLaw::linear_matched_to(
                &robot,
                &tyre,
                DEFAULT_G,
                DEFAULT_V_EPS_LINEAR,
            )),
            pacejka(tyre),
        ] {
            let a = sim(robot, gait.clone(), model, 6.0, 0.1, 1e-10)
                .samples()
                .unwrap();
            let b = sim(robot, gait.mirrored(), model, 6.0, 0.1, 1e-10)
                .samples()
                .unwrap();
            for (p, q) in a.iter().zip(&b) {
                let (sp, sq) = (p.slip.unwrap(), q.slip.unwrap());
                assert!((p.x - q.x).abs() < 1e-7, "{model}: x at {}", p.t);
                assert!((p.y + q.y).abs() < 1e-7, "{model}: y at {}", p.t);
                assert!(
                    (p.theta + q.theta).abs() < 1e-7,
                    "{model}: theta at {}",
                    p.t
                );
                assert!((sp.slip_speed[0] + sq.slip_speed[0]).abs() < 1e-6);
                assert!((sp.dissipated_energy - sq.dissipated_energy).abs() < 1e-9);
            }
        }
    }
}

#[test]
fn mirror_symmetry_holds_for_the_directional_law_and_for_bdf() {
    // The same symmetry for the law with the skid angle a lambda sign(u),
    // integrated by DOP853 and by BDF, and for Pacejka tyres under BDF:
    // neither the law nor the method may prefer a side.
    let tyre = Surface::Wet.coefficients();
    for (robot, gait) in table1().into_iter().skip(1).step_by(2) {
        let directional =
            match SlipLaw::linear_matched_to(&robot, &tyre, DEFAULT_G, DEFAULT_V_EPS_LINEAR) {
                SlipLaw::Linear { a, v_eps } => {
                    ModelKind::Slip(SlipLaw::LinearDirectional { a, v_eps })
                }
                other => unreachable!("linear_matched_to gave {other:?}"),
            };
        for (model, method) in [
            (directional, landshark_dynamics::Method::Dop853),
            (directional, landshark_dynamics::Method::Bdf),
            (pacejka(tyre), landshark_dynamics::Method::Bdf),
        ] {
            let run = |g: Gait| {
                let mut s = sim(robot, g, model, 6.0, 0.1, 1e-10);
                s.method = method;
                s.samples().unwrap()
            };
            let (a, b) = (run(gait.clone()), run(gait.mirrored()));
            assert_eq!(a.len(), b.len());
            let scale = a
                .iter()
                .map(|p| p.x.abs().max(p.y.abs()))
                .fold(1.0, f64::max);
            for (p, q) in a.iter().zip(&b) {
                let what = format!("{model} with {method:?} at t = {}", p.t);
                assert!((p.x - q.x).abs() < 1e-7 * scale, "x: {what}");
                assert!((p.y + q.y).abs() < 1e-7 * scale, "y: {what}");
                assert!((p.theta + q.theta).abs() < 1e-7, "theta: {what}");
                let (sp, sq) = (p.slip.unwrap(), q.slip.unwrap());
                assert!(
                    (sp.slip_speed[0] + sq.slip_speed[0]).abs() < 1e-6,
                    "slip: {what}"
                );
            }
        }
    }
}

#[test]
fn results_converge_as_the_regularisation_goes_to_zero() {
    // The distance between successive refinements of v_eps shrinks.
    let (robot, gait) = table1().swap_remove(2);
    let tyre = Surface::Ice.coefficients();
    for law in [
        |v: f64, r: &Robot, t: &MagicFormula| SlipLaw::linear_matched_to(r, t, DEFAULT_G, v),
        |v: f64, _: &Robot, t: &MagicFormula| SlipLaw::Pacejka {
            tyre: *t,
            g: DEFAULT_G,
            v_eps: v,
        },
    ] {
        let x: Vec<f64> = [1e-1, 1e-2, 1e-3, 1e-4]
            .iter()
            .map(|&v| {
                let m = ModelKind::Slip(law(v, &robot, &tyre));
                let s = sim(robot, gait.clone(), m, 20.0 * PI, 20.0 * PI, 1e-9);
                s.samples().unwrap().last().unwrap().x
            })
            .collect();
        let d: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        assert!(d[1] < d[0] / 3.0 && d[2] < d[1] / 3.0, "{x:?}");
        assert!(d[2] < 1e-3 * x[3].abs(), "{x:?}");
    }
}

/// The linear law's a -> 0 limit, measured. Each wheel pair's force is
/// bounded by pi / (2a) and perpendicular to its velocity; the skid angle
/// near 0 (rolling forwards) is stable, and a wheel pushed to roll
/// backwards is held at a skid angle near +-pi/2 instead, with a force along
/// its heading: in the limit a wheel pair may roll forwards without skid or
/// stand still in its rolling direction, but never roll backwards. That is
/// not the ideal model, whose wheels roll both ways.
#[test]
fn linear_limit_is_a_ratchet_not_the_ideal_model() {
    let (robot, gait) = table1().swap_remove(2);
    let t_end = 20.0 * PI;
    let ideal = sim(robot, gait.clone(), ModelKind::Full, t_end, 0.01, 1e-9)
        .samples()
        .unwrap();
    let c = Constraints::new(&robot);
    let speed = |s: &[Sample]| s.iter().map(|x| x.velocity()[0].abs()).fold(0.0, f64::max);
    let most_backwards = |s: &[Sample]| {
        s.iter()
            .map(|x| {
                let u = rolling(&c, x);
                u[0].min(u[1])
            })
            .fold(f64::INFINITY, f64::min)
    };
    // The ideal wheels roll backwards by a sizeable fraction of the speed.
    let v_ideal = speed(&ideal);
    assert!(most_backwards(&ideal) < -0.05 * v_ideal);
    let mut x = Vec::new();
    for a in [1e-1, 1e-2, 1e-3] {
        let s = sim(robot, gait.clone(), linear(a), t_end, 0.01, 1e-9)
            .samples()
            .unwrap();
        if a == 1e-3 {
            // Near the limit no wheel rolls backwards beyond the
            // regularisation band.
            assert!(
                most_backwards(&s) > -0.01 * v_ideal,
                "{}",
                most_backwards(&s)
            );
        }
        x.push(s.last().unwrap().x);
    }
    // The sequence converges (geometrically) ...
    let (d1, d2) = ((x[1] - x[0]).abs(), (x[2] - x[1]).abs());
    assert!(d2 < d1 / 4.0, "{x:?}");
    // ... to a limit (Aitken-free: the last step bounds the rest) that
    // lies far from the ideal model's displacement.
    let xi = ideal.last().unwrap().x;
    assert!(
        (x[2] - xi).abs() > 10.0 * d2 && (x[2] - xi).abs() > 0.1 * xi.abs(),
        "{x:?} vs {xi}"
    );
}

/// Table 1 row 1 moves towards +x and its ideal wheels roll backwards only
/// now and then (2 % of the time): the limit a -> 0 lies close to the ideal
/// run but is not it. The measured sequence converges geometrically, and
/// the gap to the ideal displacement is many times the remainder that the
/// observed ratio of successive differences leaves (docs/derivation.md).
#[test]
fn linear_limit_is_near_but_not_the_ideal_model_for_row_1() {
    let (robot, gait) = table1().swap_remove(0);
    let t_end = 20.0 * PI;
    let xi = final_x(robot, &gait, ModelKind::Full, t_end);
    let x: Vec<f64> = [1e-1, 1e-2, 1e-3]
        .iter()
        .map(|&a| final_x(robot, &gait, linear(a), t_end))
        .collect();
    let (d1, d2) = ((x[1] - x[0]).abs(), (x[2] - x[1]).abs());
    let ratio = d2 / d1;
    assert!(ratio < 0.25, "{x:?}");
    let remainder = d2 * ratio / (1.0 - ratio);
    // Farther than the ideal robot gets, by more than 5 remainders and 1 %.
    let gap = x[2] - xi;
    assert!(
        gap > 5.0 * remainder && gap > 0.01 * xi.abs(),
        "{x:?} vs ideal {xi}"
    );
}

#[test]
fn linear_limit_reverses_robots_that_roll_backwards() {
    // Table 1 rows 2 and 4 move towards -x in the ideal model (their wheels
    // roll backwards relative to their headings most of the time). The
    // linear law with a > 0 only lets wheels roll forwards in the limit, so
    // the robots end up on the +x side.
    for row in [1, 3] {
        reverses(row);
    }
}

fn reverses(row: usize) {
    let (robot, gait) = table1().swap_remove(row);
    let t_end = 20.0 * PI;
    let xi = final_x(robot, &gait, ModelKind::Full, t_end);
    assert!(xi < -1.0, "row {row}: ideal x {xi}");
    let xs: Vec<f64> = [1e-1, 1e-2]
        .iter()
        .map(|&a| final_x(robot, &gait, linear(a), t_end))
        .collect();
    assert!(xs.iter().all(|&x| x > 0.0), "row {row}: {xs:?}");
    assert!(
        (xs[1] - xs[0]).abs() < 0.05 * xs[1].abs(),
        "row {row}: {xs:?}"
    );
}

/// The direction-aware variant (`delta = a lambda sign(u)`, not the
/// paper's): workless like the paper's law, but tyre-like in both rolling
/// directions, so as a -> 0 it tends to the ideal model where the paper's
/// law tends to the ratchet (rows 3 and 4 of Table 1; measured with BDF,
/// `slip_measurements directional`).
#[test]
fn directional_law_tends_to_the_ideal_model_where_the_paper_law_does_not() {
    let t_end = 20.0 * PI;
    for (robot, gait) in table1().into_iter().skip(2) {
        let run = |model: ModelKind| {
            let mut s = sim(robot, gait.clone(), model, t_end, 0.1 * PI, 1e-10);
            s.method = landshark_dynamics::Method::Bdf;
            s.samples().unwrap()
        };
        let ideal = run(ModelKind::Full);
        let xi = ideal.last().unwrap().x;
        let mut errors = Vec::new();
        for a in [1e-1, 1e-2, 1e-3] {
            let s = run(ModelKind::Slip(SlipLaw::LinearDirectional {
                a: [a, a],
                v_eps: DEFAULT_V_EPS_LINEAR,
            }));
            let last = s.last().unwrap();
            let slip = last.slip.unwrap();
            // Workless.
            let scale = work_scale(&s);
            assert!(slip.dissipated_energy.abs() < 1e-12 * scale);
            assert!(
                (last.kinetic_energy - s[0].kinetic_energy - slip.joint_work).abs() < 1e-7 * scale
            );
            errors.push((last.x - xi).abs() / xi.abs());
        }
        assert!(
            errors[1] < errors[0] / 3.0 && errors[2] < errors[1] / 3.0,
            "{errors:?}"
        );
        assert!(errors[2] < 5e-3, "{errors:?}");
        // The paper's law at the same a keeps far from the ideal (row 3) or
        // turns the robot round (row 4).
        let paper = run(ModelKind::Slip(SlipLaw::Linear {
            a: [1e-2, 1e-2],
            v_eps: DEFAULT_V_EPS_LINEAR,
        }));
        let xp = paper.last().unwrap().x;
        assert!((xp - xi).abs() > 0.2 * xi.abs(), "{xp} vs {xi}");
    }
}

/// A robot whose wheel pair 1 reverses at about 3.6e-4 m/s early in the run
/// (found by an independent check): the direction-aware law's smoothing
/// band decides how it moves, so it shows whether a `v_eps` is converged.
fn early_reversal() -> (Robot, Gait) {
    let robot = Robot::new(1.2, 1.2 * 2.1, 0.9, 0.9 * 0.6, None, None).unwrap();
    let gait = Gait::single(landshark_dynamics::Waveform::Sinusoid {
        offset: 0.0,
        amplitude: 0.5,
        omega: 2.0,
        phase: 0.4,
    })
    .unwrap();
    (robot, gait)
}

fn directional(v_eps: f64) -> ModelKind {
    ModelKind::Slip(SlipLaw::LinearDirectional {
        a: [0.3, 0.15],
        v_eps,
    })
}

/// The direction-aware law's default `v_eps` is converged where the
/// paper's law's (1e-4) is not: on a wheel that reverses near rest, x at
/// t = 8 moves by 13 % from 1e-4 to 1e-5 x the default, by under 1 % from
/// the default to a tenth of it, and the refinements shrink.
#[test]
fn directional_law_is_converged_in_v_eps_at_its_default() {
    use landshark_dynamics::slip::DEFAULT_V_EPS_LINEAR_DIRECTIONAL as V;
    let (robot, gait) = early_reversal();
    let x = |v: f64| final_x(robot, &gait, directional(v), 8.0);
    let (coarse, default, fine) = (x(1e-4), x(V), x(V / 10.0));
    assert!(
        (default - fine).abs() < 0.01 * fine.abs(),
        "{default} against {fine}"
    );
    assert!(
        (coarse - fine).abs() > 0.05 * fine.abs(),
        "the case no longer tells v_eps apart: {coarse} against {fine}"
    );
    assert!((x(V * 10.0) - fine).abs() > 3.0 * (default - fine).abs());
}

/// `method = "auto"` integrates the direction-aware law with DOP853, whose
/// result moves by 0.03 % when the tolerance is a hundred times tighter;
/// the default BDF of the other slip laws can settle on another solution
/// across its switching band (here x = 0.1788 against 0.1000 at rtol 1e-10;
/// docs/design.md).
#[test]
fn auto_integrates_the_directional_law_with_dop853_and_agrees_with_tight_rtol() {
    use landshark_dynamics::slip::DEFAULT_V_EPS_LINEAR_DIRECTIONAL as V;
    use landshark_dynamics::Method;
    let law = directional(V);
    assert_eq!(Method::Auto.for_model(&law), Method::Dop853);
    for other in [linear(0.1), pacejka(Surface::Ice.coefficients())] {
        assert_eq!(Method::Auto.for_model(&other), Method::Bdf);
    }
    let (robot, gait) = early_reversal();
    let run = |rtol: f64, method: Method| {
        let mut s = sim(robot, gait.clone(), law, 1.5, 1.5, rtol);
        s.method = method;
        s.samples().unwrap().last().unwrap().x
    };
    let reference = run(1e-12, Method::Dop853);
    let auto = run(1e-10, Method::Auto);
    assert!(
        (auto - reference).abs() < 1e-3 * reference.abs(),
        "{auto} against {reference}"
    );
}
