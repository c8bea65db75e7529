//! One module per subcommand, and the flags they share.

use jnd_image::DisplayModel;

use crate::failure::{Failure, usage};

/// The display images are shown on (the VDP's observer looks at it too).
#[derive(Debug, clap::Args)]
pub struct DisplayArgs {
    /// Display peak luminance (cd/m²).
    #[arg(long, default_value_t = 100.0)]
    pub peak_luminance: f32,
    /// Display black level (cd/m²).
    #[arg(long, default_value_t = 0.5)]
    pub black_level: f32,
}

impl DisplayArgs {
    /// The display model, refusing impossible ones.
    pub fn model(&self) -> Result<DisplayModel, Failure> {
        if !(self.peak_luminance > self.black_level && self.black_level >= 0.0 && self.peak_luminance.is_finite()) {
            return Err(usage(format!(
                "the display needs 0 ≤ black level < peak luminance (got {} and {} cd/m²)",
                self.black_level, self.peak_luminance
            )));
        }
        Ok(DisplayModel {
            peak_luminance: self.peak_luminance,
            black_level: self.black_level,
            ..DisplayModel::default()
        })
    }
}

pub mod aqm;
pub mod info;
pub mod lux;
pub mod render;
pub mod solve;
pub mod tonemap;
pub mod vdp;
pub mod walkthrough;
