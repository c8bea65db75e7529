//! Library errors as Python exceptions: `OSError` (its subclass for the operating system's
//! reason) when a file cannot be read or written, `ValueError` for everything a caller's
//! data or arguments got wrong. The message is the whole cause chain, as the `jnd` command
//! prints it, so it names the file and what is wrong.

use std::error::Error;
use std::io;

use pyo3::PyErr;
use pyo3::exceptions::{PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError, PyValueError};

/// `e` and its causes, joined by `: `.
fn chain(e: &dyn Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}

/// The `OSError` subclass Python itself raises for `kind`.
fn os_error(kind: io::ErrorKind, message: String) -> PyErr {
    match kind {
        io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        io::ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
        io::ErrorKind::IsADirectory => PyIsADirectoryError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}

/// A `ValueError` with `message`.
pub fn value(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// An image file's error.
pub fn image(e: jnd_image::ImageError) -> PyErr {
    match &e {
        jnd_image::ImageError::Read { source, .. } | jnd_image::ImageError::Write { source, .. } => {
            os_error(source.kind(), chain(&e))
        }
        _ => value(chain(&e)),
    }
}

/// A scene file's error.
pub fn scene(e: jnd_scene::SceneError) -> PyErr {
    match &e {
        jnd_scene::SceneError::Read { source, .. } => os_error(source.kind(), chain(&e)),
        _ => value(chain(&e)),
    }
}

/// Any other library error: the caller's data or arguments.
pub fn other(e: &dyn Error) -> PyErr {
    value(chain(e))
}
