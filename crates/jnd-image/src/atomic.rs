//! Atomic output: every file jnd writes goes through [`write_atomically`].
//!
//! The content is written to a temporary file in the target's own directory (so the
//! final rename never crosses file systems), flushed to disk, then renamed over the
//! target. A run that fails part-way leaves no partial file and never clobbers a good one:
//! the temporary file (`tempfile`'s `NamedTempFile`, named `.NAME.PID.XXXXXX.tmp`) is
//! removed when it is dropped, on an error and on a panic alike. A process that is told to
//! stop at once (a second interrupt) can remove the temporary files still being written with
//! [`remove_pending_outputs`] before it exits, since no destructor runs then. One that is
//! killed outright (SIGKILL, a power cut) cannot: the next write into the same folder removes
//! the temporary files whose process no longer runs (on Linux, where `/proc` tells; elsewhere
//! they are left).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::ImageError;

/// The temporary files being written now.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Removes the temporary files of the writes under way, for a process about to exit
/// without unwinding (a signal handler); the targets are left as they were.
pub fn remove_pending_outputs() {
    let pending = PENDING.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    for path in pending.iter() {
        let _ = std::fs::remove_file(path);
    }
}

/// A temporary file listed in [`PENDING`] for as long as it lives.
struct Pending(PathBuf);

impl Pending {
    fn new(path: &Path) -> Self {
        PENDING.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(path.to_path_buf());
        Self(path.to_path_buf())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        PENDING.lock().unwrap_or_else(std::sync::PoisonError::into_inner).retain(|p| p != &self.0);
    }
}

/// Writes `path` through `write`, atomically.
///
/// `write` receives a buffered writer onto a temporary file; when it returns `Ok` the file
/// is synced and renamed to `path`. On any error the temporary file is removed and `path`
/// is untouched. The error of `write` is returned as is; failures of the file system become
/// [`ImageError::Write`] (or [`ImageError::MissingDirectory`]).
pub fn write_atomically<E>(path: &Path, write: impl FnOnce(&mut BufWriter<File>) -> Result<(), E>) -> Result<(), E>
where
    E: From<ImageError>,
{
    let dir = output_directory(path)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let io_err = |source| ImageError::Write { path: path.to_path_buf(), source };
    remove_stale_temporaries(&dir);
    let prefix = format!(".{name}.{}.", std::process::id());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp").rand_bytes(TEMPORARY_RANDOM_CHARS);
    // Outputs are readable by everyone and writable by their owner, as files a shell makes
    // are (temporary files are private by default).
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o644));
    let tmp = builder.tempfile_in(&dir).map_err(io_err)?;
    let _pending = Pending::new(tmp.path());
    let mut writer = BufWriter::new(tmp.as_file().try_clone().map_err(io_err)?);
    write(&mut writer)?;
    let file = writer.into_inner().map_err(|e| io_err(e.into_error()))?;
    file.sync_all().map_err(io_err)?;
    tmp.persist(path).map_err(|e| io_err(e.error))?;
    Ok(())
}

/// Removes the temporaries of outputs in `dir` (`.NAME.PID.XXXXXX.tmp`, any name) left by
/// processes that no longer run: a write killed before it finished.
fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix('.')).and_then(|r| r.strip_suffix(".tmp")) else {
            continue;
        };
        let Some((head, random)) = rest.rsplit_once('.') else { continue };
        let Some((_, pid)) = head.rsplit_once('.') else { continue };
        let Ok(pid) = pid.parse::<u32>() else { continue };
        let ours = random.len() == TEMPORARY_RANDOM_CHARS && random.chars().all(|c| c.is_ascii_alphanumeric());
        if ours && pid != std::process::id() && !process_runs(pid) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// The random characters of a temporary's name.
const TEMPORARY_RANDOM_CHARS: usize = 6;

/// Whether process `pid` runs; `true` where that cannot be told, so nothing is removed.
fn process_runs(pid: u32) -> bool {
    if cfg!(target_os = "linux") { Path::new("/proc").join(pid.to_string()).exists() } else { true }
}

/// The existing directory `path` is to be written into: what every write checks first, and
/// what a command checks before long work so that a bad output path fails at once.
///
/// # Errors
/// [`ImageError::MissingDirectory`] when it does not exist.
pub fn output_directory(path: &Path) -> Result<PathBuf, ImageError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if dir.is_dir() { Ok(dir) } else { Err(ImageError::MissingDirectory { path: path.to_path_buf(), dir }) }
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes_atomically(path: &Path, bytes: &[u8]) -> Result<(), ImageError> {
    write_atomically(path, |w| {
        w.write_all(bytes).map_err(|source| ImageError::Write { path: path.to_path_buf(), source })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.txt");
        std::fs::write(&target, b"good").unwrap();
        let r: Result<(), ImageError> = write_atomically(&target, |w| {
            w.write_all(b"partial").unwrap();
            Err(ImageError::Empty { path: target.clone() })
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&target).unwrap(), b"good");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn outputs_are_readable_by_everyone() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.txt");
        write_bytes_atomically(&target, b"x").unwrap();
        assert_eq!(std::fs::metadata(&target).unwrap().permissions().mode() & 0o777, 0o644);
    }

    #[test]
    fn a_missing_directory_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("nope").join("out.txt");
        let err = write_bytes_atomically(&target, b"x").unwrap_err();
        assert!(matches!(err, ImageError::MissingDirectory { .. }), "{err}");
    }
}
