//! `jnd aqm FRAME_A FRAME_B`: the animation quality metric, the VDP for frames whose
//! patterns move at the velocity of their pixel flow.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::anyhow;
use jnd_hvs::{Aqm, AqmConfig, EyeMovements, ImageVelocity};
use jnd_image::{LayerPixels, ReadLimits};
use serde_json::json;

use super::vdp::ComparisonArgs;
use crate::failure::{Failure, usage};

/// The EXR layer that carries the image velocity: R is the horizontal and G the vertical
/// (down) velocity, in degrees of visual angle per second; `jnd walkthrough` writes it.
pub const VELOCITY_LAYER: &str = "velocity";

/// Flags of `jnd aqm`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The frames, viewing conditions and outputs (as `jnd vdp`).
    #[command(flatten)]
    pub comparison: ComparisonArgs,
    /// EXR whose `velocity` layer gives the image velocity (°/s); by default the test
    /// frame's, else the reference frame's.
    #[arg(long, value_name = "FLOW.exr")]
    pub velocity: Option<PathBuf>,
    /// Fraction of a pattern's velocity that smooth pursuit tracks (0 for a fixating eye).
    #[arg(long, default_value_t = 0.82)]
    pub pursuit_gain: f64,
    /// Drift velocity of the eye (°/s).
    #[arg(long, default_value_t = 0.15)]
    pub drift: f64,
    /// Fastest smooth pursuit (°/s).
    #[arg(long, default_value_t = 80.0)]
    pub max_pursuit: f64,
}

/// Reads the `velocity` layer of `path`, `None` if the file has none.
fn velocity_of(path: &Path, limits: &ReadLimits) -> Result<Option<ImageVelocity>, Failure> {
    let layers = jnd_image::list_exr_layers(path).unwrap_or_default();
    if !layers.iter().any(|l| l.name == VELOCITY_LAYER) {
        return Ok(None);
    }
    let layer = jnd_image::read_exr_layer(path, Some(VELOCITY_LAYER), limits)?;
    let LayerPixels::Rgb(v) = layer.pixels else {
        return Err(Failure::input(anyhow!("{}: the velocity layer needs channels R and G (°/s)", path.display())));
    };
    if let Some(report) = v.non_finite() {
        return Err(Failure::input(anyhow!("{}: the velocity layer has {report}", path.display())));
    }
    let x = v.map(|p| p[0]);
    let y = v.map(|p| p[1]);
    Ok(Some(ImageVelocity { x, y }))
}

/// Runs `jnd aqm`.
pub fn run(args: &Args, limits: &ReadLimits) -> Result<ExitCode, Failure> {
    let started = Instant::now();
    let c = &args.comparison;
    let viewing = c.validate()?;
    let eye = EyeMovements {
        pursuit_gain: args.pursuit_gain,
        drift_deg_per_s: args.drift,
        max_pursuit_deg_per_s: args.max_pursuit,
    };
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if !((0.0..=1.0).contains(&eye.pursuit_gain)
        && positive(eye.drift_deg_per_s)
        && positive(eye.max_pursuit_deg_per_s))
    {
        return Err(usage("--pursuit-gain must be within 0…1, --drift and --max-pursuit positive"));
    }
    let sources: Vec<&Path> = match &args.velocity {
        Some(p) => vec![p.as_path()],
        None => vec![c.test.as_path(), c.reference.as_path()],
    };
    let mut velocity = None;
    for path in &sources {
        if let Some(v) = velocity_of(path, limits)? {
            velocity = Some(((*path).to_path_buf(), v));
            break;
        }
    }
    let Some((velocity_file, velocity)) = velocity else {
        let names: Vec<String> = sources.iter().map(|p| p.display().to_string()).collect();
        return Err(Failure::input(anyhow!(
            "{}: no `{VELOCITY_LAYER}` layer (R, G in °/s); give the frames' pixel flow with --velocity FILE.exr",
            names.join(" or ")
        )));
    };
    let pair = c.load(&viewing, limits, |_, _| ())?;
    if !velocity.x.same_size(&pair.reference) {
        return Err(Failure::input(anyhow!(
            "{}: the velocity layer is {}×{}, the frames {}×{}",
            velocity_file.display(),
            velocity.x.width(),
            velocity.x.height(),
            pair.reference.width(),
            pair.reference.height()
        )));
    }
    let aqm =
        Aqm::new(AqmConfig { viewing, static_csf: c.viewing.csf(), eye, pooling: c.pooling(), ..AqmConfig::default() });
    let out = aqm.compare(&pair.reference, &pair.test, &velocity).map_err(|e| c.failure(e))?;
    let tonemap = pair.tonemap.clone();
    let mean_speed =
        velocity.speed().pixels().iter().map(|&v| f64::from(v)).sum::<f64>() / velocity.x.pixels().len() as f64;
    c.write_maps(&viewing, pair, &out)?;
    let s = &out.summary;
    let seconds = started.elapsed().as_secs_f64();
    c.note_viewing(s);
    if c.json {
        let mut v = c.summary_json(s, seconds);
        v["velocity"] = json!(velocity_file.display().to_string());
        v["mean_speed_deg_per_s"] = json!(mean_speed);
        v["config"] = json!({
            "tonemap": tonemap,
            "pursuit_gain": eye.pursuit_gain,
            "drift_deg_per_s": eye.drift_deg_per_s,
            "max_pursuit_deg_per_s": eye.max_pursuit_deg_per_s,
        });
        println!("{v}");
    } else {
        c.print_summary(s, &tonemap, seconds);
        if !super::quiet() {
            println!("  image velocity from {}: mean {mean_speed:.2} °/s", velocity_file.display());
        }
    }
    Ok(c.exit_code("aqm", s))
}
