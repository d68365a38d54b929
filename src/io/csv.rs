//! CSV log directories (SPEC section 2). Filled by the foundation issue.
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::ReadOptions;
use crate::log::Log;

/// Reads a directory of per-stream CSV files into a [`Log`].
pub fn read_log_dir(path: &Path, _opts: &ReadOptions) -> Result<Log> {
    Err(Error::Other(format!(
        "{}: CSV reader not built yet",
        path.display()
    )))
}
