//! Errors of image input and output. Every variant names the file it is about.

use std::path::PathBuf;

/// What went wrong reading or writing an image file.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// The file could not be opened or read.
    #[error("{}: cannot read the file", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The output could not be written.
    #[error("{}: cannot write the file", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The output's directory does not exist.
    #[error("{}: the output directory {} does not exist", path.display(), dir.display())]
    MissingDirectory {
        /// The file that was to be written.
        path: PathBuf,
        /// Its missing parent directory.
        dir: PathBuf,
    },
    /// The file has no bytes.
    #[error("{}: the file is empty", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The file's extension is not an image format jnd reads.
    #[error("{}: unsupported image type (expected .exr, .hdr, .png, .jpg or .jpeg)", path.display())]
    UnknownExtension {
        /// The file.
        path: PathBuf,
    },
    /// The content does not match the format the extension promises.
    #[error("{}: not {expected} file{}", path.display(), found.map(|f| format!(" (its content looks like {f})")).unwrap_or_default())]
    WrongFormat {
        /// The file.
        path: PathBuf,
        /// The format the extension names, with its article ("an OpenEXR").
        expected: &'static str,
        /// The format the first bytes belong to, when recognised.
        found: Option<&'static str>,
    },
    /// The header declares more pixels than the reader accepts.
    #[error("{}: the header declares {width} × {height} pixels, more than the limit of {limit} pixels", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Declared width.
        width: u64,
        /// Declared height.
        height: u64,
        /// The limit in force ([`crate::ReadLimits`]).
        limit: u64,
    },
    /// Reading the image and working on it would take more memory than the budget.
    #[error(
        "{}: {width} × {height} pixels would need about {} of memory to read and process, more than the budget of {}",
        path.display(),
        crate::human_bytes(*estimate),
        crate::human_bytes(*budget)
    )]
    OverMemory {
        /// The file.
        path: PathBuf,
        /// Declared width.
        width: u64,
        /// Declared height.
        height: u64,
        /// Bytes estimated.
        estimate: u64,
        /// The budget in force ([`crate::MemoryLimit`]).
        budget: u64,
    },
    /// The file is damaged or truncated.
    #[error("{}: corrupt or truncated {format} data", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The format being decoded.
        format: &'static str,
        /// The decoder's reason.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An EXR layer of that name is not in the file.
    #[error("{}: no layer named {name:?} (layers: {})", path.display(), available.join(", "))]
    NoSuchLayer {
        /// The file.
        path: PathBuf,
        /// The requested layer.
        name: String,
        /// The layers the file has.
        available: Vec<String>,
    },
    /// No layer of an EXR file holds an image: colour (R, G, B) or luminance (Y).
    #[error("{}: no layer holds an image (channels R, G, B or Y); the file has: {}", path.display(), available.join(", "))]
    NoImageLayer {
        /// The file.
        path: PathBuf,
        /// The layers the file has.
        available: Vec<String>,
    },
    /// Layers to be written in one EXR file must share their size and have distinct names.
    #[error("{}: {reason}", path.display())]
    BadLayers {
        /// The file.
        path: PathBuf,
        /// What is wrong with the layers.
        reason: String,
    },
    /// Samples that are NaN or infinite where finite values are required.
    #[error("{}: {report}", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Counts and the first position.
        report: crate::NonFinite,
    },
}

/// Result with an [`ImageError`].
pub type Result<T, E = ImageError> = std::result::Result<T, E>;
