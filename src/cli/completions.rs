//! `rcv-est completions SHELL`: shell completion scripts.
use clap::{Args, CommandFactory};

use crate::cli::{Cli, GlobalArgs, Outcome};

/// Options of `rcv-est completions`.
#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell.
    pub shell: clap_complete::Shell,
}

pub fn run(args: CompletionsArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let mut cmd = Cli::command();
    clap_complete::generate(args.shell, &mut cmd, "rcv-est", &mut std::io::stdout());
    Ok(Outcome::Success)
}
