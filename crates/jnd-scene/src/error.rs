//! Errors of scene import. Every variant names the file and the element that is wrong.

use std::path::PathBuf;

/// What is wrong with a scene file.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{}: cannot read the file", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// An animation channel cannot be used.
    #[error("{path}: animation {animation}: {reason}")]
    Animation {
        /// The file.
        path: PathBuf,
        /// The animation's name or index.
        animation: String,
        /// What is wrong.
        reason: String,
    },
    /// The glTF parser refused the file (syntax, validation, or a missing buffer).
    #[error("{}: {what}", path.display())]
    Gltf {
        /// The file.
        path: PathBuf,
        /// What it was doing.
        what: String,
        /// The parser's reason.
        #[source]
        source: gltf::Error,
    },
    /// A binary glTF (GLB) container is malformed.
    #[error("{}: GLB container: {reason}", path.display())]
    Container {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// `extensionsRequired` names an extension jnd cannot honour.
    #[error("{}: extensionsRequired lists {extension:?}, which jnd does not support", path.display())]
    UnsupportedExtension {
        /// The file.
        path: PathBuf,
        /// The extension.
        extension: String,
    },
    /// A mesh element is unusable.
    #[error("{}: mesh {mesh:?} primitive {primitive}: {reason}", path.display())]
    Primitive {
        /// The file.
        path: PathBuf,
        /// Mesh name or index.
        mesh: String,
        /// Primitive index within the mesh.
        primitive: usize,
        /// What is wrong.
        reason: String,
    },
    /// A file reference or an accessor of the scene cannot be used.
    #[error("{}: {element}: {reason}", path.display())]
    Uri {
        /// The scene file.
        path: PathBuf,
        /// The referring element.
        element: String,
        /// What is wrong.
        reason: String,
    },
    /// A node or its camera is unusable.
    #[error("{}: node {node}: {reason}", path.display())]
    Node {
        /// The file.
        path: PathBuf,
        /// The node's name or index.
        node: String,
        /// What is wrong.
        reason: String,
    },
    /// A light element is unusable.
    #[error("{}: {element}: {reason}", path.display())]
    Light {
        /// The file.
        path: PathBuf,
        /// Which light or node.
        element: String,
        /// What is wrong.
        reason: String,
    },
    /// An IES file referenced by EXT_lights_ies could not be used.
    #[error("{}: IES profile {}", path.display(), ies.display())]
    Ies {
        /// The scene file.
        path: PathBuf,
        /// The IES file.
        ies: PathBuf,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A measured BRDF named in a material's extras could not be used.
    #[error("{}: material {material:?}: measured BRDF {}", path.display(), brdf.display())]
    Brdf {
        /// The scene file.
        path: PathBuf,
        /// The material.
        material: String,
        /// The MERL file.
        brdf: PathBuf,
        /// Why.
        #[source]
        source: crate::MerlError,
    },
    /// The file is valid glTF but holds no triangles.
    #[error("{}: the scene has no triangles", path.display())]
    NoGeometry {
        /// The file.
        path: PathBuf,
    },
}
