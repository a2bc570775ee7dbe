//! Invariants of the dynamics: independent cross-checks, not snapshots.

mod common;

use landshark_dynamics::constraints::Constraints;
use landshark_dynamics::{
    Gait, Initial, ModelKind, Partition, Region, Robot, Sample, Segment, Simulation, Waveform,
};
use std::f64::consts::PI;

fn sim(robot: Robot, gait: Gait, t_end: f64, model: ModelKind, dt: f64, rtol: f64) -> Simulation {
    Simulation {
        robot,
        gait,
        t_end,
        model,
        output_dt: dt,
        rtol,
        initial: Initial::default(),
        method: landshark_dynamics::Method::Auto,
    }
}

fn sine(amplitude: f64, omega: f64) -> Gait {
    Gait::single(Waveform::sine(amplitude, omega)).unwrap()
}

/// The paper's two-segment gait of Table 1 rows 3-4, switching at 10 pi.
fn table1_switching() -> Gait {
    common::switching(10.0 * PI)
}

/// A gait whose rate jumps at a switch at an arbitrary time.
fn jumping_gait() -> Gait {
    let ts: f64 = 2.3;
    let omega2 = 3.1;
    let a1: f64 = 0.3;
    let phi_s = a1 * (1.7 * ts).sin();
    // Choose segment 2's phase so phi is continuous at ts, with a different rate.
    let a2: f64 = 0.5;
    let phase = (phi_s / a2).asin() - omega2 * ts;
    Gait::new(vec![
        Segment {
            waveform: Waveform::sine(a1, 1.7),
            until: Some(ts),
        },
        Segment {
            waveform: Waveform::Sinusoid {
                offset: 0.0,
                amplitude: a2,
                omega: omega2,
                phase,
            },
            until: None,
        },
    ])
    .unwrap()
}

fn max_abs(samples: &[Sample], f: impl Fn(&Sample) -> f64) -> f64 {
    samples.iter().map(|s| f(s).abs()).fold(0.0, f64::max)
}

#[test]
fn reduced_and_full_models_agree() {
    let cases: Vec<(f64, f64, Gait, f64)> = vec![
        (0.1, 0.1, sine(0.4, 2.0), 12.0),
        (10.0, 0.1, sine(0.8, 1.0), 12.0),
        (0.1, 10.0, sine(0.6, 3.0), 8.0),
        (10.0, 10.0, sine(1.2, 1.5), 8.0),
        (2.1, 0.5, table1_switching(), 20.0 * PI),
        (0.48, 2.0, table1_switching(), 20.0 * PI),
        (0.7, 1.9, jumping_gait(), 6.0),
        (3.3, 0.35, jumping_gait(), 6.0),
    ];
    for (mu, ell, gait, t_end) in cases {
        let robot = Robot::paper(mu, ell).unwrap();
        let full = sim(robot, gait.clone(), t_end, ModelKind::Full, 0.05, 1e-11)
            .samples()
            .unwrap();
        let red = sim(robot, gait, t_end, ModelKind::Reduced, 0.05, 1e-11)
            .samples()
            .unwrap();
        assert_eq!(full.len(), red.len());
        let pos_scale = max_abs(&full, |s| s.x.hypot(s.y)).max(robot.l1 + robot.l2);
        let th_scale = max_abs(&full, |s| s.theta).max(1.0);
        let rho_scale = max_abs(&full, |s| s.rho);
        for (f, r) in full.iter().zip(&red) {
            assert_eq!(f.t, r.t);
            let ctx = format!("mu {mu} ell {ell} t {}", f.t);
            assert!(
                (f.x - r.x).abs() <= 1e-8 * pos_scale,
                "x {ctx}: {} vs {}",
                f.x,
                r.x
            );
            assert!(
                (f.y - r.y).abs() <= 1e-8 * pos_scale,
                "y {ctx}: {} vs {}",
                f.y,
                r.y
            );
            assert!((f.theta - r.theta).abs() <= 1e-8 * th_scale, "theta {ctx}");
            assert!(
                (f.rho - r.rho).abs() <= 1e-8 * rho_scale,
                "rho {ctx}: {} vs {}",
                f.rho,
                r.rho
            );
            // rho_dot measured from full-model accelerations equals eq. 24.
            let rd_scale = max_abs(&full, |s| s.rho_dot);
            assert!(
                (f.rho_dot - r.rho_dot).abs() <= 1e-7 * rd_scale,
                "rho_dot {ctx}"
            );
        }
    }
}

#[test]
fn general_inertia_full_and_reduced_agree() {
    let robot = Robot::new(1.0, 1.8, 1.0, 0.6, Some(0.3), Some(2.5)).unwrap();
    let full = sim(robot, jumping_gait(), 6.0, ModelKind::Full, 0.05, 1e-11)
        .samples()
        .unwrap();
    let red = sim(robot, jumping_gait(), 6.0, ModelKind::Reduced, 0.05, 1e-11)
        .samples()
        .unwrap();
    let rho_scale = max_abs(&full, |s| s.rho);
    for (f, r) in full.iter().zip(&red) {
        assert!((f.x - r.x).abs() < 1e-8 && (f.y - r.y).abs() < 1e-8);
        assert!((f.rho - r.rho).abs() <= 1e-8 * rho_scale);
    }
}

/// Composite Simpson on equally spaced samples (odd count).
fn simpson(values: &[f64], h: f64) -> f64 {
    assert!(values.len() % 2 == 1);
    let n = values.len() - 1;
    let mut s = values[0] + values[n];
    for (i, v) in values.iter().enumerate().take(n).skip(1) {
        s += v * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

#[test]
fn energy_balance_kinetic_energy_rate_is_joint_power() {
    for (mu, ell, amp, omega) in [
        (2.0, 2.0, 0.5, 1.3),
        (0.3, 4.0, 1.1, 2.0),
        (6.0, 0.4, 0.9, 0.7),
    ] {
        let robot = Robot::paper(mu, ell).unwrap();
        let dt = 1e-3;
        let t_end = 4.0;
        let s = sim(robot, sine(amp, omega), t_end, ModelKind::Full, dt, 1e-11)
            .samples()
            .unwrap();
        // Drop the final t_end row so spacing is uniform; keep an odd count.
        let mut body: Vec<&Sample> = s.iter().filter(|x| x.t < t_end - 1e-12).collect();
        if body.len().is_multiple_of(2) {
            body.pop();
        }
        let power: Vec<f64> = body.iter().map(|x| x.tau * x.phi_dot).collect();
        let work = simpson(&power, dt);
        let d_ke = body.last().unwrap().kinetic_energy - body[0].kinetic_energy;
        let scale = max_abs(&s, |x| x.kinetic_energy);
        assert!(
            (work - d_ke).abs() < 1e-8 * scale,
            "mu {mu}: work {work} vs dKE {d_ke}"
        );
        // And pointwise, d KE/dt by central differences.
        for w in body.windows(3).step_by(97) {
            let rate = (w[2].kinetic_energy - w[0].kinetic_energy) / (2.0 * dt);
            let p = w[1].tau * w[1].phi_dot;
            assert!((rate - p).abs() < 1e-5 * (1.0 + scale), "{rate} vs {p}");
        }
    }
}

#[test]
fn constraint_residual_stays_at_tolerance() {
    // The residual omega(q) q_dot is not enforced, only integrated; it must
    // stay at the level of the integration error (a modest multiple of rtol
    // times the velocity scale over a whole 20 pi run) and shrink with rtol.
    for (mu, ell, gait) in [
        (2.1, 0.5, table1_switching()),
        (0.48, 2.0, table1_switching()),
    ] {
        let robot = Robot::paper(mu, ell).unwrap();
        let c = Constraints::new(&robot);
        let worst = |rtol: f64| {
            let s = sim(robot, gait.clone(), 20.0 * PI, ModelKind::Full, 0.01, rtol)
                .samples()
                .unwrap();
            let vscale = max_abs(&s, |x| x.xi[0].hypot(x.xi[1]).max(x.xi[2].abs() * robot.l1));
            let mut worst = 0.0f64;
            for x in &s {
                let red = c.reduced(x.phi);
                for j in 0..2 {
                    let r = red.a[j][0] * x.xi[0]
                        + red.a[j][1] * x.xi[1]
                        + red.a[j][2] * x.xi[2]
                        + red.b[j] * x.phi_dot;
                    worst = worst.max(r.abs() / (rtol * vscale));
                }
            }
            worst
        };
        let (coarse, fine) = (worst(1e-8), worst(1e-11));
        eprintln!("mu {mu}: worst residual {coarse:.1} x rtol at 1e-8, {fine:.1} x rtol at 1e-11");
        assert!(
            coarse < 500.0 && fine < 500.0,
            "mu {mu}: residual {coarse} / {fine} x rtol"
        );
        // Proportional to the tolerance, not a floor of some other error.
        assert!(
            fine * 1e-11 < 0.05 * coarse * 1e-8,
            "mu {mu}: {coarse} {fine}"
        );
    }
}

#[test]
fn mirror_gait_mirrors_the_trajectory() {
    for (mu, ell) in [(2.1, 0.5), (0.3, 3.0)] {
        let robot = Robot::paper(mu, ell).unwrap();
        let g = jumping_gait();
        let a = sim(robot, g.clone(), 6.0, ModelKind::Full, 0.1, 1e-11)
            .samples()
            .unwrap();
        let b = sim(robot, g.mirrored(), 6.0, ModelKind::Full, 0.1, 1e-11)
            .samples()
            .unwrap();
        for (p, q) in a.iter().zip(&b) {
            assert!((p.x - q.x).abs() < 1e-9, "x at {}", p.t);
            assert!((p.y + q.y).abs() < 1e-9, "y at {}", p.t);
            assert!((p.theta + q.theta).abs() < 1e-9, "theta at {}", p.t);
            assert!((p.rho - q.rho).abs() < 1e-9 * (1.0 + p.rho.abs()));
            assert!(
                (p.multipliers[0] + q.multipliers[0]).abs() < 1e-7 * (1.0 + p.multipliers[0].abs())
            );
        }
    }
}

#[test]
fn mass_and_length_scaling_laws() {
    let base = Robot::paper(0.48, 2.0).unwrap();
    let g = table1_switching();
    let t_end = 12.0 * PI;
    let run = |r: Robot| {
        sim(r, g.clone(), t_end, ModelKind::Full, 0.1, 1e-11)
            .samples()
            .unwrap()
    };
    let a = run(base);
    let k = 3.7;
    let m = run(base.scale_masses(k));
    let ke = max_abs(&a, |s| s.kinetic_energy);
    let lam = max_abs(&a, |s| s.multipliers[0].abs().max(s.multipliers[1].abs()));
    let tau = max_abs(&a, |s| s.tau);
    for (p, q) in a.iter().zip(&m) {
        assert!((p.x - q.x).abs() < 1e-9 && (p.y - q.y).abs() < 1e-9);
        assert!((p.theta - q.theta).abs() < 1e-9);
        assert!((k * p.kinetic_energy - q.kinetic_energy).abs() < 1e-8 * k * ke);
        assert!((k * p.multipliers[0] - q.multipliers[0]).abs() < 1e-8 * k * lam);
        assert!((k * p.multipliers[1] - q.multipliers[1]).abs() < 1e-8 * k * lam);
        assert!((k * p.tau - q.tau).abs() < 1e-8 * k * tau);
    }
    let l = run(base.scale_lengths(k));
    let pos = max_abs(&a, |s| s.x.hypot(s.y));
    for (p, q) in a.iter().zip(&l) {
        assert!((k * p.x - q.x).abs() < 1e-8 * k * pos, "x at {}", p.t);
        assert!((k * p.y - q.y).abs() < 1e-8 * k * pos);
        assert!((p.theta - q.theta).abs() < 1e-8);
    }
}

#[test]
fn full_model_rho_dot_sign_follows_lemmas_1_and_2() {
    // Sample points strictly inside the Lemma 1 and Lemma 2 regions.
    let points = [
        (2.0, 2.0, Region::Increasing),
        (5.0, 1.5, Region::Increasing),
        (0.6, 3.0, Region::Increasing),
        (1.0, 0.5, Region::Decreasing),
        (0.3, 0.4, Region::Decreasing),
        (1.5, 0.5, Region::Decreasing),
    ];
    for (mu, ell, region) in points {
        let robot = Robot::paper(mu, ell).unwrap();
        assert_eq!(Partition::new(&robot).region(), region);
        for (amp, omega) in [(0.05, 1.0), (0.7, 2.0), (1.4, 0.8)] {
            let s = sim(robot, sine(amp, omega), 12.0, ModelKind::Full, 0.01, 1e-10)
                .samples()
                .unwrap();
            let scale = max_abs(&s, |x| x.rho_dot);
            let want = if region == Region::Increasing {
                1.0
            } else {
                -1.0
            };
            for x in &s {
                // Where phi_dot vanishes rho_dot is zero up to noise.
                if x.rho_dot.abs() > 1e-7 * scale {
                    assert_eq!(
                        x.rho_dot.signum(),
                        want,
                        "mu {mu} ell {ell} a {amp} t {}",
                        x.t
                    );
                }
            }
            let net = s.last().unwrap().rho - s[0].rho;
            assert_eq!(net.signum(), want);
        }
    }
}
