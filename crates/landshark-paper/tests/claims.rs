//! The claim verdicts are properties of the model, not of the numerics:
//! they must not change between a coarse and a fine tolerance. And every
//! output of `reproduce` must be written and non-empty.

use landshark_paper::reproduce::Point;
use landshark_paper::{reproduce, write};

const IDS: [&str; 7] = [
    "table1-row1",
    "table1-row2",
    "table1-row3-gait1",
    "table1-row3-gait2",
    "table1-row4-gait1",
    "table1-row4-gait2",
    "fig4-stop",
];

#[test]
fn verdicts_do_not_depend_on_the_tolerance() {
    let coarse = reproduce(1e-7, 0.05).unwrap();
    let fine = reproduce(1e-11, 0.05).unwrap();
    let ids: Vec<&str> = coarse.claims.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids, IDS);
    for (c, f) in coarse.claims.iter().zip(&fine.claims) {
        assert_eq!(c.agrees, f.agrees, "{}: verdict changes with rtol", c.id);
        let (dc, df) = (c.numbers.get("delta_rho"), f.numbers.get("delta_rho"));
        if let (Some(dc), Some(df)) = (dc, df) {
            assert!(
                (dc - df).abs() < 1e-4 * df.abs().max(1e-3),
                "{}: {dc} vs {df}",
                c.id
            );
        }
    }
    // The verdicts follow from the numbers they quote.
    for c in &fine.claims {
        if let Some(d) = c.numbers.get("delta_rho") {
            let printed_positive = c.paper.starts_with("rho_dot > 0");
            assert_eq!(c.agrees, (*d > 0.0) == printed_positive, "{}", c.id);
        }
    }
    // Where a second gait disagrees, the report offers an amplitude past a*
    // that gives the printed sign.
    for i in &fine.intents {
        if i.claim.ends_with("gait2") {
            let claim = fine.claims.iter().find(|c| c.id == i.claim).unwrap();
            let a_star = claim.numbers["critical_amplitude"];
            assert!(i.amplitude > a_star);
            let d = i.run.delta_rho(1);
            assert_eq!(
                d > 0.0,
                claim.paper.starts_with("rho_dot > 0"),
                "{}",
                i.text
            );
        }
        if i.claim == "fig4-stop" {
            let s = i.stop.expect("the amended gait stops the robot");
            assert!(
                s.rho.abs() < 1e-8
                    && s.t > 10.0 * std::f64::consts::PI
                    && s.t <= 20.0 * std::f64::consts::PI
            );
        }
    }
}

#[test]
fn every_output_is_written_and_non_empty() {
    let dir = tempfile::tempdir().unwrap();
    let r = reproduce(1e-9, 0.05).unwrap();
    let files = write(&r, dir.path(), 0.05).unwrap();
    for name in [
        "table1-row1.parquet",
        "table1-row2.parquet",
        "table1-row3.parquet",
        "table1-row4.parquet",
        "fig3.png",
        "fig3.svg",
        "fig4.png",
        "fig4.svg",
        "claims.json",
        "report.md",
    ] {
        let p = dir.path().join(name);
        assert!(files.contains(&p), "{name} not reported");
        let len = std::fs::metadata(&p).unwrap().len();
        assert!(len > 500, "{name} has {len} bytes");
    }
    let rows = landshark_store::read_trajectory(&dir.path().join("table1-row3.parquet")).unwrap();
    assert_eq!(rows.last().unwrap().t, 20.0 * std::f64::consts::PI);
    let claims: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("claims.json")).unwrap())
            .unwrap();
    let arr = claims.as_array().unwrap();
    assert_eq!(arr.len(), IDS.len());
    for (c, id) in arr.iter().zip(IDS) {
        assert_eq!(c["id"], id);
        for key in ["claim", "paper", "simulated"] {
            assert!(c[key].as_str().is_some_and(|s| !s.is_empty()), "{id}.{key}");
        }
        assert!(c["agrees"].is_boolean());
    }
    let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(report.contains("fig3.png") && report.contains("fig4.png"));
    for id in IDS {
        assert!(report.contains(id), "{id} missing from the report");
    }
    let svg = std::fs::read_to_string(dir.path().join("fig4.svg")).unwrap();
    assert!(svg.contains("gait switch") && svg.contains("start"));
}

/// Distances are named by point and come in two kinds: the straight line
/// from the start can never exceed the path, the path converges as the
/// output interval shrinks (from below: a polyline through fewer samples
/// is shorter), and the report says which is which.
#[test]
fn distances_name_the_point_and_give_line_and_path() {
    let fine = reproduce(1e-9, 0.01).unwrap();
    let coarse = reproduce(1e-9, 0.05).unwrap();
    for (f, c) in fine.runs.iter().zip(&coarse.runs) {
        let (f_end, c_end) = (f.boundaries.last().unwrap(), c.boundaries.last().unwrap());
        for point in [Point::Joint, Point::CentreOfMass] {
            let line = point.distance(&f.boundaries[0], f_end);
            let (pf, pc) = (point.path_length(f, f_end), point.path_length(c, c_end));
            assert!(
                line <= pf * (1.0 + 1e-12),
                "row {}: {line} > {pf}",
                f.row.number
            );
            assert!(
                pc <= pf * (1.0 + 1e-9),
                "row {}: coarse {pc} > fine {pf}",
                f.row.number
            );
            assert!(
                pc > 0.95 * pf,
                "row {}: {pc} vs {pf}: not converged",
                f.row.number
            );
        }
    }
    // The row 3 joint wiggles: its path is several times the straight line.
    let stop = fine.claims.iter().find(|c| c.id == "fig4-stop").unwrap();
    let (d, p) = (
        stop.numbers["joint_distance_switch"],
        stop.numbers["joint_path_switch"],
    );
    assert!(p > 3.0 * d, "{d} {p}");
    assert!(stop.simulated.contains(&format!(
        "the joint is {d:.2} m from its start in a straight line ({p:.2} m along its path)"
    )));
    let dir = tempfile::tempdir().unwrap();
    write(&fine, dir.path(), 0.01).unwrap();
    let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    // Every distance in the report says whose it is.
    let clauses = report
        .split("; ")
        .flat_map(|s| s.split(". "))
        .flat_map(|s| s.split(" | "));
    for sentence in clauses {
        if sentence.contains("from its start") {
            assert!(
                sentence.contains("joint") || sentence.contains("centre of mass"),
                "a distance without its point: {sentence}"
            );
        }
    }
    // Row 2 has M1 = M2: its Lambda is "-", and the report says why.
    let row2 = &fine.runs[1];
    assert_eq!(row2.analysis.lambda, None);
    assert!(
        report.contains("| 2 | 1 | 0.5 |") && report.contains("Lambda is undefined when M1 = M2")
    );
}

const FIG6_IDS: [&str; 6] = [
    "fig6-linear-follows-pacejka",
    "fig6-sign-preserved-linear",
    "fig6-sign-preserved-pacejka",
    "fig6-slip-reduces-displacement-linear",
    "fig6-slip-reduces-displacement-pacejka",
    "fig6-linear-dissipates-energy",
];

/// The Fig. 6 claims, from the simulation: each verdict follows from the
/// numbers it quotes (recomputed here), does not change with the
/// tolerance, and the physics the claims rest on holds (the linear law is
/// workless, the tyres dissipate).
#[test]
fn fig6_verdicts_follow_from_the_simulation() {
    use landshark_paper::fig6::fig6;
    let coarse = fig6(1e-8, 0.05).unwrap();
    let fine = fig6(1e-10, 0.05).unwrap();
    let ids: Vec<&str> = fine.claims.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids, FIG6_IDS);
    for (c, f) in coarse.claims.iter().zip(&fine.claims) {
        assert_eq!(c.agrees, f.agrees, "{}: verdict changes with rtol", c.id);
    }
    let claim = |id: &str| fine.claims.iter().find(|c| c.id == id).unwrap();
    let rows = 1..=4;
    let n = |c: &landshark_paper::reproduce::Claim, key: String| -> f64 {
        *c.numbers
            .get(&key)
            .unwrap_or_else(|| panic!("{}: {key}", c.id))
    };
    // Follows: every robot's final x within 10 % of the Pacejka run.
    let c = claim("fig6-linear-follows-pacejka");
    let worst = rows
        .clone()
        .map(|r| n(c, format!("row{r}_rel_diff_x_matched")))
        .fold(0.0, f64::max);
    assert_eq!(c.agrees, worst <= 0.1, "{worst}");
    // Signs kept on every segment of every robot.
    for (id, m) in [
        ("fig6-sign-preserved-linear", 0),
        ("fig6-sign-preserved-pacejka", 1),
    ] {
        let c = claim(id);
        let mut all = true;
        for r in &fine.robots {
            let run = if m == 0 { &r.linear } else { &r.pacejka };
            for k in 0..r.row.segments.len() {
                let (b0, b1) = (&run.boundaries[k], &run.boundaries[k + 1]);
                let (i0, i1) = (&r.ideal.boundaries[k], &r.ideal.boundaries[k + 1]);
                let speed = |s: &landshark_dynamics::Sample| {
                    let v = s.velocity();
                    v[0].hypot(v[1])
                };
                all &= (b1.rho - b0.rho).signum() == (i1.rho - i0.rho).signum();
                all &= (speed(b1) - speed(b0)).signum() == (speed(i1) - speed(i0)).signum();
            }
        }
        assert_eq!(c.agrees, all, "{id}");
    }
    // Slip reduces |x| for every robot.
    for (id, m) in [
        ("fig6-slip-reduces-displacement-linear", 0),
        ("fig6-slip-reduces-displacement-pacejka", 1),
    ] {
        let c = claim(id);
        let all = fine.robots.iter().all(|r| {
            let run = if m == 0 { &r.linear } else { &r.pacejka };
            run.boundaries.last().unwrap().x.abs() < r.ideal.boundaries.last().unwrap().x.abs()
        });
        assert_eq!(c.agrees, all, "{id}");
    }
    // The linear law is workless (its force is normal to the wheel
    // velocity): it dissipates nothing, so the claim that it reduces the
    // motion by dissipation cannot hold; the tyres dissipate.
    let c = claim("fig6-linear-dissipates-energy");
    for r in rows {
        let (e, w) = (
            n(c, format!("row{r}_dissipated_energy_linear")),
            n(c, format!("row{r}_joint_work_linear")),
        );
        assert!(e.abs() <= 1e-9 * w.max(1e-3), "row {r}: {e} of {w}");
        assert!(n(c, format!("row{r}_dissipated_energy_pacejka")) > 0.0);
    }
    assert!(!c.agrees);
}

/// A write cut short (here: a figure that cannot be written) leaves no
/// report or claims of an earlier run beside this run's files: they are
/// removed first and written last.
#[test]
fn a_write_cut_short_leaves_no_report_of_another_run() {
    let r = reproduce(1e-7, 0.05).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for name in landshark_paper::write::SUMMARY_FILES {
        std::fs::write(dir.path().join(name), "of an earlier run").unwrap();
    }
    // The first figure is written after the time series.
    std::fs::create_dir(dir.path().join("fig3.png")).unwrap();
    assert!(write(&r, dir.path(), 0.05).is_err());
    assert!(dir.path().join("table1-row1.parquet").exists());
    for name in landshark_paper::write::SUMMARY_FILES {
        assert!(!dir.path().join(name).exists(), "{name} was left");
    }
    // Written whole, the summaries are there again.
    std::fs::remove_dir(dir.path().join("fig3.png")).unwrap();
    write(&r, dir.path(), 0.05).unwrap();
    for name in landshark_paper::write::SUMMARY_FILES {
        assert!(dir.path().join(name).exists(), "{name}");
    }
}
