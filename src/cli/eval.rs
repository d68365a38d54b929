//! `rcv-est eval`: accuracy evaluation over simulated manoeuvres and sample logs. (Not built yet.)
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};

/// Options of `rcv-est eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {}

pub fn run(_args: EvalArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    anyhow::bail!("`rcv-est eval` is not built yet")
}
