//! Options shared by every command that reads a log. Filled by the foundation issue.
use clap::Args;

use crate::io::ReadOptions;

/// How to read logs.
#[derive(Debug, Clone, Args)]
pub struct LogReadArgs {
    /// Skip (and count in the warnings) rows or messages that do not parse.
    #[arg(long)]
    pub skip_bad_rows: bool,
}

impl LogReadArgs {
    /// The library's read options.
    pub fn to_read_options(&self) -> anyhow::Result<ReadOptions> {
        Ok(ReadOptions {
            skip_bad_rows: self.skip_bad_rows,
            ..Default::default()
        })
    }
}
