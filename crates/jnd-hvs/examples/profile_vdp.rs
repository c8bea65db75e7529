//! Times repeated VDP runs on a 1920 × 1080 pair, for profilers (`perf record`).
//!
//! `cargo run --release -p jnd-hvs --example profile_vdp -- [RUNS] [WIDTH HEIGHT]`

use std::time::Instant;

use jnd_hvs::{Vdp, VdpConfig};
use jnd_image::GrayImage;

fn main() -> Result<(), jnd_hvs::VdpError> {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let runs = args.first().copied().unwrap_or(5);
    let (w, h) = (args.get(1).copied().unwrap_or(1920), args.get(2).copied().unwrap_or(1080));
    let reference = GrayImage::from_fn(w, h, |x, y| 20.0 + 0.05 * ((x * 7 + y * 13) % 97) as f32);
    let test = reference.map(|l| l * 1.01);
    let vdp = Vdp::new(VdpConfig::default());
    for _ in 0..runs {
        let start = Instant::now();
        let out = vdp.compare(&reference, &test)?;
        let ms = 1e3 * start.elapsed().as_secs_f64();
        println!("{ms:.1} ms, {:.2} % above threshold", out.summary.percent_above_threshold);
    }
    Ok(())
}
