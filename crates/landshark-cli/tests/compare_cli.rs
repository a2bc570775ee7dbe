//! `landshark compare` as CI uses it: the shipped coarse sweep against its
//! committed golden map, a changed spec caught point by point, shards
//! merged against the whole run, and a damaged map refused by name.

mod common;
use common::*;

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn sweep(spec: &str, dir: &Path, extra: &[&str]) {
    let o = landshark(
        &[
            &["sweep", spec, "--out", dir.to_str().unwrap(), "-q"],
            extra,
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

fn compare(args: &[&str]) -> std::process::Output {
    landshark(&[&["compare"], args].concat())
}

#[test]
fn the_coarse_sweep_matches_its_golden_map_and_a_changed_gait_does_not() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = root().join("sweeps/ci-coarse.toml");
    let spec = spec.to_str().unwrap();
    let golden = root().join("results/golden/ci-coarse-map.csv");
    let golden = golden.to_str().unwrap();
    let dir = tmp.path().join("now");
    sweep(spec, &dir, &[]);
    let dir_s = dir.to_str().unwrap();
    let both = "region_empirical,region_analytic_in_range";
    let o = compare(&[dir_s, golden, "--columns", both]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("289 points in both"), "{}", stdout(&o));
    assert!(stdout(&o).contains("the maps agree"), "{}", stdout(&o));

    // Shards of another split, merged: the same map.
    let sharded = tmp.path().join("sharded");
    for i in 0..3 {
        sweep(spec, &sharded, &["--shard", &format!("{i}/3")]);
    }
    let o = landshark(&["merge", sharded.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = compare(&[sharded.to_str().unwrap(), dir_s, "--columns", both]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    // While a run works in a directory its map is not compared.
    #[cfg(target_os = "linux")]
    {
        use landshark_store::lock::{DirLock, LockMode, LOCK_FILE};
        let who = format!("pid {}: landshark merge", std::process::id());
        let held = DirLock::acquire(&sharded, LOCK_FILE, LockMode::Exclusive, &who).unwrap();
        let o = compare(&[sharded.to_str().unwrap(), dir_s]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("a run is working in"), "{}", stderr(&o));
        drop(held);
    }

    // Amplitudes that reach less of |phi|: the gait-dependent points near
    // the boundaries change their empirical region; listed, exit 6.
    let text = std::fs::read_to_string(spec).unwrap();
    let changed = text.replace(
        "amplitude = [0.05, 0.6, 1.2, 1.45]",
        "amplitude = [0.05, 0.6]",
    );
    assert_ne!(changed, text);
    let changed = write(tmp.path(), "changed.toml", &changed);
    let other = tmp.path().join("changed");
    sweep(&changed, &other, &[]);
    let o = compare(&[other.to_str().unwrap(), golden, "--json"]);
    assert_eq!(o.status.code(), Some(6), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["same"], false);
    assert_eq!(v["common_points"], 289);
    let diffs = v["differences"].as_array().unwrap();
    assert!(!diffs.is_empty());
    for d in diffs {
        assert_eq!(d["column"], "region_empirical");
        assert_ne!(d["golden"], d["new"]);
    }
    let o = compare(&[other.to_str().unwrap(), golden, "--show", "2"]);
    assert_eq!(o.status.code(), Some(6));
    assert!(
        stdout(&o).contains(&format!("{} labels differ", diffs.len())),
        "{}",
        stdout(&o)
    );
    assert!(
        stdout(&o).contains("more (--show N, or --json)"),
        "{}",
        stdout(&o)
    );

    // A damaged map of a sweep directory is refused by name (exit 3); a
    // map file that is no map, and a column that is not a label, exit 2.
    let map = dir.join("map.parquet");
    let mut bytes = std::fs::read(&map).unwrap();
    let i = bytes.len() / 2;
    bytes[i] ^= 0x10;
    std::fs::write(&map, bytes).unwrap();
    let o = compare(&[dir_s, golden]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains(map.to_str().unwrap()), "{}", stderr(&o));
    let o = compare(&[other.join("cells.parquet").to_str().unwrap(), golden]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("is it a landshark map.parquet"),
        "{}",
        stderr(&o)
    );
    let o = compare(&[other.to_str().unwrap(), golden, "--columns", "agree"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--columns agree"), "{}", stderr(&o));
}

/// Two slip sweeps that list their surfaces in the other order compare
/// equal (settings are matched by their values, not their numbers); a
/// slip map is not compared with an ideal one.
#[test]
fn slip_maps_match_setting_by_setting_whatever_their_order() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = |surfaces: &str| {
        format!(
            "name = \"slip-order\"\nmodel = \"full\"\n[grid]\nmass_ratio = {{ logspace = [0.3, 3.0, 3] }}\nlength_ratio = {{ logspace = [0.3, 3.0, 3] }}\n[gait]\namplitude = [0.6]\nomega = [2.0]\ncycles = 1\n[slip]\nmodel = \"pacejka\"\nsurface = {surfaces}\n"
        )
    };
    let a = write(tmp.path(), "a.toml", &spec("[\"ice\", \"dry\"]"));
    let b = write(tmp.path(), "b.toml", &spec("[\"dry\", \"ice\"]"));
    let (da, db) = (tmp.path().join("a"), tmp.path().join("b"));
    sweep(&a, &da, &[]);
    sweep(&b, &db, &[]);
    let o = compare(&[da.to_str().unwrap(), db.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["common_points"], 18, "{v}");
    let ideal = write(
        tmp.path(),
        "i.toml",
        &spec("[\"ice\"]").replace("[slip]\nmodel = \"pacejka\"\nsurface = [\"ice\"]\n", ""),
    );
    let di = tmp.path().join("i");
    sweep(&ideal, &di, &[]);
    let o = compare(&[da.to_str().unwrap(), di.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("has no slip settings"),
        "{}",
        stderr(&o)
    );
}
