//! The VDP's detection threshold for Gabor patches against the CSF's prediction.
//!
//! For each spatial frequency, finds by bisection the Gabor contrast at which the VDP's
//! peak probability reaches 0.75 on a uniform 30 cd/m² field, and prints it beside the
//! threshold contrast `1/S` of Daly's CSF for the same conditions. A well calibrated VDP
//! keeps the ratio near 1 across frequencies.
//!
//! Run with `cargo run --release -p jnd-hvs --example gabor_thresholds`.

use jnd_hvs::csf::CsfConditions;
use jnd_hvs::{CsfModel, ImageSize, Vdp, VdpConfig, ViewingConditions};
use jnd_image::GrayImage;

/// A Gabor patch of peak contrast `contrast`, `cpd` cycles/degree, σ = 0.5°, on `l0` cd/m².
fn gabor(n: usize, ppd: f64, cpd: f64, contrast: f64, l0: f64) -> GrayImage {
    let sigma = 0.5 * ppd;
    let c = n as f64 / 2.0;
    GrayImage::from_fn(n, n, |x, y| {
        let (dx, dy) = (x as f64 - c, y as f64 - c);
        let envelope = (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp();
        (l0 * (1.0 + contrast * envelope * (2.0 * std::f64::consts::PI * cpd / ppd * dx).cos())) as f32
    })
}

fn main() -> Result<(), jnd_hvs::VdpError> {
    let n = 256;
    let l0 = 30.0;
    // 32 pixels per degree: Myszkowski's (2002) 512 × 512 on a 0.2 m diagonal at 0.5 m.
    let viewing = ViewingConditions { size: ImageSize::PixelsPerDegree(32.0), ..ViewingConditions::default() };
    let config = VdpConfig { viewing, ..VdpConfig::default() };
    let vdp = Vdp::new(config);
    let ppd = config.viewing.pixels_per_degree(n, n);
    let reference = GrayImage::new(n, n, l0 as f32);
    let conditions = CsfConditions {
        adaptation_luminance: l0,
        image_area_deg2: (n as f64 / ppd).powi(2),
        viewing_distance_m: config.viewing.viewing_distance_m,
        eccentricity_deg: 0.0,
    };
    println!("{:>6} {:>12} {:>12} {:>7}", "cpd", "VDP c(0.75)", "CSF 1/S", "ratio");
    for cpd in [1.0, 2.0, 3.0, 4.0, 5.3, 8.0, 10.7, 12.0, 16.0] {
        let peak = |c: f64| -> Result<f64, jnd_hvs::VdpError> {
            Ok(vdp.compare(&reference, &gabor(n, ppd, cpd, c, l0))?.summary.fixation_probability)
        };
        let (mut lo, mut hi) = (1e-5f64, 0.5f64);
        for _ in 0..30 {
            let mid = (lo * hi).sqrt();
            if peak(mid)? < 0.75 { lo = mid } else { hi = mid }
        }
        let csf = 1.0 / CsfModel::Daly.sensitivity(cpd, 0.0, &conditions);
        println!("{cpd:>6.1} {hi:>12.5} {csf:>12.5} {:>7.3}", hi / csf);
    }
    Ok(())
}
