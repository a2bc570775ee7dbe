//! `stop`, `reproduce`, `sweep` and `merge` as a user runs them (the
//! interruptions, corruptions and refusals are in integrity_cli.rs).

mod common;
use common::*;

use std::path::{Path, PathBuf};

fn row3(second_amplitude: f64, output_dt: f64) -> String {
    format!(
        r#"
[robot]
mass_ratio = 2.1
length_ratio = 0.5
[[gait]]
amplitude = 0.1
omega = 9.2
until = 31.41592653589793
[[gait]]
amplitude = {second_amplitude}
omega = 2.0
[sim]
t_end = 62.83185307179586
output_dt = {output_dt}
rtol = 1e-10
"#
    )
}

/// `stop --out` takes its format from the name, as `simulate` does, and
/// refuses a name that says neither (before simulating, writing nothing).
#[test]
fn stop_refuses_an_output_name_of_no_known_format() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", &row3(0.8, 0.01));
    for name in ["stop.txt", "stop"] {
        let out = dir.path().join(name);
        let o = landshark(&["stop", &spec, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(".parquet or .csv"), "{}", stderr(&o));
        assert!(!out.exists(), "{name}");
    }
    let out = dir.path().join("stop.csv");
    let o = landshark(&["stop", &spec, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("t,"));
}

#[test]
fn stop_halts_the_robot_where_rho_returns_to_zero() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", &row3(0.8, 0.01));
    let out = dir.path().join("stop.parquet");
    let o = landshark(&["stop", &spec, "--json", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let t_stop = v["t_stop"].as_f64().unwrap();
    assert!(t_stop > 10.0 * std::f64::consts::PI);
    assert!(v["rho"].as_f64().unwrap().abs() < 1e-9);
    for k in ["x", "y", "theta", "distance"] {
        assert!(v[k].is_number(), "{k}");
    }
    let rows = landshark_store::read_trajectory(&out).unwrap();
    let after: Vec<_> = rows.iter().filter(|s| s.t > t_stop).collect();
    assert!(
        after.len() > 100,
        "the output shows the robot at rest after the stop"
    );
    for s in after {
        let v = s.velocity();
        assert!(
            v[0].hypot(v[1]) < 1e-9 && s.xi[2].abs() < 1e-9 && s.phi_dot == 0.0,
            "moving at {}",
            s.t
        );
    }
    // The instant does not depend on the output grid.
    let spec2 = write(dir.path(), "s2.toml", &row3(0.8, 0.37));
    let o2 = landshark(&["stop", &spec2, "--json"]);
    let v2: serde_json::Value = serde_json::from_slice(&o2.stdout).unwrap();
    assert_eq!(v2["t_stop"].as_f64().unwrap(), t_stop);
}

#[test]
fn stop_explains_when_the_momentum_never_returns() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", &row3(0.46, 0.05));
    let o = landshark(&["stop", &spec]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("never returns to zero") && text.contains("a* = 0.511"),
        "{text}"
    );
    let o = landshark(&["stop", &spec, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["t_stop"].is_null());
    assert!((v["critical_amplitude"].as_f64().unwrap() - 0.5110158710).abs() < 1e-9);
}

#[test]
fn reproduce_writes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let o = landshark(&[
        "reproduce",
        "--out",
        dir.path().to_str().unwrap(),
        "--output-dt",
        "0.05",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "claims.json",
        "report.md",
        "fig3.png",
        "fig4.svg",
        "table1-row4.parquet",
    ] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    // Every trajectory carries the spec that made it: `simulate` given the
    // spec from a file's footer writes the same rows (Table 1 and Fig. 6,
    // with its [slip] table).
    for name in ["table1-row3", "fig6-row1-linear", "fig6-row3-pacejka"] {
        let file = dir.path().join(format!("{name}.parquet"));
        let md = landshark_store::read_metadata(&file).unwrap();
        let spec = write(dir.path(), &format!("{name}.toml"), &md["landshark.spec"]);
        let again = dir.path().join(format!("{name}-again.parquet"));
        let o = landshark(&["simulate", &spec, "--out", again.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert_eq!(
            landshark_store::read_trajectory(&file).unwrap(),
            landshark_store::read_trajectory(&again).unwrap(),
            "{name}"
        );
    }
    let o = landshark(&["reproduce", "--rtol", "2"]);
    assert_eq!(o.status.code(), Some(2));
    // A file as DIR is refused before anything is simulated.
    let file = dir.path().join("report.md");
    let o = landshark(&["reproduce", "--out", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("is a file, not a directory"),
        "{}",
        stderr(&o)
    );
}

const SWEEP: &str = r#"
name = "kill-test"
model = "full"
chunk_cells = 400
[grid]
mass_ratio = { logspace = [0.1, 10.0, 70] }
length_ratio = { logspace = [0.1, 10.0, 60] }
[gait]
amplitude = [0.3, 1.2]
omega = [2.0]
cycles = 2
"#;

#[test]
fn sharded_sweep_merges_and_bad_shards_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(
        tmp.path(),
        "sweep.toml",
        &SWEEP.replace("70] }", "20] }").replace("60] }", "10] }"),
    );
    let (whole, sharded) = (tmp.path().join("whole"), tmp.path().join("sharded"));
    assert!(
        landshark(&["sweep", &spec, "--out", whole.to_str().unwrap(), "-q"])
            .status
            .success()
    );
    for i in 0..2 {
        let shard = format!("{i}/2");
        let o = landshark(&[
            "sweep",
            &spec,
            "--out",
            sharded.to_str().unwrap(),
            "--shard",
            &shard,
            "-q",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(String::from_utf8_lossy(&o.stdout).contains("landshark merge"));
    }
    let o = landshark(&["merge", sharded.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["cells.parquet", "map.parquet"] {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(sharded.join(f)).unwrap(),
            "{f}"
        );
    }
    std::fs::remove_file(sharded.join("shards/shard-0001-of-0002.cells.parquet")).unwrap();
    let o = landshark(&["merge", sharded.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("missing shard(s) 1/2"),
        "{}",
        stderr(&o)
    );
    let o = landshark(&["sweep", &spec, "--shard", "2/2", "--out", "x"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("I/N"));
}

/// The `(step, seconds since the start)` lines of a `--timings` report.
fn timing_lines(stderr: &str) -> Vec<(String, f64)> {
    let Some((_, report)) = stderr.split_once("timings (") else {
        return Vec::new();
    };
    report
        .lines()
        .skip(1)
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            let at = w.next()?.parse().ok()?;
            let _own = w.next()?;
            Some((w.next()?.to_string(), at))
        })
        .collect()
}

/// A 12 x 10 sweep's spec in `tmp` and its output directory.
fn small_sweep(tmp: &Path) -> (String, PathBuf) {
    let spec = write(
        tmp,
        "sweep.toml",
        &SWEEP.replace("70] }", "12] }").replace("60] }", "10] }"),
    );
    (spec, tmp.join("out"))
}

/// Runs `sweep SPEC --out OUT -q` with `extra`.
fn sweep_into(spec: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["sweep", spec, "--out", out.to_str().unwrap(), "-q"];
    args.extend_from_slice(extra);
    landshark(&args)
}

#[test]
fn timings_mark_every_step_of_a_sweep_in_order() {
    let tmp = tempfile::tempdir().unwrap();
    let (spec, out) = small_sweep(tmp.path());
    let run = |extra: &[&str]| sweep_into(&spec, &out, extra);
    let o = run(&["--timings"]);
    assert!(o.status.success(), "{}", text(&o));
    let marks = timing_lines(&stderr(&o));
    let steps: Vec<&str> = marks.iter().map(|(s, _)| s.as_str()).collect();
    assert_eq!(
        steps,
        [
            "set-up",
            "chunks-saved",
            "map-written",
            "cells-joining",
            "cells-written",
            "marker-written",
            "chunks-removing",
            "finished",
            "plotted"
        ],
        "{}",
        stderr(&o)
    );
    assert!(
        marks.windows(2).all(|w| w[0].1 <= w[1].1) && marks[0].1 >= 0.0,
        "{}",
        stderr(&o)
    );
    // A finished sweep only verifies and redraws: the last steps alone.
    let o = run(&["--timings"]);
    assert!(o.status.success(), "{}", text(&o));
    let steps: Vec<String> = timing_lines(&stderr(&o))
        .into_iter()
        .map(|(s, _)| s)
        .collect();
    assert_eq!(steps, ["finished", "plotted"], "{}", stderr(&o));
    // A shard has no pictures to draw.
    let shard = tmp.path().join("shard");
    let o = sweep_into(&spec, &shard, &["--shard", "0/2", "--timings"]);
    assert!(o.status.success(), "{}", text(&o));
    let steps: Vec<String> = timing_lines(&stderr(&o))
        .into_iter()
        .map(|(s, _)| s)
        .collect();
    assert_eq!(
        steps.last().map(String::as_str),
        Some("finished"),
        "{}",
        stderr(&o)
    );
    // Without the flag, no report.
    let o = run(&["--force"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!stderr(&o).contains("timings"), "{}", stderr(&o));
}

/// A run draws its map while it joins its cells; a finished sweep whose
/// pictures are gone draws them from its results: the same bytes.
#[test]
fn the_map_drawn_during_the_run_is_the_one_drawn_from_its_results() {
    let tmp = tempfile::tempdir().unwrap();
    let (spec, out) = small_sweep(tmp.path());
    let run = || sweep_into(&spec, &out, &[]);
    let o = run();
    assert!(o.status.success(), "{}", text(&o));
    let early: Vec<Vec<u8>> = ["map.png", "map.svg"]
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    assert!(early[0].starts_with(b"\x89PNG") && early[1].starts_with(b"<svg"));
    for f in ["map.png", "map.svg"] {
        std::fs::remove_file(out.join(f)).unwrap();
    }
    let o = run();
    assert!(
        o.status.success() && stdout(&o).contains("plots redrawn"),
        "{}",
        text(&o)
    );
    for (f, bytes) in ["map.png", "map.svg"].iter().zip(&early) {
        assert_eq!(&std::fs::read(out.join(f)).unwrap(), bytes, "{f}");
    }
}

#[test]
fn help_teaches() {
    let o = landshark(&["--help"]);
    let text = String::from_utf8_lossy(&o.stdout);
    for cmd in ["simulate", "regions", "sweep", "merge", "reproduce", "stop"] {
        assert!(text.contains(cmd), "{cmd} missing from --help");
    }
    let o = landshark(&["sweep", "--help"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("--resume") && text.contains("--shard") && text.contains("map.parquet"));
}

/// A `RAYON_NUM_THREADS` beyond `--threads`'s bound is refused as that
/// flag would be (rayon would start them all), by every command; 0 and
/// text rayon takes for "every core"; `--threads` overrides the variable.
#[test]
fn too_many_threads_in_the_environment_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (spec, out) = small_sweep(tmp.path());
    let many = [("RAYON_NUM_THREADS", "10000")];
    let o = out.to_str().unwrap();
    for args in [
        vec!["plan", &spec, "--calibrate", "0"],
        vec!["sweep", &spec, "--out", o, "-q"],
        vec!["merge", o],
    ] {
        let r = landshark_env(&args, &many);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", text(&r));
        assert!(
            stderr(&r).contains("RAYON_NUM_THREADS=10000: give 1 to 1024"),
            "{args:?}: {}",
            text(&r)
        );
    }
    assert!(!out.exists());
    let r = landshark_env(&["sweep", &spec, "--out", o, "-q", "--threads", "1"], &many);
    assert!(r.status.success(), "{}", text(&r));
    for fine in ["0", "abc"] {
        let r = landshark_env(
            &["plan", &spec, "--calibrate", "0"],
            &[("RAYON_NUM_THREADS", fine)],
        );
        assert!(r.status.success(), "{fine}: {}", text(&r));
    }
}
