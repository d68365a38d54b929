//! `rcv-est fuse`: run the estimator. (Not built yet.)
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};

/// Options of `rcv-est fuse`.
#[derive(Debug, Args)]
pub struct FuseArgs {
    /// Logs: directories of CSV files or .mcap files.
    #[arg(required = true)]
    pub logs: Vec<std::path::PathBuf>,
}

pub fn run(_args: FuseArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    anyhow::bail!("`rcv-est fuse` is not built yet")
}
