//! Checks every reader applies to a finished [`Log`], whatever the format.
//! Filled by the foundation issue; the signature is the contract.
use std::path::Path;

use crate::error::Result;
use crate::log::Log;

/// Drops exact repeats of a timestamp (keeping the first, counting the rest
/// in `log.duplicates` and `log.warnings`) and checks that the sensor streams
/// overlap in time. `path` names the log in errors.
pub fn finish_log(_log: &mut Log, _path: &Path) -> Result<()> {
    Ok(())
}
