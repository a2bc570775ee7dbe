//! `landshark slurm`: a sweep as a Slurm job array plus a merge job, and
//! `--shard auto` for the tasks of that array.
//!
//! Everything a task needs lives in the output directory DIR, which must be
//! on a filesystem the compute nodes share: the spec copy `DIR/sweep.toml`,
//! the scripts and the recorded plan in `DIR/slurm/`, the logs in
//! `DIR/slurm/logs/`. The scripts call the binary by its absolute path.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context;
use landshark_store::atomic::write_bytes;
use landshark_sweep::engine::{write_spec_file, SPEC_FILE};
use landshark_sweep::{Grid, Shard, SweepSpec};
use serde_json::json;

use super::read_spec;
use crate::exit::input;

pub const SLURM_DIR: &str = "slurm";
pub const PLAN_FILE: &str = "plan.json";
pub const ARRAY_SCRIPT: &str = "array.sbatch";
pub const MERGE_SCRIPT: &str = "merge.sbatch";
/// Set (by `--resubmit-missing`) in the environment of a partial array:
/// its tasks take the shard count from the recorded plan.
pub const RESUBMIT_ENV: &str = "LANDSHARK_RESUBMIT";

/// Run a sweep as a Slurm job array, then merge it.
///
/// Writes DIR/slurm/array.sbatch (a job array --array=0-(N-1), each task
/// running `landshark sweep DIR/sweep.toml --out DIR --shard auto --resume`
/// with RAYON_NUM_THREADS=$SLURM_CPUS_PER_TASK) and DIR/slurm/merge.sbatch
/// (`landshark merge DIR`, after every task succeeded), submits both with
/// `sbatch --parsable`, and prints the job ids and how to follow them.
/// DIR (the binary too) must be on a filesystem the compute nodes share.
///
/// Choose N and --cpus-per-task with `landshark plan SPEC --shards N`.
/// A preempted or cancelled task resumes from its saved chunks when it
/// runs again; `landshark status DIR` shows what is missing and
/// `--resubmit-missing` submits just those tasks and a new merge.
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The sweep spec (TOML).
    spec: PathBuf,
    /// Number of array tasks (shards), from 1 to the number of cells.
    #[arg(long)]
    tasks: usize,
    /// Output directory, on a shared filesystem (default: [output] dir of the spec).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Slurm partition (sbatch --partition).
    #[arg(long)]
    partition: Option<String>,
    /// Time limit of each task (sbatch --time, e.g. 30, 2:00:00 or 1-12).
    #[arg(long)]
    time: Option<String>,
    /// Cores per task, the task's worker threads (sbatch --cpus-per-task;
    /// default 1).
    #[arg(long)]
    cpus_per_task: Option<usize>,
    /// Memory per task (sbatch --mem, e.g. 2G).
    #[arg(long)]
    mem: Option<String>,
    /// Account to charge (sbatch --account).
    #[arg(long)]
    account: Option<String>,
    /// Another sbatch option for both scripts, e.g. --sbatch-arg=--qos=short (repeatable).
    #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
    sbatch_args: Vec<String>,
    /// Write and print the scripts without submitting them.
    #[arg(long)]
    dry_run: bool,
    /// Submit only the tasks whose shards are missing, and a new merge job.
    ///
    /// Nothing to resubmit (the sweep is complete, or the missing tasks are still queued or
    /// running) is said and exits 0; DIR is written to only when something is submitted.
    #[arg(long)]
    resubmit_missing: bool,
}

/// The options both scripts carry.
#[derive(Debug, Clone, PartialEq)]
pub struct JobOptions {
    pub partition: Option<String>,
    pub time: Option<String>,
    pub cpus_per_task: usize,
    pub mem: Option<String>,
    pub account: Option<String>,
    pub extra: Vec<String>,
}

/// Checks a Slurm time limit: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or
/// D-HH:MM:SS, or UNLIMITED.
fn valid_time(t: &str) -> bool {
    let digits = |s: &str| !s.is_empty() && s.len() <= 6 && s.bytes().all(|b| b.is_ascii_digit());
    if t.eq_ignore_ascii_case("unlimited") || t.eq_ignore_ascii_case("infinite") {
        return true;
    }
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    if days.is_some_and(|d| !digits(d)) {
        return false;
    }
    let parts: Vec<&str> = rest.split(':').collect();
    parts.iter().all(|p| digits(p)) && parts.len() <= 3
}

fn valid_mem(m: &str) -> bool {
    let m = m
        .strip_suffix(['K', 'M', 'G', 'T', 'k', 'm', 'g', 't'])
        .unwrap_or(m);
    !m.is_empty() && m.bytes().all(|b| b.is_ascii_digit())
}

impl JobOptions {
    /// Refuses values sbatch would reject or that could not sit on one
    /// `#SBATCH` line, naming the option and the fix.
    pub fn validate(&self) -> Result<(), String> {
        let word = |name: &str, v: &Option<String>| -> Result<(), String> {
            match v {
                Some(s)
                    if s.is_empty()
                        || s.chars()
                            .any(|c| c.is_whitespace() || c == '\'' || c == '"') =>
                {
                    Err(format!(
                        "--{name} {s:?}: give one word without spaces or quotes"
                    ))
                }
                _ => Ok(()),
            }
        };
        word("partition", &self.partition)?;
        word("account", &self.account)?;
        if let Some(t) = &self.time {
            if !valid_time(t) {
                return Err(format!(
                    "--time {t:?}: give a Slurm time limit: minutes (30), HH:MM:SS (2:00:00) or D-HH[:MM[:SS]] (1-12)"
                ));
            }
        }
        if let Some(m) = &self.mem {
            if !valid_mem(m) {
                return Err(format!(
                    "--mem {m:?}: give a size in megabytes (4000) or with a unit K, M, G or T (4G)"
                ));
            }
        }
        let max = super::sweep::MAX_THREADS;
        if self.cpus_per_task == 0 {
            return Err("--cpus-per-task 0: give at least 1".into());
        }
        if self.cpus_per_task > max {
            // A task runs that many worker threads (RAYON_NUM_THREADS).
            return Err(format!(
                "--cpus-per-task {}: give at most {max}, as for `landshark sweep --threads`",
                self.cpus_per_task
            ));
        }
        for a in &self.extra {
            if !a.starts_with('-') || a.contains('\n') || a.contains('\r') {
                return Err(format!(
                    "--sbatch-arg {a:?}: give one sbatch option per --sbatch-arg, starting with - (e.g. --sbatch-arg=--qos=short)"
                ));
            }
            if let Some(why) = managed_option(a) {
                return Err(format!("--sbatch-arg {a:?}: {why}"));
            }
        }
        Ok(())
    }

    /// The options given on this command line, for a resubmission: on the
    /// sbatch command line they override the script's `#SBATCH` lines (a
    /// longer --time for tasks that timed out, another partition, ...).
    pub fn given(args: &Args) -> Vec<String> {
        let mut d = Vec::new();
        if let Some(c) = args.cpus_per_task {
            d.push(format!("--cpus-per-task={c}"));
        }
        for (name, v) in [
            ("partition", &args.partition),
            ("time", &args.time),
            ("mem", &args.mem),
            ("account", &args.account),
        ] {
            if let Some(v) = v {
                d.push(format!("--{name}={v}"));
            }
        }
        d.extend(args.sbatch_args.iter().cloned());
        d
    }

    fn directives(&self, cpus: usize) -> Vec<String> {
        let mut d = vec![format!("--cpus-per-task={cpus}")];
        if let Some(p) = &self.partition {
            d.push(format!("--partition={p}"));
        }
        if let Some(t) = &self.time {
            d.push(format!("--time={t}"));
        }
        if let Some(m) = &self.mem {
            d.push(format!("--mem={m}"));
        }
        if let Some(a) = &self.account {
            d.push(format!("--account={a}"));
        }
        d.extend(self.extra.iter().cloned());
        d
    }
}

/// A string as one shell word.
pub fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"/._-+=:,@%".contains(&b))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// The paths the scripts use, all absolute.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub binary: PathBuf,
    pub dir: PathBuf,
}

impl Layout {
    pub fn slurm_dir(&self) -> PathBuf {
        self.dir.join(SLURM_DIR)
    }
    pub fn logs(&self) -> PathBuf {
        self.slurm_dir().join("logs")
    }
    pub fn spec(&self) -> PathBuf {
        self.dir.join(SPEC_FILE)
    }
}

/// The sweep's name as a Slurm job name: letters, digits, `.`, `_` and `-`
/// as they are, anything else (a space would end the `#SBATCH` option) `_`.
fn job_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn sbatch_lines(options: &[String]) -> String {
    options.iter().map(|o| format!("#SBATCH {o}\n")).collect()
}

/// `DIR/slurm/array.sbatch`: task I of N computes shard I/N.
pub fn array_script(spec: &SweepSpec, tasks: usize, layout: &Layout, opts: &JobOptions) -> String {
    let mut o = vec![
        format!("--job-name=landshark-{}", job_name(&spec.name)),
        format!("--array=0-{}", tasks - 1),
        format!("--output={}/array-%A_%a.out", layout.logs().display()),
        // A requeued (preempted) task appends to its log instead of losing it.
        "--open-mode=append".to_string(),
    ];
    o.extend(opts.directives(opts.cpus_per_task));
    format!(
        "#!/bin/bash\n\
         # Written by `landshark slurm`: shard $SLURM_ARRAY_TASK_ID of {tasks} of sweep {name}\n\
         # (spec sha256 {hash}). Submit with `sbatch --parsable {script}`,\n\
         # or let `landshark slurm` do it. A task that is preempted, cancelled or\n\
         # times out resumes from its saved chunks when it runs again.\n\
         {lines}\
         set -euo pipefail\n\
         # One worker thread per allocated core.\n\
         export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-1}}\"\n\
         echo \"landshark: task ${{SLURM_ARRAY_TASK_ID:-?}} of job ${{SLURM_ARRAY_JOB_ID:-?}} on $(hostname) with ${{RAYON_NUM_THREADS}} threads\"\n\
         exec {bin} sweep {spec_file} --out {dir} --shard auto --resume --quiet\n",
        name = spec.name,
        hash = spec.hash(),
        script = shell_quote(&layout.slurm_dir().join(ARRAY_SCRIPT).to_string_lossy()),
        lines = sbatch_lines(&o),
        bin = shell_quote(&layout.binary.to_string_lossy()),
        spec_file = shell_quote(&layout.spec().to_string_lossy()),
        dir = shell_quote(&layout.dir.to_string_lossy()),
    )
}

/// `DIR/slurm/merge.sbatch`: joins the shards once every task succeeded
/// (the dependency is given at submission, when the array's id is known).
pub fn merge_script(spec: &SweepSpec, layout: &Layout, opts: &JobOptions) -> String {
    let mut o = vec![
        format!("--job-name=landshark-{}-merge", job_name(&spec.name)),
        format!("--output={}/merge-%j.out", layout.logs().display()),
        // Removed by Slurm when a task fails or is cancelled, instead of
        // waiting forever: `landshark slurm --resubmit-missing` submits a new one.
        "--kill-on-invalid-dep=yes".to_string(),
    ];
    o.extend(opts.directives(1));
    format!(
        "#!/bin/bash\n\
         # Written by `landshark slurm`: merges the shards of sweep {name} (spec\n\
         # sha256 {hash}) into {dir}/cells.parquet and map.parquet. Submitted with\n\
         # `sbatch --parsable --dependency=afterok:ARRAY_JOB_ID {script}`.\n\
         {lines}\
         set -euo pipefail\n\
         exec {bin} merge {dir_q}\n",
        name = spec.name,
        hash = spec.hash(),
        dir = layout.dir.display(),
        script = shell_quote(&layout.slurm_dir().join(MERGE_SCRIPT).to_string_lossy()),
        lines = sbatch_lines(&o),
        bin = shell_quote(&layout.binary.to_string_lossy()),
        dir_q = shell_quote(&layout.dir.to_string_lossy()),
    )
}

/// The plan recorded in `DIR/slurm/plan.json`: the task count the shards
/// of DIR are split into, and the jobs submitted for it.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedPlan {
    pub tasks: usize,
    pub spec_sha256: String,
    pub array_jobs: Vec<String>,
    pub merge_jobs: Vec<String>,
}

impl RecordedPlan {
    pub fn path(dir: &Path) -> PathBuf {
        dir.join(SLURM_DIR).join(PLAN_FILE)
    }

    /// The plan in DIR, if any; an unreadable plan is an error naming the file.
    pub fn read(dir: &Path) -> anyhow::Result<Option<Self>> {
        let path = Self::path(dir);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            // No plan where DIR, or DIR/slurm, is missing or not a directory.
            Err(e) if landshark_sweep::layout::absent(&e) => return Ok(None),
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
        };
        let bad = || {
            input(format!(
                "{} is not a plan written by `landshark slurm`; remove it and run `landshark slurm` again",
                path.display()
            ))
        };
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|_| bad())?;
        let ids = |k: &str| -> Vec<String> {
            v[k].as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|x| x.as_str().map(String::from))
                        .collect()
                })
                .unwrap_or_default()
        };
        Ok(Some(RecordedPlan {
            tasks: v["tasks"].as_u64().filter(|&n| n > 0).ok_or_else(bad)? as usize,
            spec_sha256: v["spec_sha256"].as_str().ok_or_else(bad)?.to_string(),
            array_jobs: ids("array_jobs"),
            merge_jobs: ids("merge_jobs"),
        }))
    }

    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let v = json!({
            "tasks": self.tasks,
            "spec_sha256": self.spec_sha256,
            "array_jobs": self.array_jobs,
            "merge_jobs": self.merge_jobs,
        });
        let path = Self::path(dir);
        write_bytes(
            &path,
            format!("{}\n", serde_json::to_string_pretty(&v)?).as_bytes(),
            true,
        )
        .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    }
}

/// The shard of this task of a Slurm job array (`--shard auto`), from the
/// task's environment and the plan recorded in DIR, if any.
pub fn auto_shard(
    env: &dyn Fn(&str) -> Option<String>,
    recorded: Option<usize>,
) -> Result<Shard, String> {
    let num = |name: &str| -> Result<Option<usize>, String> {
        match env(name) {
            None => Ok(None),
            Some(v) => v.trim().parse().map(Some).map_err(|_| {
                format!(
                    "--shard auto: {name}={v:?} is not a task number; is this a Slurm job array?"
                )
            }),
        }
    };
    let id = num("SLURM_ARRAY_TASK_ID")?.ok_or(
        "--shard auto reads SLURM_ARRAY_TASK_ID, which is not set: this is not a task of a Slurm job array. \
         Submit with `landshark slurm SPEC --tasks N`, or give the shard yourself with --shard I/N",
    )?;
    let count = num("SLURM_ARRAY_TASK_COUNT")?.ok_or(
        "--shard auto: SLURM_ARRAY_TASK_COUNT is not set (Slurm older than 17.11?); give --shard I/N instead",
    )?;
    let (min, max) = (num("SLURM_ARRAY_TASK_MIN")?, num("SLURM_ARRAY_TASK_MAX")?);
    if env(RESUBMIT_ENV).is_some() {
        // A resubmission of some tasks only: the split is the recorded one.
        let n = recorded.ok_or(
            "--shard auto: this is a resubmission but DIR/slurm/plan.json is missing; run `landshark slurm SPEC --tasks N --resubmit-missing` with the same --out",
        )?;
        if id >= n {
            return Err(format!(
                "--shard auto: task {id} is not a shard of the recorded plan of {n} tasks (DIR/slurm/plan.json); resubmit with --array ids below {n}"
            ));
        }
        return Ok(Shard {
            index: id,
            count: n,
        });
    }
    if let Some(m) = min.filter(|&m| m != 0) {
        return Err(format!(
            "--shard auto: the job array starts at {m}, but shards are numbered from 0: submit with --array=0-{}",
            count - 1
        ));
    }
    if let Some(m) = max.filter(|&m| m + 1 != count) {
        return Err(format!(
            "--shard auto: the job array has {count} tasks numbered up to {m}: submit a contiguous --array=0-{}",
            count - 1
        ));
    }
    if let Some(n) = recorded.filter(|&n| n != count) {
        return Err(format!(
            "--shard auto: the job array has {count} tasks but the plan recorded in DIR/slurm/plan.json has {n}: \
             submit with --array=0-{} (or run `landshark slurm SPEC --tasks {count}` on a fresh --out DIR)",
            n - 1
        ));
    }
    if id >= count {
        return Err(format!(
            "--shard auto: SLURM_ARRAY_TASK_ID {id} is not below SLURM_ARRAY_TASK_COUNT {count}"
        ));
    }
    Ok(Shard { index: id, count })
}

/// Ids as a Slurm `--array=` list with ranges: `0-2,5,7-8`.
pub fn array_list(ids: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            ids[i].to_string()
        } else {
            format!("{}-{}", ids[i], ids[j])
        });
        i = j + 1;
    }
    out.join(",")
}

/// An absolute form of `p` (without resolving symlinks: the path the user
/// gave is the one the nodes see).
fn absolute(p: &Path) -> anyhow::Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("cannot make {} absolute", p.display()))
}

/// Runs `sbatch --parsable ARGS` and returns the job id.
fn sbatch(args: &[String]) -> anyhow::Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .context("cannot run sbatch")?;
    if !out.status.success() {
        anyhow::bail!(
            "sbatch --parsable {} failed ({}): {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    // --parsable prints "jobid" or "jobid;cluster".
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        anyhow::bail!("sbatch --parsable printed {text:?}, not a job id");
    }
    Ok(id)
}

/// Refuses, with the way out, when there is no `sbatch` to submit with.
pub(super) fn require_sbatch() -> anyhow::Result<()> {
    if on_path("sbatch") {
        return Ok(());
    }
    Err(input(
        "sbatch is not on PATH: run `landshark slurm` on a Slurm login node (or load its module), \
         or pass --dry-run to write the scripts only",
    ))
}

pub fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|d| {
            let p = d.join(program);
            p.is_file()
                && std::fs::metadata(&p).is_ok_and(|m| {
                    use std::os::unix::fs::PermissionsExt;
                    m.permissions().mode() & 0o111 != 0
                })
        })
    })
}

/// Creates DIR/slurm/logs, turning "cannot" into the fix.
pub(super) fn prepare_dir(layout: &Layout) -> anyhow::Result<()> {
    std::fs::create_dir_all(layout.logs()).map_err(|e| {
        input(format!(
            "cannot create {}: {e}; give --out a directory you can write, on a filesystem the compute nodes share",
            layout.logs().display()
        ))
    })?;
    // create_dir_all succeeds on an existing read-only directory.
    let probe = layout.slurm_dir().join(".landshark-write-test");
    std::fs::write(&probe, b"").map_err(|e| {
        input(format!(
            "cannot write in {}: {e}; give --out a directory you can write",
            layout.slurm_dir().display()
        ))
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// The spec already in DIR must be this one: the shards there came from it.
fn check_spec_in_dir(dir: &Path, spec: &SweepSpec) -> anyhow::Result<()> {
    let path = dir.join(SPEC_FILE);
    // One that cannot be read is refused here, by name: slurm writes the
    // spec file before any task runs, so the tasks would never see it.
    let Some(text) = landshark_sweep::layout::dir_spec_text(dir)? else {
        // Outputs without a spec file: nothing says they are this spec's,
        // and the tasks (shard runs) would take them as they are.
        if let Some(what) = landshark_sweep::layout::outputs_in(dir) {
            return Err(landshark_sweep::SweepError::NoSpecFile {
                dir: dir.to_path_buf(),
                what,
                checked: false,
            }
            .into());
        }
        return Ok(());
    };
    let theirs = SweepSpec::parse(&text).map(|s| s.hash()).ok();
    if theirs.as_deref() != Some(spec.hash().as_str())
        || landshark_sweep::engine::results_of_another_spec(dir, spec)
    {
        return Err(input(format!(
            "{} holds another sweep spec ({}); the shards there belong to it. Use another --out DIR for this spec, \
             or remove {} to start over",
            dir.display(),
            path.display(),
            dir.display()
        )));
    }
    Ok(())
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let text = read_spec(&args.spec)?;
    let spec =
        SweepSpec::parse(&text).with_context(|| format!("invalid spec {}", args.spec.display()))?;
    let grid = Grid::new(&spec);
    if let Err(e) = landshark_sweep::plan::check_split(&grid, args.tasks) {
        return Err(input(format!(
            "--tasks {}: {e} (one shard per array task; see `landshark plan {} --shards N`)",
            args.tasks,
            args.spec.display()
        )));
    }
    let opts = JobOptions {
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task.unwrap_or(1),
        mem: args.mem.clone(),
        account: args.account.clone(),
        extra: args.sbatch_args.clone(),
    };
    opts.validate().map_err(input)?;
    let dir = match (&args.out, &spec.output_dir) {
        (Some(d), _) => d.clone(),
        (None, Some(d)) => PathBuf::from(d),
        (None, None) => {
            return Err(input(
                "give --out DIR (on a shared filesystem) or [output] dir in the spec",
            ))
        }
    };
    let dir = absolute(&dir)?;
    let bad = dir
        .to_string_lossy()
        .chars()
        .find(|c| c.is_whitespace() || "%'\"".contains(*c));
    if let Some(c) = bad {
        return Err(input(format!(
            "--out {}: Slurm cannot take {c:?} in the log paths of #SBATCH lines; choose a directory without spaces or %",
            dir.display()
        )));
    }
    if let Some(n) = landshark_sweep::status::other_splits(&dir, args.tasks).first() {
        // Shards made by `sweep --shard` have no plan.json to tell.
        return Err(input(format!(
            "{} holds finished shards of a {n}-task split, which a {}-task array cannot join; keep --tasks {n}, or use another --out DIR",
            dir.display(),
            args.tasks
        )));
    }
    let binary = std::env::current_exe().context("cannot find the landshark binary's own path")?;
    let layout = Layout {
        binary,
        dir: dir.clone(),
    };
    // Before anything is written into DIR.
    check_spec_in_dir(&dir, &spec)?;
    // A resubmission writes into DIR only when it submits.
    if !args.resubmit_missing {
        // Complete results need no array (its tasks would compute their
        // shards again): said, as `sweep` says it, and nothing written.
        if landshark_sweep::status::dir_status(&dir, None).is_ok_and(|st| st.complete()) {
            super::status::say_complete(&dir, "submit");
            return Ok(());
        }
        // Before anything is written into DIR: a refused submission leaves
        // it as it was. (A resubmission asks once it knows there is
        // something to submit.)
        if !args.dry_run {
            require_sbatch()?;
        }
        prepare_dir(&layout)?;
    }
    let recorded = RecordedPlan::read(&dir)?;
    if let Some(r) = &recorded {
        if r.tasks != args.tasks && super::status::has_shards(&dir) {
            return Err(input(format!(
                "{} holds shards of a {}-task split; keep --tasks {} (with --resubmit-missing to finish it), or use another --out DIR",
                dir.display(),
                r.tasks,
                r.tasks
            )));
        }
    }
    if args.resubmit_missing {
        return super::status::resubmit_missing(
            &spec,
            &layout,
            &JobOptions::given(&args),
            args.tasks,
            recorded,
            args.dry_run,
        );
    }
    write_spec_file(&dir, &spec)?;
    let array = layout.slurm_dir().join(ARRAY_SCRIPT);
    let merge = layout.slurm_dir().join(MERGE_SCRIPT);
    write_bytes(
        &array,
        array_script(&spec, args.tasks, &layout, &opts).as_bytes(),
        true,
    )?;
    write_bytes(&merge, merge_script(&spec, &layout, &opts).as_bytes(), true)?;
    let mut plan = match recorded {
        Some(r) if r.tasks == args.tasks => r,
        _ => RecordedPlan {
            tasks: args.tasks,
            spec_sha256: spec.hash(),
            array_jobs: vec![],
            merge_jobs: vec![],
        },
    };
    plan.write(&dir)?;
    let array_args = vec![array.to_string_lossy().into_owned()];
    if args.dry_run {
        for p in [&array, &merge] {
            println!("==> {} <==\n{}", p.display(), std::fs::read_to_string(p)?);
        }
        println!(
            "dry run: nothing submitted. To submit:\n  ARRAY=$(sbatch --parsable {})\n  sbatch --parsable --dependency=afterok:$ARRAY {}",
            shell_quote(&array.to_string_lossy()),
            shell_quote(&merge.to_string_lossy())
        );
        return Ok(());
    }
    let (array_id, merge_id) = submit(&layout, &array_args, &[], args.tasks > 1)?;
    plan.array_jobs.push(array_id.clone());
    plan.merge_jobs.extend(merge_id.clone());
    plan.write(&dir)?;
    print_submitted(
        &layout,
        &array_id,
        merge_id.as_deref(),
        &format!("0-{}", args.tasks - 1),
    );
    Ok(())
}

/// Submits the array (with `array_args`) and, with `merge`, a merge job
/// after it (and after `also_after`, jobs of an earlier array still
/// running). A single task writes the final files itself: no merge then.
pub fn submit(
    layout: &Layout,
    array_args: &[String],
    also_after: &[String],
    merge: bool,
) -> anyhow::Result<(String, Option<String>)> {
    // The caller has checked that sbatch is on PATH, before writing anything.
    let array_id = sbatch(array_args)?;
    if !merge {
        return Ok((array_id, None));
    }
    let dep = merge_dependency(&array_id, also_after);
    let merge = layout.slurm_dir().join(MERGE_SCRIPT);
    let merge_id = sbatch(&[format!("--dependency={dep}"), merge.to_string_lossy().into_owned()])
        .with_context(|| format!("the array job {array_id} was submitted, but its merge job was not; cancel it with `scancel {array_id}` or merge by hand with `landshark merge {}` when it is done", layout.dir.display()))?;
    Ok((array_id, Some(merge_id)))
}

/// The merge job's dependency: the array `array` succeeded, and the jobs
/// `also_after` (of an earlier array still running) ended.
pub(super) fn merge_dependency(array: &str, also_after: &[String]) -> String {
    std::iter::once(format!("afterok:{array}"))
        .chain(also_after.iter().map(|j| format!("afterany:{j}")))
        .collect::<Vec<_>>()
        .join(",")
}

pub fn print_submitted(layout: &Layout, array_id: &str, merge_id: Option<&str>, tasks: &str) {
    let dir = shell_quote(&layout.dir.to_string_lossy());
    let Some(merge_id) = merge_id else {
        println!(
            "submitted job {array_id} (one task: it writes {dir}/cells.parquet and map.parquet itself, no merge job)\n\
             follow it with:\n  squeue -j {array_id}\n  landshark status {dir}\n  tail -f {logs}/array-{array_id}_0.out",
            logs = layout.logs().display(),
        );
        return;
    };
    println!(
        "submitted array job {array_id} (tasks {tasks}) and merge job {merge_id} (after all of them succeed)\n\
         follow them with:\n  \
         squeue -j {array_id},{merge_id}\n  \
         landshark status {dir}\n  \
         tail -f {logs}/array-{array_id}_*.out\n\
         results: {dir}/cells.parquet and map.parquet once job {merge_id} is done",
        logs = layout.logs().display(),
    );
}

/// Why `arg`, an sbatch option, cannot be passed with `--sbatch-arg`:
/// landshark sets it itself (the array from --tasks, the merge job's
/// dependency on it, the logs it reads, the job names), or has a flag of
/// its own for it, which plan.json then records. `None` for any other.
fn managed_option(arg: &str) -> Option<String> {
    // "--name=v", "--name v", "-x v", "-xv", "-x=v"
    let name = if let Some(long) = arg.strip_prefix("--") {
        let end = long.find(['=', ' ']).unwrap_or(long.len());
        format!("--{}", &long[..end])
    } else {
        arg.chars().take(2).collect()
    };
    let why = match name.as_str() {
        "--array" | "-a" => "landshark makes the job array from --tasks (and --resubmit-missing picks its tasks)",
        "--dependency" | "-d" => "landshark makes the merge job depend on the array",
        "--output" | "-o" | "--error" | "-e" => "landshark writes each task's log to DIR/slurm/logs, where `status` looks",
        "--job-name" | "-J" => "landshark names the jobs after the sweep",
        "--wrap" => "landshark submits its own scripts",
        "--cpus-per-task" | "-c" => "use landshark's --cpus-per-task (each task runs that many threads, and plan.json records it)",
        "--partition" | "-p" => "use landshark's --partition",
        "--time" | "-t" => "use landshark's --time",
        "--mem" => "use landshark's --mem",
        "--account" | "-A" => "use landshark's --account",
        _ => return None,
    };
    Some(why.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn auto_shard_reads_the_array_and_refuses_what_it_cannot_trust() {
        let full = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "3"),
        ];
        assert_eq!(
            auto_shard(&env(&full), None),
            Ok(Shard { index: 2, count: 4 })
        );
        assert_eq!(
            auto_shard(&env(&full), Some(4)),
            Ok(Shard { index: 2, count: 4 })
        );
        let e = auto_shard(&env(&full), Some(8)).unwrap_err();
        assert!(e.contains("plan") && e.contains("--array=0-7"), "{e}");
        let e = auto_shard(&env(&[]), None).unwrap_err();
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID") && e.contains("--shard I/N"),
            "{e}"
        );
        let from_one = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "4"),
        ];
        let e = auto_shard(&env(&from_one), None).unwrap_err();
        assert!(
            e.contains("starts at 1") && e.contains("--array=0-3"),
            "{e}"
        );
        let gappy = [
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "5"),
        ];
        assert!(auto_shard(&env(&gappy), None)
            .unwrap_err()
            .contains("contiguous"));
        let junk = [
            ("SLURM_ARRAY_TASK_ID", "x"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
        ];
        assert!(auto_shard(&env(&junk), None)
            .unwrap_err()
            .contains("not a task number"));
        // A resubmission of tasks 1 and 3 of 4: the count is the plan's.
        let resub = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "3"),
            (RESUBMIT_ENV, "1"),
        ];
        assert_eq!(
            auto_shard(&env(&resub), Some(4)),
            Ok(Shard { index: 3, count: 4 })
        );
        assert!(auto_shard(&env(&resub), None)
            .unwrap_err()
            .contains("plan.json"));
        assert!(auto_shard(&env(&resub), Some(3))
            .unwrap_err()
            .contains("below 3"));
    }

    #[test]
    fn array_lists_compress_runs() {
        assert_eq!(array_list(&[0, 1, 2, 5, 7, 8]), "0-2,5,7-8");
        assert_eq!(array_list(&[3]), "3");
        assert_eq!(array_list(&[]), "");
    }

    #[test]
    fn job_options_are_checked_before_sbatch_sees_them() {
        let ok = JobOptions {
            partition: Some("short".into()),
            time: Some("1-02:00:00".into()),
            cpus_per_task: 4,
            mem: Some("4G".into()),
            account: None,
            extra: vec!["--qos=low".into()],
        };
        assert_eq!(ok.validate(), Ok(()));
        for t in ["30", "10:00", "2:00:00", "1-12", "1-12:30", "UNLIMITED"] {
            assert!(valid_time(t), "{t}");
        }
        for t in ["", "1h", "1:2:3:4", "-5", "a-1"] {
            assert!(!valid_time(t), "{t}");
        }
        let bad = |f: &dyn Fn(&mut JobOptions)| {
            let mut o = ok.clone();
            f(&mut o);
            o.validate().unwrap_err()
        };
        assert!(bad(&|o| o.time = Some("2h".into())).contains("--time"));
        assert!(bad(&|o| o.mem = Some("lots".into())).contains("--mem"));
        assert!(bad(&|o| o.partition = Some("a b".into())).contains("--partition"));
        assert!(bad(&|o| o.extra = vec!["qos=low".into()]).contains("--sbatch-arg"));
        for (arg, says) in [
            ("--array=0-5", "--tasks"),
            ("-a 0-5", "--tasks"),
            ("--cpus-per-task=8", "landshark's --cpus-per-task"),
            ("-c8", "landshark's --cpus-per-task"),
            ("--output=/x", "DIR/slurm/logs"),
            ("-e /x", "DIR/slurm/logs"),
            ("--dependency=afterok:1", "merge job"),
            ("--job-name=x", "names the jobs"),
            ("-A acct", "landshark's --account"),
            ("--time 10", "landshark's --time"),
        ] {
            let e = bad(&|o| o.extra = vec![arg.into()]);
            assert!(e.contains(says) && e.contains(arg), "{arg}: {e}");
        }
        // Options landshark leaves alone pass.
        for arg in [
            "--qos=short",
            "--constraint=avx2",
            "-q short",
            "--mail-type=END",
        ] {
            assert_eq!(managed_option(arg), None, "{arg}");
        }
        assert!(bad(&|o| o.cpus_per_task = 0).contains("at least 1"));
        assert!(bad(&|o| o.cpus_per_task = 100_000).contains("at most 1024"));
    }

    #[test]
    fn scripts_use_absolute_paths_and_the_array_shape() {
        let spec = SweepSpec::parse(
            "name = \"s\"\n[grid]\nmass_ratio = { values = [1.0] }\nlength_ratio = { values = [1.0, 2.0] }\n[gait]\namplitude = [0.5]\nomega = [2.0]\ncycles = 1\n",
        )
        .unwrap();
        let layout = Layout {
            binary: "/opt/bin/landshark".into(),
            dir: "/scratch/it's".into(),
        };
        let opts = JobOptions {
            partition: Some("p".into()),
            time: None,
            cpus_per_task: 3,
            mem: None,
            account: Some("acc".into()),
            extra: vec!["--qos=q".into()],
        };
        let a = array_script(&spec, 4, &layout, &opts);
        for want in [
            "#SBATCH --array=0-3\n",
            "#SBATCH --cpus-per-task=3\n",
            "#SBATCH --partition=p\n",
            "#SBATCH --account=acc\n",
            "#SBATCH --qos=q\n",
            "#SBATCH --output=/scratch/it's/slurm/logs/array-%A_%a.out\n",
            "RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"",
            "exec /opt/bin/landshark sweep '/scratch/it'\\''s/sweep.toml' --out '/scratch/it'\\''s' --shard auto --resume",
        ] {
            assert!(a.contains(want), "{want} not in\n{a}");
        }
        assert!(!a.contains("--time"));
        let m = merge_script(&spec, &layout, &opts);
        assert!(m.contains("#SBATCH --cpus-per-task=1\n"), "{m}");
        assert!(
            m.contains("exec /opt/bin/landshark merge '/scratch/it'\\''s'\n"),
            "{m}"
        );
        assert!(m.contains("--kill-on-invalid-dep=yes"));
        assert!(!m.contains("--array"));
    }

    /// A name with spaces or shell characters cannot end the `#SBATCH`
    /// option or reach a command line: the job name keeps only safe
    /// characters (and the spec refuses control characters, newlines too).
    #[test]
    fn a_job_name_is_one_safe_word() {
        assert_eq!(job_name("fig2"), "fig2");
        assert_eq!(job_name("my sweep; rm -rf ~"), "my_sweep__rm_-rf__");
        assert_eq!(job_name("Λ-map v1.2"), "_-map_v1.2");
        let spec = SweepSpec::parse(
            "name = \"a b$(x)\"\n[grid]\nmass_ratio = { values = [1.0] }\nlength_ratio = { values = [2.0] }\n[gait]\namplitude = [0.5]\nomega = [2.0]\ncycles = 1\n",
        )
        .unwrap();
        let layout = Layout {
            binary: "/b".into(),
            dir: "/d".into(),
        };
        let opts = JobOptions {
            partition: None,
            time: None,
            cpus_per_task: 1,
            mem: None,
            account: None,
            extra: vec![],
        };
        assert!(array_script(&spec, 2, &layout, &opts)
            .contains("#SBATCH --job-name=landshark-a_b__x_\n"));
        assert!(merge_script(&spec, &layout, &opts)
            .contains("#SBATCH --job-name=landshark-a_b__x_-merge\n"));
    }
}
