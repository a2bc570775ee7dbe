//! The sweep engine end to end: determinism, resume, shards and merge,
//! failures, and refusals. Small grids with small chunks, so that every
//! path is exercised in seconds.

mod common;
use common::*;

use std::fs;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use landshark_sweep::engine::{
    stage, NoProgress, CELLS_FILE, CHUNKS_DIR, COMPLETE_FILE, MAP_FILE, SHARDS_DIR,
};
use landshark_sweep::{merge, run, Progress, Shard, SweepError, SweepSpec};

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

/// Another spec of the same grid: longer gaits.
fn other_spec() -> SweepSpec {
    SweepSpec::parse(&SPEC.replace("cycles = 1.5", "cycles = 2.5")).unwrap()
}

/// Every shard of a split of `s` into `count`, run into `dir`.
fn run_shards(s: &SweepSpec, dir: &Path, count: usize) {
    for index in 0..count {
        run(s, &opts(dir, Shard { index, count }), &NoProgress).unwrap();
    }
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
        matches!(&e, SweepError::MissingShards { missing, .. } if missing == &[Shard { index: 1, count: 3 }]),
        "{e}"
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
    for ext in ["cells.parquet", "map.parquet", "sha256"] {
        let name = format!("shard-0001-of-0003.{ext}");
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
        merge(empty.path()),
        Err(SweepError::NoShards { .. })
    ));
    // No directory at all: said as such, and nothing is created.
    let gone = empty.path().join("gone");
    let e = merge(&gone).unwrap_err();
    assert!(matches!(e, SweepError::Merge(_)), "{e}");
    assert!(e.to_string().contains("does not exist"), "{e}");
    assert!(!gone.exists());
    let file = empty.path().join("plain");
    fs::write(&file, "x").unwrap();
    let e = merge(&file).unwrap_err();
    assert!(e.to_string().contains("is not a directory"), "{e}");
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
    // 2 chunks of 12 cells: cells, map and marker files.
    assert_eq!(saved.len(), 6, "{saved:?}");
    // Without --resume the saved chunks are not silently discarded.
    let e = run(&s, &opts(cut.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(
        matches!(e, SweepError::Interrupted { saved: 2, .. }) && e.is_input_error(),
        "{e}"
    );
    let out = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
    assert_eq!(out.reused_chunks, 2);
    assert_eq!(
        bytes(full.path(), CELLS_FILE),
        bytes(cut.path(), CELLS_FILE)
    );
    assert_eq!(bytes(full.path(), MAP_FILE), bytes(cut.path(), MAP_FILE));
    // Resuming a finished sweep reports it and changes nothing.
    let again = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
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
    // Running a finished sweep again verifies it and changes nothing.
    let again = run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap();
    assert!(
        again.already_complete && again.total_cells == 60,
        "{again:?}"
    );
    assert_eq!(bytes(dir.path(), CELLS_FILE), before);
    let s2 = SweepSpec::parse(&SPEC.replace("cycles = 1.5", "cycles = 2")).unwrap();
    let e = run(&s2, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(
        matches!(e, SweepError::OtherSpec { .. }) && e.is_input_error(),
        "{e}"
    );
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

/// Flips one bit in the middle of a file: inside a data page of a Parquet
/// file of more than a few hundred bytes.
fn flip_a_bit(path: &Path) {
    let mut b = fs::read(path).unwrap();
    let i = b.len() / 2;
    b[i] ^= 0x04;
    fs::write(path, b).unwrap();
}

fn sharded(dir: &Path, count: usize) {
    let s = spec();
    for index in 0..count {
        run(&s, &opts(dir, Shard { index, count }), &NoProgress).unwrap();
    }
}

#[test]
fn a_shard_copied_over_another_is_refused_by_name() {
    for with_marker in [false, true] {
        let dir = tempfile::tempdir().unwrap();
        sharded(dir.path(), 3);
        let shards = dir.path().join(SHARDS_DIR);
        let mut exts = vec!["cells.parquet", "map.parquet"];
        if with_marker {
            exts.push("sha256");
        }
        for ext in exts {
            fs::copy(
                shards.join(format!("shard-0000-of-0003.{ext}")),
                shards.join(format!("shard-0001-of-0003.{ext}")),
            )
            .unwrap();
        }
        let e = merge(dir.path()).unwrap_err();
        match &e {
            SweepError::Corrupt { path, .. } => {
                let name = path.file_name().unwrap().to_string_lossy();
                assert!(name.starts_with("shard-0001-of-0003"), "{e}");
            }
            _ => panic!("{e}"),
        }
        assert!(!dir.path().join(CELLS_FILE).exists());
        assert!(!dir.path().join(COMPLETE_FILE).exists());
    }
}

#[test]
fn a_flipped_bit_in_a_shard_is_refused_by_name() {
    for file in [
        "shard-0001-of-0003.cells.parquet",
        "shard-0002-of-0003.map.parquet",
    ] {
        let dir = tempfile::tempdir().unwrap();
        sharded(dir.path(), 3);
        let path = dir.path().join(SHARDS_DIR).join(file);
        flip_a_bit(&path);
        let e = merge(dir.path()).unwrap_err();
        assert!(
            matches!(&e, SweepError::Corrupt { path: p, reason } if *p == path && reason.contains("SHA-256")),
            "{e}"
        );
        assert!(!dir.path().join(CELLS_FILE).exists());
    }
}

#[test]
fn a_merge_removes_the_empty_chunks_directory_and_marks_completion() {
    let dir = tempfile::tempdir().unwrap();
    sharded(dir.path(), 2);
    assert!(dir.path().join(CHUNKS_DIR).is_dir());
    let m = merge(dir.path()).unwrap();
    assert_eq!(m.merged_shards, Some(2));
    assert!(!dir.path().join(CHUNKS_DIR).exists());
    let inv = landshark_sweep::inspect(dir.path(), &spec()).unwrap();
    assert!(inv.results.is_complete(), "{inv:?}");
    assert_eq!(inv.shards.len(), 2);
    assert!(inv.shards.iter().all(|(_, st)| st.is_complete()));
}

#[test]
fn corrupt_results_are_refused_by_name_and_recomputed_with_force() {
    let dir = tempfile::tempdir().unwrap();
    let s = spec();
    run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap();
    let good = bytes(dir.path(), MAP_FILE);
    let map = dir.path().join(MAP_FILE);
    flip_a_bit(&map);
    let mut o = opts(dir.path(), Shard::WHOLE);
    o.resume = true;
    let e = run(&s, &o, &NoProgress).unwrap_err();
    assert!(
        matches!(&e, SweepError::Corrupt { path, .. } if *path == map),
        "{e}"
    );
    assert!(!e.is_input_error());
    o.resume = false;
    o.force = true;
    run(&s, &o, &NoProgress).unwrap();
    assert_eq!(bytes(dir.path(), MAP_FILE), good);
}

/// Progress that aborts the run (by panicking) at one stage of the
/// final assembly.
struct StopAt(&'static str);

impl Progress for StopAt {
    fn stage(&self, name: &str) {
        if name == self.0 {
            panic!("stopped at {name}");
        }
    }
}

#[test]
fn an_interruption_at_every_stage_of_the_assembly_resumes_to_the_same_bytes() {
    let full = tempfile::tempdir().unwrap();
    let s = spec();
    run(&s, &opts(full.path(), Shard::WHOLE), &NoProgress).unwrap();
    for (i, at) in stage::ALL.iter().enumerate() {
        let cut = tempfile::tempdir().unwrap();
        stop_at(&s, cut.path(), at);
        let marked = cut.path().join(COMPLETE_FILE).exists();
        assert_eq!(marked, i >= 4, "{at}: the marker is written at its stage");
        let inv = landshark_sweep::inspect(cut.path(), &s).unwrap();
        assert_eq!(inv.results.is_complete(), marked, "{at}: {inv:?}");
        assert!(inv.chunks_corrupt.is_empty(), "{at}: {inv:?}");
        // Without --resume: refused before the marker, complete after it.
        match run(&s, &opts(cut.path(), Shard::WHOLE), &NoProgress) {
            Ok(o) => assert!(marked && o.already_complete, "{at}: {o:?}"),
            Err(e) => assert!(!marked && e.is_input_error(), "{at}: {e}"),
        }
        let mut o = opts(cut.path(), Shard::WHOLE);
        o.resume = true;
        let out = run(&s, &o, &NoProgress).unwrap();
        assert_eq!(out.computed_chunks, 0, "{at}: nothing recomputed");
        for f in [CELLS_FILE, MAP_FILE, COMPLETE_FILE, "sweep.toml"] {
            assert_eq!(bytes(full.path(), f), bytes(cut.path(), f), "{at}: {f}");
        }
        assert!(!cut.path().join(CHUNKS_DIR).exists(), "{at}");
    }
}

/// The test spec run whole in one directory, and stopped at stage `at` in
/// another.
fn full_and_stopped_at(at: &'static str) -> (tempfile::TempDir, tempfile::TempDir, SweepSpec) {
    let (full, cut) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let s = spec();
    run(&s, &opts(full.path(), Shard::WHOLE), &NoProgress).unwrap();
    stop_at(&s, cut.path(), at);
    (full, cut, s)
}

/// A whole run of `s` into `dir`, stopped at stage `at` (the test hook
/// panics there).
fn stop_at(s: &SweepSpec, dir: &Path, at: &'static str) {
    let stopped = std::panic::catch_unwind(|| run(s, &opts(dir, Shard::WHOLE), &StopAt(at)));
    assert!(stopped.is_err(), "{at}");
}

#[test]
fn a_corrupt_saved_chunk_is_recomputed_on_resume() {
    let (full, cut, s) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let chunk = cut.path().join(CHUNKS_DIR).join("cells-000001.arrow");
    flip_a_bit(&chunk);
    let inv = landshark_sweep::inspect(cut.path(), &s).unwrap();
    assert_eq!(inv.chunks_corrupt.len(), 1, "{inv:?}");
    assert_eq!(inv.chunks_corrupt[0].0, 1);
    let out = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
    assert_eq!(out.recomputed_corrupt, vec![chunk]);
    assert_eq!(out.computed_chunks, 1);
    assert_eq!(
        bytes(full.path(), CELLS_FILE),
        bytes(cut.path(), CELLS_FILE)
    );
    assert_eq!(bytes(full.path(), MAP_FILE), bytes(cut.path(), MAP_FILE));
}

/// Chunks and their markers are scratch files, renamed into place without
/// a sync: after a crash of the machine any of them may be missing, empty
/// or hold what was there before. Each such loss must only cost the
/// recomputation of its chunk, never a wrong or a failed result.
#[test]
fn what_a_machine_crash_can_leave_of_unsynced_chunks_is_recomputed() {
    let (full, cut, s) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let chunks = cut.path().join(CHUNKS_DIR);
    let file = |name: &str| chunks.join(name);
    // Chunk 0: its cells written empty (data never reached the disk).
    fs::write(file("cells-000000.arrow"), b"").unwrap();
    // Chunk 1: its marker empty.
    fs::write(file("chunk-000001.xxh128"), b"").unwrap();
    // Chunk 2: its map file gone, the marker kept.
    fs::remove_file(file("map-000002.arrow")).unwrap();
    // Chunk 3: its marker replaced by zeros of the same length.
    let len = fs::metadata(file("chunk-000003.xxh128")).unwrap().len();
    fs::write(file("chunk-000003.xxh128"), vec![0u8; len as usize]).unwrap();
    let out = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
    assert_eq!(out.computed_chunks, 4, "{out:?}");
    assert_eq!(out.recomputed_corrupt.len(), 4, "{out:?}");
    same_results(full.path(), cut.path());
}

/// Asserts that chunk `k` of `dir` is untrusted, by `path`, for a reason
/// that says `why`.
fn untrusted_chunk(dir: &Path, s: &SweepSpec, k: usize, path: &Path, why: &str) {
    let grid = landshark_sweep::Grid::new(s);
    match landshark_sweep::layout::chunk_state(dir, s, &grid, k).unwrap() {
        landshark_sweep::State::Corrupt { path: p, reason } => {
            assert_eq!(p, path);
            assert!(reason.contains(why), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

/// A chunk whose map file holds its cells table, with a marker rewritten
/// to match (so the digests pass), is caught by its footer and recomputed
/// on resume, not trusted and then refused by the join on every resume.
#[test]
fn a_chunk_file_holding_the_other_table_is_recomputed() {
    use landshark_store::atomic::{digest_file, DigestKind};
    let (full, cut, s) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let chunks = cut.path().join(CHUNKS_DIR);
    let (cells, map) = (
        chunks.join("cells-000001.arrow"),
        chunks.join("map-000001.arrow"),
    );
    fs::copy(&cells, &map).unwrap();
    let line = |p: &Path| {
        let d = digest_file(p, DigestKind::Xxh3).unwrap();
        format!("{d}  {}\n", p.file_name().unwrap().to_string_lossy())
    };
    fs::write(
        chunks.join("chunk-000001.xxh128"),
        line(&cells) + &line(&map),
    )
    .unwrap();
    untrusted_chunk(cut.path(), &s, 1, &map, "cells table");
    let out = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
    assert_eq!(out.recomputed_corrupt, [map], "{out:?}");
    same_results(full.path(), cut.path());
}

/// A chunk file or marker that is a symbolic link is not trusted (its
/// target's digest would pass, and landshark removes only regular files):
/// status says so, and a resume stops before any work, leaving the link
/// alone and no results, instead of failing after writing them.
#[test]
fn a_symlinked_chunk_file_is_refused_before_any_work() {
    let (_full, cut, s) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let chunks = cut.path().join(CHUNKS_DIR);
    let marker = chunks.join("chunk-000001.xxh128");
    fs::rename(&marker, chunks.join("m1")).unwrap();
    std::os::unix::fs::symlink("m1", &marker).unwrap();
    untrusted_chunk(cut.path(), &s, 1, &marker, "symbolic link");
    let mut o = opts(cut.path(), Shard::WHOLE);
    o.resume = true;
    let e = run(&s, &o, &NoProgress).unwrap_err();
    assert!(e.to_string().contains("chunk-000001.xxh128"), "{e}");
    assert!(fs::symlink_metadata(&marker)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(!cut.path().join(CELLS_FILE).exists());
    assert!(!cut.path().join(COMPLETE_FILE).exists());
    // A linked data file: refused before anything is removed, its marker
    // included, with --force too.
    fs::remove_file(&marker).unwrap();
    fs::rename(chunks.join("m1"), &marker).unwrap();
    let data = chunks.join("cells-000002.arrow");
    fs::rename(&data, chunks.join("d2")).unwrap();
    std::os::unix::fs::symlink("d2", &data).unwrap();
    let names = || {
        let mut v: Vec<_> = fs::read_dir(&chunks)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        v.sort();
        v
    };
    let before = names();
    for force in [false, true] {
        let mut o = opts(cut.path(), Shard::WHOLE);
        (o.resume, o.force) = (!force, force);
        let e = run(&s, &o, &NoProgress).unwrap_err();
        assert!(e.to_string().contains("cells-000002.arrow"), "{e}");
        assert_eq!(names(), before, "force {force}: nothing removed");
    }
}

/// Results damaged after their marker was written, while the chunks are
/// still saved: a run without --resume refuses them (exit 3 in the CLI);
/// --resume rebuilds them from the chunks, which verify, and says so; and
/// with no chunk that verifies, --resume refuses them too.
#[test]
fn damaged_results_beside_saved_chunks_are_rebuilt_by_resume() {
    let (full, cut, s) = full_and_stopped_at(stage::MARKER_WRITTEN);
    let damaged = cut.path().join(CELLS_FILE);
    flip_a_bit(&damaged);
    let e = run(&s, &opts(cut.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(matches!(e, SweepError::Corrupt { .. }), "{e}");
    assert!(landshark_sweep::engine::rebuildable(
        cut.path(),
        &s,
        Shard::WHOLE
    ));
    let out = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
    assert_eq!(out.rebuilt, Some(damaged.clone()), "{out:?}");
    assert_eq!(out.computed_chunks, 0, "{out:?}");
    same_results(full.path(), cut.path());
    // No saved chunk verifies: nothing to rebuild from, refused.
    let (_full, cut, s) = full_and_stopped_at(stage::MARKER_WRITTEN);
    flip_a_bit(&cut.path().join(CELLS_FILE));
    for entry in fs::read_dir(cut.path().join(CHUNKS_DIR)).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|x| x == "arrow") {
            flip_a_bit(&p);
        }
    }
    assert!(!landshark_sweep::engine::rebuildable(
        cut.path(),
        &s,
        Shard::WHOLE
    ));
    let e = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap_err();
    assert!(matches!(e, SweepError::Corrupt { .. }), "{e}");
}

/// Results of another spec, with their own marker, beside this spec's
/// saved chunks: --resume does not take them for damaged results to
/// rebuild (whichever way they fail: the spec file their marker records,
/// or a marker gone to garbage), and leaves them as they are.
#[test]
fn another_specs_results_are_never_rebuilt_by_resume() {
    let s = spec();
    let other = other_spec();
    let theirs = tempfile::tempdir().unwrap();
    run(&other, &opts(theirs.path(), Shard::WHOLE), &NoProgress).unwrap();
    for garbage_marker in [false, true] {
        let (_full, cut, _) = full_and_stopped_at(stage::CHUNKS_SAVED);
        for f in [CELLS_FILE, MAP_FILE, COMPLETE_FILE] {
            fs::copy(theirs.path().join(f), cut.path().join(f)).unwrap();
        }
        if garbage_marker {
            fs::write(cut.path().join(COMPLETE_FILE), "garbage\n").unwrap();
        }
        assert!(!landshark_sweep::engine::rebuildable(
            cut.path(),
            &s,
            Shard::WHOLE
        ));
        assert!(run(&s, &resume_opts(cut.path()), &NoProgress).is_err());
        assert_eq!(
            bytes(cut.path(), CELLS_FILE),
            bytes(theirs.path(), CELLS_FILE),
            "garbage marker {garbage_marker}: their results replaced"
        );
    }
}

/// Intact chunks of another spec than the one run (DIR/sweep.toml edited
/// to the run's spec after they were saved) are not thrown away by
/// --resume as damaged ones: refused, and left; --force discards them.
#[test]
fn resume_refuses_another_specs_intact_chunks() {
    let other = other_spec();
    let (_full, cut, _s) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let theirs = tempfile::tempdir().unwrap();
    run(&other, &opts(theirs.path(), Shard::WHOLE), &NoProgress).unwrap();
    fs::copy(
        theirs.path().join("sweep.toml"),
        cut.path().join("sweep.toml"),
    )
    .unwrap();
    let chunks = cut.path().join(CHUNKS_DIR);
    let count = || fs::read_dir(&chunks).unwrap().count();
    let before = count();
    let mut o = opts(cut.path(), Shard::WHOLE);
    o.resume = true;
    let e = run(&other, &o, &NoProgress).unwrap_err();
    assert!(matches!(e, SweepError::OtherSpec { .. }), "{e}");
    assert_eq!(count(), before, "chunks removed");
    o.resume = false;
    o.force = true;
    run(&other, &o, &NoProgress).unwrap();
    assert_eq!(
        bytes(cut.path(), CELLS_FILE),
        bytes(theirs.path(), CELLS_FILE)
    );
}

/// Older versions wrote `chunk-NNNNNN.sha256` (SHA-256 digests), then
/// `chunk-NNNNNN.b3` (BLAKE3; 64 hex digits too): such a chunk is not
/// trusted, so a run without `--resume` refuses to discard it, `--resume`
/// computes it again, and its marker goes with the chunks directory at the
/// end, as does a stray one past the last chunk. (The old marker's digests
/// are SHA-256 in both cases: it is never read, only seen.)
#[test]
fn a_chunk_with_an_older_versions_marker_is_recomputed_and_removed() {
    for ext in ["sha256", "b3"] {
        an_older_marker_is_recomputed_and_removed(ext);
    }
}

fn an_older_marker_is_recomputed_and_removed(ext: &str) {
    let (full, cut, s) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let chunks = cut.path().join(CHUNKS_DIR);
    let (current, sha) = (
        chunks.join("chunk-000002.xxh128"),
        chunks.join(format!("chunk-000002.{ext}")),
    );
    let names: Vec<String> = fs::read_to_string(&current)
        .unwrap()
        .lines()
        .map(|l| l.split_once("  ").unwrap().1.to_string())
        .collect();
    let text: String = names
        .iter()
        .map(|n| {
            let d = landshark_store::atomic::sha256_file(&chunks.join(n)).unwrap();
            format!("{d}  {n}\n")
        })
        .collect();
    fs::write(&sha, text).unwrap();
    fs::remove_file(&current).unwrap();
    // And a stray one past the last chunk, which no chunk of the run names.
    fs::copy(&sha, chunks.join(format!("chunk-000099.{ext}"))).unwrap();
    let e = run(&s, &opts(cut.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(matches!(e, SweepError::Interrupted { .. }), "{ext}: {e}");
    let out = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
    assert_eq!(out.computed_chunks, 1, "{ext}: {out:?}");
    assert_eq!(out.recomputed_corrupt, [sha], "{ext}: {out:?}");
    same_results(full.path(), cut.path());
    assert!(
        !chunks.exists(),
        "the chunks and the old marker are removed"
    );
}

/// Versions before the scratch tables saved chunks as Parquet: such a
/// chunk (its marker naming `.parquet` files) is recomputed on resume, and
/// its files go with the chunks directory at the end.
#[test]
fn a_chunk_saved_as_parquet_by_an_older_version_is_recomputed_and_removed() {
    let (full, cut, s) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let chunks = cut.path().join(CHUNKS_DIR);
    for table in ["cells", "map"] {
        let name = format!("{table}-000002");
        fs::rename(
            chunks.join(format!("{name}.arrow")),
            chunks.join(format!("{name}.parquet")),
        )
        .unwrap();
    }
    let marker = chunks.join("chunk-000002.xxh128");
    let text = fs::read_to_string(&marker)
        .unwrap()
        .replace(".arrow", ".parquet");
    fs::write(&marker, text).unwrap();
    let out = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
    assert_eq!(out.computed_chunks, 1, "{out:?}");
    same_results(full.path(), cut.path());
    assert!(!chunks.exists(), "the old chunk files are left behind");
}

#[test]
fn a_locked_directory_is_refused_naming_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let s = spec();
    let held = landshark_store::lock::DirLock::acquire(
        dir.path(),
        landshark_store::lock::LOCK_FILE,
        landshark_store::lock::LockMode::Exclusive,
        "pid 1 on test: landshark sweep other.toml",
    )
    .unwrap();
    let e = run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(
        matches!(&e, SweepError::Locked { holder, .. } if holder.contains("other.toml")),
        "{e}"
    );
    let e = run(
        &s,
        &opts(dir.path(), Shard { index: 0, count: 2 }),
        &NoProgress,
    )
    .unwrap_err();
    assert!(matches!(e, SweepError::Locked { .. }), "{e}");
    drop(held);
    // Shards share the directory: two at once are fine.
    let _a = landshark_store::lock::DirLock::acquire(
        dir.path(),
        landshark_store::lock::LOCK_FILE,
        landshark_store::lock::LockMode::Shared,
        "shard",
    )
    .unwrap();
    run(
        &s,
        &opts(dir.path(), Shard { index: 1, count: 2 }),
        &NoProgress,
    )
    .unwrap();
    assert!(matches!(merge(dir.path()), Err(SweepError::Locked { .. })));
}

#[test]
fn every_one_of_forty_bit_flips_in_a_shard_is_caught() {
    let dir = tempfile::tempdir().unwrap();
    sharded(dir.path(), 3);
    for file in [
        "shard-0001-of-0003.cells.parquet",
        "shard-0000-of-0003.map.parquet",
    ] {
        let path = dir.path().join(SHARDS_DIR).join(file);
        let good = fs::read(&path).unwrap();
        for i in 0..40 {
            // Spread over the whole file: magic, data pages, footer.
            let at = i * (good.len() - 1) / 39;
            let mut b = good.clone();
            b[at] ^= 1 << (i % 8);
            fs::write(&path, &b).unwrap();
            let e = merge(dir.path()).unwrap_err();
            assert!(
                matches!(&e, SweepError::Corrupt { path: p, .. } if *p == path),
                "flip {i} at byte {at}: {e}"
            );
            assert!(!dir.path().join(CELLS_FILE).exists());
        }
        fs::write(&path, &good).unwrap();
    }
    merge(dir.path()).unwrap();
}

#[test]
fn results_without_their_marker_are_an_unfinished_run() {
    let (full, dir) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let s = spec();
    run(&s, &opts(full.path(), Shard::WHOLE), &NoProgress).unwrap();
    run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap();
    fs::remove_file(dir.path().join(COMPLETE_FILE)).unwrap();
    let e = run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(
        matches!(e, SweepError::Unfinished { .. }) && e.is_input_error(),
        "{e}"
    );
    let out = run(&s, &resume_opts(dir.path()), &NoProgress).unwrap();
    assert!(!out.already_complete && out.computed_chunks > 0);
    same_results(full.path(), dir.path());
}

/// `DIR/sweep.toml` changed after the outputs were made (an edit, a
/// damaged copy): a run of the spec they were made from writes it again
/// and keeps them, finished or not; a run of another spec is still refused,
/// and status says the spec file changed rather than "compute it again".
#[test]
fn a_changed_spec_file_is_restored_by_the_spec_the_outputs_came_from() {
    use landshark_sweep::status::{dir_status, FinalState, ShardState};
    let (full, cut, s) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let edit = |dir: &Path| {
        let p = dir.join("sweep.toml");
        let text = fs::read_to_string(&p).unwrap();
        fs::write(&p, text.replace("cycles = 1.5", "cycles = 2.5")).unwrap();
        assert_ne!(fs::read_to_string(&p).unwrap(), text, "the edit took");
    };
    // Finished: status names the spec file, a run of the spec restores it.
    edit(full.path());
    let cells = bytes(full.path(), CELLS_FILE);
    let st = dir_status(full.path(), None).unwrap();
    assert!(
        matches!(&st.finals, FinalState::SpecChanged(r) if r.contains("sweep.toml")),
        "{:?}",
        st.finals
    );
    let out = run(&s, &opts(full.path(), Shard::WHOLE), &NoProgress).unwrap();
    assert!(out.already_complete, "{out:?}");
    assert_eq!(out.restored_spec_file, Some(full.path().join("sweep.toml")));
    assert_eq!(bytes(full.path(), CELLS_FILE), cells);
    assert!(dir_status(full.path(), None).unwrap().complete());
    // Another spec is refused, whatever the spec file says.
    edit(full.path());
    let other = SweepSpec::parse(&SPEC.replace("cycles = 1.5", "cycles = 3.5")).unwrap();
    let e = run(&other, &opts(full.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(matches!(e, SweepError::OtherSpec { .. }), "{e}");
    // Unfinished, and the first chunk damaged besides: status counts the
    // others as another spec's whichever comes first, and says so; a run
    // of their spec restores the file, reuses them and computes the
    // damaged one again.
    edit(cut.path());
    let damaged = cut.path().join(CHUNKS_DIR).join("cells-000000.arrow");
    flip_a_bit(&damaged);
    let st = dir_status(cut.path(), None).unwrap();
    let saved = match &st.shards[0].1 {
        ShardState::InProgress {
            saved_chunks: 0,
            damaged: Some(d),
            ..
        } => {
            assert!(d.first.contains("cells-000000.arrow"), "{d:?}");
            assert!(d.count > 1 && d.of_another_spec == d.count - 1, "{d:?}");
            d.count
        }
        other => panic!("{other:?}"),
    };
    let out = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
    assert!(out.restored_spec_file.is_some(), "{out:?}");
    assert_eq!(out.computed_chunks, 1, "{out:?}");
    assert_eq!(out.reused_chunks, saved - 1, "{out:?}");
    assert_eq!(out.recomputed_corrupt, [damaged], "{out:?}");
    assert_eq!(bytes(cut.path(), CELLS_FILE), cells);
}

/// A restore writes the spec file only when every saved output verifies
/// against the spec run, and only in a whole run (which holds DIR alone):
/// a deleted spec file is restored; outputs of mixed specs, damaged
/// results and a shard run are refused, the spec file left as it was.
#[test]
fn a_restore_needs_every_output_to_verify_and_a_whole_run() {
    let s = spec();
    let other = other_spec();
    let refused = |dir: &Path, shard: Shard, resume: bool| {
        let before = fs::read(dir.join("sweep.toml")).ok();
        let mut o = opts(dir, shard);
        o.resume = resume;
        let e = run(&s, &o, &NoProgress).unwrap_err();
        assert!(
            matches!(e, SweepError::OtherSpec { .. } | SweepError::Corrupt { .. }),
            "{e}"
        );
        assert_eq!(
            fs::read(dir.join("sweep.toml")).ok(),
            before,
            "{e}: the spec file was written"
        );
    };
    // Deleted: the results' marker records it, the results verify.
    let (full, cut, _) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let cells = bytes(full.path(), CELLS_FILE);
    fs::remove_file(full.path().join("sweep.toml")).unwrap();
    let out = run(&s, &opts(full.path(), Shard::WHOLE), &NoProgress).unwrap();
    assert!(
        out.already_complete && out.restored_spec_file.is_some(),
        "{out:?}"
    );
    // Results of another spec under this one's marker: refused.
    let theirs = tempfile::tempdir().unwrap();
    run(&other, &opts(theirs.path(), Shard::WHOLE), &NoProgress).unwrap();
    let mixed = tempfile::tempdir().unwrap();
    for name in [CELLS_FILE, MAP_FILE, COMPLETE_FILE] {
        fs::copy(full.path().join(name), mixed.path().join(name)).unwrap();
    }
    fs::copy(
        theirs.path().join(CELLS_FILE),
        mixed.path().join(CELLS_FILE),
    )
    .unwrap();
    fs::copy(
        theirs.path().join("sweep.toml"),
        mixed.path().join("sweep.toml"),
    )
    .unwrap();
    refused(mixed.path(), Shard::WHOLE, false);
    // Chunks of two specs: one of another spec among this one's.
    let their_cut = tempfile::tempdir().unwrap();
    stop_at(&other, their_cut.path(), stage::CHUNKS_SAVED);
    for name in [
        "cells-000001.arrow",
        "map-000001.arrow",
        "chunk-000001.xxh128",
    ] {
        fs::copy(
            their_cut.path().join(CHUNKS_DIR).join(name),
            cut.path().join(CHUNKS_DIR).join(name),
        )
        .unwrap();
    }
    fs::copy(
        their_cut.path().join("sweep.toml"),
        cut.path().join("sweep.toml"),
    )
    .unwrap();
    refused(cut.path(), Shard::WHOLE, true);
    // A shard run never restores, even beside results that verify.
    let p = full.path().join("sweep.toml");
    let text = fs::read_to_string(&p).unwrap();
    fs::write(&p, text.replace("cycles = 1.5", "cycles = 2.5")).unwrap();
    refused(full.path(), Shard { index: 0, count: 2 }, true);
    assert_eq!(bytes(full.path(), CELLS_FILE), cells);
}

/// Outputs with no spec file beside them are nobody's until they verify:
/// neither a whole run nor a shard run of another spec takes them, and
/// saved chunks are taken up (and the spec file restored) only by
/// `--resume`; shard files of another spec beside complete results stop a
/// restore.
#[test]
fn outputs_without_a_spec_file_are_taken_only_when_they_verify() {
    let s = spec();
    let other = other_spec();
    // Another spec's complete results, their spec file gone.
    let theirs = tempfile::tempdir().unwrap();
    run(&other, &opts(theirs.path(), Shard::WHOLE), &NoProgress).unwrap();
    let cells = bytes(theirs.path(), CELLS_FILE);
    fs::remove_file(theirs.path().join("sweep.toml")).unwrap();
    for shard in [Shard::WHOLE, Shard { index: 0, count: 2 }] {
        let e = run(&s, &opts(theirs.path(), shard), &NoProgress).unwrap_err();
        assert!(matches!(e, SweepError::NoSpecFile { .. }), "{shard}: {e}");
        assert!(!theirs.path().join("sweep.toml").exists(), "{shard}");
    }
    assert_eq!(bytes(theirs.path(), CELLS_FILE), cells);
    // This spec's saved chunks under another's spec file: refused without
    // --resume (the spec file left as it was), restored with it.
    let (full, cut, _) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let other_file = fs::read_to_string(full.path().join("sweep.toml"))
        .unwrap()
        .replace("cycles = 1.5", "cycles = 2.5");
    fs::write(cut.path().join("sweep.toml"), &other_file).unwrap();
    let e = run(&s, &opts(cut.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(matches!(e, SweepError::Interrupted { .. }), "{e}");
    assert_eq!(
        fs::read_to_string(cut.path().join("sweep.toml")).unwrap(),
        other_file
    );
    let out = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
    assert!(
        out.restored_spec_file.is_some() && out.computed_chunks == 0,
        "{out:?}"
    );
    assert_eq!(
        bytes(cut.path(), CELLS_FILE),
        bytes(full.path(), CELLS_FILE)
    );
    // Complete results beside a shard file of another spec: no restore.
    let split = tempfile::tempdir().unwrap();
    run(
        &other,
        &opts(split.path(), Shard { index: 0, count: 2 }),
        &NoProgress,
    )
    .unwrap();
    copy_shards(split.path(), full.path());
    fs::write(full.path().join("sweep.toml"), &other_file).unwrap();
    let e = run(&s, &opts(full.path(), Shard::WHOLE), &NoProgress).unwrap_err();
    assert!(matches!(e, SweepError::OtherSpec { .. }), "{e}");
    assert_eq!(
        fs::read_to_string(full.path().join("sweep.toml")).unwrap(),
        other_file
    );
}

/// Complete results whose marker records another spec file are replaced
/// neither by a shard run of the spec file now there nor by a merge of
/// another spec's shards; a refused shard run's lock file does not stop a
/// later whole run's restore.
#[test]
fn shard_runs_and_merges_leave_another_specs_results_alone() {
    let s = spec();
    let other = other_spec();
    let (full, cut, _) = full_and_stopped_at(stage::CHUNKS_SAVED);
    let cells = bytes(full.path(), CELLS_FILE);
    let theirs = tempfile::tempdir().unwrap();
    run_shards(&other, theirs.path(), 2);
    // Their spec file over these results: a shard run of it is refused.
    fs::copy(
        theirs.path().join("sweep.toml"),
        full.path().join("sweep.toml"),
    )
    .unwrap();
    let mut o = opts(full.path(), Shard { index: 0, count: 2 });
    o.resume = true;
    let e = run(&other, &o, &NoProgress).unwrap_err();
    assert!(matches!(e, SweepError::OtherSpec { .. }), "{e}");
    // Their shards beside these results, no spec file: merge refuses.
    fs::remove_file(full.path().join("sweep.toml")).unwrap();
    copy_shards(theirs.path(), full.path());
    let e = merge(full.path()).unwrap_err();
    assert!(e.to_string().contains("another spec"), "{e}");
    assert_eq!(bytes(full.path(), CELLS_FILE), cells);
    // A refused shard run leaves its lock file in DIR/shards; the whole
    // run of the chunks' spec still restores.
    fs::remove_file(cut.path().join("sweep.toml")).unwrap();
    let mut o = opts(cut.path(), Shard { index: 0, count: 2 });
    o.resume = true;
    assert!(run(&s, &o, &NoProgress).is_err());
    let out = run(&s, &resume_opts(cut.path()), &NoProgress).unwrap();
    assert!(out.restored_spec_file.is_some(), "{out:?}");
    assert_eq!(bytes(cut.path(), CELLS_FILE), cells);
}

/// A damaged saved chunk is reported by status (named, counted), not only
/// left out of the count of saved chunks; it is damage, not another spec's
/// chunk, even in a directory whose name says "another spec".
#[test]
fn status_names_a_damaged_saved_chunk() {
    use landshark_sweep::status::{dir_status, ShardState};
    let parent = tempfile::tempdir().unwrap();
    let cut = parent.path().join("it was made from another spec");
    let s = spec();
    stop_at(&s, &cut, stage::CHUNKS_SAVED);
    let chunk = cut.join(CHUNKS_DIR).join("cells-000001.arrow");
    let before = match dir_status(&cut, None).unwrap().shards[0].1.clone() {
        ShardState::InProgress {
            saved_chunks,
            damaged: None,
            ..
        } => saved_chunks,
        other => panic!("{other:?}"),
    };
    flip_a_bit(&chunk);
    match &dir_status(&cut, None).unwrap().shards[0].1 {
        ShardState::InProgress {
            saved_chunks,
            damaged: Some(d),
            ..
        } => {
            assert_eq!(*saved_chunks, before - 1);
            assert_eq!(d.count, 1, "{d:?}");
            assert!(d.first.contains("cells-000001.arrow"), "{d:?}");
            assert_eq!(d.of_another_spec, 0, "{d:?}");
        }
        other => panic!("{other:?}"),
    }
}

/// A file where the chunks (or the shard files) go is named before any
/// work (the CLI's exit 2, as for an --out it cannot create), not met as
/// an I/O failure halfway.
#[test]
fn a_file_where_the_chunks_go_is_refused_by_name() {
    let s = spec();
    for sub in [CHUNKS_DIR, "shards"] {
        let dir = tempfile::tempdir().unwrap();
        fs::write(dir.path().join(sub), b"not a directory").unwrap();
        let e = run(&s, &opts(dir.path(), Shard::WHOLE), &NoProgress).unwrap_err();
        assert!(matches!(e, SweepError::OutDir { .. }), "{sub}: {e}");
        assert!(e.to_string().contains(sub), "{e}");
        assert!(!dir.path().join(CELLS_FILE).exists());
    }
}

/// Another spec's results beside this spec's complete shards are not
/// replaced by a merge, whatever their marker: gone or garbage, their
/// footers still say whose they are.
#[test]
fn merge_leaves_another_specs_results_whatever_their_marker() {
    let s = spec();
    let other = other_spec();
    let theirs = tempfile::tempdir().unwrap();
    run(&other, &opts(theirs.path(), Shard::WHOLE), &NoProgress).unwrap();
    for marker in [None, Some("garbage\n")] {
        let dir = tempfile::tempdir().unwrap();
        run_shards(&s, dir.path(), 2);
        for f in [CELLS_FILE, MAP_FILE] {
            fs::copy(theirs.path().join(f), dir.path().join(f)).unwrap();
        }
        if let Some(text) = marker {
            fs::write(dir.path().join(COMPLETE_FILE), text).unwrap();
        }
        let e = merge(dir.path()).unwrap_err();
        assert!(matches!(e, SweepError::Merge(_)), "{marker:?}: {e}");
        assert_eq!(
            bytes(dir.path(), CELLS_FILE),
            bytes(theirs.path(), CELLS_FILE),
            "{marker:?}: their results replaced"
        );
    }
}

/// A shard stopped after its marker keeps its chunks (its next run would
/// remove them); the merge, which holds the directory alone and needs
/// none of them, removes them.
#[test]
fn merge_removes_the_chunks_a_stopped_shard_left() {
    let (whole, dir) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let s = spec();
    run(&s, &opts(whole.path(), Shard::WHOLE), &NoProgress).unwrap();
    let first = Shard { index: 0, count: 2 };
    let stopped = std::panic::catch_unwind(|| {
        run(&s, &opts(dir.path(), first), &StopAt(stage::MARKER_WRITTEN))
    });
    assert!(stopped.is_err());
    assert!(fs::read_dir(dir.path().join(CHUNKS_DIR)).unwrap().count() > 0);
    run(
        &s,
        &opts(dir.path(), Shard { index: 1, count: 2 }),
        &NoProgress,
    )
    .unwrap();
    merge(dir.path()).unwrap();
    assert!(!dir.path().join(CHUNKS_DIR).exists());
    assert_eq!(
        bytes(whole.path(), CELLS_FILE),
        bytes(dir.path(), CELLS_FILE)
    );
    assert_eq!(bytes(whole.path(), MAP_FILE), bytes(dir.path(), MAP_FILE));
}
