//! The local map says where a difference is: a blob is marked where the blob is, a step
//! where the step is, not over the pooling aperture around them.
//!
//! Blobs of σ = 4–12 pixels at 1–3 × their detection threshold (the fixation probability
//! at 0.75), at 30 and 60 pixels/degree, are marked within 3σ + 1 pixels of their centre;
//! a step on the left half of a grey field no further than 0.25° into the right half.

use jnd_hvs::*;
use jnd_image::GrayImage;

const N: usize = 256;

fn vdp(ppd: f64) -> Vdp {
    Vdp::new(VdpConfig {
        viewing: ViewingConditions { size: ImageSize::PixelsPerDegree(ppd), ..Default::default() },
        ..VdpConfig::default()
    })
}

/// A mid-grey display field (sRGB code 128 on the default display), cd/m².
fn grey() -> f32 {
    ViewingConditions::default().display().luminance(128.0 / 255.0)
}

fn blob(sigma_px: f64, contrast: f64) -> GrayImage {
    let c = N as f64 / 2.0;
    let l0 = grey();
    GrayImage::from_fn(N, N, |x, y| {
        let r2 = (x as f64 - c).powi(2) + (y as f64 - c).powi(2);
        l0 * (1.0 + contrast * (-r2 / (2.0 * sigma_px * sigma_px)).exp()) as f32
    })
}

/// The blob's peak contrast at which the fixation probability reaches 0.75.
fn blob_threshold(vdp: &Vdp, sigma_px: f64) -> f64 {
    let field = GrayImage::new(N, N, grey());
    let (mut lo, mut hi) = (1e-4f64.ln(), 1.0f64.ln());
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        let p = vdp.compare(&field, &blob(sigma_px, mid.exp())).unwrap().summary.fixation_probability;
        if p < 0.75 { lo = mid } else { hi = mid }
    }
    (0.5 * (lo + hi)).exp()
}

#[test]
fn a_blob_is_marked_within_three_sigma_of_its_centre() {
    let field = GrayImage::new(N, N, grey());
    let c = N as f64 / 2.0;
    for ppd in [30.0, 60.0] {
        let vdp = vdp(ppd);
        for sigma in [4.0, 6.0, 8.0, 12.0] {
            let threshold = blob_threshold(&vdp, sigma);
            for times in [1.0, 2.0, 3.0] {
                let out = vdp.compare(&field, &blob(sigma, times * threshold)).unwrap();
                let mut farthest = 0f64;
                for y in 0..N {
                    for x in 0..N {
                        if out.probability[(x, y)] > 0.75 {
                            farthest = farthest.max(((x as f64 - c).powi(2) + (y as f64 - c).powi(2)).sqrt());
                        }
                    }
                }
                assert!(
                    farthest <= 3.0 * sigma + 1.0,
                    "{ppd} ppd, σ {sigma} px, {times} × threshold: a pixel {farthest:.1} px from the centre is marked"
                );
                if times == 3.0 {
                    assert!(out.summary.max_probability > 0.75, "{ppd} ppd, σ {sigma} px: 3 × threshold is not marked");
                }
            }
        }
    }
}

#[test]
fn a_step_on_the_left_half_is_not_marked_on_the_right() {
    let display = ViewingConditions::default().display();
    for ppd in [30.0, 60.0] {
        let vdp = vdp(ppd);
        let limit = (N / 2) as f64 + 0.25 * ppd;
        for step in [6.0, 25.0] {
            let reference = GrayImage::new(N, N, grey());
            let brighter = display.luminance((128.0 + step) / 255.0);
            let test = GrayImage::from_fn(N, N, |x, _| if x < N / 2 { brighter } else { grey() });
            let out = vdp.compare(&reference, &test).unwrap();
            let farthest = (0..N)
                .flat_map(|y| (0..N).map(move |x| (x, y)))
                .filter(|&(x, y)| out.probability[(x, y)] > 0.75)
                .map(|(x, _)| x as f64 + 0.5)
                .fold(0.0, f64::max);
            assert!(
                farthest <= limit,
                "{ppd} ppd, +{step}/255: marked {:.2}° into the right half",
                (farthest - (N / 2) as f64) / ppd
            );
            // The edge itself is seen, within 0.25° on its own side.
            let edge = (N / 2 - (0.25 * ppd) as usize)..N / 2;
            let at_edge = (0..N).all(|y| edge.clone().any(|x| out.probability[(x, y)] > 0.75));
            assert!(at_edge, "{ppd} ppd, +{step}/255: the step's edge is not marked");
        }
    }
}

/// Probability summation: an observer fixating a pixel sees a difference there no more often
/// than one anywhere around it.
#[test]
fn the_local_map_never_exceeds_the_fixation_map() {
    let mut config = VdpConfig {
        viewing: ViewingConditions { size: ImageSize::PixelsPerDegree(30.0), ..Default::default() },
        ..VdpConfig::default()
    };
    config.pooling.fixation_map = true;
    let field = GrayImage::new(N, N, grey());
    let test = GrayImage::from_fn(N, N, |x, y| {
        let speckle = ((x * 7919 + y * 104_729) % 97) as f32 / 97.0 - 0.5;
        grey() * (1.0 + 0.2 * speckle * if x < N / 2 { 1.0 } else { 0.3 })
    });
    let out = Vdp::new(config).compare(&field, &test).unwrap();
    let fixation = out.fixation.expect("asked for");
    assert!(out.probability.pixels().iter().zip(fixation.pixels()).all(|(l, f)| l <= f));
    assert!(
        out.summary.percent_above_threshold > 1.0,
        "the speckle is visible: {}",
        out.summary.percent_above_threshold
    );
    let max = fixation.pixels().iter().copied().fold(0.0f32, f32::max);
    assert_eq!(f64::from(max), out.summary.fixation_probability);
}
