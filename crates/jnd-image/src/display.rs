//! The display model: how a pixel value becomes luminance on a screen, and back.
//!
//! the display model: `L = L_black + (L_peak − L_black) · f(v)`, with `f` the sRGB decoding
//! (IEC 61966-2-1) or a pure power `v^γ`. Defaults follow Myszkowski (2002): a 100 cd/m² display
//! with a 0.5 cd/m² black level (contrast ratio 200:1) and the sRGB transfer function.

use crate::{Rgb, Rgb8};

/// sRGB decoding of a code value in [0, 1] to linear light in [0, 1].
pub fn srgb_decode(v: f32) -> f32 {
    if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) }
}

/// sRGB encoding of linear light in [0, 1] to a code value in [0, 1].
pub fn srgb_encode(linear: f32) -> f32 {
    if linear <= 0.003_130_8 { 12.92 * linear } else { 1.055 * linear.powf(1.0 / 2.4) - 0.055 }
}

/// The display's transfer function from code value to relative light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transfer {
    /// The sRGB curve.
    Srgb,
    /// A pure power law `v^γ`.
    Gamma(f32),
}

impl Transfer {
    /// Code value → relative linear light.
    pub fn decode(self, v: f32) -> f32 {
        match self {
            Self::Srgb => srgb_decode(v),
            Self::Gamma(g) => v.max(0.0).powf(g),
        }
    }

    /// Relative linear light → code value.
    pub fn encode(self, linear: f32) -> f32 {
        match self {
            Self::Srgb => srgb_encode(linear),
            Self::Gamma(g) => linear.max(0.0).powf(1.0 / g),
        }
    }
}

/// A display: peak luminance, black level (both cd/m²) and transfer function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisplayModel {
    /// Luminance of full white, cd/m².
    pub peak_luminance: f32,
    /// Luminance of code value 0 (ambient reflection and leakage), cd/m².
    pub black_level: f32,
    /// Code value → relative light.
    pub transfer: Transfer,
}

impl Default for DisplayModel {
    fn default() -> Self {
        Self { peak_luminance: 100.0, black_level: 0.5, transfer: Transfer::Srgb }
    }
}

impl DisplayModel {
    /// A display with the given peak luminance and the default black level and sRGB curve.
    pub fn with_peak(peak_luminance: f32) -> Self {
        Self { peak_luminance, ..Self::default() }
    }

    /// Luminance (cd/m²) shown for the code value `v` in [0, 1].
    pub fn luminance(&self, v: f32) -> f32 {
        self.luminance_of_linear(self.transfer.decode(v.clamp(0.0, 1.0)))
    }

    /// Luminance (cd/m²) shown for relative linear light in [0, 1].
    pub fn luminance_of_linear(&self, linear: f32) -> f32 {
        self.black_level + (self.peak_luminance - self.black_level) * linear
    }

    /// The code value in [0, 1] that shows `luminance`, clamped to the display's range.
    pub fn code_value(&self, luminance: f32) -> f32 {
        self.transfer.encode(self.relative_linear(luminance))
    }

    /// Relative linear light in [0, 1] for `luminance` (cd/m²), clamped.
    pub fn relative_linear(&self, luminance: f32) -> f32 {
        let range = self.peak_luminance - self.black_level;
        if range <= 0.0 {
            return 0.0;
        }
        let v = (luminance - self.black_level) / range;
        if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) }
    }

    /// Encodes display luminances (cd/m², per channel) as an 8-bit pixel.
    pub fn encode_rgb8(&self, rgb: Rgb) -> Rgb8 {
        rgb.map(|c| (self.code_value(c) * 255.0).round() as u8)
    }

    /// Maximum contrast `C_max = L_peak / L_black`.
    pub fn contrast_ratio(&self) -> f32 {
        self.peak_luminance / self.black_level.max(f32::MIN_POSITIVE)
    }

    /// The luminance an observer of this display adapts to, `L_peak / √C_max`
    /// (Tumblin and Rushmeier 1993), which is the geometric mean of black and peak.
    pub fn adaptation_luminance(&self) -> f32 {
        self.peak_luminance / self.contrast_ratio().sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_code_128_is_the_published_linear_value() {
        // 128/255 = 0.50196 → ((0.50196 + 0.055)/1.055)^2.4 = 0.21586
        assert!((srgb_decode(128.0 / 255.0) - 0.215_861).abs() < 1e-5);
        assert!((srgb_decode(10.0 / 255.0) - 10.0 / 255.0 / 12.92).abs() < 1e-7);
    }

    #[test]
    fn display_model_and_inverse_are_the_identity() {
        for transfer in [Transfer::Srgb, Transfer::Gamma(2.2)] {
            let d = DisplayModel { transfer, ..DisplayModel::default() };
            for i in 0..=1000 {
                let v = i as f32 / 1000.0;
                let back = d.code_value(d.luminance(v));
                assert!((back - v).abs() < 1e-5, "{transfer:?}: {v} -> {back}");
            }
        }
    }

    #[test]
    fn display_range_ends_are_black_and_peak() {
        let d = DisplayModel::default();
        assert_eq!(d.luminance(0.0), 0.5);
        assert!((d.luminance(1.0) - 100.0).abs() < 1e-4);
        assert!((d.adaptation_luminance() - (100.0f32 * 0.5).sqrt()).abs() < 1e-4);
    }
}
