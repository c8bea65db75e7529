#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

mod bvh;
mod camera;
pub mod camera_path;
mod error;
pub mod generated;
mod geometry;
mod gltf_import;
pub mod ies;
mod light;
pub mod light_tree;
mod material;
pub mod merl;
pub mod mirror_images;
pub mod preflight;
pub mod sampling;
mod scene;
mod texture;

pub use crate::bvh::{Bvh, Hit, Ray};
pub use crate::camera::{Camera, Projection, View};
pub use crate::camera_path::{CameraPath, Interpolation, Keyframes};
pub use crate::error::SceneError;
pub use crate::geometry::{Bounds, Triangle, axis_aligned_box, quad};
pub use crate::gltf_import::SUPPORTED_EXTENSIONS;
pub use crate::ies::{IesError, IesProfile};
pub use crate::light::{Extent, Light, LightSample, Photon, light_colour, spot_attenuation};
pub use crate::light_tree::LightTree;
pub use crate::material::{Kind, Material, Sample};
pub use crate::merl::{MerlBrdf, MerlError};
pub use crate::mirror_images::{MirrorImage, PlanarMirrors};
pub use crate::preflight::LoadOptions;
pub use crate::scene::{Scene, SurfaceMaterial};
pub use crate::texture::{Texture, Wrap, texture_transform};

/// A colour times a scalar.
pub(crate) fn scale(c: jnd_image::Rgb, k: f32) -> jnd_image::Rgb {
    c.map(|v| v * k)
}
