//! Turning errors into one readable paragraph, the advice that gets past
//! them, and an exit status.
//!
//! The library crates return typed errors that say what is in the way; the
//! options that get past it (`--force`, `--resume`, `--out`) are named here.

use std::borrow::Cow;
use std::process::ExitCode;

use landshark_store::StoreError;
use landshark_sweep::SweepError;

/// Exit statuses of `landshark` (also in `landshark --help` and the README).
pub mod status {
    /// The input is at fault: spec, arguments, or an output in the way.
    pub const INPUT: u8 = 2;
    /// The computation or the file system failed (a full disk, an I/O
    /// error), or every cell of a sweep failed.
    pub const FAILED: u8 = 1;
    /// A saved file (results, shard or chunk marker) failed verification.
    pub const CORRUPT: u8 = 3;
    /// Another landshark run holds the output directory.
    pub const LOCKED: u8 = 4;
    /// `landshark status`: the sweep is not complete yet (nothing damaged).
    pub const NOT_COMPLETE: u8 = 5;
    /// `landshark compare`: the maps differ.
    pub const DIFFER: u8 = 6;
    /// Interrupted by SIGINT, SIGTERM or SIGHUP (its temporaries removed).
    pub const INTERRUPTED: u8 = 130;
    /// The reader of stdout or stderr went away (`| head`): 128 + SIGPIPE,
    /// the status a classic Unix tool dies with there.
    pub const CLOSED_PIPE: u8 = 141;
    /// Stopped by the test-only hook `LANDSHARK_TEST_STOP_AT`.
    pub const TEST_STOP: u8 = 86;
}

/// An error the user can fix by changing the input.
#[derive(Debug)]
pub struct InputError(pub String);

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

pub fn input(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(InputError(msg.into()))
}

/// Every cell of a sweep failed: the files are written, but hold no result.
#[derive(Debug)]
pub struct AllFailed(pub String);

impl std::fmt::Display for AllFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for AllFailed {}

/// How to compute again a saved file that failed verification: the command
/// that replaces it, which depends on what the file is.
fn recompute_advice(path: &std::path::Path) -> Cow<'static, str> {
    use crate::commands::sweep_again;
    use landshark_sweep::engine::rebuildable_in;
    use landshark_sweep::layout::{role, Role};
    let advice = match role(path) {
        Role::Shard { dir, shard } if rebuildable_in(&dir, shard) => format!(
            "; nothing was written from it. `{}` rebuilds the shard from its saved chunks \
             (`{}` computes it all again)",
            sweep_again(&dir, &format!("--shard {shard} --resume")),
            sweep_again(&dir, &format!("--shard {shard} --force"))
        ),
        Role::Shard { dir, shard } => format!(
            "; nothing was written from it. Compute the shard again: `{}`",
            sweep_again(&dir, &format!("--shard {shard} --force"))
        ),
        Role::Chunk { dir } => format!(
            "; nothing was written from it. `--resume` computes such a chunk again (`{}`)",
            sweep_again(&dir, "--resume")
        ),
        Role::Results { dir }
            if path.file_name()
                == Some(std::ffi::OsStr::new(landshark_sweep::layout::SPEC_FILE)) =>
        {
            format!(
                "; nothing was written from it. It changed after the results were made: to keep \
                 them, run the spec they were made from (`landshark sweep SPEC --out {}` writes it \
                 again); to replace them with this file's: `{}`",
                crate::commands::slurm::shell_quote(&dir.display().to_string()),
                sweep_again(&dir, "--force")
            )
        }
        Role::Results { dir } if rebuildable_in(&dir, landshark_sweep::Shard::WHOLE) => {
            format!(
                "; nothing was written from it. `{}` rebuilds the results from the saved chunks \
             (`{}` computes the sweep all again)",
                sweep_again(&dir, "--resume"),
                sweep_again(&dir, "--force")
            )
        }
        Role::Results { dir } => format!(
            "; nothing was written from it. Compute the sweep again: `{}`",
            sweep_again(&dir, "--force")
        ),
    };
    Cow::Owned(advice)
}

/// The status and the advice for one error of the chain.
fn classify(c: &(dyn std::error::Error + 'static)) -> Option<(u8, Cow<'static, str>)> {
    if let Some(SweepError::Corrupt { path, .. }) = c.downcast_ref::<SweepError>() {
        return Some((status::CORRUPT, recompute_advice(path)));
    }
    classify_fixed(c).map(|(code, advice)| (code, Cow::Borrowed(advice)))
}

/// [`classify`] where the advice does not depend on the error's fields.
fn classify_fixed(c: &(dyn std::error::Error + 'static)) -> Option<(u8, &'static str)> {
    use status::*;
    if c.is::<InputError>() || c.is::<landshark_spec::SpecError>() {
        return Some((INPUT, ""));
    }
    if c.is::<AllFailed>() {
        return Some((FAILED, ""));
    }
    if let Some(e) = c.downcast_ref::<SweepError>() {
        return Some(match e {
            SweepError::Spec(_)
            | SweepError::Merge(_)
            | SweepError::Point { .. }
            | SweepError::Compare { .. }
            | SweepError::SpecFile { .. } => (INPUT, ""),
            SweepError::BadSpecFile { .. } | SweepError::NoSpecFile { .. } => (
                INPUT,
                "; to keep the outputs, copy the spec they were made from to DIR/sweep.toml (shard runs \
                 and merge read it), or run it whole (`landshark sweep SPEC --out DIR`, with --resume for \
                 saved chunks), which writes it again when they all verify against it; else use another \
                 --out DIR, or pass --force to replace them",
            ),
            SweepError::NoShards { .. } => (
                INPUT,
                "; run `landshark sweep SPEC --out DIR --shard I/N` for I = 0..N-1 first",
            ),
            SweepError::MissingShards { .. } => (
                INPUT,
                "; run `landshark sweep SPEC --out DIR --shard I/N --resume` for each (--resume finishes \
                 a shard with saved chunks, and starts one with none)",
            ),
            SweepError::Label { .. } | SweepError::NoSpec { .. } => (CORRUPT, ""),
            SweepError::Split { .. } | SweepError::OtherSplit { .. } => (INPUT, ""),
            SweepError::OutDir { .. } => (INPUT, "; give --out a directory you can write"),
            SweepError::NoSweep { .. } => (
                INPUT,
                "; give the --out DIR of a `landshark sweep` or `landshark slurm` run",
            ),
            SweepError::OtherSpec { .. } => (
                INPUT,
                "; use another --out DIR, or pass --force to replace them",
            ),
            SweepError::Interrupted { .. } => (
                INPUT,
                "; pass --resume to finish that run, or --force to start over",
            ),
            SweepError::Unfinished { .. } => (
                INPUT,
                "; pass --resume to finish it from its saved chunks, or --force to start over",
            ),
            SweepError::Corrupt { .. } => (CORRUPT, ""),
            SweepError::Locked { .. } => {
                (LOCKED, "; wait until it finishes, or use another --out DIR")
            }
            SweepError::Store(s) => return classify_fixed(s),
            SweepError::Io { .. } => (FAILED, ""),
        });
    }
    if let Some(e) = c.downcast_ref::<StoreError>() {
        return Some(match e {
            StoreError::Exists { .. } => (INPUT, "; pass --force to overwrite it"),
            StoreError::NotRegular { .. } | StoreError::NoDirectory { .. } => (INPUT, ""),
            StoreError::Corrupt { .. } => (CORRUPT, ""),
            StoreError::Locked { .. } => (LOCKED, "; wait until it finishes"),
            _ => (FAILED, ""),
        });
    }
    None
}

pub fn report(e: &anyhow::Error) -> ExitCode {
    let closed = |c: &(dyn std::error::Error + 'static)| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    };
    if e.chain().any(closed) {
        return closed_pipe();
    }
    let mut msg = format!("error: {e}");
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(&format!(": {c}"));
        }
    }
    let (code, advice) = e
        .chain()
        .find_map(classify)
        .unwrap_or((status::FAILED, Cow::Borrowed("")));
    eprintln!("{msg}{advice}");
    ExitCode::from(code)
}

/// What an interruption prints: what is saved and how to go on, which
/// changes as a run goes on ([`set_interrupt_note`]).
static INTERRUPT_NOTE: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

/// A note that replaces [`INTERRUPT_NOTE`] once its file exists: a marker
/// is in place (renamed) a little before the run can say so, while its
/// directory is synced.
static INTERRUPT_NOTE_ONCE: std::sync::Mutex<Option<(std::path::PathBuf, String)>> =
    std::sync::Mutex::new(None);

/// Removes this process's temporaries and exits on SIGINT, SIGTERM or
/// SIGHUP; `note` is printed first.
pub fn on_interrupt(note: String) {
    set_interrupt_note(note);
    let _ = ctrlc::set_handler(|| interrupted());
}

/// What a signal does: the temporaries removed, the note, status 130.
fn interrupted() -> ! {
    landshark_store::atomic::remove_live_temporaries();
    let once = INTERRUPT_NOTE_ONCE
        .lock()
        .ok()
        .and_then(|o| o.clone())
        .filter(|(file, _)| file.exists());
    let note = match once {
        Some((_, note)) => note,
        None => INTERRUPT_NOTE.lock().map(|n| n.clone()).unwrap_or_default(),
    };
    if !note.is_empty() {
        eprintln!("\n{note}");
    }
    std::process::exit(i32::from(status::INTERRUPTED));
}

/// Replaces what an interruption prints from now on.
pub fn set_interrupt_note(note: String) {
    if let Ok(mut n) = INTERRUPT_NOTE.lock() {
        *n = note;
    }
}

/// What an interruption prints instead once `file` exists.
pub fn set_interrupt_note_once(file: std::path::PathBuf, note: String) {
    if let Ok(mut n) = INTERRUPT_NOTE_ONCE.lock() {
        *n = Some((file, note));
    }
}

/// What the standard library's `print!` family panics with when a write to
/// stdout or stderr fails: for a reader that has gone away (`landshark plan
/// ... | head -1`), that is `Broken pipe`.
fn closed_pipe_message(payload: &(dyn std::any::Any + Send)) -> Option<&str> {
    let text = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())?;
    let printing = text.starts_with("failed printing to stdout")
        || text.starts_with("failed printing to stderr");
    (printing && text.contains("Broken pipe")).then_some(text)
}

/// True for the panic of a print to a closed pipe.
pub fn is_closed_pipe(payload: &(dyn std::any::Any + Send)) -> bool {
    closed_pipe_message(payload).is_some()
}

/// Keeps the panic hook quiet for a print to a closed pipe (`main` turns
/// that panic into [`closed_pipe`]); any other panic is reported as usual.
pub fn quiet_on_closed_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !is_closed_pipe(info.payload()) {
            default(info);
        }
    }));
}

/// The exit of a run whose reader closed the pipe (`| head -1`): nothing
/// is printed, the pipe being gone, and the status is 128 + SIGPIPE, as for
/// `cat` or `grep`, so that a script with `set -o pipefail` knows the
/// output was cut short. Files are written before the lines that report
/// them, so those already reported are complete; this process's
/// temporaries are removed.
pub fn closed_pipe() -> ExitCode {
    landshark_store::atomic::remove_live_temporaries();
    ExitCode::from(status::CLOSED_PIPE)
}

/// The environment variable of the test-only stop hook.
pub const TEST_STOP_VAR: &str = "LANDSHARK_TEST_STOP_AT";

/// Test-only: exits at once, as a kill -9 would (no cleanup), when
/// `LANDSHARK_TEST_STOP_AT` names `stage`, or as a SIGTERM would when it
/// names `interrupt:STAGE`. Lets tests interrupt a run at a chosen instant
/// of its final assembly, deterministically.
pub fn test_stop(stage: &str) {
    let Some(v) = std::env::var_os(TEST_STOP_VAR) else {
        return;
    };
    if v == stage {
        std::process::exit(i32::from(status::TEST_STOP));
    }
    if v.to_str().and_then(|v| v.strip_prefix("interrupt:")) == Some(stage) {
        interrupted();
    }
}
