//! `landshark man`: manual pages (roff), from the same clap definition that
//! parses the command line.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::Context;

/// Print the manual page landshark(1) to stdout, or write every page.
///
/// Without --dir, prints landshark(1) (read it with `landshark man | man -l -`).
/// With --dir DIR, writes landshark.1 and one page per command
/// (landshark-simulate.1, landshark-sweep.1, ...) into DIR, for example
/// ~/.local/share/man/man1.
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// Write all pages into this directory (created if needed) instead of
    /// printing landshark(1).
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
}

/// Every page: `(file name, roff text)`, landshark.1 first, then one per
/// command as `landshark-COMMAND.1` (clap names built subcommands so).
pub fn pages(cmd: clap::Command) -> anyhow::Result<Vec<(String, Vec<u8>)>> {
    let mut cmd = cmd.disable_help_subcommand(true);
    cmd.build();
    std::iter::once(&cmd)
        .chain(cmd.get_subcommands().filter(|s| !s.is_hide_set()))
        .map(|c| {
            // Every page comes from the landshark package, whatever command
            // it documents.
            let man = clap_mangen::Man::new(c.clone())
                .source(format!("landshark {}", env!("CARGO_PKG_VERSION")));
            let mut buf = Vec::new();
            man.render(&mut buf)
                .context("cannot render the manual page")?;
            Ok((man.get_filename(), buf))
        })
        .collect()
}

pub fn run(args: Args, cmd: clap::Command) -> anyhow::Result<()> {
    let pages = pages(cmd)?;
    let Some(dir) = args.dir else {
        let mut out = std::io::stdout().lock();
        return out
            .write_all(&pages[0].1)
            .and_then(|()| out.flush())
            .context("cannot write the manual page to stdout");
    };
    super::refuse_file_as_dir("--dir ", &dir, "give a directory")?;
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create directory {}", dir.display()))?;
    for (file, text) in &pages {
        let path = dir.join(file);
        landshark_store::atomic::write_bytes(&path, text, true)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("{}", path.display());
    }
    Ok(())
}
