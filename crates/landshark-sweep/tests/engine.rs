//! The sweep engine end to end: determinism, resume, shards and merge,
//! failures, and refusals. Small grids with small chunks, so that every
//! path is exercised in seconds.

use std::fs;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use landshark_sweep::engine::{NoProgress, CELLS_FILE, CHUNKS_DIR, MAP_FILE, SHARDS_DIR};
use landshark_sweep::{merge, run, Progress, RunOptions, Shard, SweepError, SweepSpec};

const SPEC: &str = r#"
name = "engine-test"
model = "full"
rtol = 1e-8
chunk_cells = 12
max_steps = 2000
[grid]
mass_ratio = { logspace = [0.2, 5.0, 6] }
length_ratio = { values = [0.3, 0.8, 1.0, 1.6, 4.0] }
[gait]
amplitude = [0.1, 0.9]
omega = [2.0]
cycles = 1.5
"#;

fn spec() -> SweepSpec {
    SweepSpec::parse(SPEC).unwrap()
}

fn opts(dir: &Path, shard: Shard) -> RunOptions {
    RunOptions {
        dir: dir.to_path_buf(),
        shard,
        resume: false,
        force: false,
    }
}

fn bytes(dir: &Path, name: &str) -> Vec<u8> {
    fs::read(dir.join(name)).unwrap()
}

fn with_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn same_spec_same_bytes_whatever_the_thread_count() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let s = spec();
    let out = with_threads(1, || {
        run(&s, &opts(a.path(), Shard::WHOLE), &NoProgress).unwrap()
    });
    with_threads(2, || {
        run(&s, &opts(b.path(), Shard::WHOLE), &NoProgress).unwrap()
    });
    assert!(out.complete && out.computed_chunks > 3, "{out:?}");
    assert_eq!(bytes(a.path(), CELLS_FILE), bytes(b.path(), CELLS_FILE));
    assert_eq!(bytes(a.path(), MAP_FILE), bytes(b.path(), MAP_FILE));
    // Nothing but the results and the spec remain.
    assert!(!a.path().join(CHUNKS_DIR).exists());
    let map = landshark_sweep::tables::read_map(&a.path().join(MAP_FILE)).unwrap();
    assert_eq!(map.mass_ratio.len(), 30);
    assert!(map.agree.iter().all(|x| *x), "{:?}", map.region_empirical);
    assert_eq!(map.metadata.get("landshark.spec_sha256"), Some(&s.hash()));
}

#[test]
fn shards_merge_into_the_unsharded_bytes() {
    let (whole, sharded) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let s = spec();
    run(&s, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
    for index in [2, 0, 1] {
        let o = run(
            &s,
            &opts(sharded.path(), Shard { index, count: 3 }),
            &NoProgress,
        )
        .unwrap();
        assert!(!o.complete);
    }
    let m = merge(sharded.path()).unwrap();
    assert!(m.complete);
    assert_eq!(
        bytes(whole.path(), CELLS_FILE),
        bytes(sharded.path(), CELLS_FILE)
    );
    assert_eq!(
        bytes(whole.path(), MAP_FILE),
        bytes(sharded.path(), MAP_FILE)
    );
}

#[test]
fn merge_refuses_missing_or_foreign_shards() {
    let dir = tempfile::tempdir().unwrap();
    let s = spec();
    run(
        &s,
        &opts(dir.path(), Shard { index: 0, count: 3 }),
        &NoProgress,
    )
    .unwrap();
    run(
        &s,
        &opts(dir.path(), Shard { index: 2, count: 3 }),
        &NoProgress,
    )
    .unwrap();
    let e = merge(dir.path()).unwrap_err();
    assert!(
        matches!(e, SweepError::MissingShards { ref missing, .. } if missing == &[Shard { index: 1, count: 3 }])
    );
    assert!(e.to_string().contains("missing shard(s) 1/3"), "{e}");
    // A shard of another spec, dropped into the same directory.
    let other = tempfile::tempdir().unwrap();
    let s2 = SweepSpec::parse(&SPEC.replace("omega = [2.0]", "omega = [3.0]")).unwrap();
    run(
        &s2,
        &opts(other.path(), Shard { index: 1, count: 3 }),
        &NoProgress,
    )
    .unwrap();
    for ext in ["cells", "map"] {
        let name = format!("shard-0001-of-0003.{ext}.parquet");
        fs::copy(
            other.path().join(SHARDS_DIR).join(&name),
            dir.path().join(SHARDS_DIR).join(&name),
        )
        .unwrap();
    }
    let e = merge(dir.path()).unwrap_err();
    assert!(e.to_string().contains("another spec"), "{e}");
    assert!(!dir.path().join(CELLS_FILE).exists());
    // No shards at all.
    let empty = tempfile::tempdir().unwrap();
    assert!(matches!(
        merge(empty.path()).unwrap_err(),
        SweepError::NoShards { .. }
    ));
}

/// Progress that aborts the run (by panicking in a worker) after `n` cells,
/// as a kill would, between two saved chunks or in the middle of one.
struct KillAfter(u64, AtomicU64);

impl Progress for KillAfter {
    fn advance(&self, cells: u64) {
        if self.1.fetch_add(cells, Ordering::SeqCst) + cells >= self.0 {
            panic!("killed");
        }
    }
}

#[test]
fn resume_finishes_an_interrupted_run_without_recomputing() {
    let (full, cut) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let s = spec();
    run(&s, &opts(full.path(), Shard::WHOLE), &NoProgress).unwrap();
    let killed = std::panic::catch_unwind(|| {
        with_threads(1, || {
            run(
                &s,
                &opts(cut.path(), Shard::WHOLE),
                &KillAfter(31, AtomicU64::new(0)),
            )
        })
    });
    assert!(killed.is_err());
    // Only whole chunks were saved; no results yet.
    assert!(!cut.path().join(CELLS_FILE).exists());
    let saved: Vec<_> = fs::read_dir(cut.path().join(CHUNKS_DIR))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(saved.len(), 4, "{saved:?}"); // 2 chunks of 12 cells, cells + map files
                                             // Without --resume the saved chunks are not silently discarded.
    let e = run(&s, &opts(cut.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(matches!(e, SweepError::Interrupted { saved: 2, .. }), "{e}");
    let mut o = opts(cut.path(), Shard::WHOLE);
    o.resume = true;
    let out = run(&s, &o, &NoProgress).unwrap();
    assert_eq!(out.reused_chunks, 2);
    assert_eq!(
        bytes(full.path(), CELLS_FILE),
        bytes(cut.path(), CELLS_FILE)
    );
    assert_eq!(bytes(full.path(), MAP_FILE), bytes(cut.path(), MAP_FILE));
    // Resuming a finished sweep reports it and changes nothing.
    let again = run(&s, &o, &NoProgress).unwrap();
    assert!(again.already_complete);
    assert_eq!(
        bytes(full.path(), CELLS_FILE),
        bytes(cut.path(), CELLS_FILE)
    );
}

#[test]
fn refusals_protect_existing_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let s = spec();
    run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap();
    let before = bytes(dir.path(), CELLS_FILE);
    let e = run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(
        e.is_input_error() && matches!(e, SweepError::AlreadyComplete { .. }),
        "{e}"
    );
    let s2 = SweepSpec::parse(&SPEC.replace("cycles = 1.5", "cycles = 2")).unwrap();
    let e = run(&s2, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(matches!(e, SweepError::OtherSpec { .. }), "{e}");
    assert_eq!(bytes(dir.path(), CELLS_FILE), before);
    let mut o = opts(dir.path(), Shard::WHOLE);
    o.force = true;
    run(&s2, &o, &NoProgress).unwrap();
    assert_ne!(bytes(dir.path(), CELLS_FILE), before);
}

#[test]
fn failed_cells_are_recorded_and_do_not_stop_the_sweep() {
    let dir = tempfile::tempdir().unwrap();
    // Near folding with L1 = L2 the velocities blow up; a small step budget
    // makes those cells fail fast.
    let s =
        SweepSpec::parse(&SPEC.replace("amplitude = [0.1, 0.9]", "amplitude = [0.1, 1.5707963]"))
            .unwrap();
    let out = run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap();
    assert!(
        out.failed_cells > 0 && out.failed_cells < out.total_cells,
        "{out:?}"
    );
    let t = landshark_store::read_table(
        &dir.path().join(CELLS_FILE),
        &landshark_sweep::tables::CELLS.fields(),
    )
    .unwrap();
    let status = t.strs("status").unwrap();
    let failed: Vec<usize> = (0..status.len()).filter(|&i| status[i] != "ok").collect();
    assert_eq!(failed.len(), out.failed_cells);
    assert!(
        status[failed[0]].contains("integrator"),
        "{}",
        status[failed[0]]
    );
    match t.column("delta_rho").unwrap() {
        landshark_store::Values::OptF64(v) => assert!(failed.iter().all(|&i| v[i].is_none())),
        _ => unreachable!(),
    }
}
