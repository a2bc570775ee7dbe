//! `simulate` and `stop` with a `[slip]` table, as a user runs them: the
//! slip columns, the energy balance in the file, and nothing written on bad
//! input.

mod common;
use common::*;

const SPEC: &str = r#"
[robot]
mass_ratio = 2.1
length_ratio = 0.5

[[gait]]
amplitude = 0.1
omega = 9.2

[sim]
t_end = 6.283185307179586
output_dt = 0.01
rtol = 1e-9
"#;

#[test]
fn simulate_with_pacejka_writes_the_slip_columns() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "s.toml",
        &format!("{SPEC}\n[slip]\nmodel = \"pacejka\"\nsurface = \"ice\"\n"),
    );
    let out = dir.path().join("o.csv");
    let o = landshark(&["simulate", &spec, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for c in [
        "delta",
        "gamma",
        "slip_speed1",
        "slip_speed2",
        "dissipated_energy",
        "joint_work",
    ] {
        assert!(header.contains(&c), "{header:?}");
    }
    let col = |row: &[f64], name: &str| row[header.iter().position(|h| *h == name).unwrap()];
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (first, last) = (&rows[0], rows.last().unwrap());
    // The file's own energy balance: dKE = W - E_diss, with E_diss > 0, to
    // the integration error (BDF, the default under slip, at rtol 1e-9:
    // 3.6e-7 of W measured).
    let dke = col(last, "kinetic_energy") - col(first, "kinetic_energy");
    let (w, e) = (col(last, "joint_work"), col(last, "dissipated_energy"));
    assert!(e > 0.0);
    assert!(
        (dke - (w - e)).abs() < 2e-6 * w.abs().max(1e-3),
        "{dke} {w} {e}"
    );
}

/// A slip run's Parquet footer names the law it ran as a `[slip]` table,
/// defaults resolved: appended to the spec without its own `[slip]`, it
/// reruns to the same rows.
#[test]
fn a_slip_runs_footer_names_its_law_as_a_table_that_reruns_it() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "s.toml",
        &format!(
            "{SPEC}
[slip]
model = \"linear-directional\"\na = 0.2\n"
        ),
    );
    let out = dir.path().join("o.parquet");
    let o = landshark(&["simulate", &spec, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = landshark_store::read_metadata(&out).unwrap();
    let table = &md["landshark.slip"];
    assert!(
        table.starts_with("[slip]\nmodel = \"linear-directional\"\n"),
        "{table}"
    );
    // The default v_eps of this law, written out.
    let v_eps = landshark_dynamics::slip::DEFAULT_V_EPS_LINEAR_DIRECTIONAL;
    assert!(table.contains(&format!("v_eps = {v_eps:?}\n")), "{table}");
    let again_spec = write(dir.path(), "again.toml", &format!("{SPEC}\n{table}"));
    let again = dir.path().join("again.parquet");
    let o = landshark(&["simulate", &again_spec, "--out", again.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        landshark_store::read_trajectory(&out).unwrap(),
        landshark_store::read_trajectory(&again).unwrap()
    );
}

#[test]
fn bad_slip_input_names_the_field_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for (slip, field) in [
        ("model = \"linear\"\na = -0.1", "[slip] a1"),
        ("model = \"pacejka\"\nsurface = \"sand\"", "[slip] surface"),
        (
            "model = \"pacejka\"\nsurface = \"ice\"\nv_eps = 0",
            "[slip] v_eps",
        ),
        (
            "model = \"pacejka\"\nsurface = \"ice\"\nfriction = 1",
            "friction",
        ),
    ] {
        let spec = write(dir.path(), "bad.toml", &format!("{SPEC}\n[slip]\n{slip}\n"));
        let out = dir.path().join("o.parquet");
        let o = landshark(&["simulate", &spec, "--out", out.to_str().unwrap()]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(field), "{slip}: {err}");
        assert!(!out.exists());
    }
    let reduced = SPEC.replace("rtol = 1e-9", "rtol = 1e-9\nmodel = \"reduced\"");
    let spec = write(
        dir.path(),
        "r.toml",
        &format!("{reduced}\n[slip]\nmodel = \"linear\"\na = 0.1\n"),
    );
    let o = landshark(&["simulate", &spec, "--out", "/dev/null/never"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no reduced model"));
}

#[test]
fn stop_with_slip_reports_that_rho_zero_is_not_rest() {
    let dir = tempfile::tempdir().unwrap();
    let text = r#"
[robot]
mass_ratio = 2.1
length_ratio = 0.5

[[gait]]
amplitude = 0.1
omega = 9.2
until = 31.41592653589793

[[gait]]
amplitude = 0.8
omega = 2.0

[sim]
t_end = 94.24777960769379
rtol = 1e-8

[slip]
model = "pacejka"
surface = "dry"
"#;
    let spec = write(dir.path(), "s.toml", text);
    let o = landshark(&["stop", &spec, "--json", "--rest", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["t_stop"].as_f64().unwrap() > 31.4, "{v}");
    assert!(
        v["kinetic_energy_after_halt"].as_f64().unwrap() > 0.0,
        "{v}"
    );
    assert!(v["drift_after_stop"].as_f64().is_some(), "{v}");
}
