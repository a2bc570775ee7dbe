//! `plan`, `slurm`, `status` and `--shard auto` as a user runs them. The
//! job-array scripts are run here by bash with the environment Slurm gives
//! a task, so that the whole path is exercised without a cluster (CI also
//! runs it on a real one: .ci/slurm-test.sh).

mod common;
use common::*;

use std::path::Path;
use std::process::{Command, Output};

/// 4 x 3 points x 2 gaits = 24 cells, chunks of 2 points.
const SPEC: &str = r#"
name = "cluster-test"
model = "full"
chunk_cells = 4
max_steps = 5000
[grid]
mass_ratio = { logspace = [0.3, 3.0, 4] }
length_ratio = { values = [0.5, 1.0, 2.0] }
[gait]
amplitude = [0.2, 1.0]
omega = [2.0]
cycles = 1
"#;

/// Runs a `landshark slurm` script as Slurm would run task `task` of `count`.
fn run_task(script: &Path, task: Option<(usize, usize)>) -> Output {
    let mut c = Command::new("bash");
    c.arg(script)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_ARRAY_TASK_COUNT")
        .env("SLURM_CPUS_PER_TASK", "1");
    if let Some((i, n)) = task {
        c.env("SLURM_ARRAY_TASK_ID", i.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", n.to_string())
            .env("SLURM_ARRAY_TASK_MIN", "0")
            .env("SLURM_ARRAY_TASK_MAX", (n - 1).to_string())
            .env("SLURM_ARRAY_JOB_ID", "77");
    }
    c.output().unwrap()
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(o)))
}

#[test]
fn plan_counts_splits_and_estimates_without_writing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("never");
    let spec = write(
        tmp.path(),
        "s.toml",
        &format!("{SPEC}[output]\ndir = \"{}\"\n", out.display()),
    );
    let o = landshark(&["plan", &spec, "--shards", "5", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v = json(&o);
    assert_eq!(v["cells"], 24);
    assert_eq!(v["grid_points"], 12);
    assert_eq!(v["chunks"], 6);
    assert_eq!(v["estimate"]["is_estimate"], true);
    assert!(v["estimate"]["seconds_per_cell"].as_f64().unwrap() > 0.0);
    let shards = v["shards"].as_array().unwrap();
    assert_eq!(shards.len(), 5);
    let mut next = 0;
    for s in shards {
        assert_eq!(s["first_cell"], next);
        next += s["cells"].as_u64().unwrap();
    }
    assert_eq!(next, 24);
    assert!(!out.exists(), "plan wrote {}", out.display());
    let o = landshark(&["plan", &spec, "--shards", "3"]);
    let t = text(&o);
    assert!(
        t.contains("ESTIMATE") && t.contains("24 cells") && t.contains("shard    2"),
        "{t}"
    );
    for bad in ["0", "25"] {
        let o = landshark(&["plan", &spec, "--shards", bad, "--calibrate", "0"]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains("--shards"), "{}", text(&o));
    }
    let o = landshark(&["plan", &spec, "--shards", "25", "--calibrate", "0"]);
    assert!(
        text(&o).contains("only 24 cells") && text(&o).contains("at most 24"),
        "{}",
        text(&o)
    );
}

/// 1 point x 9 gaits = 9 cells.
const ONE_POINT: &str = r#"
name = "one-point"
model = "full"
max_steps = 5000
[grid]
mass_ratio = { values = [2.0] }
length_ratio = { values = [0.7] }
[gait]
amplitude = [0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95]
omega = [2.0]
cycles = 1
"#;

#[test]
fn plan_shows_every_shard_of_a_split_into_more_shards_than_points() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "one.toml", ONE_POINT);
    for n in [2usize, 3, 5, 9] {
        let o = landshark(&["plan", &spec, "--shards", &n.to_string(), "--json"]);
        assert!(o.status.success(), "{}", text(&o));
        let v = json(&o);
        let shards = v["shards"].as_array().unwrap();
        assert_eq!(shards.len(), n);
        let (mut next, mut rows, mut extra) = (0, 0, 0);
        for s in shards {
            assert_eq!(s["first_cell"], next);
            let c = s["cells"].as_u64().unwrap();
            assert!(c > 0, "{n}: {s}");
            next += c;
            rows += s["map_rows"].as_u64().unwrap();
            extra += s["recomputed_cells"].as_u64().unwrap();
        }
        assert_eq!((next, rows), (9, 1));
        // The one map row is written by the last shard, which recomputes
        // the point's cells of the shards before it.
        let last = &shards[n - 1];
        assert_eq!(last["map_rows"], 1);
        assert_eq!(extra, last["first_cell"].as_u64().unwrap());
        let o = landshark(&[
            "plan",
            &spec,
            "--shards",
            &n.to_string(),
            "--calibrate",
            "0",
        ]);
        let t = text(&o);
        for i in 0..n {
            assert!(t.contains(&format!("shard {i:>4}: cells")), "{t}");
        }
        assert!(
            t.contains("recomputed") && t.contains("at most 8 extra cells"),
            "{t}"
        );
    }
    let o = landshark(&["plan", &spec, "--shards", "10", "--calibrate", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("at most 9"), "{}", text(&o));
}

#[test]
fn a_job_array_run_by_its_scripts_gives_the_single_machine_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SPEC);
    let (whole, dir) = (tmp.path().join("whole"), tmp.path().join("array"));
    let o = landshark(&["sweep", &spec, "--out", whole.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let d = dir.to_str().unwrap();
    let o = landshark(&[
        "slurm",
        &spec,
        "--tasks",
        "4",
        "--out",
        d,
        "--cpus-per-task",
        "2",
        "--time",
        "10:00",
        "--partition",
        "debug",
        "--sbatch-arg=--qos=short",
        "--dry-run",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(
        printed.contains("nothing submitted") && printed.contains("#SBATCH --array=0-3"),
        "{printed}"
    );
    let array = dir.join("slurm/array.sbatch");
    let merge = dir.join("slurm/merge.sbatch");
    let a = std::fs::read_to_string(&array).unwrap();
    for want in [
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --time=10:00",
        "#SBATCH --partition=debug",
        "#SBATCH --qos=short",
        &format!("#SBATCH --output={d}/slurm/logs/array-%A_%a.out"),
        &format!(
            "{} sweep {d}/sweep.toml --out {d} --shard auto --resume",
            env!("CARGO_BIN_EXE_landshark")
        ),
    ] {
        assert!(a.contains(want), "{want} not in\n{a}");
    }
    assert!(dir.join("slurm/logs").is_dir() && dir.join("sweep.toml").is_file());
    // Tasks in any order, as the scheduler pleases; status follows them.
    for (done, i) in [3, 0, 2, 1].into_iter().enumerate() {
        let o = landshark(&["status", d, "--json"]);
        assert_eq!(o.status.code(), Some(5), "{}", text(&o));
        assert_eq!(json(&o)["missing"].as_array().unwrap().len(), 4 - done);
        let o = run_task(&array, Some((i, 4)));
        assert!(o.status.success(), "task {i}: {}", text(&o));
    }
    let o = landshark(&["status", d]);
    assert_eq!(o.status.code(), Some(5));
    assert!(text(&o).contains("landshark merge"), "{}", text(&o));
    let o = run_task(&merge, None);
    assert!(o.status.success(), "{}", text(&o));
    for f in ["cells.parquet", "map.parquet"] {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(dir.join(f)).unwrap(),
            "{f}"
        );
    }
    let o = landshark(&["status", d, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v = json(&o);
    assert_eq!(v["complete"], true);
    assert_eq!(v["final_files"]["matches_spec"], true);
    // Nothing to resubmit on a complete sweep, and it stays complete; said
    // so also where there is no sbatch to submit with.
    let o = command(&[
        "slurm",
        &spec,
        "--tasks",
        "4",
        "--out",
        d,
        "--resubmit-missing",
    ])
    .env("PATH", "/nonexistent")
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("complete") && text(&o).contains("nothing to resubmit"),
        "{}",
        text(&o)
    );
    assert_eq!(
        std::fs::read(whole.join("cells.parquet")).unwrap(),
        std::fs::read(dir.join("cells.parquet")).unwrap()
    );
}

#[test]
fn missing_shards_are_named_and_resubmitted_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SPEC);
    let dir = tmp.path().join("array");
    let d = dir.to_str().unwrap();
    let o = landshark(&["slurm", &spec, "--tasks", "4", "--out", d, "--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
    let array = dir.join("slurm/array.sbatch");
    for i in [0, 2] {
        assert!(run_task(&array, Some((i, 4))).status.success());
    }
    let o = landshark(&["status", d, "--json"]);
    assert_eq!(o.status.code(), Some(5));
    let v = json(&o);
    assert_eq!(v["missing"], serde_json::json!([1, 3]));
    assert_eq!(v["missing_array"], "1,3");
    let o = landshark(&["status", d]);
    assert!(
        text(&o).contains("--array=1,3") && text(&o).contains("--resubmit-missing"),
        "{}",
        text(&o)
    );
    let o = landshark(&["merge", d]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("1/4") && text(&o).contains("3/4"),
        "{}",
        text(&o)
    );
    // --resubmit-missing --dry-run names just those tasks; options given
    // now (a longer time limit) override the script's.
    let o = landshark(&[
        "slurm",
        &spec,
        "--tasks",
        "4",
        "--out",
        d,
        "--resubmit-missing",
        "--time",
        "30:00",
        "--dry-run",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("--array=1,3")
            && t.contains("LANDSHARK_RESUBMIT=1")
            && t.contains("--time=30:00"),
        "{t}"
    );
    assert!(!t.contains("--cpus-per-task"), "{t}");
    // Without sbatch on PATH: a clear error, and nothing computed is lost.
    let before = std::fs::read(dir.join("shards/shard-0000-of-0004.cells.parquet")).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_landshark"))
        .args([
            "slurm",
            &spec,
            "--tasks",
            "4",
            "--out",
            d,
            "--resubmit-missing",
        ])
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("sbatch is not on PATH"), "{}", text(&o));
    assert_eq!(
        before,
        std::fs::read(dir.join("shards/shard-0000-of-0004.cells.parquet")).unwrap()
    );
    // A resubmitted task of a partial array takes its count from the plan.
    let mut c = Command::new("bash");
    let o = c
        .arg(&array)
        .env("SLURM_ARRAY_TASK_ID", "3")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_MAX", "3")
        .env("LANDSHARK_RESUBMIT", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let o = landshark(&["status", d, "--json"]);
    assert_eq!(json(&o)["missing"], serde_json::json!([1]));
    // The same partial array without the resubmission mark is refused.
    let o = Command::new("bash")
        .arg(&array)
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_MAX", "3")
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(text(&o).contains("starts at 1"), "{}", text(&o));
}

#[test]
fn bad_cluster_input_is_refused_with_the_fix() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SPEC);
    let d = tmp.path().join("out");
    let d = d.to_str().unwrap();
    let refused = |args: &[&str], want: &[&str]| {
        let o = landshark(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        for w in want {
            assert!(text(&o).contains(w), "{args:?}: {w:?} not in {}", text(&o));
        }
    };
    refused(
        &["slurm", &spec, "--tasks", "0", "--out", d, "--dry-run"],
        &["--tasks 0", "at least 1"],
    );
    refused(
        &["slurm", &spec, "--tasks", "25", "--out", d, "--dry-run"],
        &["only 24 cells", "at most 24"],
    );
    refused(
        &["sweep", &spec, "--out", d, "--shard", "24/25"],
        &["only 24 cells", "at most 24"],
    );
    refused(
        &[
            "slurm",
            &spec,
            "--tasks",
            "2",
            "--out",
            d,
            "--time",
            "2h",
            "--dry-run",
        ],
        &["--time"],
    );
    // An unwritable DIR (under a file: even root cannot create it).
    let file = write(tmp.path(), "plain", "x");
    refused(
        &[
            "slurm",
            &spec,
            "--tasks",
            "2",
            "--out",
            &format!("{file}/sub"),
            "--dry-run",
        ],
        &["cannot create", "give --out a directory you can write"],
    );
    // --shard auto outside a job array.
    refused(
        &["sweep", &spec, "--out", d, "--shard", "auto"],
        &["SLURM_ARRAY_TASK_ID", "--shard I/N"],
    );
    // A spec that differs from the one in DIR; what DIR holds is kept.
    let o = landshark(&["slurm", &spec, "--tasks", "2", "--out", d, "--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = landshark(&["sweep", &spec, "--out", d, "--shard", "0/2", "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let shard = Path::new(d).join("shards/shard-0000-of-0002.cells.parquet");
    let before = std::fs::read(&shard).unwrap();
    let other = write(
        tmp.path(),
        "o.toml",
        &SPEC.replace("cycles = 1", "cycles = 2"),
    );
    refused(
        &["slurm", &other, "--tasks", "2", "--out", d, "--dry-run"],
        &["another sweep spec", "another --out"],
    );
    // Another split of a directory that has shards.
    refused(
        &["slurm", &spec, "--tasks", "3", "--out", d, "--dry-run"],
        &["2-task split", "--tasks 2"],
    );
    // An array that disagrees with the recorded plan.
    let o = Command::new("bash")
        .arg(Path::new(d).join("slurm/array.sbatch"))
        .env("SLURM_ARRAY_TASK_ID", "0")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .env("SLURM_ARRAY_TASK_MIN", "0")
        .env("SLURM_ARRAY_TASK_MAX", "2")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("plan recorded") && text(&o).contains("--array=0-1"),
        "{}",
        text(&o)
    );
    assert_eq!(std::fs::read(&shard).unwrap(), before);
    // Not a sweep directory at all, and not a directory.
    refused(
        &["status", tmp.path().to_str().unwrap()],
        &["holds no sweep"],
    );
    refused(
        &["status", &file],
        &["is a file, not a directory", "--out DIR"],
    );
}

#[test]
fn a_job_array_of_more_tasks_than_points_gives_the_single_machine_bytes() {
    // 1 point x 9 gaits in 5 tasks (points < 5 <= cells).
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "one.toml", ONE_POINT);
    let (whole, dir) = (tmp.path().join("whole"), tmp.path().join("array"));
    let o = landshark(&["sweep", &spec, "--out", whole.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let d = dir.to_str().unwrap();
    // Ten tasks for nine cells: refused, naming the limit.
    let o = landshark(&["slurm", &spec, "--tasks", "10", "--out", d, "--dry-run"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("only 9 cells") && text(&o).contains("at most 9"),
        "{}",
        text(&o)
    );
    let o = landshark(&["slurm", &spec, "--tasks", "5", "--out", d, "--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
    let array = dir.join("slurm/array.sbatch");
    for i in [4, 1, 0, 3, 2] {
        let o = run_task(&array, Some((i, 5)));
        assert!(o.status.success(), "task {i}: {}", text(&o));
    }
    let o = run_task(&dir.join("slurm/merge.sbatch"), None);
    assert!(o.status.success(), "{}", text(&o));
    for f in ["cells.parquet", "map.parquet"] {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(dir.join(f)).unwrap(),
            "{f}"
        );
    }
    let o = landshark(&["status", d]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // --shard auto in an array of more tasks than cells is refused too.
    let other = tmp.path().join("other");
    let o = Command::new(env!("CARGO_BIN_EXE_landshark"))
        .args([
            "sweep",
            &spec,
            "--out",
            other.to_str().unwrap(),
            "--shard",
            "auto",
        ])
        .env("SLURM_ARRAY_TASK_ID", "0")
        .env("SLURM_ARRAY_TASK_COUNT", "10")
        .env("SLURM_ARRAY_TASK_MIN", "0")
        .env("SLURM_ARRAY_TASK_MAX", "9")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("at most 9"), "{}", text(&o));
}

/// What `slurm` refuses is refused before anything is written into DIR, and
/// shards of another split are seen whoever made them.
#[test]
fn slurm_refuses_before_writing_and_sees_shards_of_another_split() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write(tmp.path(), "s.toml", SPEC);
    // No sbatch: DIR is not even made.
    let fresh = tmp.path().join("fresh");
    let o = command(&[
        "slurm",
        &spec,
        "--tasks",
        "2",
        "--out",
        fresh.to_str().unwrap(),
    ])
    .env("PATH", "/nonexistent")
    .output()
    .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("sbatch is not on PATH"), "{}", text(&o));
    assert!(!fresh.exists());
    // Finished shards of a 2-way split made by `sweep --shard`, which
    // writes no plan.json: a 3-task array would fail in every task.
    let dir = tmp.path().join("split");
    let d = dir.to_str().unwrap();
    let o = landshark(&["sweep", &spec, "--out", d, "--shard", "0/2", "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = landshark(&["slurm", &spec, "--tasks", "3", "--out", d, "--dry-run"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("2-task split"), "{}", text(&o));
    assert!(!dir.join("slurm").exists());
    let o = landshark(&["slurm", &spec, "--tasks", "2", "--out", d, "--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
}

/// SPEC written into `tmp` and swept whole into `tmp/out`: the spec's path
/// and the output directory.
fn complete_sweep(tmp: &Path) -> (String, std::path::PathBuf) {
    let spec = write(tmp, "s.toml", SPEC);
    let dir = tmp.join("out");
    let o = landshark(&[
        "sweep",
        &spec,
        "--out",
        dir.to_str().unwrap(),
        "--threads",
        "1",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    (spec, dir)
}

/// Complete results under a spec file changed afterwards: status says the
/// spec file changed (exit 3) and lists nothing as missing, so that a
/// wrapper that resubmits what is missing submits nothing.
#[test]
fn complete_results_under_a_changed_spec_file_are_not_missing() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, dir) = complete_sweep(tmp.path());
    let d = dir.to_str().unwrap();
    let file = dir.join("sweep.toml");
    let edited = std::fs::read_to_string(&file)
        .unwrap()
        .replace("cycles = 1", "cycles = 2");
    std::fs::write(&file, edited).unwrap();
    let o = landshark(&["status", d, "--json"]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let v = json(&o);
    assert_eq!(v["final_files"]["spec_file_changed"], true, "{v}");
    assert_eq!(v["missing"], serde_json::json!([]), "{v}");
    assert!(v["missing_array"].is_null(), "{v}");
}

/// A file where a sweep's chunks go is named by status (exit 2), not
/// reported as damaged chunks that `--resume` would compute again (a run
/// refuses the file too).
#[test]
fn status_names_a_file_where_the_chunks_go() {
    let tmp = tempfile::tempdir().unwrap();
    let (spec, dir) = complete_sweep(tmp.path());
    let d = dir.to_str().unwrap();
    std::fs::write(dir.join("chunks"), "x").unwrap();
    for extra in [None, Some("--json")] {
        let mut args = vec!["status", d];
        args.extend(extra);
        let o = landshark(&args);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(
            text(&o).contains("chunks is not a directory"),
            "{}",
            text(&o)
        );
        assert!(o.stdout.is_empty(), "{}", text(&o));
    }
    let o = landshark(&["sweep", &spec, "--out", d, "--threads", "1", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

/// `--resubmit-missing` writes into DIR only when it submits: a sweep
/// computed on one machine (no plan) is complete, not "submit it first";
/// a refusal and a dry run leave DIR as it was, and the dry run shows the
/// merge job too.
#[test]
fn resubmit_missing_writes_only_when_it_submits() {
    let tmp = tempfile::tempdir().unwrap();
    let (spec, dir) = complete_sweep(tmp.path());
    // `slurm SPEC --tasks 4 --out D` and `extra`, where sbatch is not.
    let slurm = |d: &Path, extra: &[&str]| {
        let mut args = vec!["slurm", &spec, "--tasks", "4", "--out", d.to_str().unwrap()];
        args.extend(extra);
        command(&args).env("PATH", "/nonexistent").output().unwrap()
    };
    let resubmit =
        |d: &Path, extra: &[&str]| slurm(d, &[&["--resubmit-missing"][..], extra].concat());
    for extra in [&[][..], &["--dry-run"]] {
        let o = resubmit(&dir, extra);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("nothing to resubmit"), "{}", text(&o));
        assert!(!dir.join("slurm").exists(), "{extra:?}");
        // Nor does a new array on complete results: its tasks would
        // compute their shards again.
        let o = slurm(&dir, extra);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("nothing to submit"), "{}", text(&o));
        assert!(!dir.join("slurm").exists(), "{extra:?}");
    }
    // Under a file: not a plan to make first.
    let file = tmp.path().join("afile");
    std::fs::write(&file, "x").unwrap();
    for d in [file.clone(), file.join("sub")] {
        let o = resubmit(&d, &[]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains("is not a directory"), "{}", text(&o));
    }
    // No plan and nothing done: refused, and nothing made.
    let fresh = tmp.path().join("fresh");
    let o = resubmit(&fresh, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("no recorded Slurm plan"), "{}", text(&o));
    assert!(!fresh.exists());
    // A plan, one shard done: the dry run lists the rest and their merge,
    // and changes nothing.
    let planned = tmp.path().join("planned");
    let p = planned.to_str().unwrap();
    let o = landshark(&["slurm", &spec, "--tasks", "4", "--out", p, "--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
    // The plan's count, not another, also before any shard is done.
    let mut args = vec!["slurm", &spec, "--tasks", "3", "--out", p];
    args.extend(["--resubmit-missing", "--dry-run"]);
    let o = landshark(&args);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("give --tasks 4"), "{}", text(&o));
    let o = landshark(&["sweep", &spec, "--out", p, "--shard", "0/4", "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let before = std::fs::read_dir(planned.join("slurm")).unwrap().count();
    let o = resubmit(&planned, &["--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(
        t.contains("--array=1-3")
            && t.contains("--dependency=afterok:$ARRAY")
            && t.contains("merge.sbatch"),
        "{t}"
    );
    assert_eq!(
        std::fs::read_dir(planned.join("slurm")).unwrap().count(),
        before
    );
}
