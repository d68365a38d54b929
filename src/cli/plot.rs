//! `rcv-est plot`: PNG figures. (Not built yet.)
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};

/// Options of `rcv-est plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// estimates.csv to plot.
    pub est: std::path::PathBuf,
    /// Output directory.
    #[arg(short, long)]
    pub output: std::path::PathBuf,
}

pub fn run(_args: PlotArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    anyhow::bail!("`rcv-est plot` is not built yet")
}
