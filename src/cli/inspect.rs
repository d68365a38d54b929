//! `rcv-est inspect`: what is in a log. (Not built yet.)
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};

/// Options of `rcv-est inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// A log: directory of CSV files or .mcap file.
    pub log: std::path::PathBuf,
}

pub fn run(_args: InspectArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    anyhow::bail!("`rcv-est inspect` is not built yet")
}
