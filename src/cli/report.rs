//! `rcv-est report`: HTML/Markdown/JSON report. (Not built yet.)
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};

/// Options of `rcv-est report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// A fuse output folder, or a log to fuse first.
    pub input: std::path::PathBuf,
}

pub fn run(_args: ReportArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    anyhow::bail!("`rcv-est report` is not built yet")
}
