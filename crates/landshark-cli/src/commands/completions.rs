//! `landshark completions`: a shell completion script, from the same clap
//! definition that parses the command line, so it cannot drift from it.

use std::io::Write as _;

use anyhow::Context;
use clap_complete::Shell;

/// Print a shell completion script to stdout.
///
/// Install it where your shell looks for completions, for example:
///   landshark completions bash > ~/.local/share/bash-completion/completions/landshark
///   landshark completions zsh  > ~/.zfunc/_landshark   # with fpath+=~/.zfunc
///   landshark completions fish > ~/.config/fish/completions/landshark.fish
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The shell to complete for.
    #[arg(value_enum)]
    shell: Shell,
}

/// The completion script for `shell`, as bytes.
pub fn script(shell: Shell, mut cmd: clap::Command) -> Vec<u8> {
    let name = cmd.get_name().to_string();
    let mut buf = Vec::new();
    clap_complete::generate(shell, &mut cmd, name, &mut buf);
    buf
}

pub fn run(args: Args, cmd: clap::Command) -> anyhow::Result<()> {
    let buf = script(args.shell, cmd);
    let mut out = std::io::stdout().lock();
    out.write_all(&buf)
        .and_then(|()| out.flush())
        .context("cannot write the completion script to stdout")
}
