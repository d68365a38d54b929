//! Atomic output: write to a temporary name beside the target, rename when complete.
//!
//! An existing output is never overwritten unless `force` is set, and a
//! failed or interrupted write leaves nothing under the final name.
//!
//! Interruption (SIGINT/SIGTERM): the binary installs a handler
//! (the binary's signal handler) that calls [`interrupt`]. From then on no write
//! is published under its final name, the temporary files being written
//! (kept in a registry while they exist) are removed, and the handler
//! exits the process with 128 + the signal number. The library itself
//! installs nothing: [`interrupt`] is only a flag and a clean-up.
use std::collections::BTreeSet;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::{Mutex, MutexGuard};

use crate::error::{Error, Result};

/// The signal number that interrupted the run, 0 while not interrupted.
static INTERRUPTED: AtomicI32 = AtomicI32::new(0);

/// Temporary files that exist right now (created, not yet renamed or removed).
static IN_PROGRESS: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

fn in_progress() -> MutexGuard<'static, BTreeSet<PathBuf>> {
    // A panic while holding the lock leaves a valid set: keep using it.
    IN_PROGRESS.lock().unwrap_or_else(|e| e.into_inner())
}

/// The signal that interrupted the run, if one did.
pub fn interrupted() -> Option<i32> {
    match INTERRUPTED.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Marks the run as interrupted by signal `signo` (no write is published
/// after this) and removes every temporary output file that exists; returns
/// the files removed. Called by the signal handler thread before it exits.
///
/// The registry stays locked when this returns, until the process exits,
/// so that no other thread can create a new temporary file in between: call
/// it only right before exiting.
pub fn interrupt(signo: i32) -> Vec<PathBuf> {
    INTERRUPTED.store(signo.max(1), Ordering::SeqCst);
    let set = in_progress();
    let mut removed = Vec::new();
    for tmp in set.iter() {
        if std::fs::remove_file(tmp).is_ok() {
            removed.push(tmp.clone());
        }
    }
    // Hold the lock until the process exits (see above).
    std::mem::forget(set);
    removed
}

fn interrupted_error(path: &Path) -> Error {
    Error::Interrupted {
        path: path.into(),
        signal: interrupted().unwrap_or(0),
    }
}

/// The temporary name used while `path` is being written.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.part-{}", std::process::id()))
}

/// Fails with [`Error::OutputExists`] if `path` exists and `force` is false.
pub fn check_writable(path: &Path, force: bool) -> Result<()> {
    if !force && path.exists() {
        return Err(Error::OutputExists { path: path.into() });
    }
    Ok(())
}

/// Creates the temporary file and registers it, under one lock, so that
/// [`interrupt`] either sees it or runs before it exists.
fn create_temp(tmp: &Path) -> Result<File> {
    let mut set = in_progress();
    if interrupted().is_some() {
        return Err(interrupted_error(tmp));
    }
    let file = File::create(tmp).map_err(|e| Error::io(tmp, e))?;
    set.insert(tmp.to_path_buf());
    Ok(file)
}

/// Removes the temporary file (if it is still there) and unregisters it.
fn discard_temp(tmp: &Path) {
    let mut set = in_progress();
    let _ = std::fs::remove_file(tmp);
    set.remove(tmp);
}

/// Moves the complete temporary file to `path`. Without `force` this does
/// not replace a file that appeared at `path` since [`check_writable`]
/// (a hard link fails if the target exists); file systems without hard
/// links fall back to a rename after a fresh check.
fn publish(tmp: &Path, path: &Path, force: bool) -> Result<()> {
    if interrupted().is_some() {
        return Err(interrupted_error(path));
    }
    if force {
        return std::fs::rename(tmp, path).map_err(|e| Error::io(path, e));
    }
    match std::fs::hard_link(tmp, path) {
        Ok(()) => {
            let _ = std::fs::remove_file(tmp);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            Err(Error::OutputExists { path: path.into() })
        }
        Err(_) => {
            check_writable(path, false)?;
            std::fs::rename(tmp, path).map_err(|e| Error::io(path, e))
        }
    }
}

/// Writes `path` atomically through `write`.
pub fn write_atomic<F>(path: &Path, force: bool, write: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<()>,
{
    write_atomic_or_discard(path, force, |w| write(w).map(Outcome::Publish)).map(|_| ())
}

/// What a writer of [`write_atomic_or_discard`] decided, with its value:
/// publish the file, or discard it (nothing appears under the final name).
/// A decision of the writer, not an error: the caller gets the value back
/// either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome<T> {
    Publish(T),
    Discard(T),
}

impl<T> Outcome<T> {
    /// The value, whichever the decision.
    pub fn into_inner(self) -> T {
        match self {
            Outcome::Publish(v) | Outcome::Discard(v) => v,
        }
    }
}

/// [`write_atomic`] whose writer may decide, having written, that the file
/// is not to be published ([`Outcome::Discard`]): the temporary file is
/// removed and the writer's value returned.
pub fn write_atomic_or_discard<T, F>(path: &Path, force: bool, write: F) -> Result<Outcome<T>>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<Outcome<T>>,
{
    check_writable(path, force)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let tmp = temp_path(path);
    let file = create_temp(&tmp)?;
    let result = (|| {
        let mut w = BufWriter::new(file);
        let value = match write(&mut w)? {
            Outcome::Publish(v) => v,
            discard => return Ok(discard),
        };
        w.flush().map_err(|e| Error::io(&tmp, e))?;
        let file = w
            .into_inner()
            .map_err(|e| Error::io(&tmp, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io(&tmp, e))?;
        drop(file);
        publish(&tmp, path, force).map(|()| Outcome::Publish(value))
    })();
    discard_temp(&tmp);
    result
}

/// Writes bytes atomically.
pub fn write_bytes_atomic(path: &Path, force: bool, bytes: &[u8]) -> Result<()> {
    write_atomic(path, force, |w| {
        w.write_all(bytes).map_err(|e| Error::io(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_refuses_and_forces() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("sub").join("a.txt");
        write_bytes_atomic(&p, false, b"one").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        let e = write_bytes_atomic(&p, false, b"two").unwrap_err();
        assert!(matches!(e, Error::OutputExists { .. }), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        write_bytes_atomic(&p, true, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        // Nothing left beside it.
        let names: Vec<_> = std::fs::read_dir(p.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn a_discarded_write_leaves_nothing_and_gives_its_value() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("c.txt");
        let o = write_atomic_or_discard(&p, false, |w| {
            w.write_all(b"half").unwrap();
            Ok(Outcome::Discard(7))
        })
        .unwrap();
        assert_eq!(o, Outcome::Discard(7));
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
        let o = write_atomic_or_discard(&p, false, |w| {
            w.write_all(b"all").unwrap();
            Ok(Outcome::Publish(8))
        })
        .unwrap();
        assert_eq!(o.into_inner(), 8);
        assert_eq!(std::fs::read(&p).unwrap(), b"all");
    }

    #[test]
    fn failed_write_leaves_nothing() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("b.txt");
        let e = write_atomic(&p, false, |w| {
            w.write_all(b"half").unwrap();
            Err(Error::Other("boom".into()))
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "boom");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
    }

    #[test]
    fn a_file_appearing_meanwhile_is_not_replaced() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("c.txt");
        let e = write_atomic(&p, false, |w| {
            std::fs::write(&p, b"theirs").unwrap();
            w.write_all(b"ours").map_err(|e| Error::io("c", e))
        })
        .unwrap_err();
        assert!(matches!(e, Error::OutputExists { .. }), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"theirs");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }
}
