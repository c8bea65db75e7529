#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

mod bvh;
mod geometry;
pub mod ies;
mod light;
mod material;
pub mod sampling;

pub use crate::bvh::{Bvh, Hit, Ray};
pub use crate::geometry::{Bounds, Triangle, axis_aligned_box, quad};
pub use crate::ies::{IesError, IesProfile};
pub use crate::light::{Light, LightSample, Photon, spot_attenuation, unit_luminance};
pub use crate::material::{Kind, Material, Sample};
