//! `landshark status`: how far a sweep in DIR is, and `--resubmit-missing`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use landshark_sweep::status::{
    dir_status, shard_counts, DamagedChunks, DirStatus, FinalState, ShardState,
};
use landshark_sweep::{Grid, SweepSpec};
use serde_json::json;

use super::slurm::{
    array_list, on_path, print_submitted, shell_quote, submit, Layout, RecordedPlan, ARRAY_SCRIPT,
    RESUBMIT_ENV,
};
use crate::exit::input;

/// Exit status of `status` when the sweep is not complete yet.
pub const NOT_COMPLETE: u8 = crate::exit::status::NOT_COMPLETE;

/// Show what is done and what is missing in a sweep's output directory.
///
/// Lists the shards that are complete, running (or pending) in Slurm,
/// running on this machine (a run holds their lock: it is named, and no
/// second run is advised), in progress (chunks saved, no run working on
/// them: interrupted) and missing; the failed cells with the first
/// reasons; whether DIR/cells.parquet and DIR/map.parquet exist and
/// match DIR/sweep.toml; and, once they do, whether map.png and map.svg
/// are there (a run interrupted while drawing leaves them out). For a
/// `landshark slurm` run the missing shards are also given as an
/// --array= list, and squeue is asked about the recorded jobs.
///
/// Exit status: 0 when the sweep is complete (final files match the
/// spec), 5 when it is not complete yet (also when an interrupted run
/// left final files without their marker: `--resume` finishes it; and
/// while a run works in DIR, whatever it finds), 3 when a saved file is
/// damaged (the results, a shard, or a chunk, which `--resume` computes
/// again; the command is printed) or DIR/sweep.toml changed after the
/// results were made (how to restore it is printed), 2 when DIR holds no
/// sweep, its sweep.toml cannot be read or a file stands where its chunks
/// or shards go (then, as for every command, the error goes to stderr and
/// nothing to stdout, even with --json).
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The sweep's output directory.
    dir: PathBuf,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

/// True when DIR has shard files or saved chunks: work a new split would lose.
pub fn has_shards(dir: &Path) -> bool {
    !shard_counts(dir).is_empty()
        || std::fs::read_dir(dir.join(landshark_sweep::engine::CHUNKS_DIR))
            .is_ok_and(|mut d| d.next().is_some())
}

/// Array task id -> Slurm state (PENDING, RUNNING, ...) of the recorded
/// array jobs that squeue still knows; empty without squeue.
fn queued_tasks(plan: Option<&RecordedPlan>) -> BTreeMap<usize, String> {
    let mut out = BTreeMap::new();
    let Some(plan) = plan else { return out };
    if plan.array_jobs.is_empty() || !on_path("squeue") {
        return out;
    }
    let Ok(o) = Command::new("squeue")
        .args(["-h", "-r", "-o", "%i %T", "-j", &plan.array_jobs.join(",")])
        .output()
    else {
        return out;
    };
    for line in String::from_utf8_lossy(&o.stdout).lines() {
        let mut it = line.split_whitespace();
        let (Some(id), Some(state)) = (it.next(), it.next()) else {
            continue;
        };
        // "123_4" is task 4 of array job 123.
        let Some(task) = id.split_once('_').and_then(|(_, t)| t.parse().ok()) else {
            continue;
        };
        if !matches!(
            state,
            "COMPLETED"
                | "CANCELLED"
                | "FAILED"
                | "TIMEOUT"
                | "PREEMPTED"
                | "NODE_FAIL"
                | "OUT_OF_MEMORY"
                | "BOOT_FAIL"
                | "DEADLINE"
        ) {
            out.insert(task, state.to_string());
        }
    }
    out
}

/// The status of DIR, with the plan recorded there (if any) deciding the split.
pub fn read(dir: &Path) -> anyhow::Result<(DirStatus, Option<RecordedPlan>)> {
    super::refuse_file_as_dir(
        "",
        dir,
        "give the --out DIR of a `landshark sweep` or `landshark slurm` run",
    )?;
    // A file where the chunks or the shards go hides them: named (a run
    // refuses it too), not reported as damaged chunks to --resume.
    if let Some((p, _, what)) = landshark_sweep::layout::subdir_in_the_way(dir) {
        return Err(input(format!(
            "{} is not a directory, where landshark keeps its {what}; move it away",
            p.display()
        )));
    }
    let plan = RecordedPlan::read(dir)?;
    let status = dir_status(dir, plan.as_ref().map(|p| p.tasks))?;
    Ok((status, plan))
}

fn state_name(s: &ShardState, queued: Option<&String>, running: bool) -> String {
    match (s, queued) {
        (ShardState::Complete { .. }, _) => "complete".into(),
        _ if running => "running".into(),
        (_, Some(q)) => q.to_lowercase(),
        (ShardState::InProgress { .. }, None) => "in_progress".into(),
        (ShardState::Missing, None) => "missing".into(),
        (ShardState::Invalid(_), None) => "invalid".into(),
    }
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let (st, plan) = read(&args.dir)?;
    let queued = queued_tasks(plan.as_ref());
    let running = running_shards(&st);
    let whole = whole_run(&st).is_some();
    let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (shard, state) in &st.shards {
        groups
            .entry(state_name(
                state,
                queued.get(&shard.index),
                running.contains(&shard.index) || whole,
            ))
            .or_default()
            .push(shard.index);
    }
    // Missing = nothing will produce it without a new submission; a whole
    // run (or a merge) working now produces everything.
    let missing: Vec<usize> = st
        .incomplete()
        .into_iter()
        .filter(|i| !queued.contains_key(i) && !running.contains(i))
        .filter(|_| !whole)
        // Complete results under a changed spec file: nothing is to be
        // computed, the spec file to be put back (a submission of the
        // changed file would be refused, or with --force replace them).
        .filter(|_| !matches!(st.finals, FinalState::SpecChanged(_)))
        .collect();
    let dir = args.dir.display().to_string();
    if args.json {
        let finals = match &st.finals {
            FinalState::Absent => json!({"present": false, "matches_spec": false}),
            FinalState::Matches { .. } => json!({"present": true, "matches_spec": true}),
            FinalState::Unfinished(r) => {
                json!({"present": true, "matches_spec": false, "unfinished": true, "reason": r})
            }
            FinalState::Mismatch(d) => json!({
                "present": true, "matches_spec": false, "unfinished": false,
                "of_another_spec": d.of_another_spec, "reason": d.reason
            }),
            FinalState::SpecChanged(r) => json!({
                "present": true, "matches_spec": false, "unfinished": false,
                "spec_file_changed": true, "reason": r
            }),
        };
        let v = json!({
            "dir": dir,
            "name": st.spec.name,
            "spec_sha256": st.spec.hash(),
            "complete": st.complete(),
            "shards": st.count,
            "slurm": plan.as_ref().map(|p| json!({"array_jobs": p.array_jobs, "merge_jobs": p.merge_jobs})),
            "by_state": groups,
            "missing": missing,
            "missing_array": (!missing.is_empty()).then(|| array_list(&missing)),
            "invalid": st.shards.iter().filter_map(|(s, x)| match x {
                ShardState::Invalid(d) => Some(json!({"shard": s.index, "reason": d.reason})),
                _ => None,
            }).collect::<Vec<_>>(),
            "running": st.running.iter().map(|r| json!({
                "shard": r.shard.map(|s| s.to_string()),
                "who": r.who,
            })).collect::<Vec<_>>(),
            "damaged_chunks": damaged_chunks(&st),
            "damaged_chunks_of_another_spec": st.shards.iter().map(|(_, s)| match s {
                ShardState::InProgress { damaged: Some(d), .. } => d.of_another_spec,
                _ => 0,
            }).sum::<usize>(),
            "first_damaged_chunk": st.shards.iter().find_map(|(_, s)| match s {
                ShardState::InProgress { damaged: Some(d), .. } => Some(&d.first),
                _ => None,
            }),
            "failed_cells": st.failed_cells,
            "first_failures": st.first_failures.iter().map(|f| json!({"cell": f.cell, "reason": f.reason})).collect::<Vec<_>>(),
            "final_files": finals,
            "plots_missing": if st.complete() { missing_plots(&args.dir) } else { Vec::new() },
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_text(&st, plan.as_ref(), &groups, &missing, &dir);
    }
    let damaged = damaged_chunks(&st) > 0
        || matches!(
            st.finals,
            FinalState::Mismatch(_) | FinalState::SpecChanged(_)
        )
        || st
            .shards
            .iter()
            .any(|(_, s)| matches!(s, ShardState::Invalid(_)));
    // While a run works in DIR, what looks damaged may be a file it is
    // replacing this instant (a --force run): not complete, not corrupt.
    Ok(if st.complete() {
        ExitCode::SUCCESS
    } else if damaged && st.running.is_empty() {
        ExitCode::from(crate::exit::status::CORRUPT)
    } else {
        ExitCode::from(NOT_COMPLETE)
    })
}

/// Saved chunks that fail verification: how many, the first, and what
/// `--resume` does with them; chunks of another spec than DIR/sweep.toml
/// say that it may have changed under them.
fn print_damaged(damaged: Option<&DamagedChunks>, dir: &str, sharded: bool) {
    let Some(d) = damaged else {
        return;
    };
    // A resume recomputes damaged chunks but refuses another spec's.
    let resume = if d.of_another_spec == 0 {
        "; `--resume` computes them again"
    } else {
        ""
    };
    println!(
        "  {} saved chunk(s) cannot be trusted (first: {}){resume}",
        d.count, d.first
    );
    if d.of_another_spec > 0 {
        println!(
            "  {} of them are intact but were made from another spec than {dir}/sweep.toml",
            d.of_another_spec
        );
        if sharded {
            print_spec_copy_hint(dir, "they were saved");
        } else {
            println!(
                "  (if {dir}/sweep.toml changed since they were saved, run the spec they were made from instead: \
                 `landshark sweep SPEC --out {} --resume` writes it again, keeps the chunks that verify \
                 against it and computes the others again; `{}` discards them)",
                super::slurm::shell_quote(dir),
                super::sweep_again(Path::new(dir), "--force")
            );
        }
    }
}

/// Shard runs and `merge` take the spec in DIR/sweep.toml (and a whole
/// run does not restore it beside shards): outputs of another spec than
/// it may mean it changed, and copying the right spec over it mends that.
fn print_spec_copy_hint(dir: &str, when: &str) {
    println!(
        "  (if {dir}/sweep.toml changed since {when}, copy the spec they were made from over it instead: \
         `cp SPEC {}`; shard runs and merge take their spec from it)",
        super::slurm::shell_quote(&format!("{dir}/sweep.toml"))
    );
}

/// The plots of complete results that are not there as regular files (a
/// link, even to a file, is one that a run refuses to replace).
fn missing_plots(dir: &Path) -> Vec<&'static str> {
    landshark_sweep::engine::PLOT_FILES
        .into_iter()
        .filter(|p| !dir.join(p).symlink_metadata().is_ok_and(|m| m.is_file()))
        .collect()
}

/// Saved chunks that fail verification, over all shards.
fn damaged_chunks(st: &DirStatus) -> usize {
    st.shards
        .iter()
        .map(|(_, s)| match s {
            ShardState::InProgress {
                damaged: Some(d), ..
            } => d.count,
            _ => 0,
        })
        .sum()
}

/// The shards of this split that a run is computing now.
fn running_shards(st: &DirStatus) -> Vec<usize> {
    st.running
        .iter()
        .filter_map(|r| r.shard.filter(|s| s.count == st.count).map(|s| s.index))
        .collect()
}

/// True when a run holds the whole directory: a sweep without `--shard`,
/// or a merge.
fn whole_run(st: &DirStatus) -> Option<&str> {
    st.running
        .iter()
        .find(|r| r.shard.is_none())
        .map(|r| r.who.as_str())
}

fn print_text(
    st: &DirStatus,
    plan: Option<&RecordedPlan>,
    groups: &BTreeMap<String, Vec<usize>>,
    missing: &[usize],
    dir: &str,
) {
    let grid = Grid::new(&st.spec);
    println!(
        "sweep {} in {dir}: {} cells, {}",
        st.spec.name,
        grid.cells(),
        if st.count == 1 {
            "unsharded".to_string()
        } else {
            format!("{} shards", st.count)
        }
    );
    for r in &st.running {
        match r.shard {
            None => println!("  running now: {}", r.who),
            Some(s) => println!("  shard {s} running now: {}", r.who),
        }
    }
    if st.count > 1 && st.complete() {
        let there = st
            .shards
            .iter()
            .filter(|(_, s)| matches!(s, ShardState::Complete { .. }))
            .count();
        println!(
            "  the results are complete; the shard files there ({there} of {}) are no longer needed",
            st.count
        );
    } else if st.count > 1 {
        for (name, ids) in groups {
            println!("  {name}: {} ({})", ids.len(), array_list(ids));
        }
        for (s, x) in &st.shards {
            match x {
                ShardState::Invalid(d) => {
                    println!("  shard {} cannot be trusted: {}", s.index, d.reason);
                }
                ShardState::InProgress {
                    saved_chunks,
                    chunks,
                    damaged,
                } => {
                    println!(
                        "  shard {}: {saved_chunks} of {chunks} chunks saved",
                        s.index
                    );
                    print_damaged(damaged.as_ref(), dir, true);
                }
                _ => {}
            }
        }
    } else if let Some((
        _,
        ShardState::InProgress {
            saved_chunks,
            chunks,
            damaged,
        },
    )) = st.shards.first()
    {
        let foreign = damaged.as_ref().is_some_and(|d| d.of_another_spec > 0);
        if !st.running.is_empty() || foreign {
            // A resume refuses another spec's chunks: the advice on them
            // follows.
            println!("  in progress: {saved_chunks} of {chunks} chunks saved");
        } else {
            println!(
                "  in progress: {saved_chunks} of {chunks} chunks saved; finish with `{}`",
                super::sweep_again(Path::new(dir), "--resume")
            );
        }
        print_damaged(damaged.as_ref(), dir, false);
    }
    if st.failed_cells > 0 {
        let so_far = if st.complete() { "" } else { " so far" };
        println!("  failed cells: {}{so_far}; first:", st.failed_cells);
        for f in &st.first_failures {
            println!("    cell {}: {}", f.cell, f.reason);
        }
    } else {
        println!("  failed cells: 0");
    }
    match &st.finals {
        FinalState::Absent => println!("  final files: not written yet"),
        FinalState::Matches { .. } => {
            println!("  final files: {dir}/cells.parquet and map.parquet, match the spec");
        }
        FinalState::Unfinished(r) => println!("  final files: unfinished: {r}"),
        FinalState::Mismatch(d) => {
            println!("  final files: present but cannot be trusted: {}", d.reason);
        }
        FinalState::SpecChanged(r) => {
            println!("  final files: present, but the spec file changed after they were made: {r}");
        }
    }
    if st.complete() {
        let missing = missing_plots(Path::new(dir));
        // A directory or link where a plot goes is refused by a run, which
        // never replaces one: it has to go first.
        let in_the_way: Vec<&str> = missing
            .iter()
            .copied()
            .filter(|p| Path::new(dir).join(p).symlink_metadata().is_ok())
            .collect();
        if !in_the_way.is_empty() {
            let (is, it) = if in_the_way.len() == 1 {
                ("is not a regular file", "it")
            } else {
                ("are not regular files", "them")
            };
            println!(
                "  plots: {} {is} (a directory or a link); remove {it}, then `{}` draws the plots again",
                in_the_way.join(" and "),
                super::sweep_again(Path::new(dir), "")
            );
        } else if !missing.is_empty() {
            // Drawn from map.parquet after the results are complete: a
            // run interrupted then leaves them out, and a run again draws
            // them (the results are verified, not computed again).
            println!(
                "  plots: {} missing; `{}` draws them again",
                missing.join(" and "),
                super::sweep_again(Path::new(dir), "")
            );
        }
        println!("complete");
        return;
    }
    let again = |flags: &str| super::sweep_again(Path::new(dir), flags);
    if whole_run(st).is_some() {
        // Whatever it finds, the run working now mends or finishes it; a
        // second run would be refused while it holds the directory.
        println!(
            "a run is working in {dir} now: wait for it (`landshark status {dir}` again shows how far it is)"
        );
    } else if st.count == 1 && !st.running.is_empty() {
        println!(
            "shard runs are working in {dir} now: wait for them, then `landshark status {dir}` again"
        );
    } else if st.count == 1 {
        // One run makes everything: say which way to run it.
        let running = matches!(st.shards.first(), Some((_, ShardState::InProgress { .. })));
        match &st.finals {
            // Damaged, with saved chunks of this spec beside them: --resume
            // rebuilds them from those and keeps the chunks.
            FinalState::Mismatch(_)
                if landshark_sweep::engine::rebuildable(
                    Path::new(dir),
                    &st.spec,
                    landshark_sweep::Shard::WHOLE,
                ) =>
            {
                println!(
                    "rebuild them from the saved chunks: `{}` (`{}` would compute every chunk again)",
                    again("--resume"),
                    again("--force")
                );
            }
            FinalState::Mismatch(_) => println!("compute it again: `{}`", again("--force")),
            FinalState::SpecChanged(_) => println!(
                "to keep the results, run the spec they were made from: `landshark sweep SPEC --out {}` \
                 writes {}/sweep.toml again when they verify against it (their footer key landshark.spec \
                 holds that spec); `{}` would instead replace them with the changed file's",
                super::slurm::shell_quote(dir),
                dir,
                again("--force")
            ),
            FinalState::Unfinished(_) => println!("finish it: `{}`", again("--resume")),
            // The progress line above says how to finish it.
            _ if running => {}
            _ => println!("run it: `{}`", again("")),
        }
    } else if st.count > 1 && st.incomplete().is_empty() {
        println!(
            "all {} shards are done: run `landshark merge {dir}`",
            st.count
        );
    } else if !missing.is_empty() {
        println!(
            "missing shards: {}",
            missing
                .iter()
                .map(std::string::ToString::to_string)
                .collect::<Vec<_>>()
                .join(" ")
        );
        if let Some(p) = plan {
            println!(
                "  as a job array: --array={}\n  resubmit them (and a new merge) with: landshark slurm {dir}/sweep.toml --tasks {} --out {dir} --resubmit-missing",
                array_list(missing),
                p.tasks
            );
        } else {
            let invalid: Vec<usize> = st
                .shards
                .iter()
                .filter(|(s, x)| matches!(x, ShardState::Invalid(_)) && missing.contains(&s.index))
                .map(|(s, _)| s.index)
                .collect();
            if invalid.len() < missing.len() {
                println!(
                    "  run `{}` for each{}",
                    again(&format!("--shard I/{} --resume", st.count)),
                    if invalid.is_empty() {
                        ""
                    } else {
                        " of the others"
                    }
                );
            }
            let foreign = st
                .shards
                .iter()
                .any(|(_, s)| matches!(s, ShardState::Invalid(d) if d.of_another_spec));
            if foreign {
                print_spec_copy_hint(dir, "the shards were made");
            }
            for i in invalid {
                let shard = landshark_sweep::Shard {
                    index: i,
                    count: st.count,
                };
                if landshark_sweep::engine::rebuildable(Path::new(dir), &st.spec, shard) {
                    println!(
                        "  shard {i} is invalid: rebuild it from its saved chunks with `{}` (`{}` computes it all again)",
                        again(&format!("--shard {i}/{} --resume", st.count)),
                        again(&format!("--shard {i}/{} --force", st.count))
                    );
                } else {
                    println!(
                        "  shard {i} is invalid: compute it again with `{}`",
                        again(&format!("--shard {i}/{} --force", st.count))
                    );
                }
            }
        }
    }
    println!("not complete");
}

/// What `slurm` says instead of submitting anything for complete results.
pub(super) fn say_complete(dir: &Path, nothing_to: &str) {
    println!(
        "nothing to {nothing_to}: the sweep in {} is complete (cells.parquet and map.parquet match the spec). \
         To compute it again, use another --out DIR",
        dir.display()
    );
}

/// `landshark slurm SPEC --tasks N --resubmit-missing`.
pub fn resubmit_missing(
    spec: &SweepSpec,
    layout: &Layout,
    overrides: &[String],
    tasks: usize,
    plan: Option<RecordedPlan>,
    dry_run: bool,
) -> anyhow::Result<()> {
    let dir = &layout.dir;
    // A complete sweep has nothing to resubmit, whoever computed it (an
    // array, or one machine without a plan): said, and not an error, so
    // that a wrapper that resubmits until the sweep is done stops there.
    // `slurm` has checked that DIR's spec file is this spec.
    let st = dir_status(dir, plan.as_ref().map(|p| p.tasks));
    if st.as_ref().is_ok_and(DirStatus::complete) {
        say_complete(dir, "resubmit");
        return Ok(());
    }
    let Some(mut plan) = plan else {
        let not_a_dir = match std::fs::metadata(dir) {
            Ok(m) => !m.is_dir(),
            Err(e) => e.kind() == std::io::ErrorKind::NotADirectory,
        };
        if not_a_dir {
            return Err(input(format!(
                "--resubmit-missing: {} is not a directory (or lies under a file); give the --out DIR the sweep was submitted with",
                dir.display()
            )));
        }
        return Err(input(format!(
            "--resubmit-missing: {} has no recorded Slurm plan ({}); submit the sweep first with `landshark slurm SPEC --tasks {tasks} --out {}`",
            dir.display(),
            RecordedPlan::path(dir).display(),
            dir.display()
        )));
    };
    if plan.spec_sha256 != spec.hash() {
        return Err(input(format!(
            "--resubmit-missing: the plan in {} was made for another spec; give the spec in {}/sweep.toml",
            RecordedPlan::path(dir).display(),
            dir.display()
        )));
    }
    if plan.tasks != tasks {
        return Err(input(format!(
            "--resubmit-missing: the plan in {} is a {}-task array; give --tasks {} to finish it (or use another --out DIR for a {tasks}-task one)",
            RecordedPlan::path(dir).display(),
            plan.tasks,
            plan.tasks
        )));
    }
    let st = st?;
    let queued = queued_tasks(Some(&plan));
    let missing: Vec<usize> = st
        .incomplete()
        .into_iter()
        .filter(|i| !queued.contains_key(i))
        .collect();
    let array = layout.slurm_dir().join(ARRAY_SCRIPT);
    if missing.is_empty() && queued.is_empty() {
        return Err(input(format!(
            "--resubmit-missing: all {} shards of {} are done, only the merge is missing; run `landshark merge {}` \
             (or `sbatch {}`)",
            plan.tasks,
            dir.display(),
            dir.display(),
            layout.slurm_dir().join(super::slurm::MERGE_SCRIPT).display()
        )));
    }
    if missing.is_empty() {
        println!(
            "nothing to resubmit: the tasks of the missing shards ({}) are still queued or running in Slurm. Wait for them (`landshark status {}`)",
            array_list(&queued.keys().copied().collect::<Vec<_>>()),
            dir.display()
        );
        return Ok(());
    }
    let list = array_list(&missing);
    let mut array_args = vec![
        format!("--array={list}"),
        format!("--export=ALL,{RESUBMIT_ENV}=1"),
    ];
    array_args.extend(overrides.iter().cloned());
    array_args.push(array.to_string_lossy().into_owned());
    // The new merge also waits for tasks of earlier arrays still running.
    let still: Vec<String> = plan
        .array_jobs
        .iter()
        .filter(|_| !queued.is_empty())
        .cloned()
        .collect();
    if dry_run {
        let quoted = |args: &[String]| {
            args.iter()
                .map(|a| shell_quote(a))
                .collect::<Vec<_>>()
                .join(" ")
        };
        println!(
            "dry run: would resubmit shards {list} of {}:\n  ARRAY=$(sbatch --parsable {})",
            plan.tasks,
            quoted(&array_args)
        );
        if plan.tasks > 1 {
            let merge = layout.slurm_dir().join(super::slurm::MERGE_SCRIPT);
            println!(
                "  sbatch --parsable --dependency={} {}",
                super::slurm::merge_dependency("$ARRAY", &still),
                shell_quote(&merge.to_string_lossy())
            );
        }
        return Ok(());
    }
    // Only now, with something to submit, is DIR written to.
    super::slurm::require_sbatch()?;
    super::slurm::prepare_dir(layout)?;
    let (array_id, merge_id) = submit(layout, &array_args, &still, plan.tasks > 1)?;
    plan.array_jobs.push(array_id.clone());
    plan.merge_jobs.extend(merge_id.clone());
    plan.write(dir)?;
    print_submitted(layout, &array_id, merge_id.as_deref(), &list);
    Ok(())
}
