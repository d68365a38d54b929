//! The library's typed errors.
//!
//! Every error that comes from a file names the file and, where it has one,
//! the line (CSV, NMEA, VBO), the byte offset (MCAP) and the field. The
//! binary wraps these with `anyhow` context and prints the whole chain.
use std::path::PathBuf;

/// Result alias of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What can go wrong when reading inputs or writing outputs.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused a read or write.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A required file is not there.
    #[error("{path}: file not found")]
    MissingFile { path: PathBuf },
    /// A required column (CSV) or field (JSON message) is absent; `found`:
    /// the CSV header's names (empty for a JSON message), listed in the
    /// message with the way to map another name.
    #[error("{path}: missing column `{column}`{}", found_columns(found))]
    MissingColumn {
        path: PathBuf,
        column: String,
        found: Vec<String>,
    },
    /// A cell that does not parse or holds a value that is not allowed.
    #[error("{path}:{line}: column `{column}`: {message}")]
    BadCell {
        path: PathBuf,
        line: u64,
        column: String,
        message: String,
    },
    /// A row with a structural problem (wrong number of fields, ...).
    #[error("{path}:{line}: {message}")]
    BadRow {
        path: PathBuf,
        line: u64,
        message: String,
    },
    /// A file with no data rows.
    #[error("{path}: no data rows")]
    Empty { path: PathBuf },
    /// Timestamps that go backwards.
    #[error("{path}:{line}: column `t`: time goes backwards ({t} s after {previous} s)")]
    TimeBackwards {
        path: PathBuf,
        line: u64,
        previous: f64,
        t: f64,
    },
    /// A mapping, vehicle or config file that does not parse.
    #[error("{path}: {message}")]
    BadConfig { path: PathBuf, message: String },
    /// An MCAP file that cannot be read at some byte offset.
    #[error("{path}: byte offset {offset}: {message}")]
    Mcap {
        path: PathBuf,
        offset: u64,
        message: String,
    },
    /// A log that is readable but cannot be used as a whole (streams that do
    /// not overlap in time, a stream missing that the estimator needs, ...).
    #[error("{path}: {message}")]
    BadLog { path: PathBuf, message: String },
    /// An output that exists and `--force` was not given.
    #[error("{path}: exists already (use --force to overwrite)")]
    OutputExists { path: PathBuf },
    /// An output file not written because the process was interrupted by
    /// a signal (the binary exits 128 + `signal`).
    #[error("{path}: not written: interrupted by signal {signal}")]
    Interrupted { path: PathBuf, signal: i32 },
    /// An output that could not be encoded (MCAP, GeoJSON, ...).
    #[error("{path}: {message}")]
    Encode { path: PathBuf, message: String },
    /// A value that could not be serialised (JSON, CSV text) before writing.
    #[error("{0}")]
    Serialize(String),
    /// Settings of a command that cannot be used (an unknown tuning
    /// parameter, search steps out of order, an invalid configuration).
    #[error("{0}")]
    Settings(String),
    /// A long run's temporary file (see `spill`: a smoother's steps, the
    /// pre-processed streams, a forward pass's states) could not be created
    /// or written: `full` when the disk is full; `needed_mb` is the size
    /// the file was expected to reach, MB.
    #[error(
        "a temporary file of the run in {dir} (set TMPDIR to use another directory): {}{source}; it needs about {needed_mb} MB there",
        if *full { "disk full: " } else { "" }
    )]
    Spill {
        dir: PathBuf,
        needed_mb: u64,
        full: bool,
        #[source]
        source: std::io::Error,
    },
    /// The streamed reader of an MCAP file stopped where streaming cannot
    /// give the in-memory result (a sample out of order beyond the reorder
    /// window, a count that differs between passes): the caller reads the
    /// log in memory instead.
    #[error("{}: streamed reading stopped: {why}", path.display())]
    StreamingStopped { path: PathBuf, why: String },
    /// Anything else that is not about one file.
    #[error("{0}")]
    Other(String),
}

impl Error {
    /// Wraps an `std::io::Error` with the path it happened on.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// The tail of [`Error::MissingColumn`]'s message: the header found and
/// how to use another name for the column.
fn found_columns(found: &[String]) -> String {
    if found.is_empty() {
        return String::new();
    }
    format!(
        "; the header has: {}; if one of them is it under another name or unit, \
         map it in a --mapping file (see docs/mapping.md)",
        found.join(", ")
    )
}
