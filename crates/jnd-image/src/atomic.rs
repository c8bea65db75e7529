//! Atomic output: every file jnd writes goes through [`write_atomically`].
//!
//! The content is written to a temporary file in the target's own directory (so the
//! final rename never crosses file systems), flushed to disk, then renamed over the
//! target. A run that fails part-way leaves no partial file and never clobbers a good one.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::ImageError;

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
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = output_directory(path)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.{}.tmp", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed)));
    let io_err = |source| ImageError::Write { path: path.to_path_buf(), source };
    let file = File::create(&tmp).map_err(io_err)?;
    let mut writer = BufWriter::new(file);
    let outcome = write(&mut writer).and_then(|()| {
        let file = writer.into_inner().map_err(|e| io_err(e.into_error()))?;
        file.sync_all().map_err(io_err)?;
        std::fs::rename(&tmp, path).map_err(io_err)?;
        Ok(())
    });
    if outcome.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    outcome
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

    #[test]
    fn a_missing_directory_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("nope").join("out.txt");
        let err = write_bytes_atomically(&target, b"x").unwrap_err();
        assert!(matches!(err, ImageError::MissingDirectory { .. }), "{err}");
    }
}
