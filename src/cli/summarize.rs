//! `rcv-est summarize`: merge summary.json files. (Not built yet.)
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};

/// Options of `rcv-est summarize`.
#[derive(Debug, Args)]
pub struct SummarizeArgs {
    /// fuse output folders (or their parent).
    #[arg(required = true)]
    pub dirs: Vec<std::path::PathBuf>,
}

pub fn run(_args: SummarizeArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    anyhow::bail!("`rcv-est summarize` is not built yet")
}
