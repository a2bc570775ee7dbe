//! The outputs' one definition: docs/SCHEMA.md is what the definitions
//! generate, and every column written holds what its name says.
//!
//! Regenerate docs/SCHEMA.md after changing a definition with
//! `LANDSHARK_BLESS=1 cargo test --release -p landshark-sweep --test schema_doc`.

use std::path::PathBuf;

use landshark_dynamics::{Partition, Robot};
use landshark_store::{read_table, Values};
use landshark_sweep::engine::{NoProgress, CELLS_FILE, MAP_FILE};
use landshark_sweep::tables::{schema_markdown, CELLS, CELLS_SLIP, MAP, MAP_SLIP};
use landshark_sweep::{run, RunOptions, Shard, SweepSpec};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn committed_schema_doc_is_generated_from_the_definitions() {
    let path = root().join("docs/SCHEMA.md");
    let generated = schema_markdown();
    if std::env::var_os("LANDSHARK_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "docs/SCHEMA.md differs from the table definitions; regenerate it with \
         LANDSHARK_BLESS=1 cargo test --release -p landshark-sweep --test schema_doc"
    );
    // Every column of every table is documented, with its type.
    for name in CELLS
        .names()
        .into_iter()
        .chain(MAP.names())
        .chain(CELLS_SLIP.names())
        .chain(MAP_SLIP.names())
    {
        assert!(generated.contains(&format!("| `{name}` |")), "{name}");
    }
    for name in landshark_store::trajectory::TRAJECTORY.names() {
        assert!(
            generated.contains(&format!("| `{name}` | float64 |")),
            "{name}"
        );
    }
}

const SPEC: &str = r#"
name = "layout"
model = "full"
[grid]
mass_ratio = { values = [0.5, 1.0, 2.1] }
length_ratio = { values = [0.5, 2.0] }
[gait]
amplitude = [0.2, 1.0]
omega = [2.0]
offset = [0.0, 0.1]
cycles = 2
"#;

fn f64s(t: &landshark_store::Table, name: &str) -> Vec<Option<f64>> {
    match t.column(name) {
        Some(Values::F64(v)) => v.iter().map(|x| Some(*x)).collect(),
        Some(Values::OptF64(v)) => v.clone(),
        other => panic!("{name}: {other:?}"),
    }
}

fn i64s(t: &landshark_store::Table, name: &str) -> Vec<Option<i64>> {
    match t.column(name) {
        Some(Values::I64(v)) => v.iter().map(|x| Some(*x)).collect(),
        Some(Values::OptI64(v)) => v.clone(),
        other => panic!("{name}: {other:?}"),
    }
}

/// Cross-checks of the written columns against each other and against an
/// independent evaluation of the partition: a column written under another
/// column's name breaks one of them.
#[test]
fn columns_hold_what_their_names_say() {
    let spec = SweepSpec::parse(SPEC).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        dir: dir.path().to_path_buf(),
        shard: Shard::WHOLE,
        resume: false,
        force: false,
    };
    run(&spec, &opts, &NoProgress).unwrap();
    let cells = read_table(&dir.path().join(CELLS_FILE), &CELLS.fields()).unwrap();
    let map = read_table(&dir.path().join(MAP_FILE), &MAP.fields()).unwrap();
    assert_eq!((cells.rows(), map.rows()), (24, 6));
    let (lo, hi) = (f64s(&cells, "rho_dot_min"), f64s(&cells, "rho_dot_max"));
    let (pos, neg) = (
        f64s(&cells, "frac_rho_dot_positive"),
        f64s(&cells, "frac_rho_dot_negative"),
    );
    let (phi_lo, phi_hi) = (f64s(&cells, "phi_abs_low"), f64s(&cells, "phi_abs_high"));
    let (s_lo, s_hi) = (
        i64s(&cells, "rho_dot_sign_low"),
        i64s(&cells, "rho_dot_sign_high"),
    );
    let (amp, off) = (f64s(&cells, "amplitude"), f64s(&cells, "offset"));
    let (mu, ell) = (f64s(&cells, "mass_ratio"), f64s(&cells, "length_ratio"));
    let (dx, dy, dist) = (
        f64s(&cells, "net_dx"),
        f64s(&cells, "net_dy"),
        f64s(&cells, "net_distance"),
    );
    let floor = f64s(&cells, "rho_dot_floor");
    let index = i64s(&cells, "cell");
    let point = i64s(&cells, "point");
    let lambda = f64s(&cells, "lambda");
    let in_range = cells.strs("region_analytic_in_range").unwrap();
    let analytic = cells.strs("region_analytic").unwrap();
    for i in 0..cells.rows() {
        assert_eq!(index[i], Some(i as i64));
        assert_eq!(point[i], Some(i as i64 / 4));
        // Point-major, amplitude outermost: the four gaits of a point.
        assert_eq!(amp[i], Some(if i % 4 < 2 { 0.2 } else { 1.0 }));
        assert_eq!(off[i], Some(if i % 2 == 0 { 0.0 } else { 0.1 }));
        let (lo, hi) = (lo[i].unwrap(), hi[i].unwrap());
        assert!(lo <= hi);
        let (p, n) = (pos[i].unwrap(), neg[i].unwrap());
        assert!(p >= 0.0 && n >= 0.0 && p + n <= 1.0);
        // A positive (negative) sample exists iff the largest (smallest)
        // sample is beyond the floor; a sign is known iff one of them does.
        let floor = floor[i].unwrap();
        assert_eq!(p > 0.0, hi > floor);
        assert_eq!(n > 0.0, lo < -floor);
        assert_eq!(s_lo[i].is_some(), p + n > 0.0);
        if let (Some(a), Some(b)) = (phi_lo[i], phi_hi[i]) {
            assert!(a <= b && b <= amp[i].unwrap() + off[i].unwrap() + 1e-12);
        }
        assert!((dist[i].unwrap() - dx[i].unwrap().hypot(dy[i].unwrap())).abs() < 1e-15);
        // The analytic columns, from an independent evaluation.
        let part = Partition::new(&Robot::paper(mu[i].unwrap(), ell[i].unwrap()).unwrap());
        assert_eq!(lambda[i], part.lambda());
        assert_eq!(analytic[i], part.region().label());
        let (a, o) = (amp[i].unwrap(), off[i].unwrap());
        let want = part.region_in_range((o - a).max(0.0), o + a);
        assert_eq!(in_range[i], want.label(), "cell {i}");
    }
    // The map's signs are those of its cells at the extreme |phi|.
    let (m_lo, m_hi) = (
        i64s(&map, "rho_dot_sign_low"),
        i64s(&map, "rho_dot_sign_high"),
    );
    let mean_dx = f64s(&map, "mean_net_dx");
    for p in 0..map.rows() {
        let rows = p * 4..(p + 1) * 4;
        let low = rows
            .clone()
            .filter(|&i| phi_lo[i].is_some())
            .min_by(|&a, &b| phi_lo[a].unwrap().total_cmp(&phi_lo[b].unwrap()));
        let high = rows
            .clone()
            .filter(|&i| phi_hi[i].is_some())
            .max_by(|&a, &b| phi_hi[a].unwrap().total_cmp(&phi_hi[b].unwrap()));
        assert_eq!(m_lo[p], Some(low.map_or(0, |i| s_lo[i].unwrap())));
        assert_eq!(m_hi[p], Some(high.map_or(0, |i| s_hi[i].unwrap())));
        let mean = rows.map(|i| dx[i].unwrap()).sum::<f64>() / 4.0;
        assert!((mean_dx[p].unwrap() - mean).abs() < 1e-12);
    }
    // The footer describes every column.
    let description = &cells.metadata["landshark.description"];
    for name in CELLS.names() {
        assert!(description.contains(&format!("\n{name} (")), "{name}");
    }
}

/// Every footer key of a sweep's files (unsharded and sharded) is listed
/// under "Footer keys", and the list names no key that none of them has
/// but the ones other commands write.
#[test]
fn every_footer_key_of_a_sweep_is_documented() {
    let doc = schema_markdown();
    let section = &doc[doc.find("## Footer keys").expect("a Footer keys section")..];
    let documented: std::collections::BTreeSet<String> = section
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect();
    let spec = SweepSpec::parse(SPEC).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for (dir, shard) in [
        (tmp.path().join("whole"), Shard::WHOLE),
        (tmp.path().join("sharded"), Shard { index: 0, count: 2 }),
    ] {
        let opts = RunOptions {
            dir: dir.clone(),
            shard,
            resume: false,
            force: false,
        };
        run(&spec, &opts, &NoProgress).unwrap();
        let files: Vec<PathBuf> = if shard.count == 1 {
            vec![dir.join(CELLS_FILE), dir.join(MAP_FILE)]
        } else {
            std::fs::read_dir(dir.join("shards"))
                .unwrap()
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
                .collect()
        };
        assert!(!files.is_empty());
        for f in files {
            seen.extend(landshark_store::read_metadata(&f).unwrap().into_keys());
        }
    }
    // ARROW:schema is the Arrow schema itself, not a landshark key.
    seen.remove("ARROW:schema");
    let missing: Vec<&String> = seen.difference(&documented).collect();
    assert!(missing.is_empty(), "undocumented footer keys: {missing:?}");
    let others = ["landshark.slip", "landshark.t_stop"];
    for key in documented.difference(&seen) {
        assert!(
            others.contains(&key.as_str()),
            "{key} documented, not written"
        );
    }
}
