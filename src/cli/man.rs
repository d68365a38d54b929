//! `rcv-est man DIR` (hidden): writes one man page per subcommand, for
//! packaging. The pages are committed under `man/` and regenerated with
//! `cargo run -- man man/`; a test fails when they are stale.
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, CommandFactory};

use crate::cli::{Cli, GlobalArgs, Outcome};

/// Options of `rcv-est man`.
#[derive(Debug, Args)]
pub struct ManArgs {
    /// Directory to write the pages into (created if needed; pages there are replaced).
    pub dir: PathBuf,
}

pub fn run(args: ManArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    write_man_pages(&args.dir)?;
    Ok(Outcome::Success)
}

/// Writes `rcv-est.1` and `rcv-est-SUB.1` into `dir`.
pub fn write_man_pages(dir: &std::path::Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    clap_mangen::generate_to(Cli::command(), dir)
        .with_context(|| format!("writing man pages into {}", dir.display()))?;
    Ok(())
}
