//! docs/SPEC.md documents both spec formats: its examples parse, every key
//! is there, and the defaults and ranges it states are the code's.

use landshark_dynamics::integrate::RTOL_RANGE;
use landshark_spec::{simulate, sweep, SweepSpec};

fn doc() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/SPEC.md");
    std::fs::read_to_string(path).expect("docs/SPEC.md")
}

/// The ```toml blocks whose first line is `# landshark <command>`.
fn examples(doc: &str, command: &str) -> Vec<String> {
    doc.split("```toml\n")
        .skip(1)
        .filter_map(|b| b.split("```").next())
        .filter(|b| b.starts_with(&format!("# landshark {command}\n")))
        .map(str::to_string)
        .collect()
}

#[test]
fn examples_parse() {
    let doc = doc();
    let sim = examples(&doc, "simulate");
    let swp = examples(&doc, "sweep");
    assert!(!sim.is_empty() && !swp.is_empty());
    for text in sim {
        landshark_spec::parse_simulation(&text).unwrap();
    }
    for text in swp {
        SweepSpec::parse(&text).unwrap();
    }
}

#[test]
fn every_key_is_documented_with_the_code_defaults() {
    let doc = doc();
    let keys = [
        "m1",
        "l1",
        "m2",
        "l2",
        "mass_ratio",
        "length_ratio",
        "j1",
        "j2",
        "amplitude",
        "omega",
        "phase",
        "offset",
        "until",
        "t_end",
        "model",
        "output_dt",
        "rtol",
        "x",
        "y",
        "theta",
        "rho",
        "method",
        "surface",
        "E",
        "g",
        "v_eps",
        "name",
        "samples_per_cycle",
        "chunk_cells",
        "max_steps",
        "cycles",
        "dir",
        "a",
        "surface",
        "E",
        "g",
        "v_eps",
    ];
    for key in keys {
        assert!(
            doc.contains(&format!("| `{key}` |")),
            "`{key}` is not in docs/SPEC.md"
        );
    }
    for (key, default) in [
        (
            "samples_per_cycle",
            sweep::DEFAULT_SAMPLES_PER_CYCLE.to_string(),
        ),
        ("chunk_cells", sweep::DEFAULT_CHUNK_CELLS.to_string()),
        ("max_steps", sweep::DEFAULT_MAX_STEPS.to_string()),
    ] {
        assert!(
            doc.contains(&format!("| `{key}` | {default} |")),
            "{key}: default {default}"
        );
    }
    assert!(doc.contains("| `a1`, `a2` |") && doc.contains("| `B`, `C`, `D` |"));
    use landshark_dynamics::slip::{
        DEFAULT_G, DEFAULT_V_EPS_LINEAR, DEFAULT_V_EPS_LINEAR_DIRECTIONAL, DEFAULT_V_EPS_PACEJKA,
    };
    assert!(doc.contains(&format!(
        "| `v_eps` | {DEFAULT_V_EPS_LINEAR:e} (linear), {DEFAULT_V_EPS_LINEAR_DIRECTIONAL:e} (linear-directional), {DEFAULT_V_EPS_PACEJKA:e} (pacejka) |"
    )));
    assert!(doc.contains(&format!("| `g` | {DEFAULT_G} |")));
    assert!(doc.contains(&format!(
        "at most {} slip settings",
        sweep::MAX_SLIP_SETTINGS
    )));
    assert!(doc.contains(&format!("| `rtol` | {:e} |", sweep::DEFAULT_RTOL)));
    assert!(doc.contains(&format!("| `rtol` | {:e} |", simulate::DEFAULT_RTOL)));
    let range = format!("[{:e}, {:e}]", RTOL_RANGE.0, RTOL_RANGE.1);
    assert!(doc.matches(&range).count() >= 3, "{range}");
}
