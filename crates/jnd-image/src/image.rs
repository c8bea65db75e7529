//! The HDR image type: width, height and row-major pixels.
//!
//! One generic [`Image`] serves every raster in jnd: RGB radiometry in cd/m²
//! ([`RgbImage`]), single-channel luminance, probability or depth maps ([`GrayImage`]),
//! and 8-bit display images ([`DisplayImage`]). Pixel (x, y) lives at index `y · width + x`;
//! y grows downwards, as in every image file format jnd reads.

use std::ops::{Index, IndexMut};

/// A linear RGB triple with Rec.709/sRGB primaries (cd/m² for scene images).
pub type Rgb = [f32; 3];

/// An 8-bit sRGB-encoded display pixel.
pub type Rgb8 = [u8; 3];

/// An RGB image with f32 channels.
pub type RgbImage = Image<Rgb>;

/// A single-channel f32 image (luminance, probability, depth, ...).
pub type GrayImage = Image<f32>;

/// An 8-bit sRGB image, ready to be written as PNG.
pub type DisplayImage = Image<Rgb8>;

/// Luminance of a linear Rec.709 RGB triple: `Y = 0.2126 R + 0.7152 G + 0.0722 B`.
pub fn luminance(rgb: Rgb) -> f32 {
    0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
}

/// A raster of pixels of type `P`, stored row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Image<P> {
    width: usize,
    height: usize,
    pixels: Vec<P>,
}

/// The pixel buffer handed to [`Image::from_pixels`] does not hold `width · height` pixels.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("a {width}×{height} image needs {} pixels, the buffer holds {len}", width * height)]
pub struct ShapeError {
    /// Requested width.
    pub width: usize,
    /// Requested height.
    pub height: usize,
    /// Length of the buffer that was given.
    pub len: usize,
}

impl<P: Copy> Image<P> {
    /// An image with every pixel set to `fill`.
    pub fn new(width: usize, height: usize, fill: P) -> Self {
        Self { width, height, pixels: vec![fill; width * height] }
    }

    /// An image over an existing row-major buffer.
    pub fn from_pixels(width: usize, height: usize, pixels: Vec<P>) -> Result<Self, ShapeError> {
        if pixels.len() != width * height {
            return Err(ShapeError { width, height, len: pixels.len() });
        }
        Ok(Self { width, height, pixels })
    }

    /// An image whose pixel (x, y) is `f(x, y)`.
    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> P) -> Self {
        let mut pixels = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                pixels.push(f(x, y));
            }
        }
        Self { width, height, pixels }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// `true` when the image has no pixels.
    pub fn is_empty(&self) -> bool {
        self.pixels.is_empty()
    }

    /// The pixels, row-major.
    pub fn pixels(&self) -> &[P] {
        &self.pixels
    }

    /// The pixels, row-major, for writing.
    pub fn pixels_mut(&mut self) -> &mut [P] {
        &mut self.pixels
    }

    /// The pixel buffer, row-major.
    pub fn into_pixels(self) -> Vec<P> {
        self.pixels
    }

    /// Row `y`.
    pub fn row(&self, y: usize) -> &[P] {
        &self.pixels[y * self.width..(y + 1) * self.width]
    }

    /// A new image with `f` applied to every pixel.
    pub fn map<Q>(&self, f: impl FnMut(P) -> Q) -> Image<Q> {
        Image { width: self.width, height: self.height, pixels: self.pixels.iter().copied().map(f).collect() }
    }

    /// `true` when `other` has the same width and height.
    pub fn same_size<Q>(&self, other: &Image<Q>) -> bool {
        self.width == other.width && self.height == other.height
    }
}

impl<P> Index<(usize, usize)> for Image<P> {
    type Output = P;
    fn index(&self, (x, y): (usize, usize)) -> &P {
        assert!(x < self.width && y < self.height, "pixel ({x}, {y}) outside {}×{}", self.width, self.height);
        &self.pixels[y * self.width + x]
    }
}

impl<P> IndexMut<(usize, usize)> for Image<P> {
    fn index_mut(&mut self, (x, y): (usize, usize)) -> &mut P {
        assert!(x < self.width && y < self.height, "pixel ({x}, {y}) outside {}×{}", self.width, self.height);
        &mut self.pixels[y * self.width + x]
    }
}

impl RgbImage {
    /// The luminance `Y` of every pixel.
    pub fn luminance(&self) -> GrayImage {
        self.map(luminance)
    }
}

/// A pixel made of f32 samples, so that finiteness can be checked.
pub trait FloatPixel: Copy {
    /// The samples of this pixel.
    fn samples(&self) -> &[f32];
}

impl FloatPixel for f32 {
    fn samples(&self) -> &[f32] {
        std::slice::from_ref(self)
    }
}

impl FloatPixel for Rgb {
    fn samples(&self) -> &[f32] {
        self
    }
}

/// Where an image holds NaN or infinite samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NonFinite {
    /// Pixels with at least one NaN sample.
    pub nan_pixels: usize,
    /// Pixels with an infinite sample (and no NaN).
    pub infinite_pixels: usize,
    /// The first offending pixel in row-major order, as (x, y).
    pub first: (usize, usize),
}

impl NonFinite {
    /// All offending pixels.
    pub fn count(&self) -> usize {
        self.nan_pixels + self.infinite_pixels
    }
}

impl std::fmt::Display for NonFinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} pixel(s) are not finite ({} NaN, {} infinite); the first at x={}, y={}",
            self.count(),
            self.nan_pixels,
            self.infinite_pixels,
            self.first.0,
            self.first.1
        )
    }
}

impl<P: FloatPixel> Image<P> {
    /// `None` when every sample is finite, otherwise the counts and the first position.
    pub fn non_finite(&self) -> Option<NonFinite> {
        let mut report: Option<NonFinite> = None;
        for (i, p) in self.pixels.iter().enumerate() {
            let nan = p.samples().iter().any(|s| s.is_nan());
            let inf = !nan && p.samples().iter().any(|s| s.is_infinite());
            if nan || inf {
                let r = report.get_or_insert(NonFinite {
                    nan_pixels: 0,
                    infinite_pixels: 0,
                    first: (i % self.width, i / self.width),
                });
                if nan {
                    r.nan_pixels += 1;
                } else {
                    r.infinite_pixels += 1;
                }
            }
        }
        report
    }

    /// `None` when no sample is negative, otherwise how many pixels have one and the first
    /// of them in row-major order, as (x, y).
    pub fn negative(&self) -> Option<(usize, (usize, usize))> {
        let mut negative = self.pixels.iter().enumerate().filter(|(_, p)| p.samples().iter().any(|&s| s < 0.0));
        let (first, _) = negative.next()?;
        Some((1 + negative.count(), (first % self.width, first / self.width)))
    }
}

/// Summary statistics of a luminance image, over its finite pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LuminanceStats {
    /// Smallest finite luminance.
    pub min: f32,
    /// Largest finite luminance.
    pub max: f32,
    /// Arithmetic mean.
    pub mean: f64,
    /// Log-mean `exp(mean(ln(δ + max(L, 0))))` with δ = [`LOG_MEAN_DELTA`], the adaptation
    /// luminance of the tone-mapping operators.
    pub log_mean: f64,
    /// Number of finite pixels the statistics are taken over.
    pub finite_pixels: usize,
}

/// The small offset that keeps black pixels from sending the log-mean to zero (cd/m²).
pub const LOG_MEAN_DELTA: f64 = 1e-4;

impl GrayImage {
    /// Statistics over the finite pixels; `None` when there are none.
    pub fn luminance_stats(&self) -> Option<LuminanceStats> {
        let mut min = f32::INFINITY;
        let mut max = f32::NEG_INFINITY;
        let (mut sum, mut log_sum, mut n) = (0.0f64, 0.0f64, 0usize);
        for &l in self.pixels.iter().filter(|l| l.is_finite()) {
            min = min.min(l);
            max = max.max(l);
            sum += f64::from(l);
            log_sum += (LOG_MEAN_DELTA + f64::from(l.max(0.0))).ln();
            n += 1;
        }
        (n > 0).then(|| LuminanceStats {
            min,
            max,
            mean: sum / n as f64,
            log_mean: (log_sum / n as f64).exp(),
            finite_pixels: n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn luminance_weights_sum_to_one() {
        assert!((luminance([1.0, 1.0, 1.0]) - 1.0).abs() < 1e-6);
        assert!((luminance([0.0, 1.0, 0.0]) - 0.7152).abs() < 1e-7);
    }

    #[test]
    fn from_pixels_checks_the_shape() {
        assert!(Image::from_pixels(2, 2, vec![0.0f32; 3]).is_err());
        let img = Image::from_pixels(3, 2, (0..6).map(|i| i as f32).collect()).unwrap();
        assert_eq!(img[(2, 1)], 5.0);
        assert_eq!(img.row(1), &[3.0, 4.0, 5.0]);
    }

    #[test]
    fn non_finite_counts_and_locates() {
        let mut img = GrayImage::new(4, 3, 1.0);
        assert!(img.non_finite().is_none());
        img[(2, 1)] = f32::NAN;
        img[(3, 2)] = f32::INFINITY;
        let nf = img.non_finite().unwrap();
        assert_eq!((nf.nan_pixels, nf.infinite_pixels, nf.first), (1, 1, (2, 1)));
    }

    #[test]
    fn log_mean_of_a_uniform_image_is_its_value() {
        let s = GrayImage::new(8, 8, 30.0).luminance_stats().unwrap();
        assert!((s.log_mean - 30.0).abs() < 1e-3);
        assert_eq!((s.min, s.max), (30.0, 30.0));
    }
}
