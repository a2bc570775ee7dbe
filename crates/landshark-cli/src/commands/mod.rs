//! One module per subcommand.

pub mod compare;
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
use landshark_spec::MAX_SPEC_BYTES;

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

/// Reads a spec file (at most [`MAX_SPEC_BYTES`]), naming it in the error.
pub fn read_spec(path: &Path) -> anyhow::Result<String> {
    let cannot =
        |e: &dyn std::fmt::Display| input(format!("cannot read spec {}: {e}", path.display()));
    let Some(bytes) =
        landshark_store::atomic::read_at_most(path, MAX_SPEC_BYTES).map_err(|e| cannot(&e))?
    else {
        return Err(input(format!(
            "spec {} is larger than {} MiB, the most a spec may be; give a TOML spec file",
            path.display(),
            MAX_SPEC_BYTES >> 20
        )));
    };
    String::from_utf8(bytes).map_err(|_| cannot(&"it is not UTF-8 text"))
}

/// Tells on stderr which temporaries of interrupted runs were removed.
pub fn note_removed_temporaries(paths: &[std::path::PathBuf]) {
    for p in paths {
        eprintln!(
            "note: removed {}, a temporary file left by an interrupted run",
            p.display()
        );
    }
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

/// The command that runs the sweep of `dir` again with `flags` (its spec is
/// `dir/sweep.toml`), as errors and `status` advise it.
pub fn sweep_again(dir: &std::path::Path, flags: &str) -> String {
    // Quoted for the shell, so that the advice runs as printed.
    let q = |p: &std::path::Path| slurm::shell_quote(&p.display().to_string());
    format!(
        "landshark sweep {} --out {} {flags}",
        q(&dir.join("sweep.toml")),
        q(dir)
    )
    .trim_end()
    .to_string()
}

/// A number for a reader: with a precision (`{:.6}`), fixed-point for
/// everyday sizes (0, or 1e-4 <= |x| < 1e7) and scientific beyond, so that
/// `x = 1e308` does not print 309 digits; without one, as
/// [`landshark_dynamics::Num`].
pub struct Short(pub f64);

impl std::fmt::Display for Short {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (x, num) = (self.0, landshark_dynamics::Num(self.0));
        match f.precision() {
            Some(p) if num.is_everyday() => write!(f, "{x:.p$}"),
            Some(p) => write!(f, "{x:.p$e}"),
            None => write!(f, "{num}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{sweep_again, Short};

    #[test]
    fn advised_commands_quote_paths_for_the_shell() {
        let dir = std::path::Path::new("/tmp/un fin");
        assert_eq!(
            sweep_again(dir, "--resume"),
            "landshark sweep '/tmp/un fin/sweep.toml' --out '/tmp/un fin' --resume"
        );
        assert_eq!(
            sweep_again(std::path::Path::new("results/fig2"), ""),
            "landshark sweep results/fig2/sweep.toml --out results/fig2"
        );
    }

    #[test]
    fn short_numbers_keep_everyday_sizes_fixed_and_the_rest_scientific() {
        assert_eq!(format!("{:.6}", Short(1.5)), "1.500000");
        assert_eq!(format!("{:.6}", Short(-0.25)), "-0.250000");
        assert_eq!(format!("{:.6}", Short(0.0)), "0.000000");
        assert_eq!(format!("{:.6}", Short(1e308)), "1.000000e308");
        assert_eq!(format!("{:.3}", Short(-2.5e-9)), "-2.500e-9");
        assert_eq!(format!("{}", Short(1e-300)), "1e-300");
        assert_eq!(format!("{}", Short(6.0)), "6");
    }
}
