//! Test images with known content, shared by the perception tests and the bench.

#![allow(dead_code)]

use jnd_image::{DisplayModel, GrayImage};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// A Gabor patch of peak contrast `contrast` at `cpd` cycles/degree, orientation `theta`
/// (radians, 0 = vertical bars), σ = `sigma_deg`, centred, added to `background`.
pub fn add_gabor(background: &GrayImage, ppd: f64, cpd: f64, theta: f64, sigma_deg: f64, contrast: f64) -> GrayImage {
    let (w, h) = (background.width(), background.height());
    let sigma = sigma_deg * ppd;
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    let k = 2.0 * std::f64::consts::PI * cpd / ppd;
    GrayImage::from_fn(w, h, |x, y| {
        let (dx, dy) = (x as f64 - cx, y as f64 - cy);
        let envelope = (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp();
        let carrier = (k * (dx * theta.cos() + dy * theta.sin())).cos();
        let l = f64::from(background[(x, y)]);
        (l * (1.0 + contrast * envelope * carrier)) as f32
    })
}

/// A full-field sinusoidal grating of contrast `contrast` around `mean` cd/m².
pub fn grating(n: usize, ppd: f64, cpd: f64, theta: f64, mean: f64, contrast: f64) -> GrayImage {
    let k = 2.0 * std::f64::consts::PI * cpd / ppd;
    GrayImage::from_fn(n, n, |x, y| {
        let (x, y) = (x as f64, y as f64);
        (mean * (1.0 + contrast * (k * (x * theta.cos() + y * theta.sin())).cos())) as f32
    })
}

/// A rendering-like interior: a lit back wall with a soft light falloff, a floor, two boxes
/// with soft shadows, a textured rug, and a bright window; luminances from ~0.5 to ~400 cd/m².
pub fn interior(w: usize, h: usize) -> GrayImage {
    let (fw, fh) = (w as f64, h as f64);
    GrayImage::from_fn(w, h, |x, y| {
        let (u, v) = (x as f64 / fw, y as f64 / fh);
        let falloff = 1.0 / (1.0 + 4.0 * ((u - 0.4).powi(2) + (v - 0.1).powi(2)));
        let mut l = if v < 0.62 { 60.0 * falloff } else { 25.0 * falloff * (1.2 - 0.4 * v) };
        if (0.7..0.9).contains(&u) && (0.12..0.4).contains(&v) {
            l = 400.0;
        }
        for (x0, x1, top) in [(0.15, 0.35, 0.5), (0.5, 0.62, 0.42)] {
            if (x0..x1).contains(&u) && v > top && v < 0.85 {
                l = 18.0 * (1.0 - 0.5 * (v - top));
            }
            let shadow = (u - x1).max(0.0) / 0.08;
            if u > x1 && v > 0.62 && v < 0.85 && shadow < 1.0 {
                l *= 0.35 + 0.65 * shadow;
            }
        }
        if v > 0.86 && (0.2..0.8).contains(&u) {
            l *= 0.8 + 0.2 * ((u * 90.0).sin() * (v * 70.0).sin());
        }
        l.max(0.5) as f32
    })
}

/// `image` with multiplicative Gaussian noise of relative standard deviation `sigma`, the
/// way a Monte Carlo renderer's error looks, from a fixed seed.
pub fn with_noise(image: &GrayImage, sigma: f64, seed: u64) -> GrayImage {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    image.map(|l| {
        // Box–Muller.
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-12), rng.random());
        let n = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
        (f64::from(l) * (1.0 + sigma * n)).max(0.0) as f32
    })
}

/// `image` with low-frequency multiplicative noise: white noise blurred by a Gaussian of
/// `blur_px`, rescaled to relative standard deviation `sigma` — the blotches of an
/// unconverged photon-tracing solution.
pub fn with_blotches(image: &GrayImage, sigma: f64, blur_px: f64, seed: u64) -> GrayImage {
    let (w, h) = (image.width(), image.height());
    let white = with_noise(&GrayImage::new(w, h, 1.0), 1.0, seed).map(|v| f64::from(v) - 1.0);
    let radius = (3.0 * blur_px).ceil() as isize;
    let kernel: Vec<f64> = (-radius..=radius).map(|i| (-(i * i) as f64 / (2.0 * blur_px * blur_px)).exp()).collect();
    let blur = |src: &jnd_image::Image<f64>, horizontal: bool| {
        jnd_image::Image::from_fn(w, h, |x, y| {
            let mut s = 0.0;
            for (k, &g) in kernel.iter().enumerate() {
                let o = k as isize - radius;
                let (sx, sy) = if horizontal { (x as isize + o, y as isize) } else { (x as isize, y as isize + o) };
                s += g * src[(sx.clamp(0, w as isize - 1) as usize, sy.clamp(0, h as isize - 1) as usize)];
            }
            s
        })
    };
    let field = blur(&blur(&white, true), false);
    let sd = (field.pixels().iter().map(|v| v * v).sum::<f64>() / (w * h) as f64).sqrt();
    GrayImage::from_fn(w, h, |x, y| (f64::from(image[(x, y)]) * (1.0 + sigma * field[(x, y)] / sd)).max(0.0) as f32)
}

/// Display code values in [0, 1] of `image` (cd/m²) on the default display, three channels
/// per pixel, as the peer metrics (flip-rs, colorvideovdp) take them.
pub fn display_codes(image: &GrayImage) -> Vec<f32> {
    let display = DisplayModel::default();
    image.pixels().iter().flat_map(|&l| [display.code_value(l); 3]).collect()
}
