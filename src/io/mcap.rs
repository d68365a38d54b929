//! MCAP logs (SPEC section 3). Filled by the MCAP issue.
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::ReadOptions;
use crate::log::Log;

/// Reads an MCAP file into a [`Log`].
pub fn read_log(path: &Path, _opts: &ReadOptions) -> Result<Log> {
    Err(Error::Other(format!(
        "{}: MCAP reader not built yet",
        path.display()
    )))
}
