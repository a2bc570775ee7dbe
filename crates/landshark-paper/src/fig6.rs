//! Fig. 6 and the claims of section 4.2: the four Table 1 robots (one per
//! region of Fig. 2, with their printed gaits) under the ideal constraints,
//! the paper's linear skid model and Sidek & Sarkar's Pacejka tyres on one
//! surface, over the same span (0 to 20 pi).
//!
//! The paper gives no values of `a`. Two choices are shown side by side:
//! `a_i` matched to the tyres' cornering stiffness at zero slip, `a_i = 1 /
//! (B C D N_i)`, and `a_i = c / (B C D N_i)` with `c` fitted by least squares
//! of the linear model's x(t) against the Pacejka x(t). The verdicts use the
//! matched values.

use std::collections::BTreeMap;

use landshark_dynamics::slip::{DEFAULT_G, DEFAULT_V_EPS_LINEAR, DEFAULT_V_EPS_PACEJKA};
use landshark_dynamics::{ModelKind, Sample, SimError, SlipLaw, Surface};

use crate::reproduce::Claim;
use crate::table1::{rows, Row, END};

/// The surface of Fig. 6: the slipperiest preset, where skid matters most
/// (and the cheapest to integrate, see `docs/design.md`).
pub const SURFACE: Surface = Surface::Ice;

/// Relative tolerance of the slip runs (they are stiff; `docs/design.md`).
pub const SLIP_RTOL: f64 = 1e-9;

/// One model's run of one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelRun {
    /// The legend label.
    pub label: String,
    /// The model it ran, with its slip law.
    pub model: ModelKind,
    /// The relative tolerance it ran at.
    pub rtol: f64,
    /// Samples on the output grid.
    pub samples: Vec<Sample>,
    /// The exact state at every segment boundary (0, [10 pi,] 20 pi).
    pub boundaries: Vec<Sample>,
}

impl ModelRun {
    fn end(&self) -> &Sample {
        self.boundaries.last().expect("boundaries")
    }

    fn delta_rho(&self, k: usize) -> f64 {
        self.boundaries[k + 1].rho - self.boundaries[k].rho
    }

    /// Change of the centre of mass speed over segment `k`, between the
    /// boundaries (the same gait phase).
    fn delta_speed(&self, k: usize) -> f64 {
        let v = |s: &Sample| {
            let v = s.velocity();
            v[0].hypot(v[1])
        };
        v(&self.boundaries[k + 1]) - v(&self.boundaries[k])
    }
}

/// The four models of one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotRuns {
    /// The Table 1 row.
    pub row: Row,
    /// Ideal constraints.
    pub ideal: ModelRun,
    /// The linear law with `a` matched.
    pub linear: ModelRun,
    /// The Pacejka tyres.
    pub pacejka: ModelRun,
    /// The linear model with the fitted compliance.
    pub fitted: ModelRun,
    /// `a_i` matched, and the fitted factor `c` on them.
    pub a_matched: [f64; 2],
    /// The least-squares factor `c`.
    pub fit_factor: f64,
}

/// Everything Fig. 6 reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Fig6 {
    /// The Pacejka surface.
    pub surface: Surface,
    /// The four robots.
    pub robots: Vec<RobotRuns>,
    /// The section 4.2 claims, judged.
    pub claims: Vec<Claim>,
}

fn run(
    row: &Row,
    model: ModelKind,
    rtol: f64,
    dt: f64,
    label: String,
) -> Result<ModelRun, SimError> {
    let gait = row.gait();
    let mut sim = row.simulation(gait, rtol, dt, END);
    sim.model = model;
    let samples = sim.samples()?;
    let mut boundaries = vec![samples[0]];
    for s in &row.segments {
        let mut b = sim.clone();
        b.t_end = s.t1;
        b.output_dt = s.t1;
        boundaries.push(b.run(|_| {})?.last);
    }
    Ok(ModelRun {
        label,
        model,
        rtol,
        samples,
        boundaries,
    })
}

fn linear(row: &Row, factor: f64) -> ModelKind {
    let tyre = SURFACE.coefficients();
    let SlipLaw::Linear { a, v_eps } =
        SlipLaw::linear_matched_to(&row.robot(), &tyre, DEFAULT_G, DEFAULT_V_EPS_LINEAR)
    else {
        unreachable!("linear_matched_to gives a linear law")
    };
    ModelKind::Slip(SlipLaw::Linear {
        a: [a[0] * factor, a[1] * factor],
        v_eps,
    })
}

/// Sum of squared differences of x on a coarse grid (0.1 s).
fn misfit(row: &Row, factor: f64, target: &[(f64, f64)]) -> Result<f64, SimError> {
    let mut sim = row.simulation(row.gait(), 1e-7, 0.1, END);
    sim.model = linear(row, factor);
    let mut k = 0;
    let mut sum = 0.0;
    sim.run(|s| {
        if let Some(&(t, x)) = target.get(k) {
            debug_assert!((t - s.t).abs() < 1e-9);
            sum += (s.x - x).powi(2);
            k += 1;
        }
    })?;
    Ok(sum)
}

/// Least-squares factor `c` in [0.1, 10] (log scan, then golden section).
fn fit(row: &Row, target: &[(f64, f64)]) -> Result<f64, SimError> {
    let f = |lc: f64| misfit(row, 10f64.powf(lc), target);
    let scan: Vec<f64> = (0..9).map(|i| -1.0 + 0.25 * i as f64).collect();
    let vals = scan.iter().map(|&l| f(l)).collect::<Result<Vec<_>, _>>()?;
    let best = (0..scan.len())
        .min_by(|&i, &j| vals[i].total_cmp(&vals[j]))
        .unwrap_or(0);
    let (mut lo, mut hi) = (
        scan[best.saturating_sub(1)],
        scan[(best + 1).min(scan.len() - 1)],
    );
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut fa, mut fb) = (f(a)?, f(b)?);
    for _ in 0..10 {
        if fa < fb {
            hi = b;
            b = a;
            fb = fa;
            a = hi - g * (hi - lo);
            fa = f(a)?;
        } else {
            lo = a;
            a = b;
            fa = fb;
            b = lo + g * (hi - lo);
            fb = f(b)?;
        }
    }
    Ok(10f64.powf(0.5 * (lo + hi)))
}

fn robot_runs(row: &Row, rtol: f64, dt: f64) -> Result<RobotRuns, SimError> {
    let tyre = SURFACE.coefficients();
    let ideal = run(row, ModelKind::Full, rtol, dt, "ideal constraints".into())?;
    let pac = ModelKind::Slip(SlipLaw::Pacejka {
        tyre,
        g: DEFAULT_G,
        v_eps: DEFAULT_V_EPS_PACEJKA,
    });
    let srtol = rtol.max(SLIP_RTOL);
    let pacejka = run(row, pac, srtol, dt, format!("Pacejka ({SURFACE})"))?;
    let linear_run = run(row, linear(row, 1.0), srtol, dt, "linear, a matched".into())?;
    // The Pacejka x(t) on the fit's grid.
    let target: Vec<(f64, f64)> = {
        let mut sim = row.simulation(row.gait(), srtol, 0.1, END);
        sim.model = pac;
        sim.samples()?.iter().map(|s| (s.t, s.x)).collect()
    };
    let c = fit(row, &target)?;
    let fitted = run(
        row,
        linear(row, c),
        srtol,
        dt,
        format!("linear, a fitted ({c:.3} x matched)"),
    )?;
    let ModelKind::Slip(SlipLaw::Linear { a, .. }) = linear(row, 1.0) else {
        unreachable!("linear law")
    };
    Ok(RobotRuns {
        row: row.clone(),
        ideal,
        linear: linear_run,
        pacejka,
        fitted,
        a_matched: a,
        fit_factor: c,
    })
}

fn all_robots(rs: &[RobotRuns], f: impl Fn(&RobotRuns) -> bool) -> bool {
    rs.iter().all(f)
}

fn claims(rs: &[RobotRuns]) -> Vec<Claim> {
    let mut out = Vec::new();
    let per = |f: &dyn Fn(&RobotRuns) -> f64, name: &str| -> BTreeMap<String, f64> {
        rs.iter()
            .map(|r| (format!("row{}_{name}", r.row.number), f(r)))
            .collect()
    };
    // 1. The linear model follows the Pacejka model: final x within 10 %.
    let rel = |r: &RobotRuns, m: &ModelRun| {
        (m.end().x - r.pacejka.end().x).abs() / r.pacejka.end().x.abs().max(1e-12)
    };
    let mut numbers = per(&|r| rel(r, &r.linear), "rel_diff_x_matched");
    numbers.extend(per(&|r| rel(r, &r.fitted), "rel_diff_x_fitted"));
    let worst = rs.iter().map(|r| rel(r, &r.linear)).fold(0.0, f64::max);
    let worst_fit = rs.iter().map(|r| rel(r, &r.fitted)).fold(0.0, f64::max);
    out.push(Claim {
        id: "fig6-linear-follows-pacejka".into(),
        claim: format!(
            "the linear model (a matched) closely follows the Sidek/Pacejka model ({SURFACE}): final x within 10 % for every robot"
        ),
        paper: "\"the proposed Linear model closely follows the Sidek model\"".into(),
        simulated: format!(
            "largest |x_linear - x_pacejka| / |x_pacejka| at t = 20pi: {:.1} % with a matched, {:.1} % with a fitted",
            100.0 * worst,
            100.0 * worst_fit
        ),
        agrees: worst <= 0.1,
        numbers,
    });
    // 2-3. Momentum grows/shrinks as in the ideal case.
    for (id, pick, name) in [
        ("fig6-sign-preserved-linear", 0, "linear (a matched)"),
        ("fig6-sign-preserved-pacejka", 1, "Pacejka"),
    ] {
        let model = |r: &RobotRuns| {
            if pick == 0 {
                r.linear.clone()
            } else {
                r.pacejka.clone()
            }
        };
        let mut bad = Vec::new();
        let mut numbers = BTreeMap::new();
        for r in rs {
            let m = model(r);
            for k in 0..r.row.segments.len() {
                let (di, dm) = (r.ideal.delta_rho(k), m.delta_rho(k));
                let (si, sm) = (r.ideal.delta_speed(k), m.delta_speed(k));
                numbers.insert(
                    format!("row{}_seg{}_delta_rho_ideal", r.row.number, k + 1),
                    di,
                );
                numbers.insert(format!("row{}_seg{}_delta_rho", r.row.number, k + 1), dm);
                numbers.insert(
                    format!("row{}_seg{}_delta_speed_ideal", r.row.number, k + 1),
                    si,
                );
                numbers.insert(format!("row{}_seg{}_delta_speed", r.row.number, k + 1), sm);
                if di.signum() != dm.signum() || si.signum() != sm.signum() {
                    bad.push(format!(
                        "row {} segment {}: delta rho {:+.4} (ideal {:+.4}), speed change {:+.4} (ideal {:+.4})",
                        r.row.number, k + 1, dm, di, sm, si
                    ));
                }
            }
        }
        out.push(Claim {
            id: id.into(),
            claim: format!(
                "with slip ({name}) the momentum grows or shrinks exactly as in the ideal case: the sign of delta rho and of the speed change over every gait segment, every robot"
            ),
            paper: "\"the overall behavior of the system, in terms of increasing or decreasing momentum exactly follows that of the ideal case\"".into(),
            simulated: if bad.is_empty() {
                "every segment of every robot keeps both signs".into()
            } else {
                format!("signs differ: {}", bad.join("; "))
            },
            agrees: bad.is_empty(),
            numbers,
        });
    }
    // 4-5. Slip only reduces the displacement.
    for (id, pick, name) in [
        (
            "fig6-slip-reduces-displacement-linear",
            0,
            "linear (a matched)",
        ),
        ("fig6-slip-reduces-displacement-pacejka", 1, "Pacejka"),
    ] {
        let x = |r: &RobotRuns| {
            if pick == 0 {
                r.linear.end().x
            } else {
                r.pacejka.end().x
            }
        };
        let mut numbers = per(&|r| r.ideal.end().x, "x_ideal");
        numbers.extend(per(&x, "x_slip"));
        let agrees = all_robots(rs, |r| x(r).abs() < r.ideal.end().x.abs());
        out.push(Claim {
            id: id.into(),
            claim: format!("slip ({name}) only reduces the magnitude of the displacement: |x(20pi)| below the ideal one, every robot"),
            paper: "\"wheel slippage merely affects the magnitude of the displacement\"".into(),
            simulated: rs
                .iter()
                .map(|r| format!("row {}: x = {:+.3} m (ideal {:+.3} m)", r.row.number, x(r), r.ideal.end().x))
                .collect::<Vec<_>>()
                .join("; "),
            agrees,
            numbers,
        });
    }
    // 6. The linear model dissipates energy?
    let e = |r: &RobotRuns| r.linear.end().slip.map_or(0.0, |s| s.dissipated_energy);
    let w = |r: &RobotRuns| r.linear.end().slip.map_or(0.0, |s| s.joint_work.abs());
    let mut numbers = per(&e, "dissipated_energy_linear");
    numbers.extend(per(&w, "joint_work_linear"));
    numbers.extend(per(
        &|r: &RobotRuns| r.pacejka.end().slip.map_or(0.0, |s| s.dissipated_energy),
        "dissipated_energy_pacejka",
    ));
    let dissipates = all_robots(rs, |r| e(r) > 1e-6 * w(r));
    out.push(Claim {
        id: "fig6-linear-dissipates-energy".into(),
        claim: "the linear model's reduction of the motion is due to the dissipation of energy".into(),
        paper: "\"achieves smaller magnitudes of acceleration/deceleration due to the dissipation of energy\"".into(),
        simulated: format!(
            "the linear model dissipates at most {:.1e} J against joint work up to {:.3} J (its constraint force is normal to the wheel velocity: workless); the Pacejka tyres dissipate {} J",
            rs.iter().map(|r| e(r).abs()).fold(0.0, f64::max),
            rs.iter().map(w).fold(0.0, f64::max),
            rs.iter()
                .map(|r| format!("{:.4}", r.pacejka.end().slip.map_or(0.0, |s| s.dissipated_energy)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        agrees: dissipates,
        numbers,
    });
    out
}

/// Runs Fig. 6 (ideal runs at `rtol`, slip runs at `max(rtol, SLIP_RTOL)`)
/// with samples every `output_dt`.
pub fn fig6(rtol: f64, output_dt: f64) -> Result<Fig6, SimError> {
    let robots = rows()
        .iter()
        .map(|row| robot_runs(row, rtol, output_dt))
        .collect::<Result<Vec<_>, _>>()?;
    let claims = claims(&robots);
    Ok(Fig6 {
        surface: SURFACE,
        robots,
        claims,
    })
}

/// The report section.
pub fn markdown(f: &Fig6) -> String {
    let mut s = format!(
        "\n## Fig. 6: frictional slip ({} surface)\n\n\
         The four Table 1 robots (one per region of Fig. 2, first gaits as printed), x of the centre of mass at t = 20pi. \
         Linear model: the paper's rotated constraints with delta = a lambda, a_i matched to the tyres (a_i = 1/(B C D M_i g)) \
         and a_i = c / (B C D M_i g) with c fitted by least squares of x(t) against the Pacejka run (0.1 s grid, c in [0.1, 10]). \
         Slip runs at rtol {:e}; v_eps defaults (docs/design.md).\n\n\
         | row | region | a1, a2 matched (rad/N) | x ideal | x linear (matched) | x linear (fitted, c) | x Pacejka | E_diss linear | E_diss Pacejka |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        f.surface, SLIP_RTOL
    );
    for r in &f.robots {
        let e = |m: &ModelRun| m.end().slip.map_or(0.0, |x| x.dissipated_energy);
        s += &format!(
            "| {} | {} | {:.4}, {:.4} | {:+.3} | {:+.3} | {:+.3} (c = {:.3}) | {:+.3} | {:.1e} J | {:.4} J |\n",
            r.row.number,
            r.row.region.label(),
            r.a_matched[0],
            r.a_matched[1],
            r.ideal.end().x,
            r.linear.end().x,
            r.fitted.end().x,
            r.fit_factor,
            r.pacejka.end().x,
            e(&r.linear),
            e(&r.pacejka),
        );
    }
    let at_bound: Vec<String> = f
        .robots
        .iter()
        .filter(|r| !(0.1001..=9.99).contains(&r.fit_factor))
        .map(|r| r.row.number.to_string())
        .collect();
    if !at_bound.is_empty() {
        s += &format!(
            "\nThe fitted c of row(s) {} lies at the edge of the range searched: no compliance of the linear law \
             brings its x(t) closer to the Pacejka run (as a -> 0 the linear law tends to a limit that is not the \
             ideal model either).\n",
            at_bound.join(", ")
        );
    }
    s += "\nThe linear model as stated is tyre-like only for wheels rolling forwards along their headings: \
          a wheel rolling backwards gets a force that aids its lateral slip, and the model turns it round \
          (docs/derivation.md, \"The limit a -> 0 is not the ideal model\"). Robots whose ideal motion rolls \
          their wheels backwards (rows 2 and 4 move towards -x) therefore change direction under the linear model, \
          and the workless linear model cannot reduce the motion by dissipation: it dissipates nothing.\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table1::rows;
    use landshark_dynamics::SlipSample;

    /// A run whose boundary states have scaled momentum `rho[k]`, forward
    /// speed `speed[k]` and x `x[k]`, with `e` dissipated and `w` of joint
    /// work at the end.
    fn synthetic(rho: &[f64], speed: &[f64], x: &[f64], e: f64, w: f64) -> ModelRun {
        let boundaries: Vec<Sample> = (0..rho.len())
            .map(|k| Sample {
                rho: rho[k],
                xi: [speed[k], 0.0, 0.0],
                x: x[k],
                slip: Some(SlipSample {
                    dissipated_energy: if k + 1 == rho.len() { e } else { 0.0 },
                    joint_work: if k + 1 == rho.len() { w } else { 0.0 },
                    ..SlipSample::default()
                }),
                ..Sample::default()
            })
            .collect();
        ModelRun {
            label: "synthetic".into(),
            model: ModelKind::Full,
            rtol: 1e-10,
            samples: boundaries.clone(),
            boundaries,
        }
    }

    /// Every robot: the ideal run gains momentum and speed on every
    /// segment and ends at x = 10; both slip models keep the signs and end
    /// at x = 8 (linear, workless) and 8.4 (Pacejka, dissipating).
    fn agreeing() -> Vec<RobotRuns> {
        rows()
            .into_iter()
            .map(|row| {
                let n = row.segments.len() + 1;
                let up: Vec<f64> = (0..n).map(|k| k as f64).collect();
                let xs = |end: f64| -> Vec<f64> {
                    (0..n).map(|k| end * k as f64 / (n - 1) as f64).collect()
                };
                let ideal = synthetic(&up, &up, &xs(10.0), 0.0, 1.0);
                let linear = synthetic(&up, &up, &xs(8.0), 1e-12, 1.0);
                let pacejka = synthetic(&up, &up, &xs(8.4), 0.3, 1.0);
                RobotRuns {
                    row,
                    ideal,
                    linear: linear.clone(),
                    pacejka,
                    fitted: linear,
                    a_matched: [0.1, 0.1],
                    fit_factor: 1.0,
                }
            })
            .collect()
    }

    fn verdict(rs: &[RobotRuns], id: &str) -> bool {
        claims(rs)
            .into_iter()
            .find(|c| c.id == id)
            .map(|c| c.agrees)
            .expect("claim present")
    }

    #[test]
    fn claims_judge_the_runs_they_are_given() {
        let good = agreeing();
        let ids: Vec<String> = claims(&good).into_iter().map(|c| c.id).collect();
        assert_eq!(
            ids,
            [
                "fig6-linear-follows-pacejka",
                "fig6-sign-preserved-linear",
                "fig6-sign-preserved-pacejka",
                "fig6-slip-reduces-displacement-linear",
                "fig6-slip-reduces-displacement-pacejka",
                "fig6-linear-dissipates-energy",
            ]
        );
        // 8 against 8.4: 4.8 % apart, within the 10 % of the claim.
        assert!(verdict(&good, "fig6-linear-follows-pacejka"));
        assert!(verdict(&good, "fig6-sign-preserved-linear"));
        assert!(verdict(&good, "fig6-sign-preserved-pacejka"));
        assert!(verdict(&good, "fig6-slip-reduces-displacement-linear"));
        assert!(verdict(&good, "fig6-slip-reduces-displacement-pacejka"));
        // Workless: 1e-12 J against 1 J of work is no dissipation.
        assert!(!verdict(&good, "fig6-linear-dissipates-energy"));

        // One robot at a time, each claim turns when its measure does.
        let last = good.len() - 1;
        let mut bad = good.clone();
        let k = bad[last].linear.boundaries.len() - 1;
        bad[last].linear.boundaries[k].x = 7.0;
        assert!(
            !verdict(&bad, "fig6-linear-follows-pacejka"),
            "7 vs 8.4 is 17 %"
        );

        let mut bad = good.clone();
        let k = bad[0].pacejka.boundaries.len() - 1;
        bad[0].pacejka.boundaries[k].rho = bad[0].pacejka.boundaries[k - 1].rho - 0.5;
        assert!(!verdict(&bad, "fig6-sign-preserved-pacejka"));
        assert!(verdict(&bad, "fig6-sign-preserved-linear"));

        let mut bad = good.clone();
        // Row 4 (two segments): the speed drops over the second one.
        let k = bad[3].linear.boundaries.len() - 1;
        bad[3].linear.boundaries[k].xi[0] = 0.5 * bad[3].linear.boundaries[k - 1].xi[0];
        assert!(
            !verdict(&bad, "fig6-sign-preserved-linear"),
            "speed change sign"
        );

        let mut bad = good.clone();
        let k = bad[2].pacejka.boundaries.len() - 1;
        bad[2].pacejka.boundaries[k].x = -10.5;
        assert!(!verdict(&bad, "fig6-slip-reduces-displacement-pacejka"));
        assert!(verdict(&bad, "fig6-slip-reduces-displacement-linear"));

        let mut bad = good;
        for r in &mut bad {
            let k = r.linear.boundaries.len() - 1;
            if let Some(s) = r.linear.boundaries[k].slip.as_mut() {
                s.dissipated_energy = 0.2;
            }
        }
        assert!(verdict(&bad, "fig6-linear-dissipates-energy"));
    }
}
