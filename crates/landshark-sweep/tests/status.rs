//! `landshark_sweep::status` against what the engine and merge really
//! leave in a directory: shards complete, missing and damaged, failed
//! cells with their reasons, and the final files.

mod common;
use common::*;

use std::fs;

use landshark_sweep::engine::{NoProgress, SHARDS_DIR};
use landshark_sweep::status::{dir_status, FinalState, ShardState};
use landshark_sweep::{merge, run, Grid, Shard, SweepSpec};

// Near folding with L1 = L2 the velocities blow up: with a small step
// budget some cells fail, fast.
const SPEC: &str = r#"
name = "status-test"
model = "full"
chunk_cells = 8
max_steps = 2000
[grid]
mass_ratio = { logspace = [0.2, 5.0, 4] }
length_ratio = { values = [0.5, 1.0, 2.0] }
[gait]
amplitude = [0.1, 1.5707963]
omega = [2.0]
cycles = 1.5
"#;

#[test]
fn status_follows_shards_failures_and_the_final_files() {
    let dir = tempfile::tempdir().unwrap();
    let spec = SweepSpec::parse(SPEC).unwrap();
    let grid = Grid::new(&spec);
    let e = dir_status(dir.path(), None).unwrap_err();
    assert!(e.to_string().contains("holds no sweep"), "{e}");
    let mut failed = 0;
    for index in [0, 2] {
        failed += run(
            &spec,
            &opts(dir.path(), Shard { index, count: 3 }),
            &NoProgress,
        )
        .unwrap()
        .failed_cells;
    }
    assert!(failed > 0, "the spec is meant to have failing cells");
    let st = dir_status(dir.path(), None).unwrap();
    assert_eq!(st.count, 3);
    assert_eq!(st.missing(), vec![1]);
    assert!(!st.complete());
    assert_eq!(st.finals, FinalState::Absent);
    assert_eq!(st.failed_cells, failed);
    assert!(!st.first_failures.is_empty());
    assert!(st.first_failures.windows(2).all(|w| w[0].cell < w[1].cell));
    for f in &st.first_failures {
        // A failed cell is a cell of the large amplitude (gait 1).
        assert_eq!(f.cell % 2, 1, "{f:?}");
        assert!(f.reason != "ok" && !f.reason.is_empty());
    }
    // A shard file removed behind the engine's back is not trusted.
    run(
        &spec,
        &opts(dir.path(), Shard { index: 1, count: 3 }),
        &NoProgress,
    )
    .unwrap();
    assert!(dir_status(dir.path(), None).unwrap().missing().is_empty());
    let map1 = dir
        .path()
        .join(SHARDS_DIR)
        .join("shard-0001-of-0003.map.parquet");
    let saved = fs::read(&map1).unwrap();
    fs::remove_file(&map1).unwrap();
    let st = dir_status(dir.path(), Some(3)).unwrap();
    assert!(
        matches!(st.shards[1].1, ShardState::Invalid(_)),
        "{:?}",
        st.shards[1]
    );
    assert_eq!(st.missing(), vec![1]);
    fs::write(&map1, saved).unwrap();
    // Merged: complete, with the same failures as the shards had.
    let m = merge(dir.path()).unwrap();
    let st = dir_status(dir.path(), Some(3)).unwrap();
    assert!(st.complete(), "{:?}", st.finals);
    assert_eq!(
        st.finals,
        FinalState::Matches {
            failed_cells: m.failed_cells
        }
    );
    assert_eq!(st.failed_cells, m.failed_cells);
    assert!(st.failed_cells <= grid.cells());
}

/// Every reader of `DIR/sweep.toml` (status, merge, a run into DIR) goes
/// through one bounded reader: a file that is too large, not text, a
/// directory or not a spec is refused naming the file, before any work.
#[test]
fn an_unreadable_spec_file_is_refused_by_name_by_every_reader() {
    let dir = tempfile::tempdir().unwrap();
    let spec = SweepSpec::parse(SPEC).unwrap();
    assert!(landshark_sweep::layout::dir_spec(dir.path())
        .unwrap()
        .is_none());
    for index in 0..2 {
        run(
            &spec,
            &opts(dir.path(), Shard { index, count: 2 }),
            &NoProgress,
        )
        .unwrap();
    }
    let path = dir.path().join("sweep.toml");
    let max = usize::try_from(landshark_spec::MAX_SPEC_BYTES).unwrap();
    let cases: [(&str, &dyn Fn()); 4] = [
        ("larger than 4 MiB", &|| {
            fs::write(&path, vec![b'#'; max + 1]).unwrap();
        }),
        ("not UTF-8", &|| fs::write(&path, b"\xff\xfe").unwrap()),
        ("a directory", &|| fs::create_dir(&path).unwrap()),
        ("expected struct", &|| {
            fs::write(&path, "grid = 3\n").unwrap();
        }),
    ];
    for (why, make) in cases {
        let _ = fs::remove_file(&path);
        let _ = fs::remove_dir(&path);
        make();
        let status = dir_status(dir.path(), None).unwrap_err().to_string();
        let merged = merge(dir.path()).unwrap_err().to_string();
        for e in [&status, &merged] {
            assert!(
                e.contains(&*path.to_string_lossy()) && e.contains(why),
                "{why}: {e}"
            );
        }
        // A run into DIR: an unparseable file is another spec's (`--force`
        // replaces it); the others are refused by name.
        let ran = run(&spec, &opts(dir.path(), Shard::WHOLE), &NoProgress)
            .unwrap_err()
            .to_string();
        let expected = if why == "expected struct" {
            "another sweep spec"
        } else {
            why
        };
        assert!(ran.contains(expected), "{why}: {ran}");
    }
    // A spec file of exactly the bound is read (and then parsed).
    let _ = fs::remove_file(&path);
    let mut text = SPEC.as_bytes().to_vec();
    text.resize(max, b'\n');
    fs::write(&path, text).unwrap();
    let read = landshark_sweep::layout::dir_spec(dir.path())
        .unwrap()
        .unwrap();
    assert_eq!(read.hash(), spec.hash());
}

/// Complete results make the shards beside them moot: a stray shard file
/// (of a split the results were not made from) leaves nothing "missing".
#[test]
fn complete_results_leave_no_shard_missing() {
    let (whole, split) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let spec = SweepSpec::parse(SPEC).unwrap();
    run(&spec, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
    run(
        &spec,
        &opts(split.path(), Shard { index: 0, count: 3 }),
        &NoProgress,
    )
    .unwrap();
    copy_shards(split.path(), whole.path());
    let st = dir_status(whole.path(), None).unwrap();
    assert_eq!(st.count, 3, "the shard file says the split");
    assert!(st.complete());
    assert!(
        st.missing().is_empty() && st.incomplete().is_empty(),
        "{st:?}"
    );
}
