//! One module per subcommand.

pub mod completions;
pub mod man;
mod progress;
pub mod regions;
pub mod reproduce;
pub mod simulate;
pub mod stop;
pub mod sweep;

use std::path::Path;

use anyhow::Context;

use crate::exit::input;

/// Reads a spec file, naming it in the error.
pub fn read_spec(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path)
        .map_err(|e| input(format!("cannot read spec {}: {e}", path.display())))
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
