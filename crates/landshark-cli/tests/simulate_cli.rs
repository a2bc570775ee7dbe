//! The `simulate` and `regions` commands as a user runs them: exit
//! statuses, error messages, and nothing written on bad input.

mod common;
use common::*;

use std::path::Path;

const SPEC: &str = r#"
[robot]
mass_ratio = 2.1
length_ratio = 0.5

[[gait]]
amplitude = 0.1
omega = 9.0
until = 3.141592653589793

[[gait]]
amplitude = 0.46
omega = 2.0

[sim]
t_end = 6.283185307179586
model = "full"
output_dt = 0.01
rtol = 1e-9
"#;

#[test]
fn simulate_writes_parquet_with_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let out = dir.path().join("o.parquet");
    let o = landshark(&["simulate", &spec, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = landshark_store::read_trajectory(&out).unwrap();
    assert_eq!(rows.len(), 630); // 0, 0.01, ..., 6.28 and t_end
    assert_eq!(rows.last().unwrap().t, std::f64::consts::TAU);
    let meta = landshark_store::table::read_metadata(&out).unwrap();
    assert_eq!(meta.get("landshark.spec").map(String::as_str), Some(SPEC));
    assert_eq!(
        meta.get("landshark.version").map(String::as_str),
        Some(env!("CARGO_PKG_VERSION"))
    );
    // Only the output is left in the directory: no temporaries.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn csv_output_matches_parquet() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let pq = dir.path().join("o.parquet");
    let csv = dir.path().join("o.csv");
    assert!(
        landshark(&["simulate", &spec, "--out", pq.to_str().unwrap()])
            .status
            .success()
    );
    assert!(
        landshark(&["simulate", &spec, "--out", csv.to_str().unwrap()])
            .status
            .success()
    );
    let rows = landshark_store::read_trajectory(&pq).unwrap();
    let text = std::fs::read_to_string(csv).unwrap();
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(
        last,
        landshark_store::trajectory::trajectory_row(rows.last().unwrap())
    );
}

#[test]
fn bad_specs_fail_cleanly_and_write_nothing() {
    let cases = [
        (
            SPEC.replace("model = \"full\"", "model = \"full\"\nspeed = 3"),
            "speed",
        ),
        (
            SPEC.replace("mass_ratio = 2.1", "mass_ratio = 0"),
            "mass_ratio",
        ),
        (
            SPEC.replace("mass_ratio = 2.1", "mass_ratio = 2.1\nm2 = 2.1"),
            "not both",
        ),
        (SPEC.replace("amplitude = 0.46", "amplitude = 1.6"), "pi/2"),
        (
            SPEC.replace("amplitude = 0.46", "amplitude = 0.46\nphase = 1.0"),
            "continuous",
        ),
        (
            SPEC.replace("t_end = 6.283185307179586", "t_end = -1"),
            "t_end",
        ),
        (
            SPEC.replace("output_dt = 0.01", "output_dt = 0"),
            "output_dt",
        ),
        (
            SPEC.replace("model = \"full\"", "model = \"exact\""),
            "model",
        ),
        (SPEC.replace("[sim]", "[sim"), "line 15, column"),
    ];
    for (text, needle) in cases {
        let dir = tempfile::tempdir().unwrap();
        let spec = write(dir.path(), "s.toml", &text);
        let out = dir.path().join("o.parquet");
        let o = landshark(&["simulate", &spec, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{needle}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(needle), "expected `{needle}` in: {e}");
        assert!(
            !e.contains("panicked") && !e.contains("RUST_BACKTRACE"),
            "{e}"
        );
        assert_eq!(e.trim().lines().count(), 1, "one paragraph: {e}");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "{needle}: something was written"
        );
    }
}

#[test]
fn existing_output_is_left_untouched_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let out = write(dir.path(), "o.parquet", "precious");
    let o = landshark(&["simulate", &spec, "--out", &out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--force"));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
    let o = landshark(&["simulate", &spec, "--out", &out, "--force"]);
    assert!(o.status.success());
    assert!(landshark_store::read_trajectory(Path::new(&out)).is_ok());
}

#[test]
fn the_output_is_never_the_spec_and_its_name_tells_its_format() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    // Even with --force, and through another path to the same file.
    let other = format!("{}/./s.toml", dir.path().display());
    for cmd in ["simulate", "stop"] {
        for out in [&spec, &other] {
            let o = landshark(&[cmd, &spec, "--out", out, "--force"]);
            assert_eq!(o.status.code(), Some(2), "{cmd} {out}: {}", stderr(&o));
            assert!(stderr(&o).contains("is the spec itself"), "{}", stderr(&o));
            assert_eq!(std::fs::read_to_string(&spec).unwrap(), SPEC);
        }
    }
    // A name that says CSV does not get Parquet.
    let csv = dir.path().join("o.csv");
    let o = landshark(&[
        "simulate",
        &spec,
        "--out",
        csv.to_str().unwrap(),
        "--format",
        "parquet",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("named as CSV"), "{}", stderr(&o));
    assert!(!csv.exists());
    // Extensions in capitals name their format.
    let up = dir.path().join("o.PARQUET");
    let o = landshark(&["simulate", &spec, "--out", up.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(landshark_store::read_trajectory(&up).is_ok());
}

#[test]
fn missing_spec_file_is_an_input_error() {
    let o = landshark(&[
        "simulate",
        "/nonexistent/spec.toml",
        "--out",
        "/tmp/never.parquet",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cannot read spec"));
}

#[test]
fn regions_json_has_the_keys() {
    let o = landshark(&[
        "regions",
        "--mass-ratio",
        "2.1",
        "--length-ratio",
        "0.5",
        "--json",
    ]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["region"], "gait_dependent_plus");
    for k in ["lambda", "region", "mti_angle", "critical_amplitude"] {
        assert!(v.get(k).is_some(), "{k}");
    }
    let lambda = v["lambda"].as_f64().unwrap();
    let phi = v["mti_angle"].as_f64().unwrap();
    assert!(((2.0 * phi).cos() - lambda).abs() < 1e-12);
    let o = landshark(&[
        "regions",
        "--mass-ratio",
        "1",
        "--length-ratio",
        "1",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["region"], "neutral");
    assert!(v["critical_amplitude"].is_null());
    let o = landshark(&["regions", "--mass-ratio", "-2", "--length-ratio", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--mass-ratio"));
}
