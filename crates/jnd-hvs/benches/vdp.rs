//! The VDP's cost at 512 × 512 and 1920 × 1080 on an image pair with rendering-like noise,
//! beside the AQM's on the same pair, its FFT floor and the peers flip-rs (FLIP) and colorvideovdp (ColorVideoVDP) on
//! the same pairs, so the ratios come from one run on one machine.
//!
//! `cargo bench -p jnd-hvs --bench vdp`

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use jnd_hvs::{Aqm, AqmConfig, ImageVelocity, Vdp, VdpConfig};
use jnd_image::GrayImage;

const SIZES: [(usize, usize, &str); 2] = [(512, 512, "512x512"), (1920, 1080, "1920x1080")];

fn pair(w: usize, h: usize) -> (GrayImage, GrayImage) {
    let reference = common::interior(w, h);
    let test = common::with_noise(&reference, 0.02, 42);
    (reference, test)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("vdp");
    group.sample_size(10);
    for (w, h, name) in SIZES {
        let (reference, test) = pair(w, h);
        let vdp = Vdp::new(VdpConfig::default());
        vdp.compare(&reference, &test).expect("valid pair");
        group.bench_function(BenchmarkId::new("jnd-vdp", name), |b| b.iter(|| vdp.compare(&reference, &test).unwrap()));
        group.bench_function(BenchmarkId::new("fft-floor", name), |b| b.iter(|| vdp.run_transforms_only(w, h)));
        // The AQM on the same pair, its patterns panning at 3 °/s.
        let aqm = Aqm::new(AqmConfig::default());
        let velocity = ImageVelocity::uniform(w, h, (3.0, 0.0));
        aqm.compare(&reference, &test, &velocity).expect("valid pair");
        group.bench_function(BenchmarkId::new("jnd-aqm", name), |b| {
            b.iter(|| aqm.compare(&reference, &test, &velocity).unwrap())
        });

        let (r, t) = (common::display_codes(&reference), common::display_codes(&test));
        let flip_ref = flip_rs::RgbImage::new(w, h, r.clone()).unwrap();
        let flip_test = flip_rs::RgbImage::new(w, h, t.clone()).unwrap();
        let ppd = jnd_hvs::ViewingConditions::default().pixels_per_degree(w, h) as f32;
        group.bench_function(BenchmarkId::new("flip-rs", name), |b| {
            b.iter(|| flip_rs::ldr_flip(&flip_ref, &flip_test, ppd).unwrap())
        });

        let cv_ref = colorvideovdp::Image::new(w, h, 3, r).unwrap();
        let cv_test = colorvideovdp::Image::new(w, h, 3, t).unwrap();
        let display = colorvideovdp::DisplayModel::from_name("standard_fhd").unwrap();
        let metric = colorvideovdp::Cvvdp::new(display, colorvideovdp::Options::default()).unwrap();
        group.bench_function(BenchmarkId::new("colorvideovdp", name), |b| {
            b.iter(|| metric.predict_image(&cv_test, &cv_ref, colorvideovdp::Color::Srgb).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
