//! One module per subcommand.

pub mod completions;
pub mod man;
pub mod plan;
mod progress;
pub mod regions;
pub mod reproduce;
pub mod simulate;
pub mod slurm;
pub mod status;
pub mod stop;
pub mod sweep;

use std::path::Path;

use anyhow::Context;

use crate::exit::input;

/// Refuses `dir` when something other than a directory is there, naming
/// it (after `flag`, e.g. `"--out "`) and saying what to give instead; a
/// missing `dir` is fine, the command creates it.
pub fn refuse_file_as_dir(flag: &str, dir: &Path, fix: &str) -> anyhow::Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(input(format!(
            "{flag}{}: it is a file, not a directory; {fix}",
            dir.display()
        )));
    }
    Ok(())
}

/// Largest spec file read: specs are a few kilobytes; the bound keeps a
/// path such as /dev/zero from being read until memory runs out.
pub const MAX_SPEC_BYTES: u64 = 4 << 20;

/// Reads a spec file (at most [`MAX_SPEC_BYTES`]), naming it in the error.
pub fn read_spec(path: &Path) -> anyhow::Result<String> {
    use std::io::Read;
    let cannot =
        |e: &dyn std::fmt::Display| input(format!("cannot read spec {}: {e}", path.display()));
    let file = std::fs::File::open(path).map_err(|e| cannot(&e))?;
    let mut bytes = Vec::new();
    file.take(MAX_SPEC_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| cannot(&e))?;
    if bytes.len() as u64 > MAX_SPEC_BYTES {
        return Err(input(format!(
            "spec {} is larger than {} MiB, the most a spec may be; give a TOML spec file",
            path.display(),
            MAX_SPEC_BYTES >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|_| cannot(&"it is not UTF-8 text"))
}

/// Footer metadata shared by every file landshark writes.
pub fn base_metadata(command: &str, spec: &str) -> Vec<(String, String)> {
    vec![
        ("landshark.command".into(), command.into()),
        ("landshark.version".into(), env!("CARGO_PKG_VERSION").into()),
        ("landshark.spec".into(), spec.into()),
    ]
}

/// Creates the parent directory of an output file if needed.
pub fn ensure_parent(path: &Path) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create directory {}", dir.display()))?;
        }
    }
    Ok(())
}
