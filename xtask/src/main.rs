//! Project automation, run as `cargo xtask <task>`.
//!
//! - `scenes`: writes the bundled procedural scenes and images into `scenes/`,
//!   deterministically (the same bytes on every run).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use jnd_image::{GrayImage, Layer, RgbImage, write_exr};

fn main() -> Result<()> {
    let task = std::env::args().nth(1).unwrap_or_default();
    match task.as_str() {
        "scenes" => scenes(&workspace_root().join("scenes")),
        _ => bail!("usage: cargo xtask scenes"),
    }
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace root").to_path_buf()
}

fn scenes(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join("point-light-floor.exr");
    let (beauty, illuminance) = point_light_floor();
    write_exr(&path, &[Layer::rgb("beauty", beauty), Layer::gray("illuminance", illuminance)])?;
    println!("wrote {}", path.display());
    Ok(())
}

/// A floor seen from straight above, lit by an isotropic point light, in cd/m².
///
/// 4 m × 4 m of Lambertian checkerboard (ρ = 0.3 and 0.7, 0.5 m squares) under a
/// 1000 cd point light 1.5 m above its centre, seen as 256 × 256 pixels by an orthographic
/// camera. Illuminance is `E = I cos θ / d² = I h / d³` (lux), luminance `L = ρ E / π`.
/// The light's housing shows as a 5 cm disc of 10⁵ cd/m², so the image spans seven
/// decades: a tone-mapping test with an analytic answer.
fn point_light_floor() -> (RgbImage, GrayImage) {
    const N: usize = 256;
    const SIZE_M: f64 = 4.0;
    const HEIGHT_M: f64 = 1.5;
    const INTENSITY_CD: f64 = 1000.0;
    const LAMP_RADIUS_M: f64 = 0.025;
    const LAMP_LUMINANCE: f32 = 1e5;
    // Warm white, normalised to unit luminance.
    const TINT: [f32; 3] = [1.1, 0.98, 0.8];
    let tint_y = jnd_image::luminance(TINT);
    let pos = |i: usize| (i as f64 + 0.5) / N as f64 * SIZE_M - SIZE_M / 2.0;
    let illuminance = GrayImage::from_fn(N, N, |x, y| {
        let (px, pz) = (pos(x), pos(y));
        let d = (px * px + pz * pz + HEIGHT_M * HEIGHT_M).sqrt();
        (INTENSITY_CD * HEIGHT_M / (d * d * d)) as f32
    });
    let beauty = RgbImage::from_fn(N, N, |x, y| {
        let (px, pz) = (pos(x), pos(y));
        if (px * px + pz * pz).sqrt() < LAMP_RADIUS_M {
            return TINT.map(|c| c / tint_y * LAMP_LUMINANCE);
        }
        let square = ((px + SIZE_M).div_euclid(0.5) + (pz + SIZE_M).div_euclid(0.5)) as i64;
        let rho = if square % 2 == 0 { 0.3 } else { 0.7 };
        let l = rho * illuminance[(x, y)] / std::f32::consts::PI;
        TINT.map(|c| c / tint_y * l)
    });
    (beauty, illuminance)
}
