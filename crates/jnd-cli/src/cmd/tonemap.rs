//! `jnd tonemap IN -o OUT.png`: a scene-referred image shown on a display.

use std::path::PathBuf;

use anyhow::anyhow;
use jnd_image::{Exposure, ImageError, PixelEncoding, ReadLimits, ToneMap, TumblinRushmeier, Ward};

use crate::failure::{Failure, usage};

/// The tone-mapping operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Operator {
    /// Tumblin and Rushmeier's brightness-preserving operator (1993).
    TumblinRushmeier,
    /// Ward's contrast-based scale factor (1994).
    Ward,
    /// Linear exposure, log-mean at 18 % of peak, plus --exposure stops.
    Exposure,
}

/// Flags of `jnd tonemap`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene-referred input in cd/m² (.exr or .hdr).
    pub input: PathBuf,
    /// Output PNG (8-bit sRGB); `-` writes it to standard output.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The operator.
    #[arg(long, value_enum, default_value_t = Operator::TumblinRushmeier)]
    pub operator: Operator,
    /// Exposure compensation in stops (EV), for --operator exposure.
    #[arg(long, allow_negative_numbers = true)]
    pub exposure: Option<f32>,
    /// The display.
    #[command(flatten)]
    pub display: super::DisplayArgs,
    /// Scene adaptation luminance (cd/m²); the image's log-mean by default.
    #[arg(long)]
    pub adaptation_luminance: Option<f32>,
    /// EXR layer to show (the first by default).
    #[arg(long)]
    pub layer: Option<String>,
}

/// Runs `jnd tonemap`.
pub fn run(args: &Args, limits: &ReadLimits) -> Result<(), Failure> {
    if args.exposure.is_some() && args.operator != Operator::Exposure {
        return Err(usage("--exposure applies to --operator exposure only"));
    }
    if let Some(ev) = args.exposure.filter(|ev| !(ev.is_finite() && ev.abs() <= 64.0)) {
        return Err(usage(format!("--exposure must be a number of stops within ±64 (got {ev})")));
    }
    let display = args.display.model()?;
    if let Some(l) = args.adaptation_luminance.filter(|l| !(*l > 0.0 && l.is_finite())) {
        return Err(usage(format!("--adaptation-luminance must be positive (got {l})")));
    }
    let to_stdout = args.output.as_os_str() == "-";
    if !to_stdout {
        super::check_outputs(&[&args.input], &[(&args.output, &["png"])])?;
    }
    let input = jnd_image::read_image_layer(&args.input, args.layer.as_deref(), limits)?;
    if input.encoding != PixelEncoding::SceneLinear {
        return Err(Failure::input(anyhow!(
            "{}: holds display code values, not scene luminance; tone mapping takes an EXR or Radiance HDR image",
            args.input.display()
        )));
    }
    if let Some(report) = input.rgb.non_finite() {
        return Err(ImageError::NonFinite { path: args.input.clone(), report }.into());
    }
    super::refuse_negative(&args.input, &input.rgb)?;
    let shown = match args.operator {
        Operator::TumblinRushmeier => {
            TumblinRushmeier { display, scene_adaptation: args.adaptation_luminance }.tone_map(&input.rgb)
        }
        Operator::Ward => Ward { display, scene_adaptation: args.adaptation_luminance }.tone_map(&input.rgb),
        Operator::Exposure => Exposure {
            display,
            scene_adaptation: args.adaptation_luminance,
            compensation_ev: args.exposure.unwrap_or(0.0),
        }
        .tone_map(&input.rgb),
    };
    if to_stdout {
        let mut png = Vec::new();
        jnd_image::encode_png(&mut png, &shown, &args.output)?;
        return super::write_stdout(&png);
    }
    jnd_image::write_png(&args.output, &shown)?;
    Ok(())
}
