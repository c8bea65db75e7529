//! What can stop a validation run.

use std::path::PathBuf;

/// Errors of the validation crate.
#[derive(Debug, thiserror::Error)]
pub enum ValidationError {
    /// A bundled scene could not be loaded.
    #[error(transparent)]
    Scene(#[from] jnd_scene::SceneError),
    /// The simulation refused the scene.
    #[error(transparent)]
    Lighting(#[from] jnd_lighting::LightingError),
    /// A reference data file is malformed.
    #[error("{}: line {line}: {reason}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The visual model refused a comparison.
    #[error(transparent)]
    Metric(#[from] jnd_hvs::VdpError),
    /// A peer metric failed on a pair.
    #[error("peer metric {peer}: {reason}")]
    Peer {
        /// The peer's name.
        peer: String,
        /// What it said.
        reason: String,
    },
    /// A MERL file could not be read.
    #[error("{}: {reason}", path.display())]
    Merl {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A report file could not be written (the error names it).
    #[error(transparent)]
    Image(#[from] jnd_image::ImageError),
    /// The report's directory could not be created.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A plot could not be drawn.
    #[error("{}: plotting failed: {reason}", path.display())]
    Plot {
        /// The file.
        path: PathBuf,
        /// What plotters said.
        reason: String,
    },
}
