//! `landshark sweep` with a `[slip]` table, as a user runs it: the answer
//! per slip setting on the terminal, the one-panel-per-setting map, and bad
//! slip input refused with exit status 2, naming the field, writing nothing.

mod common;
use common::*;

const SPEC: &str = r#"
name = "slip-cli"
model = "full"
[grid]
mass_ratio = { values = [0.48, 2.1] }
length_ratio = { values = [0.5, 2.0] }
[gait]
amplitude = [0.3, 1.2]
omega = [2.0]
cycles = 1
"#;

#[test]
fn a_slip_sweep_prints_the_answer_per_setting_and_draws_a_panel_each() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "s.toml",
        &format!("{SPEC}[slip]\nmodel = \"pacejka\"\nsurface = [\"ice\", \"dry\"]\n"),
    );
    let out = dir.path().join("out");
    let o = landshark(&["sweep", &spec, "--out", out.to_str().unwrap(), "--quiet"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        text.contains("the ideal partition predicts the sign"),
        "{text}"
    );
    for label in ["pacejka, ice: ", "pacejka, dry: "] {
        let line = text.lines().find(|l| l.contains(label)).expect(label);
        assert!(line.contains(" of 4 grid points"), "{line}");
    }
    let svg = std::fs::read_to_string(out.join("map.svg")).unwrap();
    assert!(svg.contains("pacejka, ice:") && svg.contains("pacejka, dry:"));
    assert!(out.join("map.png").is_file());
}

#[test]
fn bad_slip_tables_of_a_sweep_exit_2_naming_the_field_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for (slip, field) in [
        ("model = \"linear\"\na = 0", "[slip] a"),
        ("model = \"linear\"\na = nan", "[slip] a"),
        (
            "model = \"linear\"\na = { logspace = [1e-4, 0.1] }",
            "[slip] a",
        ),
        (
            "model = \"pacejka\"\nsurface = [\"ice\", \"sand\"]",
            "[slip] surface",
        ),
        ("model = \"pacejka\"\nB = 4\nC = 2\nD = -1", "[slip] D"),
        (
            "model = \"pacejka\"\nsurface = \"ice\"\nv_eps = 0",
            "[slip] v_eps",
        ),
        (
            "model = \"pacejka\"\nsurface = \"ice\"\nmu = 0.3",
            "[slip] mu",
        ),
    ] {
        let spec = write(dir.path(), "bad.toml", &format!("{SPEC}[slip]\n{slip}\n"));
        let out = dir.path().join("never");
        let o = landshark(&["sweep", &spec, "--out", out.to_str().unwrap(), "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "{slip}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(field), "{slip}: {err}");
        assert!(!out.exists(), "{slip}: nothing written");
    }
    let reduced = SPEC.replace("model = \"full\"", "model = \"reduced\"");
    let spec = write(
        dir.path(),
        "r.toml",
        &format!("{reduced}[slip]\nmodel = \"linear\"\na = 0.1\n"),
    );
    let out = dir.path().join("never");
    let o = landshark(&["sweep", &spec, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no reduced model under slip"));
    assert!(!out.exists());
}
