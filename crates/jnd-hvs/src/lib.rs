#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

pub mod aqm;
mod blur;
pub mod brightness;
pub mod csf;
pub mod decomposition;
mod fft2;
pub mod masking;
pub mod nonlinearity;
pub mod psychometric;
pub mod spatiovelocity;
pub mod vdp;
pub mod viewing;

pub use crate::aqm::{Aqm, AqmConfig, ImageVelocity};
pub use crate::brightness::BrightnessJnd;
pub use crate::csf::CsfModel;
pub use crate::decomposition::Decomposition;
pub use crate::masking::{LearningSlope, Masking};
pub use crate::nonlinearity::Adaptation;
pub use crate::spatiovelocity::{EyeMovements, KellyDaly};
pub use crate::vdp::{Contrast, Pooling, VDP_BYTES_PER_PIXEL, Vdp, VdpConfig, VdpError, VdpOutput, VdpSummary, Which};
pub use crate::viewing::{ImageSize, ViewingConditions};
