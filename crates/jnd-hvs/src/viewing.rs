//! Viewing conditions: the display and how far from it the observer sits.
//!
//! Pixels per degree of visual angle, from the viewing geometry:
//! `ppd = 2 · tan(0.5°) · d · x_res / width_m`, with `d` the viewing distance and `width_m`
//! the image's physical width, derived from the display diagonal and the image's aspect
//! ratio (the image fills the display). The defaults follow Myszkowski (2002): a 512 × 512 image on a
//! 0.2 m diagonal seen from 0.5 m (31.6 pixels per degree) on a 100 cd/m² display.

use jnd_image::DisplayModel;

/// How the image's angular size is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ImageSize {
    /// The image fills a display of this diagonal (metres).
    DisplayDiagonal(f64),
    /// Pixels per degree of visual angle, given directly.
    PixelsPerDegree(f64),
}

/// The display and the observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewingConditions {
    /// Luminance of display white (cd/m²).
    pub peak_luminance: f32,
    /// Luminance of display black (cd/m²).
    pub black_level: f32,
    /// Distance from the eye to the display (metres).
    pub viewing_distance_m: f64,
    /// The image's size on the display.
    pub size: ImageSize,
}

impl Default for ViewingConditions {
    fn default() -> Self {
        Self { peak_luminance: 100.0, black_level: 0.5, viewing_distance_m: 0.5, size: ImageSize::DisplayDiagonal(0.2) }
    }
}

impl ViewingConditions {
    /// Pixels per degree for an image of `width` × `height` pixels.
    pub fn pixels_per_degree(&self, width: usize, height: usize) -> f64 {
        match self.size {
            ImageSize::PixelsPerDegree(ppd) => ppd,
            ImageSize::DisplayDiagonal(diagonal) => {
                let (w, h) = (width as f64, height as f64);
                let width_m = diagonal * w / (w * w + h * h).sqrt();
                2.0 * 0.5f64.to_radians().tan() * self.viewing_distance_m * w / width_m
            }
        }
    }

    /// The display model PNG and JPEG inputs are shown on.
    pub fn display(&self) -> DisplayModel {
        DisplayModel { peak_luminance: self.peak_luminance, black_level: self.black_level, ..DisplayModel::default() }
    }

    /// Checks that the numbers describe a possible viewing situation.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.viewing_distance_m) {
            return Err(format!("viewing distance must be positive, got {} m", self.viewing_distance_m));
        }
        match self.size {
            ImageSize::DisplayDiagonal(d) if !positive(d) => {
                return Err(format!("display diagonal must be positive, got {d} m"));
            }
            ImageSize::PixelsPerDegree(p) if !positive(p) => {
                return Err(format!("pixels per degree must be positive, got {p}"));
            }
            _ => {}
        }
        if !(self.black_level >= 0.0 && self.peak_luminance > self.black_level && self.peak_luminance.is_finite()) {
            return Err(format!(
                "the display needs 0 ≤ black level < peak luminance, got {} and {} cd/m²",
                self.black_level, self.peak_luminance
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seed_default_is_about_32_pixels_per_degree() {
        // 512 px over 0.2/√2 m seen from 0.5 m: 2·tan(0.5°)·0.5·512/0.14142 = 31.60
        let ppd = ViewingConditions::default().pixels_per_degree(512, 512);
        assert!((ppd - 31.60).abs() < 0.01, "{ppd}");
    }

    #[test]
    fn twice_the_distance_twice_the_pixels_per_degree() {
        let near = ViewingConditions::default();
        let far = ViewingConditions { viewing_distance_m: 1.0, ..near };
        let ratio = far.pixels_per_degree(1920, 1080) / near.pixels_per_degree(1920, 1080);
        assert!((ratio - 2.0).abs() < 1e-12);
        assert!(ViewingConditions { viewing_distance_m: 0.0, ..near }.validate().is_err());
    }
}
