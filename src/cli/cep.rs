//! `rcv-est cep`: accuracy of trajectories against a reference. (Not built yet.)
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};

/// Options of `rcv-est cep`.
#[derive(Debug, Args)]
pub struct CepArgs {
    /// Reference trajectory (truth CSV, NMEA, VBO).
    #[arg(long)]
    pub truth: std::path::PathBuf,
    /// Trajectories to score (estimates.csv, gps.csv, MCAP).
    #[arg(required = true)]
    pub est: Vec<std::path::PathBuf>,
}

pub fn run(_args: CepArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    anyhow::bail!("`rcv-est cep` is not built yet")
}
