//! `rcv-est completions SHELL`: shell completion scripts, printed to stdout;
//! `rcv-est completions --dir DIR` writes the bash, zsh and fish scripts
//! (committed under `completions/`, regenerated with
//! `cargo run -- completions --dir completions/`).
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, CommandFactory};
use clap_complete::Shell;

use crate::cli::{Cli, GlobalArgs, Outcome};

/// Options of `rcv-est completions`.
#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell whose script to print.
    #[arg(required_unless_present = "dir")]
    pub shell: Option<Shell>,
    /// Write the bash, zsh and fish scripts into DIR instead (for packaging).
    #[arg(long, value_name = "DIR", conflicts_with = "shell")]
    pub dir: Option<PathBuf>,
}

/// The shells whose scripts are committed under `completions/`.
pub const SHELLS: [Shell; 3] = [Shell::Bash, Shell::Zsh, Shell::Fish];

pub fn run(args: CompletionsArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    match (args.shell, args.dir) {
        (_, Some(dir)) => {
            write_completions(&dir)?;
        }
        (Some(shell), None) => {
            let mut cmd = Cli::command();
            clap_complete::generate(shell, &mut cmd, "rcv-est", &mut std::io::stdout());
        }
        (None, None) => anyhow::bail!("give a SHELL or --dir DIR"),
    }
    Ok(Outcome::Success)
}

/// Writes `rcv-est.bash`, `_rcv-est` (zsh) and `rcv-est.fish` into `dir`.
pub fn write_completions(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut cmd = Cli::command();
    SHELLS
        .iter()
        .map(|s| {
            clap_complete::generate_to(*s, &mut cmd, "rcv-est", dir)
                .with_context(|| format!("writing the {s} completions into {}", dir.display()))
        })
        .collect()
}
