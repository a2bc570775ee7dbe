//! Measurements behind the slip models' defaults and the claims in
//! `docs/design.md` and `docs/derivation.md`: the Table 1 robots under the
//! ideal, linear and Pacejka models; the convergence in `v_eps`; DOP853's
//! step count against the friction stiffness; the limit a -> 0.
//!
//! `cargo run --release -p landshark-dynamics --example slip_measurements [what]`
//! with `what` one of `table1`, `veps`, `stiffness`, `limit`, `directional`,
//! `directional-veps` (default: all).

use std::f64::consts::PI;
use std::time::Instant;

use landshark_dynamics::slip::{DEFAULT_G, DEFAULT_V_EPS_LINEAR, DEFAULT_V_EPS_PACEJKA};
use landshark_dynamics::{
    Gait, Initial, Method, ModelKind, Robot, Segment, Simulation, SlipLaw, Surface, Waveform,
};

fn robots() -> Vec<(&'static str, Robot, Gait)> {
    let single = |a: f64, w: f64| Gait::single(Waveform::sine(a, w)).unwrap();
    let switching = || {
        Gait::new(vec![
            Segment {
                waveform: Waveform::sine(0.1, 9.2),
                until: Some(10.0 * PI),
            },
            Segment {
                waveform: Waveform::sine(0.46, 2.0),
                until: None,
            },
        ])
        .unwrap()
    };
    vec![
        (
            "row1 (2, 2)",
            Robot::paper(2.0, 2.0).unwrap(),
            single(0.05, 1.0),
        ),
        (
            "row2 (1, 0.5)",
            Robot::paper(1.0, 0.5).unwrap(),
            single(0.1, 1.0),
        ),
        (
            "row3 (2.1, 0.5)",
            Robot::paper(2.1, 0.5).unwrap(),
            switching(),
        ),
        (
            "row4 (0.48, 2)",
            Robot::paper(0.48, 2.0).unwrap(),
            switching(),
        ),
    ]
}

fn run(robot: Robot, gait: &Gait, model: ModelKind, rtol: f64) -> (f64, f64, f64, usize, f64, f64) {
    run_with(robot, gait, model, rtol, Method::Dop853)
}

/// The measurements in `docs/design.md` and `docs/derivation.md` before the
/// BDF method were made with DOP853 (`run`); `directional` uses BDF.
fn run_with(
    robot: Robot,
    gait: &Gait,
    model: ModelKind,
    rtol: f64,
    method: Method,
) -> (f64, f64, f64, usize, f64, f64) {
    let sim = Simulation {
        robot,
        gait: gait.clone(),
        t_end: 20.0 * PI,
        model,
        output_dt: 20.0 * PI,
        rtol,
        initial: Initial::default(),
        method,
    };
    let t = Instant::now();
    let mut first = None;
    match sim.run(|s| {
        first.get_or_insert(*s);
    }) {
        Ok(sum) => {
            let secs = t.elapsed().as_secs_f64();
            let e = sum.last.slip.map_or(0.0, |s| s.dissipated_energy);
            let f = first.unwrap_or_default();
            (
                sum.last.x,
                sum.last.rho - f.rho,
                e,
                sum.stats.accepted,
                secs,
                sum.last.kinetic_energy,
            )
        }
        Err(e) => {
            println!("    failed: {e}");
            (f64::NAN, f64::NAN, f64::NAN, 0, 0.0, f64::NAN)
        }
    }
}

fn pacejka(s: Surface, v_eps: f64) -> ModelKind {
    ModelKind::Slip(SlipLaw::Pacejka {
        tyre: s.coefficients(),
        g: DEFAULT_G,
        v_eps,
    })
}

fn table1() {
    println!(
        "# Table 1 robots, t_end = 20 pi, rtol 1e-8: x_end, delta rho, E_diss, steps, seconds"
    );
    for (name, robot, gait) in robots() {
        println!("{name}");
        let show = |label: &str, m: ModelKind| {
            let (x, dr, e, n, s, ke) = run(robot, &gait, m, 1e-8);
            println!("  {label:<22} x = {x:>10.5}  drho = {dr:>10.5}  E_diss = {e:>10.4e}  KE = {ke:>9.4e} steps = {n:>8}  {s:.3} s");
        };
        show("ideal", ModelKind::Full);
        for s in Surface::ALL {
            let tyre = s.coefficients();
            show(
                &format!("linear matched {s}"),
                ModelKind::Slip(SlipLaw::linear_matched_to(
                    &robot,
                    &tyre,
                    DEFAULT_G,
                    DEFAULT_V_EPS_LINEAR,
                )),
            );
            show(&format!("pacejka {s}"), pacejka(s, DEFAULT_V_EPS_PACEJKA));
        }
    }
}

fn veps() {
    println!("# convergence in v_eps (rtol 1e-10): x_end per robot");
    for (name, robot, gait) in robots() {
        println!("{name}");
        let tyre = Surface::Ice.coefficients();
        for v in [1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 1e-5] {
            let lin = ModelKind::Slip(SlipLaw::linear_matched_to(&robot, &tyre, DEFAULT_G, v));
            let (xl, _, _, nl, _, _) = run(robot, &gait, lin, 1e-10);
            let (xp, _, _, np, _, _) = run(robot, &gait, pacejka(Surface::Ice, v), 1e-10);
            println!("  v_eps {v:>7.0e}  linear x = {xl:>12.8} ({nl:>7} steps)  pacejka(ice) x = {xp:>12.8} ({np:>7} steps)");
        }
    }
}

fn stiffness() {
    println!("# DOP853 steps against friction stiffness (row 3, rtol 1e-8, v_eps default)");
    let (_, robot, gait) = robots().swap_remove(2);
    for scale in [0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0] {
        let mut tyre = Surface::Ice.coefficients();
        tyre.d *= scale;
        let k = tyre.cornering_stiffness() * DEFAULT_G;
        let lin = ModelKind::Slip(SlipLaw::linear_matched_to(
            &robot,
            &tyre,
            DEFAULT_G,
            DEFAULT_V_EPS_LINEAR,
        ));
        let pac = ModelKind::Slip(SlipLaw::Pacejka {
            tyre,
            g: DEFAULT_G,
            v_eps: DEFAULT_V_EPS_PACEJKA,
        });
        let (_, _, _, nl, sl, _) = run(robot, &gait, lin, 1e-8);
        let (_, _, _, np, sp, _) = run(robot, &gait, pac, 1e-8);
        println!("  B C D g = {k:>8.2} 1/rad   linear: {nl:>8} steps {sl:>7.3} s   pacejka: {np:>8} steps {sp:>7.3} s");
    }
    let (_, _, _, n, s, _) = run(robot, &gait, ModelKind::Full, 1e-8);
    println!("  ideal: {n} steps {s:.3} s");
}

fn limit() {
    println!("# linear model as a -> 0 (rtol 1e-9): x_end and delta rho against the ideal");
    for (name, robot, gait) in robots() {
        let (xi, dri, _, _, _, _) = run(robot, &gait, ModelKind::Full, 1e-9);
        println!("{name}: ideal x = {xi:.6}, drho = {dri:.6}");
        for a in [1e-1, 1e-2, 1e-3, 1e-4, 1e-5] {
            let m = ModelKind::Slip(SlipLaw::Linear {
                a: [a, a],
                v_eps: DEFAULT_V_EPS_LINEAR,
            });
            let (x, dr, _, n, s, _) = run(robot, &gait, m, 1e-9);
            println!("  a = {a:>6.0e}  x = {x:>12.6}  drho = {dr:>12.6}  steps = {n:>8} {s:.2} s");
        }
    }
}

fn directional() {
    println!("# paper's linear law and the direction-aware variant as a -> 0 (BDF, rtol 1e-10): x_end and the joint work W against the ideal");
    for (name, robot, gait) in robots() {
        let (xi, dri, _, _, _, _) = run(robot, &gait, ModelKind::Full, 1e-10);
        println!("{name}: ideal x = {xi:.6}, drho = {dri:.6}");
        for a in [1e-1, 1e-2, 1e-3, 1e-4] {
            for (label, law) in [
                (
                    "linear",
                    SlipLaw::Linear {
                        a: [a, a],
                        v_eps: DEFAULT_V_EPS_LINEAR,
                    },
                ),
                (
                    "directional",
                    SlipLaw::LinearDirectional {
                        a: [a, a],
                        v_eps: DEFAULT_V_EPS_LINEAR,
                    },
                ),
            ] {
                let (x, dr, e, n, s, _) =
                    run_with(robot, &gait, ModelKind::Slip(law), 1e-10, Method::Bdf);
                println!(
                    "  a = {a:>6.0e} {label:>12}  x = {x:>12.6}  drho = {dr:>12.6}  E_diss = {e:>9.1e}  steps = {n:>7} {s:.2} s"
                );
            }
        }
    }
}

/// The direction-aware law's convergence in `v_eps`, by method: the four
/// Table 1 robots (`a` matched to ice, as in Fig. 6) and a robot whose
/// wheel reverses at a few `v_eps` early in the run (found by an
/// independent check), each integrated by DOP853 and by BDF at rtol 1e-10:
/// x at the end, accepted steps, seconds.
fn directional_veps() {
    println!("# direction-aware law: x_end against v_eps, DOP853 and BDF at rtol 1e-10");
    let tyre = Surface::Ice.coefficients();
    let mut cases: Vec<(String, Robot, Gait, [f64; 2], f64)> = robots()
        .into_iter()
        .map(|(name, robot, gait)| {
            let SlipLaw::Linear { a, .. } =
                SlipLaw::linear_matched_to(&robot, &tyre, DEFAULT_G, DEFAULT_V_EPS_LINEAR)
            else {
                unreachable!("a linear law")
            };
            (
                format!("{name}, a matched to ice"),
                robot,
                gait,
                a,
                20.0 * PI,
            )
        })
        .collect();
    let early = Robot::new(1.2, 1.2 * 2.1, 0.9, 0.9 * 0.6, None, None).expect("robot");
    let gait = Gait::single(Waveform::Sinusoid {
        offset: 0.0,
        amplitude: 0.5,
        omega: 2.0,
        phase: 0.4,
    })
    .expect("gait");
    cases.push((
        "early reversal (m1 1.2, l1 0.9, 2.1, 0.6; 0.5 sin(2t + 0.4); a 0.3, 0.15)".into(),
        early,
        gait,
        [0.3, 0.15],
        8.0,
    ));
    for (name, robot, gait, a, t_end) in cases {
        println!("{name}, t_end = {t_end:.4}");
        for v_eps in [1e-3, 1e-4, 1e-5, 1e-6, 1e-7] {
            let model = ModelKind::Slip(SlipLaw::LinearDirectional { a, v_eps });
            let mut line = format!("  v_eps {v_eps:>7.0e}");
            for method in [Method::Dop853, Method::Bdf] {
                let (x, n, secs) = run_to(robot, &gait, model, 1e-10, method, t_end);
                line += &format!("  {method:?}: x = {x:>12.8} ({n:>8} steps, {secs:>6.2} s)");
            }
            println!("{line}");
        }
    }
}

/// x at `t_end`, accepted steps and seconds of one run from rest.
fn run_to(
    robot: Robot,
    gait: &Gait,
    model: ModelKind,
    rtol: f64,
    method: Method,
    t_end: f64,
) -> (f64, usize, f64) {
    let sim = Simulation {
        robot,
        gait: gait.clone(),
        t_end,
        model,
        output_dt: t_end,
        rtol,
        initial: Initial::default(),
        method,
    };
    let t = Instant::now();
    match sim.run(|_| {}) {
        Ok(sum) => (sum.last.x, sum.stats.accepted, t.elapsed().as_secs_f64()),
        Err(e) => {
            println!("    failed: {e}");
            (f64::NAN, 0, t.elapsed().as_secs_f64())
        }
    }
}

fn main() {
    let what = std::env::args().nth(1).unwrap_or_else(|| "all".into());
    if what == "directional-veps" || what == "all" {
        directional_veps();
    }
    if what == "table1" || what == "all" {
        table1();
    }
    if what == "veps" || what == "all" {
        veps();
    }
    if what == "stiffness" || what == "all" {
        stiffness();
    }
    if what == "limit" || what == "all" {
        limit();
    }
    if what == "directional" || what == "all" {
        directional();
    }
}
