//! Column and topic mapping file (TOML): other headers, units and topics.
//! Filled by the foundation issue; the API below is the contract.
use std::path::Path;

use crate::error::Result;

/// Where and how to find one canonical column in a user's file.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnSpec {
    /// Header name in the user's file.
    pub name: String,
    /// Value in SPEC units = raw · scale + offset.
    pub scale: f64,
    /// See `scale`.
    pub offset: f64,
}

/// How to find the SPEC's files, columns and topics in a user's data.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mapping {}

impl Mapping {
    /// Reads a mapping TOML file.
    pub fn from_file(_path: &Path) -> Result<Self> {
        Ok(Mapping::default())
    }

    /// File name of a stream in a CSV log directory (default `<stream>.csv`).
    pub fn file(&self, stream: &str) -> String {
        format!("{stream}.csv")
    }

    /// MCAP topic of a stream (default `/<stream>`).
    pub fn topic(&self, stream: &str) -> String {
        format!("/{stream}")
    }

    /// Source column of canonical column `column` of `stream` (default: same name, unit scale).
    pub fn column(&self, _stream: &str, column: &str) -> ColumnSpec {
        ColumnSpec {
            name: column.to_string(),
            scale: 1.0,
            offset: 0.0,
        }
    }
}
