//! Balanced shards: a split into more shards than the sweep has chunks
//! leaves no shard empty, and whatever the split, the merged files are the
//! bytes of an unsharded run.

mod common;
use common::*;

use std::fs;
use std::path::Path;

use landshark_sweep::engine::{NoProgress, CELLS_FILE, MAP_FILE};
use landshark_sweep::{merge, run, Grid, Shard, SweepSpec};

/// 4 x 3 = 12 points x 2 gaits = 24 cells, all in one chunk.
const SPEC: &str = r#"
name = "split-test"
model = "full"
chunk_cells = 2048
max_steps = 5000
[grid]
mass_ratio = { logspace = [0.3, 3.0, 4] }
length_ratio = { values = [0.5, 1.0, 2.0] }
[gait]
amplitude = [0.2, 1.0]
omega = [2.0]
cycles = 1
"#;

fn bytes(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    (
        fs::read(dir.join(CELLS_FILE)).unwrap(),
        fs::read(dir.join(MAP_FILE)).unwrap(),
    )
}

#[test]
fn every_split_merges_to_the_unsharded_bytes_without_empty_shards() {
    let spec = SweepSpec::parse(SPEC).unwrap();
    assert_eq!(Grid::new(&spec).chunks(), 1);
    let whole = tempfile::tempdir().unwrap();
    run(&spec, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
    let expected = bytes(whole.path());
    for count in [2, 3, 5, 12] {
        let dir = tempfile::tempdir().unwrap();
        let mut cells = 0;
        for index in (0..count).rev() {
            let o = run(
                &spec,
                &opts(dir.path(), Shard { index, count }),
                &NoProgress,
            )
            .unwrap();
            assert!(o.total_cells > 0, "shard {index}/{count} is empty");
            // Balanced: 24 cells in whole points of 2 cells.
            let ideal = 24.0 / count as f64;
            assert!(
                (o.total_cells as f64 - ideal).abs() <= 2.0,
                "{index}/{count}: {o:?}"
            );
            cells += o.total_cells;
        }
        assert_eq!(cells, 24);
        merge(dir.path()).unwrap();
        assert!(
            bytes(dir.path()) == expected,
            "the split into {count} gives other bytes"
        );
    }
    // More shards than cells: refused, naming the limit.
    let dir = tempfile::tempdir().unwrap();
    let e = run(
        &spec,
        &opts(
            dir.path(),
            Shard {
                index: 0,
                count: 25,
            },
        ),
        &NoProgress,
    )
    .unwrap_err();
    assert!(
        e.is_input_error() && e.to_string().contains("at most 24"),
        "{e}"
    );
}

/// `points` grid points (mass ratios) x `gaits` amplitudes.
fn small_spec(points: usize, gaits: usize) -> SweepSpec {
    let amps: Vec<String> = (0..gaits)
        .map(|i| format!("{}", 0.15 + 0.1 * i as f64))
        .collect();
    let masses = if points == 1 {
        "values = [2.0]".to_string()
    } else {
        format!("logspace = [0.3, 3.0, {points}]")
    };
    SweepSpec::parse(
        &SPEC
            .replace("logspace = [0.3, 3.0, 4]", &masses)
            .replace("values = [0.5, 1.0, 2.0]", "values = [0.7]")
            .replace(
                "amplitude = [0.2, 1.0]",
                &format!("amplitude = [{}]", amps.join(", ")),
            ),
    )
    .unwrap()
}

#[test]
fn more_shards_than_points_split_the_cells_and_merge_to_the_unsharded_bytes() {
    for (points, gaits) in [(1, 9), (2, 3)] {
        let spec = small_spec(points, gaits);
        let cells = points * gaits;
        assert_eq!(Grid::new(&spec).cells(), cells);
        let whole = tempfile::tempdir().unwrap();
        run(&spec, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
        let expected = bytes(whole.path());
        for count in [2, 3, 5, 9] {
            if count > cells {
                continue;
            }
            let dir = tempfile::tempdir().unwrap();
            let mut total = 0;
            for index in (0..count).rev() {
                let o = run(
                    &spec,
                    &opts(dir.path(), Shard { index, count }),
                    &NoProgress,
                )
                .unwrap();
                // No empty shard; balanced by cells within one cell.
                assert!(o.total_cells > 0, "shard {index}/{count} is empty");
                let ideal = cells as f64 / count as f64;
                assert!(
                    (o.total_cells as f64 - ideal).abs() < 1.0,
                    "{points}x{gaits}, {index}/{count}: {o:?}"
                );
                total += o.total_cells;
            }
            assert_eq!(total, cells);
            merge(dir.path()).unwrap();
            assert!(
                bytes(dir.path()) == expected,
                "{points}x{gaits}: the split into {count} gives other bytes"
            );
        }
        // One shard more than cells: refused, naming the limit.
        let dir = tempfile::tempdir().unwrap();
        let e = run(
            &spec,
            &opts(
                dir.path(),
                Shard {
                    index: 0,
                    count: cells + 1,
                },
            ),
            &NoProgress,
        )
        .unwrap_err();
        assert!(
            e.is_input_error() && e.to_string().contains(&format!("at most {cells}")),
            "{e}"
        );
    }
}

/// Progress that aborts the run once its chunks are saved.
struct StopAtChunksSaved;

impl landshark_sweep::Progress for StopAtChunksSaved {
    fn stage(&self, name: &str) {
        if name == landshark_sweep::engine::stage::CHUNKS_SAVED {
            panic!("stopped at {name}");
        }
    }
}

#[test]
fn a_chunk_of_another_cell_split_is_not_reused() {
    // 9 cells of one point: split into 2, shard 0 is cells 0..4; split
    // into 3, cells 0..3. A resumed run of the second split must not take
    // the first split's chunk 0.
    let spec = small_spec(1, 9);
    assert_eq!(Grid::split(&spec, 2).chunk_cells(0), 0..4);
    assert_eq!(Grid::split(&spec, 3).chunk_cells(0), 0..3);
    let whole = tempfile::tempdir().unwrap();
    run(&spec, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
    let dir = tempfile::tempdir().unwrap();
    // Shard 0/2 stops with its chunk saved, before its assembly.
    let stopped = std::panic::catch_unwind(|| {
        run(
            &spec,
            &opts(dir.path(), Shard { index: 0, count: 2 }),
            &StopAtChunksSaved,
        )
    });
    assert!(stopped.is_err());
    assert!(dir.path().join("chunks/cells-000000.arrow").exists());
    let mut o = opts(dir.path(), Shard { index: 0, count: 3 });
    o.resume = true;
    let out = run(&spec, &o, &NoProgress).unwrap();
    assert_eq!(out.reused_chunks, 0, "{out:?}");
    for index in 1..3 {
        let mut o = opts(dir.path(), Shard { index, count: 3 });
        o.resume = true;
        run(&spec, &o, &NoProgress).unwrap();
    }
    merge(dir.path()).unwrap();
    assert!(bytes(dir.path()) == bytes(whole.path()));
}

#[test]
fn many_chunks_in_unaligned_shards_merge_to_the_same_bytes() {
    // 36 points in chunks of 1: the final row groups (16 chunks) span
    // several of the 7 shards, whose boundaries fall inside them.
    let spec = SweepSpec::parse(
        &SPEC
            .replace("chunk_cells = 2048", "chunk_cells = 2")
            .replace("logspace = [0.3, 3.0, 4]", "logspace = [0.3, 3.0, 12]"),
    )
    .unwrap();
    let whole = tempfile::tempdir().unwrap();
    run(&spec, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
    let t = landshark_store::read_table(
        &whole.path().join(CELLS_FILE),
        &landshark_sweep::tables::CELLS.fields(),
    )
    .unwrap();
    assert_eq!((t.rows(), t.row_groups), (72, 3));
    let dir = tempfile::tempdir().unwrap();
    for index in 0..7 {
        run(
            &spec,
            &opts(dir.path(), Shard { index, count: 7 }),
            &NoProgress,
        )
        .unwrap();
    }
    merge(dir.path()).unwrap();
    assert!(bytes(dir.path()) == bytes(whole.path()));
}

/// Progress that aborts the run (by panicking in a worker) after `n` cells.
struct KillAfter(u64, std::sync::atomic::AtomicU64);

impl landshark_sweep::Progress for KillAfter {
    fn advance(&self, cells: u64) {
        use std::sync::atomic::Ordering;
        if self.1.fetch_add(cells, Ordering::SeqCst) + cells >= self.0 {
            panic!("killed");
        }
    }
}

#[test]
fn chunks_saved_by_another_split_are_not_taken_for_this_ones() {
    // 12 points in chunks of 5. Split into 2, shard 0's first chunk is
    // points 0..5; split into 3, it is points 0..4.
    let spec = SweepSpec::parse(&SPEC.replace("chunk_cells = 2048", "chunk_cells = 10")).unwrap();
    assert_eq!(Grid::split(&spec, 2).chunk_points(0), 0..5);
    assert_eq!(Grid::split(&spec, 3).chunk_points(0), 0..4);
    let whole = tempfile::tempdir().unwrap();
    run(&spec, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let killed = std::panic::catch_unwind(|| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| {
                run(
                    &spec,
                    &opts(dir.path(), Shard { index: 0, count: 2 }),
                    &KillAfter(11, std::sync::atomic::AtomicU64::new(0)),
                )
            })
    });
    assert!(killed.is_err());
    // Its first chunk (points 0..5) was saved before the kill.
    assert!(dir.path().join("chunks/cells-000000.arrow").exists());
    let mut o = opts(dir.path(), Shard { index: 0, count: 3 });
    o.resume = true;
    let out = run(&spec, &o, &NoProgress).unwrap();
    assert_eq!(out.reused_chunks, 0, "{out:?}");
    for index in 1..3 {
        run(
            &spec,
            &opts(dir.path(), Shard { index, count: 3 }),
            &NoProgress,
        )
        .unwrap();
    }
    merge(dir.path()).unwrap();
    assert!(bytes(dir.path()) == bytes(whole.path()));
}

#[test]
fn a_stopped_shard_of_a_cell_split_resumes_from_its_saved_chunk() {
    // Shard 1/2 of 9 cells of one point (cells 4..9) writes the map row
    // and recomputes cells 0..4; stopped once its chunk is saved, it
    // resumes without computing anything again.
    let spec = small_spec(1, 9);
    let whole = tempfile::tempdir().unwrap();
    run(&spec, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let stopped = std::panic::catch_unwind(|| {
        run(
            &spec,
            &opts(dir.path(), Shard { index: 1, count: 2 }),
            &StopAtChunksSaved,
        )
    });
    assert!(stopped.is_err());
    let mut o = opts(dir.path(), Shard { index: 1, count: 2 });
    o.resume = true;
    let out = run(&spec, &o, &NoProgress).unwrap();
    assert_eq!(
        (out.computed_chunks, out.reused_chunks, out.total_cells),
        (0, 1, 5),
        "{out:?}"
    );
    run(
        &spec,
        &opts(dir.path(), Shard { index: 0, count: 2 }),
        &NoProgress,
    )
    .unwrap();
    merge(dir.path()).unwrap();
    assert!(bytes(dir.path()) == bytes(whole.path()));
}

#[test]
fn a_shard_of_another_split_is_refused_where_one_split_has_finished_shards() {
    let spec = small_spec(4, 1);
    let whole = tempfile::tempdir().unwrap();
    run(&spec, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
    let dir = tempfile::tempdir().unwrap();
    run(
        &spec,
        &opts(dir.path(), Shard { index: 0, count: 2 }),
        &NoProgress,
    )
    .unwrap();
    let e = run(
        &spec,
        &opts(dir.path(), Shard { index: 1, count: 3 }),
        &NoProgress,
    )
    .unwrap_err();
    assert!(e.is_input_error(), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("a split into 2") && msg.contains("--shard I/2"),
        "{msg}"
    );
    // Nothing of the refused split was written (bar the lock file every
    // shard run leaves), and the first split finishes.
    let names: Vec<String> = fs::read_dir(dir.path().join("shards"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| n.starts_with('.') || !n.contains("-of-0003")),
        "{names:?}"
    );
    run(
        &spec,
        &opts(dir.path(), Shard { index: 1, count: 2 }),
        &NoProgress,
    )
    .unwrap();
    merge(dir.path()).unwrap();
    assert!(bytes(dir.path()) == bytes(whole.path()));
}
