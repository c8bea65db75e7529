//! The VDP against its peers, flip-rs (FLIP) and colorvideovdp (ColorVideoVDP), on the
//! bench's rendering-like pair (an interior with 2 % noise): each metric runs in turn,
//! round after round, and the fastest run of each is kept, so a machine whose speed drifts
//! from minute to minute (other tenants) cannot bias the ratios.
//!
//! `cargo run --release -p jnd-hvs --example peers -- WIDTH HEIGHT [ROUNDS]`

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use jnd_hvs::{Vdp, VdpConfig, ViewingConditions};

/// The fastest of `rounds` runs of each of `runs`, taken in turn, in seconds.
fn fastest_in_turn<const N: usize>(rounds: usize, mut runs: [&mut dyn FnMut(); N]) -> [f64; N] {
    let mut best = [f64::INFINITY; N];
    for _ in 0..rounds {
        for (run, best) in runs.iter_mut().zip(&mut best) {
            let start = Instant::now();
            run();
            *best = best.min(start.elapsed().as_secs_f64());
        }
    }
    best
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let (w, h) = (args.first().copied().unwrap_or(512), args.get(1).copied().unwrap_or(512));
    let rounds = args.get(2).copied().unwrap_or(10);
    let reference = common::interior(w, h);
    let test = common::with_noise(&reference, 0.02, 42);
    let vdp = Vdp::new(VdpConfig::default());
    vdp.prepare(w, h);

    let (r, t) = (common::display_codes(&reference), common::display_codes(&test));
    let (flip_ref, flip_test) = (flip_rs::RgbImage::new(w, h, r.clone())?, flip_rs::RgbImage::new(w, h, t.clone())?);
    let ppd = ViewingConditions::default().pixels_per_degree(w, h) as f32;
    let (cv_ref, cv_test) = (colorvideovdp::Image::new(w, h, 3, r)?, colorvideovdp::Image::new(w, h, 3, t)?);
    let display = colorvideovdp::DisplayModel::from_name("standard_fhd")?;
    let cvvdp = colorvideovdp::Cvvdp::new(display, colorvideovdp::Options::default())?;

    let [jnd, flip, cv] = fastest_in_turn(
        rounds,
        [
            &mut || drop(vdp.compare(&reference, &test).expect("valid pair")),
            &mut || drop(flip_rs::ldr_flip(&flip_ref, &flip_test, ppd).expect("valid pair")),
            &mut || drop(cvvdp.predict_image(&cv_test, &cv_ref, colorvideovdp::Color::Srgb).expect("valid pair")),
        ],
    );
    println!(
        "{w}×{h}, fastest of {rounds} in turn: jnd {:.1} ms, flip-rs {:.1} ms, colorvideovdp {:.1} ms; \
         jnd / flip-rs {:.2}, colorvideovdp / jnd {:.2}",
        1e3 * jnd,
        1e3 * flip,
        1e3 * cv,
        jnd / flip,
        cv / jnd
    );
    Ok(())
}
