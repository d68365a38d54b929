//! `rcv-est tune`: fit the config noise parameters. (Not built yet.)
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};

/// Options of `rcv-est tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// A log.
    pub log: std::path::PathBuf,
}

pub fn run(_args: TuneArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    anyhow::bail!("`rcv-est tune` is not built yet")
}
