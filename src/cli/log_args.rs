//! Options shared by every command that reads a log (`--mapping`,
//! `--skip-bad-rows`), flattened into each command's clap `Args`.
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use rcv_est::io::mapping::Mapping;
use rcv_est::io::ReadOptions;

/// How to read logs.
#[derive(Debug, Clone, Args)]
pub struct LogReadArgs {
    /// Skip (and count in the warnings) rows or messages that do not parse.
    #[arg(long)]
    pub skip_bad_rows: bool,
    /// Column/topic mapping file (TOML) for logs whose file names, headers,
    /// units or topics differ from the SPEC's (see docs/mapping.md).
    #[arg(long, value_name = "FILE")]
    pub mapping: Option<PathBuf>,
    /// Refuse an NMEA or VBO reference (--truth) at its first bad or
    /// checksum-less GGA/RMC sentence or bad VBO row (by default it is
    /// skipped with a warning).
    #[arg(long)]
    pub strict_nmea: bool,
}

impl LogReadArgs {
    /// The library's read options (reads and checks the mapping file).
    pub fn to_read_options(&self) -> anyhow::Result<ReadOptions> {
        let mapping = match &self.mapping {
            Some(p) => Mapping::from_file(p).context("reading the --mapping file")?,
            None => Mapping::default(),
        };
        Ok(ReadOptions {
            skip_bad_rows: self.skip_bad_rows,
            mapping,
            strict_nmea: self.strict_nmea,
        })
    }
}
