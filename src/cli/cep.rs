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

/// The accuracy blocks of `fuse --truth`: (estimate, raw GPS) against the reference.
pub fn score_for_fuse(
    _truth: &std::path::Path,
    _estimates: &std::path::Path,
    _log: &crate::log::Log,
) -> crate::Result<(serde_json::Value, Option<serde_json::Value>)> {
    Err(crate::Error::Other(
        "`fuse --truth` needs the cep metrics, not built yet".into(),
    ))
}
