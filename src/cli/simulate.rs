//! `rcv-est simulate`: simulated logs. (Not built yet.)
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};

/// Options of `rcv-est simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Manoeuvre: straight-uturn, slalom or circle.
    #[arg(long)]
    pub scenario: String,
    /// Output directory.
    #[arg(short, long)]
    pub output: std::path::PathBuf,
}

pub fn run(_args: SimulateArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    anyhow::bail!("`rcv-est simulate` is not built yet")
}
