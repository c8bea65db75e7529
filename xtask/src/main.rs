//! Project automation, run as `cargo xtask <task>`.
//!
//! - `scenes`: writes the bundled procedural scenes and images into `scenes/`,
//!   deterministically (the same bytes on every run).
//! - `validate [--quick] [--merl FILE]`: runs the validation cases and writes the report.
//! - `meshing-theater`: the meshing study on the theatre (a quarter of an hour), into
//!   `docs/meshing-theater.md`.
//! - `mitsuba-scores DIR`: judges Mitsuba 3's Cornell-box renders in DIR once, for the
//!   converged-image study's data.
//! - `judge-cornell FILE.exr...`: judges renders of the bundled Cornell box (256², its own
//!   camera) against the Mitsuba reference as the converged-image study does, and writes
//!   beside each a picture of where it is brighter (red) or darker (blue) than the reference.
//! - `building OUT_DIR [--triangles N] [--rooms R] [--lights L] [--fine]`: a generated office
//!   floor of about N triangles (default 1 000 000), R rooms (64) and L lights (one a room),
//!   for measuring memory and photon rate against scene size.

mod building;
mod gltf_writer;
mod peers;
mod scenes;
mod validate;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use jnd_image::{GrayImage, Layer, RgbImage, write_exr};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("scenes") => scenes(&workspace_root().join("scenes")),
        Some("validate") => validate::run(&workspace_root(), &args[1..]),
        Some("meshing-theater") => validate::meshing_theater(&workspace_root()),
        Some("mitsuba-scores") => {
            let dir = args.get(1).context("usage: cargo xtask mitsuba-scores DIR")?;
            validate::mitsuba_scores(&workspace_root(), Path::new(dir))
        }
        Some("judge-cornell") if args.len() > 1 => validate::judge_cornell(&args[1..]),
        Some("building") => building::run(&args[1..]),
        _ => bail!(
            "usage: cargo xtask scenes | cargo xtask validate [--quick] [--merl FILE.binary] | cargo xtask meshing-theater | cargo xtask mitsuba-scores DIR | cargo xtask judge-cornell FILE.exr... | cargo xtask building OUT_DIR [--triangles N] [--rooms R] [--lights L] [--fine]"
        ),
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
    scenes::write_all(dir)?;
    println!("wrote the glTF scenes into {}", dir.display());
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_scenes_are_deterministic_and_up_to_date() {
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        scenes(a.path()).unwrap();
        scenes(b.path()).unwrap();
        let committed = workspace_root().join("scenes");
        for entry in std::fs::read_dir(a.path()).unwrap() {
            let name = entry.unwrap().file_name();
            let first = std::fs::read(a.path().join(&name)).unwrap();
            assert_eq!(first, std::fs::read(b.path().join(&name)).unwrap(), "{name:?} differs between runs");
            let bundled = std::fs::read(committed.join(&name)).unwrap_or_default();
            assert!(first == bundled, "scenes/{name:?} is stale: run `cargo xtask scenes`");
        }
    }

    #[test]
    fn the_analytic_cube_faces_in_and_holds_a_100_cd_light() {
        let dir = tempfile::tempdir().unwrap();
        scenes::analytic_cube(dir.path()).unwrap();
        let text = std::fs::read_to_string(dir.path().join("analytic-cube.gltf")).unwrap();
        let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(doc["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"], 100.0);
        // Every flat normal points towards the centre: n · p < 0 at the vertex p.
        let bin = std::fs::read(dir.path().join("analytic-cube.bin")).unwrap();
        let floats: Vec<f32> = bin.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        let n = floats.len() / 6;
        let (positions, normals) = floats.split_at(3 * n);
        for (p, q) in positions.chunks_exact(3).zip(normals.chunks_exact(3)) {
            assert!(p[0] * q[0] + p[1] * q[1] + p[2] * q[2] < 0.0);
        }
    }
}
