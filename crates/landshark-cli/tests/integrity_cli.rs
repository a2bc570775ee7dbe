//! Issue 7 as a user meets it: corrupted and copied files caught by name,
//! interruptions at every stage of the final assembly (through the
//! test-only hook LANDSHARK_TEST_STOP_AT, so that nothing depends on
//! timing), a real SIGTERM, a locked directory, and the bounds on input.
//! Each test names the numbered case of the issue it covers.

mod common;
use common::*;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const SWEEP: &str = r#"
name = "integrity"
model = "full"
chunk_cells = 40
[grid]
mass_ratio = { logspace = [0.1, 10.0, 12] }
length_ratio = { logspace = [0.1, 10.0, 10] }
[gait]
amplitude = [0.3, 1.2]
omega = [2.0]
cycles = 1
"#;

const SIM: &str = r#"
[robot]
mass_ratio = 2.1
length_ratio = 0.5
[[gait]]
amplitude = 0.46
omega = 2.0
[sim]
t_end = 6.0
output_dt = OUTPUT_DT
"#;

fn flip_a_bit(path: &Path) {
    let mut b = fs::read(path).unwrap();
    let i = b.len() / 2;
    b[i] ^= 0x04;
    fs::write(path, b).unwrap();
}

fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for d in [dir.to_path_buf(), dir.join("chunks"), dir.join("shards")] {
        for e in fs::read_dir(d).into_iter().flatten().flatten() {
            if e.file_name()
                .to_string_lossy()
                .starts_with(".landshark-tmp-")
            {
                v.push(e.path());
            }
        }
    }
    v
}

fn sweep(spec: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["sweep", spec, "--out", out.to_str().unwrap(), "-q"];
    args.extend_from_slice(extra);
    landshark(&args)
}

/// A whole run, for comparing bytes.
fn reference(tmp: &Path, spec: &str) -> PathBuf {
    let whole = tmp.join("whole");
    let o = sweep(spec, &whole, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    whole
}

fn same_results(a: &Path, b: &Path) {
    for f in [
        "cells.parquet",
        "map.parquet",
        "complete.sha256",
        "sweep.toml",
    ] {
        assert_eq!(
            fs::read(a.join(f)).unwrap(),
            fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
}

fn shards(dir: &Path, spec: &str, n: usize) {
    for i in 0..n {
        let s = format!("{i}/{n}");
        let o = sweep(spec, dir, &["--shard", &s]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
}

/// The last command an error or `status` advises, `landshark ...` between
/// backticks, run as a user would paste it (the test paths hold no spaces).
fn run_advice(text: &str) -> Output {
    let start = text
        .rfind("`landshark ")
        .expect("a command between backticks")
        + 1;
    let len = text[start..].find('`').expect("its closing backtick");
    let words: Vec<&str> = text[start..start + len].split_whitespace().collect();
    assert_eq!(words[0], "landshark", "{text}");
    landshark(&words[1..])
}

/// Case 1: a copied shard is refused by name, and nothing is merged.
#[test]
fn case1_a_copied_shard_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let dir = tmp.path().join("sharded");
    shards(&dir, &spec, 3);
    let sd = dir.join("shards");
    for ext in ["cells.parquet", "map.parquet", "sha256"] {
        fs::copy(
            sd.join(format!("shard-0000-of-0003.{ext}")),
            sd.join(format!("shard-0001-of-0003.{ext}")),
        )
        .unwrap();
    }
    let o = landshark(&["merge", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("shard-0001-of-0003"), "{}", stderr(&o));
    assert!(!dir.join("cells.parquet").exists());
}

/// Case 2: one flipped bit in a shard, a chunk or a result is caught by
/// name; a chunk is computed again, a shard or result is refused.
#[test]
fn case2_flipped_bits_are_caught_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let whole = reference(tmp.path(), &spec);
    // A shard.
    let dir = tmp.path().join("sharded");
    shards(&dir, &spec, 3);
    let bad = dir.join("shards/shard-0002-of-0003.cells.parquet");
    flip_a_bit(&bad);
    let o = landshark(&["merge", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains(bad.to_str().unwrap()), "{}", stderr(&o));
    assert!(!dir.join("cells.parquet").exists());
    // `status` names it too, and both advise the command that mends it.
    let st = landshark(&["status", dir.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(3), "{}", stdout(&st));
    assert!(
        stdout(&st).contains("--shard 2/3 --force"),
        "{}",
        stdout(&st)
    );
    let fix = run_advice(&stderr(&o));
    assert!(fix.status.success(), "{}", stderr(&fix));
    let o = landshark(&["merge", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    same_results(&whole, &dir);
    // A chunk of an interrupted run: recomputed, and said so.
    let cut = tmp.path().join("cut");
    let o = landshark_env(
        &["sweep", &spec, "--out", cut.to_str().unwrap(), "-q"],
        &[("LANDSHARK_TEST_STOP_AT", "chunks-saved")],
    );
    assert_eq!(o.status.code(), Some(86));
    let chunk = cut.join("chunks/cells-000001.arrow");
    flip_a_bit(&chunk);
    let o = sweep(&spec, &cut, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(chunk.to_str().unwrap()) && stderr(&o).contains("computed again"),
        "{}",
        stderr(&o)
    );
    assert!(stdout(&o).contains("1 chunks computed"), "{}", stdout(&o));
    same_results(&whole, &cut);
    // A result: --resume refuses it by name instead of redrawing from it.
    let map = cut.join("map.parquet");
    flip_a_bit(&map);
    let o = sweep(&spec, &cut, &["--resume"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains(map.to_str().unwrap()), "{}", stderr(&o));
    let st = landshark(&["status", cut.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(3), "{}", stdout(&st));
    let o = run_advice(&stderr(&o));
    assert!(o.status.success(), "{}", stderr(&o));
    same_results(&whole, &cut);
}

/// Case 3: tiny output steps are refused with the rows asked for, and
/// nothing is written.
#[test]
fn case3_output_rows_are_bounded() {
    let tmp = tempfile::tempdir().unwrap();
    for dt in ["1e-17", "1e-19", "1e-20", "1e-300", "5e-324"] {
        let spec = write(tmp.path(), "s.toml", &SIM.replace("OUTPUT_DT", dt));
        let out = tmp.path().join("o.parquet");
        for cmd in ["simulate", "stop"] {
            let o = landshark(&[cmd, &spec, "--out", out.to_str().unwrap()]);
            assert_eq!(o.status.code(), Some(2), "{cmd} {dt}: {}", stderr(&o));
            let e = stderr(&o);
            assert!(
                e.contains("output_dt") && e.contains("rows") && e.contains("limit of 10000000"),
                "{e}"
            );
            assert!(!out.exists());
        }
    }
    // The rows that flags add are bounded before any simulation, naming the
    // flag: `stop --rest` extends the output, `reproduce --output-dt` sets
    // the step of runs 20 pi s long.
    let spec = write(tmp.path(), "s.toml", &SIM.replace("OUTPUT_DT", "0.01"));
    let out = tmp.path().join("o.parquet");
    let o = landshark(&[
        "stop",
        &spec,
        "--rest",
        "999000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("give --rest at most 99993.99 s"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let rp = tmp.path().join("rp");
    let o = landshark(&[
        "reproduce",
        "--out",
        rp.to_str().unwrap(),
        "--output-dt",
        "1e-9",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("give --output-dt at least 6.28"),
        "{}",
        stderr(&o)
    );
    assert!(!rp.exists());
}

/// Case 4: interrupted (as by kill -9) at every stage of the final
/// assembly, `--resume` finishes to the same bytes; without it the run
/// says what to do, or reports the finished sweep.
#[test]
fn case4_resume_finishes_from_every_stage_of_the_assembly() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let whole = reference(tmp.path(), &spec);
    let stages = [
        "chunks-saved",
        "map-written",
        "cells-joining",
        "cells-written",
        "marker-written",
        "chunks-removing",
    ];
    for (i, at) in stages.iter().enumerate() {
        let cut = tmp.path().join(format!("cut-{at}"));
        let o = landshark_env(
            &["sweep", &spec, "--out", cut.to_str().unwrap(), "-q"],
            &[("LANDSHARK_TEST_STOP_AT", at)],
        );
        assert_eq!(o.status.code(), Some(86), "{at}: {}", stderr(&o));
        // kill -9 semantics: a half-written join stays behind as a temporary.
        assert_eq!(
            temporaries(&cut).len(),
            usize::from(*at == "cells-joining"),
            "{at}: {:?}",
            temporaries(&cut)
        );
        let marked = cut.join("complete.sha256").exists();
        assert_eq!(marked, i >= 4, "{at}");
        // The map is drawn while the cells are joined, but the pictures
        // are written only by a run that finished.
        for f in ["map.png", "map.svg"] {
            assert!(!cut.join(f).exists(), "{at}: {f} of an unfinished run");
        }
        // `status`: an unfinished run (5) before the marker, not a damaged
        // one (3), with the command that finishes it.
        let st = landshark(&["status", cut.to_str().unwrap()]);
        if !marked {
            assert_eq!(st.status.code(), Some(5), "{at}: {}", stdout(&st));
            assert!(stdout(&st).contains("--resume`"), "{at}: {}", stdout(&st));
        }
        // Without --resume: advice before the marker, a summary after.
        let o = sweep(&spec, &cut, &[]);
        if marked {
            assert!(o.status.success(), "{at}: {}", stderr(&o));
            assert!(
                stdout(&o).contains("already complete") && stdout(&o).contains("--force"),
                "{at}: {}",
                stdout(&o)
            );
        } else {
            assert_eq!(o.status.code(), Some(2), "{at}");
            assert!(stderr(&o).contains("--resume"), "{at}: {}", stderr(&o));
        }
        let o = sweep(&spec, &cut, &["--resume"]);
        assert!(o.status.success(), "{at}: {}", stderr(&o));
        same_results(&whole, &cut);
        assert!(!cut.join("chunks").exists(), "{at}: chunks left");
        assert!(
            temporaries(&cut).is_empty(),
            "{at}: {:?}",
            temporaries(&cut)
        );
    }
}

/// Case 5: SIGTERM removes the temporaries of the run it stops, and a
/// stale temporary of a killed run is removed by the next run there.
/// Case 4b: complete results whose plots a kill left out: status says
/// complete (exit 0), names the missing plot and the command that draws it,
/// and that command does.
#[test]
fn case4b_status_names_a_missing_plot_and_how_to_draw_it() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let dir = tmp.path().join("out");
    let o = landshark(&["sweep", &spec, "--out", dir.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    fs::remove_file(dir.join("map.svg")).unwrap();
    let o = landshark(&["status", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let line = text
        .lines()
        .find(|l| l.contains("plots: map.svg missing"))
        .unwrap_or_else(|| panic!("{text}"));
    let command = line.split('`').nth(1).unwrap();
    let args: Vec<&str> = command.split(' ').skip(1).collect();
    let o = landshark(&args);
    assert!(o.status.success(), "{command}: {}", stderr(&o));
    assert!(dir.join("map.svg").is_file());
    let o = landshark(&["status", dir.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["plots_missing"], serde_json::json!([]));
    // A directory where a plot goes, which no run replaces: status says
    // to remove it first, as the run that refuses it does.
    fs::remove_file(dir.join("map.svg")).unwrap();
    fs::create_dir(dir.join("map.svg")).unwrap();
    let o = landshark(&["status", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        text.contains(
            "plots: map.svg is not a regular file (a directory or a link); remove it, then"
        ),
        "{text}"
    );
    let o = landshark(&args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    fs::remove_dir(dir.join("map.svg")).unwrap();
    // A link, even to a regular file, is in the way too.
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(dir.join("map.png"), dir.join("map.svg")).unwrap();
        let o = landshark(&["status", dir.to_str().unwrap()]);
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(text.contains("map.svg is not a regular file"), "{text}");
        fs::remove_file(dir.join("map.svg")).unwrap();
    }
    let o = landshark(&args);
    assert!(o.status.success(), "{command}: {}", stderr(&o));
}

#[test]
fn case5_sigterm_and_stale_temporaries() {
    let tmp = tempfile::tempdir().unwrap();
    let long = SIM
        .replace("OUTPUT_DT", "1e-4")
        .replace("t_end = 6.0", "t_end = 900.0");
    let spec = write(tmp.path(), "long.toml", &long);
    let out = tmp.path().join("long.parquet");
    let mut child = Command::new(env!("CARGO_BIN_EXE_landshark"))
        .args(["simulate", &spec, "--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait (on a condition, not a clock) until it is writing.
    let started = Instant::now();
    while temporaries(tmp.path()).is_empty() && started.elapsed() < Duration::from_secs(60) {
        assert!(child.try_wait().unwrap().is_none(), "finished too soon");
        std::thread::sleep(Duration::from_millis(2));
    }
    assert_eq!(temporaries(tmp.path()).len(), 1);
    let k = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert!(
        temporaries(tmp.path()).is_empty(),
        "{:?}",
        temporaries(tmp.path())
    );
    assert!(!out.exists());
    // A stale temporary (nobody holds its lock) is removed by the next run.
    let stale = tmp.path().join(".landshark-tmp-o.parquet-XYZ123");
    fs::write(&stale, vec![0u8; 4096]).unwrap();
    let spec = write(tmp.path(), "s.toml", &SIM.replace("OUTPUT_DT", "0.01"));
    let o = landshark(&[
        "simulate",
        &spec,
        "--out",
        tmp.path().join("o.parquet").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("temporary file left"), "{}", stderr(&o));
    assert!(!stale.exists());
}

/// Case 5b: `reproduce` stopped by SIGTERM while it simulates exits 130,
/// says so, and leaves its directory as it was (it writes nothing until
/// every simulation is done).
#[test]
fn case5b_sigterm_stops_reproduce_and_leaves_its_directory_as_it_was() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("paper");
    fs::create_dir_all(&dir).unwrap();
    for name in ["report.md", "claims.json", "table1-row1.parquet"] {
        fs::write(dir.join(name), "of an earlier run").unwrap();
    }
    let child = Command::new(env!("CARGO_BIN_EXE_landshark"))
        .args([
            "reproduce",
            "--out",
            dir.to_str().unwrap(),
            "--rtol",
            "1e-11",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Its simulations take seconds at this tolerance; the signal comes
    // well before the first file could be written.
    std::thread::sleep(Duration::from_millis(300));
    let k = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("nothing was written"), "{err}");
    let mut names: Vec<String> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["claims.json", "report.md", "table1-row1.parquet"]);
    assert_eq!(
        fs::read(dir.join("report.md")).unwrap(),
        b"of an earlier run"
    );
}

/// Case 6: a second run on a locked directory is refused, naming the first.
#[test]
fn case6_a_locked_directory_is_refused_naming_the_other_run() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let dir = tmp.path().join("out");
    fs::create_dir_all(&dir).unwrap();
    // This test process stands for the other run: it holds the lock.
    let held = landshark_store::lock::DirLock::acquire(
        &dir,
        landshark_store::lock::LOCK_FILE,
        landshark_store::lock::LockMode::Exclusive,
        "pid 4242 on node7: landshark sweep other.toml",
    )
    .unwrap();
    for extra in [&[][..], &["--resume"], &["--force"], &["--shard", "0/2"]] {
        let o = sweep(&spec, &dir, extra);
        assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
        assert!(stderr(&o).contains("pid 4242 on node7"), "{}", stderr(&o));
    }
    let o = landshark(&["merge", dir.to_str().unwrap()]);
    assert_ne!(o.status.code(), Some(0));
    drop(held);
    let o = sweep(&spec, &dir, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A run working in DIR now is seen by `status` from its lock (without
/// taking it): it is named, and no second run is advised, which its lock
/// would refuse. A shard run counts as running, not missing.
#[cfg(target_os = "linux")]
#[test]
fn case6_status_names_the_run_working_now_instead_of_advising_another() {
    use landshark_store::lock::{DirLock, LockMode, LOCK_FILE};
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let dir = tmp.path().join("out");
    let o = landshark_env(
        &["sweep", &spec, "--out", dir.to_str().unwrap(), "-q"],
        &[("LANDSHARK_TEST_STOP_AT", "chunks-saved")],
    );
    assert_eq!(o.status.code(), Some(86), "{}", stderr(&o));
    let st = landshark(&["status", dir.to_str().unwrap()]);
    assert!(stdout(&st).contains("--resume"), "{}", stdout(&st));
    assert!(!stdout(&st).contains("running now"), "{}", stdout(&st));
    // This test process stands for the run working in DIR.
    let me = std::process::id();
    let who = format!("pid {me} on node7: landshark sweep s.toml --resume");
    let held = DirLock::acquire(&dir, LOCK_FILE, LockMode::Exclusive, &who).unwrap();
    let st = landshark(&["status", dir.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(5), "{}", stdout(&st));
    let text = stdout(&st);
    assert!(text.contains(&format!("running now: {who}")), "{text}");
    assert!(text.contains("wait for it"), "{text}");
    assert!(!text.contains("--resume`"), "no second run advised: {text}");
    let st = landshark(&["status", dir.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&st)).unwrap();
    assert_eq!(v["running"][0]["shard"], serde_json::Value::Null);
    assert_eq!(v["running"][0]["who"], who.as_str());
    // The run produces everything: nothing is missing, its shard runs.
    assert_eq!(v["missing"], serde_json::json!([]), "{v}");
    assert_eq!(v["by_state"], serde_json::json!({"running": [0]}), "{v}");
    drop(held);
    let st = landshark(&["status", dir.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&st)).unwrap();
    assert_eq!(v["running"], serde_json::json!([]));

    // Shards: 0/2 done, 1/2 running (its run holds the directory shared
    // and its own lock), so nothing is missing.
    let sharded = tmp.path().join("sharded");
    let o = sweep(&spec, &sharded, &["--shard", "0/2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let _dir_lock = DirLock::acquire(&sharded, LOCK_FILE, LockMode::Shared, "").unwrap();
    let _shard_lock = DirLock::acquire(
        &sharded.join("shards"),
        ".shard-0001-of-0002.lock",
        LockMode::Exclusive,
        // A note that names another process is not this holder's.
        "pid 0 on node3: landshark sweep s.toml --shard 1/2",
    )
    .unwrap();
    let st = landshark(&["status", sharded.to_str().unwrap(), "--json"]);
    assert_eq!(st.status.code(), Some(5), "{}", stdout(&st));
    let v: serde_json::Value = serde_json::from_str(&stdout(&st)).unwrap();
    assert_eq!(v["by_state"]["running"], serde_json::json!([1]), "{v}");
    assert_eq!(v["missing"], serde_json::json!([]), "{v}");
    assert_eq!(v["running"][0]["shard"], "1/2", "{v}");
    let st = landshark(&["status", sharded.to_str().unwrap()]);
    let text = stdout(&st);
    assert!(
        text.contains(&format!("shard 1/2 running now: pid {me}\n")),
        "{text}"
    );
    assert!(!text.contains("missing shards"), "{text}");

    // A job array's first minutes: both shard runs working, neither done
    // (no shard file yet says the split): their locks say it.
    let early = tmp.path().join("early");
    let o = landshark_env(
        &[
            "sweep",
            &spec,
            "--out",
            early.to_str().unwrap(),
            "-q",
            "--shard",
            "0/2",
        ],
        &[("LANDSHARK_TEST_STOP_AT", "chunks-saved")],
    );
    assert_eq!(o.status.code(), Some(86), "{}", stderr(&o));
    let _early_dir = DirLock::acquire(&early, LOCK_FILE, LockMode::Shared, "").unwrap();
    let _locks: Vec<DirLock> = (0..2)
        .map(|i| {
            DirLock::acquire(
                &early.join("shards"),
                &format!(".shard-{i:04}-of-0002.lock"),
                LockMode::Exclusive,
                &format!("pid {me} on node{i}: landshark sweep s.toml --shard {i}/2"),
            )
            .unwrap()
        })
        .collect();
    let st = landshark(&["status", early.to_str().unwrap(), "--json"]);
    assert_eq!(st.status.code(), Some(5), "{}", stdout(&st));
    let v: serde_json::Value = serde_json::from_str(&stdout(&st)).unwrap();
    assert_eq!(v["shards"], 2, "{v}");
    assert_eq!(v["by_state"], serde_json::json!({"running": [0, 1]}), "{v}");
    assert_eq!(v["missing"], serde_json::json!([]), "{v}");
    let text = stdout(&landshark(&["status", early.to_str().unwrap()]));
    assert!(!text.contains("--resume"), "{text}");
}

/// Cases 7, 8, 10 and 12: what cannot be computed is refused before any
/// work, with the field and the limit.
#[test]
fn cases7_8_10_12_unbounded_or_meaningless_input_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let cases = [
        (
            SWEEP.replace(
                "length_ratio = { logspace = [0.1, 10.0, 10] }",
                "length_ratio = { values = [5e-324] }",
            ),
            "length_ratio",
        ),
        (SWEEP.replace("cycles = 1", "t_end = 1e308"), "t_end"),
        (SWEEP.replace("cycles = 1", "t_end = 1e9"), "t_end"),
        (
            SWEEP.replace("omega = [2.0]", "omega = [2.0]\nphase = [3e19]"),
            "modulo 2 pi",
        ),
        (
            SWEEP
                .replace(
                    "{ logspace = [0.1, 10.0, 12] }",
                    "{ logspace = [0.1, 10.0, 1000000] }",
                )
                .replace(
                    "{ logspace = [0.1, 10.0, 10] }",
                    "{ logspace = [0.1, 10.0, 1000000] }",
                ),
            "more than the limit",
        ),
        (SWEEP.replace("cycles = 1", "cycles = 1e6"), "at most 10000"),
        (
            SWEEP.replace("cycles = 1", "cycles = 1e308"),
            "at most 10000",
        ),
        (
            SWEEP.replace("amplitude = [0.3, 1.2]", "amplitude = [0.3, 1.2, 0.3]"),
            "listed twice",
        ),
        (format!("{SWEEP}[output]\ndir = \"\"\n"), "[output] dir"),
    ];
    for (text, needle) in cases {
        let spec = write(tmp.path(), "bad.toml", &text);
        let o = landshark(&["sweep", &spec, "--out", out.to_str().unwrap(), "-q"]);
        assert_eq!(o.status.code(), Some(2), "{needle}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{needle}: {}", stderr(&o));
        assert!(!out.exists(), "{needle}: nothing written");
    }
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let o = landshark(&[
        "sweep",
        &spec,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "100000",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("give 1 to 1024"), "{}", stderr(&o));
    let o = landshark(&[
        "sweep",
        &spec,
        "--out",
        out.to_str().unwrap(),
        "--shard",
        "18446744073709551614/18446744073709551615",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // Stop: the rest after the stop is bounded with the simulation.
    let sim = write(tmp.path(), "sim.toml", &SIM.replace("OUTPUT_DT", "0.1"));
    let o = landshark(&["stop", &sim, "--rest", "1e308"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--rest"), "{}", stderr(&o));
    // Simulate: t_end and the rows of the output.
    for (t_end, dt, needle) in [
        ("1e9", "1.0", "t_end"),
        ("1e308", "1.0", "t_end"),
        ("1e4", "1e-4", "rows"),
    ] {
        let text = SIM
            .replace("OUTPUT_DT", dt)
            .replace("t_end = 6.0", &format!("t_end = {t_end}"));
        let spec = write(tmp.path(), "sim.toml", &text);
        let o = landshark(&[
            "simulate",
            &spec,
            "--out",
            tmp.path().join("x.parquet").to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
    }
    // An output directory that cannot be made (under a file) is the
    // input's fault, and a refused argument leaves no directory behind.
    let spec = write(tmp.path(), "ok.toml", SWEEP);
    let file = write(tmp.path(), "plain", "x");
    let o = sweep(&spec, &Path::new(&file).join("sub"), &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cannot create the output directory")
            && stderr(&o).contains("give --out a directory you can write"),
        "{}",
        stderr(&o)
    );
    let never = tmp.path().join("never");
    let o = sweep(&spec, &never, &["--shard", "3/2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!never.exists());
}

/// Case 9: a spec that never ends is refused at the size cap.
#[test]
fn case9_an_endless_spec_is_refused_at_the_size_cap() {
    let o = landshark(&["sweep", "/dev/zero", "--out", "never"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("larger than 4 MiB"), "{}", stderr(&o));
    assert!(!Path::new("never").exists());
}

/// Case 11: --force never replaces a symlink, FIFO or device.
#[cfg(unix)]
#[test]
fn case11_force_replaces_only_regular_files() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", &SIM.replace("OUTPUT_DT", "0.1"));
    let target = tmp.path().join("precious.txt");
    fs::write(&target, "keep").unwrap();
    let link = tmp.path().join("link.csv");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let fifo = tmp.path().join("fifo.csv");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    for (out, kind) in [
        (link.to_str().unwrap(), "symbolic link"),
        (fifo.to_str().unwrap(), "FIFO"),
        ("/dev/null", "character device"),
        (
            tmp.path().to_str().unwrap(),
            "is a directory; give the file to write",
        ),
    ] {
        let o = landshark(&[
            "simulate", &spec, "--out", out, "--force", "--format", "csv",
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(kind), "{}", stderr(&o));
    }
    assert_eq!(fs::read_to_string(&target).unwrap(), "keep");
    assert!(fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
}

/// Case 12: exit statuses that say what happened.
#[test]
fn case12_exit_statuses() {
    let tmp = tempfile::tempdir().unwrap();
    // Every cell fails (omega far beyond what the step budget allows).
    let all_fail = SWEEP
        .replace("omega = [2.0]", "omega = [1e6]")
        .replace("chunk_cells = 40", "chunk_cells = 40\nmax_steps = 10");
    let spec = write(tmp.path(), "fail.toml", &all_fail);
    let o = sweep(&spec, &tmp.path().join("fail"), &[]);
    assert_eq!(o.status.code(), Some(1), "{}{}", stdout(&o), stderr(&o));
    assert!(stderr(&o).contains("every one of the"), "{}", stderr(&o));
    // --out at an existing file is an input fault.
    let file = tmp.path().join("a-file");
    fs::write(&file, "x").unwrap();
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let o = sweep(&spec, &file, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // The statuses are documented.
    let help = stdout(&landshark(&["--help"]));
    for s in ["130", "another landshark run", "failed verification"] {
        assert!(help.contains(s), "{s} missing from --help");
    }
}

/// Issue 11: merge speaks of merging and leaves no empty chunks/.
#[test]
fn merge_says_merged_and_removes_the_empty_chunks_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let whole = reference(tmp.path(), &spec);
    let dir = tmp.path().join("sharded");
    shards(&dir, &spec, 2);
    let o = landshark(&["merge", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).starts_with("merged 2 shards"), "{}", stdout(&o));
    assert!(!stdout(&o).contains("chunks computed"), "{}", stdout(&o));
    assert!(!dir.join("chunks").exists());
    same_results(&whole, &dir);
    // A finished shard run again: verified and summarised, not recomputed.
    let o = sweep(&spec, &dir, &["--shard", "1/2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).starts_with("shard already complete (verified)"),
        "{}",
        stdout(&o)
    );
}

/// Case 6 with two real landshark processes: while one sweeps, a second on
/// the same directory is refused naming the first; once the first is
/// killed (its lock goes with it), the second finishes its work.
#[test]
fn case6_two_concurrent_sweeps_on_one_directory() {
    let tmp = tempfile::tempdir().unwrap();
    // Long enough (tens of seconds on one thread) to be running throughout.
    let long = SWEEP
        .replace(
            "{ logspace = [0.1, 10.0, 12] }",
            "{ logspace = [0.1, 10.0, 120] }",
        )
        .replace("cycles = 1", "cycles = 20");
    let spec = write(tmp.path(), "long.toml", &long);
    let dir = tmp.path().join("shared");
    let mut first = Command::new(env!("CARGO_BIN_EXE_landshark"))
        .args([
            "sweep",
            &spec,
            "--out",
            dir.to_str().unwrap(),
            "-q",
            "--threads",
            "1",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let pid = format!("pid {}", first.id());
    // Wait (on a condition) until the first run holds the lock.
    let lock = dir.join(".landshark.lock");
    let started = Instant::now();
    while !fs::read_to_string(&lock).is_ok_and(|t| t.contains(&pid)) {
        assert!(started.elapsed() < Duration::from_secs(60), "never locked");
        assert!(first.try_wait().unwrap().is_none(), "finished too soon");
        std::thread::sleep(Duration::from_millis(2));
    }
    let o = sweep(&spec, &dir, &["--resume"]);
    let still_running = first.try_wait().unwrap().is_none();
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(still_running, "the first run ended before the check");
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(stderr(&o).contains(&pid), "{}", stderr(&o));
    // The first run's chunks are intact: nothing of it was disturbed.
    let inv =
        landshark_sweep::inspect(&dir, &landshark_sweep::SweepSpec::parse(&long).unwrap()).unwrap();
    assert!(inv.chunks_corrupt.is_empty(), "{inv:?}");
}

/// Case 12: a write that fails for lack of room (a file-size limit, as a
/// full disk would) says "cannot write", exits 1, and leaves nothing.
#[cfg(unix)]
#[test]
fn case12_a_full_disk_is_a_write_error_and_leaves_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let text = SIM
        .replace("OUTPUT_DT", "1e-3")
        .replace("t_end = 6.0", "t_end = 60.0");
    let spec = write(tmp.path(), "s.toml", &text);
    let out = tmp.path().join("o.csv");
    // SIGXFSZ ignored: writes beyond 64 KiB fail with EFBIG.
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 64; exec '{}' simulate '{spec}' --out '{}'",
            env!("CARGO_BIN_EXE_landshark"),
            out.display()
        ))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cannot write") && !stderr(&o).contains("not a readable Parquet"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    assert!(
        temporaries(tmp.path()).is_empty(),
        "{:?}",
        temporaries(tmp.path())
    );
}

/// Case 5, the note: what an interrupted run prints follows the run. Before
/// the marker, its chunks are saved and `--resume` finishes; after it, the
/// results are complete and only the pictures are missing. On one thread
/// too, where the map is drawn only after the join.
#[test]
fn case5_the_interruption_note_says_what_is_left_at_each_stage() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let whole = reference(tmp.path(), &spec);
    for threads in ["1", "2"] {
        for (at, says, then) in [
            ("chunks-saved", "--resume", vec!["--resume"]),
            ("cells-written", "--resume", vec!["--resume"]),
            ("marker-written", "draw map.png", vec![]),
            ("chunks-removing", "draw map.png", vec![]),
        ] {
            let cut = tmp.path().join(format!("note-{at}-{threads}"));
            let o = landshark_env(
                &[
                    "sweep",
                    &spec,
                    "--out",
                    cut.to_str().unwrap(),
                    "-q",
                    "--threads",
                    threads,
                ],
                &[("LANDSHARK_TEST_STOP_AT", &format!("interrupt:{at}"))],
            );
            assert_eq!(o.status.code(), Some(130), "{at}: {}", stderr(&o));
            assert!(stderr(&o).contains(says), "{at}: {}", stderr(&o));
            assert!(temporaries(&cut).is_empty(), "{at}");
            let o = sweep(&spec, &cut, &then);
            assert!(o.status.success(), "{at}: {}", stderr(&o));
            same_results(&whole, &cut);
            for f in ["map.png", "map.svg"] {
                assert!(cut.join(f).exists(), "{at}: {f}");
            }
        }
    }
}

/// `merge` where a run without shards made the results says so, instead
/// of asking for shards of a split that never was.
#[test]
fn merge_of_an_unsharded_sweep_says_there_is_nothing_to_merge() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SWEEP);
    let whole = reference(tmp.path(), &spec);
    let o = landshark(&["merge", whole.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("nothing to merge") && stderr(&o).contains("landshark status"),
        "{}",
        stderr(&o)
    );
}
