//! The peer metrics of the noise study: FLIP (Andersson et al., "FLIP: A Difference
//! Evaluator for Alternating Images", 2020) through flip-rs, and ColorVideoVDP (Mantiuk et
//! al., "ColorVideoVDP: A visual difference predictor for image, video and display
//! distortions", 2024) through colorvideovdp. Both are shown what jnd's VDP is shown: the
//! display luminance of a 100 cd/m² sRGB display with a 0.5 cd/m² black level, as code
//! values, grey.

use jnd_image::{DisplayModel, GrayImage};
use jnd_validation::noise::PeerMetric;

fn code_values(image: &GrayImage) -> Vec<f32> {
    let display = DisplayModel::default();
    image.pixels().iter().flat_map(|&l| [display.code_value(l); 3]).collect()
}

/// FLIP's mean error over the image (LDR-FLIP).
pub struct Flip;

impl PeerMetric for Flip {
    fn name(&self) -> &str {
        "FLIP (mean)"
    }

    fn score(&self, reference: &GrayImage, test: &GrayImage, ppd: f64) -> Result<f64, String> {
        let (w, h) = (reference.width(), reference.height());
        let r = flip_rs::RgbImage::new(w, h, code_values(reference)).map_err(|e| e.to_string())?;
        let t = flip_rs::RgbImage::new(w, h, code_values(test)).map_err(|e| e.to_string())?;
        let map = flip_rs::ldr_flip(&r, &t, ppd as f32).map_err(|e| e.to_string())?;
        Ok(f64::from(map.statistics().mean))
    }
}

/// ColorVideoVDP's quality as the loss from a perfect 10 JOD.
pub struct ColorVideoVdp;

impl PeerMetric for ColorVideoVdp {
    fn name(&self) -> &str {
        "ColorVideoVDP (10 − JOD)"
    }

    fn score(&self, reference: &GrayImage, test: &GrayImage, ppd: f64) -> Result<f64, String> {
        let (w, h) = (reference.width(), reference.height());
        let d = DisplayModel::default();
        let err = |e: colorvideovdp::Error| e.to_string();
        let photometry = colorvideovdp::Photometry::new(
            f64::from(d.peak_luminance),
            f64::from(d.peak_luminance / d.black_level),
            0.0,
            0.0,
            1.0,
        )
        .map_err(err)?;
        let geometry = colorvideovdp::Geometry::from_ppd([w, h], ppd).map_err(err)?;
        let display = colorvideovdp::DisplayModel::new("jnd", photometry, geometry, "sRGB").map_err(err)?;
        let metric = colorvideovdp::Cvvdp::new(display, colorvideovdp::Options::default()).map_err(err)?;
        let r = colorvideovdp::Image::new(w, h, 3, code_values(reference)).map_err(err)?;
        let t = colorvideovdp::Image::new(w, h, 3, code_values(test)).map_err(err)?;
        let jod = metric.predict_image(&t, &r, colorvideovdp::Color::Srgb).map_err(err)?.jod;
        Ok(10.0 - f64::from(jod))
    }
}
