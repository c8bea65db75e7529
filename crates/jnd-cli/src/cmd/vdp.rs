//! `jnd vdp REFERENCE TEST`: the probability that a person sees the difference, per pixel.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::anyhow;
use clap::ValueEnum;
use jnd_hvs::{
    Adaptation, Contrast, Decomposition, LearningSlope, Masking, Pooling, Vdp, VdpConfig, VdpError, VdpOutput,
    VdpSummary, ViewingConditions,
};
use jnd_image::{Exposure, GrayImage, ImageError, Layer, PixelEncoding, ReadLimits, THRESHOLD_1JND, TumblinRushmeier};
use serde_json::json;

use crate::failure::{Failure, usage};

/// Decomposition choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DecompositionArg {
    /// Cortex transform, 31 channels.
    Cortex,
    /// Laplacian pyramid with 4 orientations, 21 channels.
    Laplacian,
}

/// Adaptation choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AdaptationArg {
    /// A low-pass of the images around each pixel.
    Local,
    /// The mean of the images.
    Global,
    /// Each pixel's own luminance.
    Pixel,
}

/// Contrast choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ContrastArg {
    /// Relative to the local mean.
    Local,
    /// Relative to the image mean.
    Global,
}

/// How scene-referred (EXR, HDR) inputs reach the display before they are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TonemapArg {
    /// Tumblin and Rushmeier's brightness-preserving operator (the renderer's PNG).
    TumblinRushmeier,
    /// The log-mean at 18 % of the display's peak.
    Exposure,
    /// None: the values are display luminance already (cd/m²), compared as they are.
    None,
}

/// Masking choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MaskingArg {
    /// The smaller threshold elevation of the two images.
    Mutual,
    /// The reference image's elevation only.
    MaskOnly,
}

/// How two images are read and shown before a metric compares them: the display, the
/// observer, the tone mapping of scene-referred inputs, and the outputs every metric writes.
#[derive(Debug, clap::Args)]
pub struct ComparisonArgs {
    /// The reference (mask) image: EXR/HDR in cd/m², or PNG/JPEG shown on the display.
    pub reference: PathBuf,
    /// The test (target) image, of the same size.
    pub test: PathBuf,
    /// Write the local probability map (where a difference would be seen) as a heat map over
    /// the dimmed reference (PNG).
    #[arg(long, value_name = "MAP.png")]
    pub map: Option<PathBuf>,
    /// Write the local probabilities (`probability`), the fixation map (`fixation`: an
    /// observer looking at each pixel, pooled over the aperture around it) and both
    /// luminances as EXR layers.
    #[arg(long, value_name = "MAP.exr")]
    pub map_exr: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// The observer.
    #[command(flatten)]
    pub viewing: super::ViewingArgs,
    /// How EXR/HDR inputs (scene luminance) are shown on the display before they are
    /// compared; both through the reference's adaptation. `none` takes them as display
    /// luminance. PNG/JPEG are display images already.
    #[arg(long, value_enum, default_value_t = TonemapArg::TumblinRushmeier)]
    pub tonemap: TonemapArg,
    /// Exit with code 3 when more than this percent of pixels is above one JND (for CI
    /// image checks).
    #[arg(long, value_name = "PERCENT")]
    pub fail_above: Option<f64>,
    /// Multiply EXR/HDR values by this to get cd/m².
    #[arg(long, default_value_t = 1.0)]
    pub exr_scale: f32,
    /// EXR layer to compare (the first by default).
    #[arg(long)]
    pub layer: Option<String>,
}

/// The pair as the display shows it.
pub struct DisplayedPair {
    /// Reference luminance on the display (cd/m²).
    pub reference: GrayImage,
    /// Test luminance on the display (cd/m²).
    pub test: GrayImage,
    /// The tone mapping's spelling, or `display` for display-referred inputs.
    pub tonemap: String,
}

impl ComparisonArgs {
    /// Checks the flags and the outputs before any work; returns the viewing conditions.
    pub fn validate(&self) -> Result<ViewingConditions, Failure> {
        if !(self.exr_scale.is_finite() && self.exr_scale > 0.0) {
            return Err(usage(format!("--exr-scale must be positive (got {})", self.exr_scale)));
        }
        if let Some(p) = self.fail_above
            && !(0.0..=100.0).contains(&p)
        {
            return Err(usage(format!("--fail-above must be a percentage within 0…100 (got {p})")));
        }
        let viewing = self.viewing.conditions()?;
        let mut outputs: Vec<(&Path, &[&str])> = Vec::new();
        if let Some(map) = &self.map {
            outputs.push((map, &["png"]));
        }
        if let Some(map) = &self.map_exr {
            outputs.push((map, &["exr"]));
        }
        super::check_outputs(&[&self.reference, &self.test], &outputs)?;
        Ok(viewing)
    }

    /// Reads both images and shows them on the display of `viewing`. `sized(width, height)`
    /// runs once the reference is read, while the test may still be decoding.
    pub fn load(
        &self,
        viewing: &ViewingConditions,
        limits: &ReadLimits,
        sized: impl Fn(usize, usize) + Sync,
    ) -> Result<DisplayedPair, Failure> {
        // Decoding is serial within an image: the two are read at once.
        let (reference, test) = rayon::join(
            || {
                let read = self.luminance(&self.reference, viewing, limits);
                if let Ok((image, _)) = &read {
                    sized(image.width(), image.height());
                }
                read
            },
            || self.luminance(&self.test, viewing, limits),
        );
        let ((reference, ref_encoding), (test, test_encoding)) = (reference?, test?);
        let scene_referred = ref_encoding == PixelEncoding::SceneLinear && test_encoding == PixelEncoding::SceneLinear;
        let display = viewing.display();
        let (reference, test) = match (scene_referred, self.tonemap) {
            (true, TonemapArg::TumblinRushmeier) => {
                jnd_image::displayed_luminance(&TumblinRushmeier { display, scene_adaptation: None }, &reference, &test)
            }
            (true, TonemapArg::Exposure) => jnd_image::displayed_luminance(
                &Exposure { display, scene_adaptation: None, compensation_ev: 0.0 },
                &reference,
                &test,
            ),
            _ => (reference, test),
        };
        let tonemap = if scene_referred { spelling(self.tonemap) } else { "display".to_string() };
        Ok(DisplayedPair { reference, test, tonemap })
    }

    /// Reads an image as luminance in cd/m², refusing NaN and infinite values.
    fn luminance(
        &self,
        path: &Path,
        viewing: &ViewingConditions,
        limits: &ReadLimits,
    ) -> Result<(GrayImage, PixelEncoding), Failure> {
        // Code values are finite and non-negative: a display image goes straight to luminance.
        if matches!(jnd_image::Format::from_path(path), Some(jnd_image::Format::Png | jnd_image::Format::Jpeg)) {
            return Ok((jnd_image::read_luminance(path, limits, &viewing.display())?, PixelEncoding::DisplayLinear));
        }
        let decoded = jnd_image::read_image_layer(path, self.layer.as_deref(), limits)?;
        if let Some(report) = decoded.rgb.non_finite() {
            return Err(ImageError::NonFinite { path: path.to_path_buf(), report }.into());
        }
        super::refuse_negative(path, &decoded.rgb)?;
        let l = decoded.luminance(&viewing.display());
        let l = if decoded.encoding == PixelEncoding::SceneLinear { l.map(|v| v * self.exr_scale) } else { l };
        Ok((l, decoded.encoding))
    }

    /// A metric's error, naming the files.
    pub fn failure(&self, e: VdpError) -> Failure {
        match e {
            VdpError::SizeMismatch { reference: r, test: t } => Failure::input(anyhow!(
                "{} is {}×{} but {} is {}×{}: the metric compares images of the same size",
                self.reference.display(),
                r.0,
                r.1,
                self.test.display(),
                t.0,
                t.1
            )),
            VdpError::Empty(which) => {
                let path = if which == jnd_hvs::Which::Reference { &self.reference } else { &self.test };
                Failure::input(anyhow!("{}: the image has no pixels", path.display()))
            }
            other => Failure::input(other),
        }
    }

    /// Pooling as the VDP's default, with the fixation map when the EXR map is written.
    pub fn pooling(&self) -> Pooling {
        Pooling { fixation_map: self.map_exr.is_some(), ..VdpConfig::default().pooling }
    }

    /// Writes the heat map and the EXR map the flags ask for.
    pub fn write_maps(&self, viewing: &ViewingConditions, pair: DisplayedPair, out: &VdpOutput) -> Result<(), Failure> {
        if let Some(path) = &self.map {
            let display = viewing.display();
            let background = pair.reference.map(|l| display.code_value(l));
            jnd_image::write_png(path, &jnd_image::heat_map(&out.probability, Some(&background)))?;
        }
        if let Some(path) = &self.map_exr {
            let mut layers = vec![Layer::gray("probability", out.probability.clone())];
            layers.extend(out.fixation.clone().map(|f| Layer::gray("fixation", f)));
            layers.extend([Layer::gray("reference", pair.reference), Layer::gray("test", pair.test)]);
            jnd_image::write_exr(path, &layers)?;
        }
        Ok(())
    }

    /// The summary keys every metric's JSON has.
    pub fn summary_json(&self, s: &VdpSummary, seconds: f64) -> serde_json::Value {
        json!({
            "reference": self.reference.display().to_string(),
            "test": self.test.display().to_string(),
            "width": s.width,
            "height": s.height,
            "pixels_per_degree": s.pixels_per_degree,
            "adaptation_luminance": s.adaptation_luminance,
            "threshold": THRESHOLD_1JND,
            "percent_above_threshold": s.percent_above_threshold,
            "percent_above_2jnd": s.percent_above_2jnd,
            "percent_above_95": s.percent_above_95,
            "max_probability": s.max_probability,
            "fixation_probability": s.fixation_probability,
            "detection_probability": s.detection_probability,
            "pooled_jnd": s.pooled_jnd,
            "viewing": self.viewing.json(s.pixels_per_degree),
            "seconds": seconds,
        })
    }

    /// A note on stderr when the viewing conditions put the image's pixels where vision
    /// cannot judge them: below 8 pixels per degree the finest pattern an image holds (half
    /// the pixel rate) is coarser than the 4 cycles/degree where contrast sensitivity peaks;
    /// above 240 it is beyond the eye's resolution limit of about 60 cycles/degree.
    pub fn note_viewing(&self, s: &VdpSummary) {
        let ppd = s.pixels_per_degree;
        let why = if ppd < 8.0 {
            "each pixel spans more than 7.5 arcmin, so the image holds nothing finer than 4 cycles/degree, where the \
             eye is most sensitive"
        } else if ppd > 240.0 {
            "its finest patterns are beyond the eye's resolution of about 60 cycles/degree"
        } else {
            return;
        };
        if !super::quiet() {
            eprintln!(
                "note: the image is seen at {ppd:.1} pixels/degree: {why}; check --viewing-distance and \
                 --display-diagonal, or give --ppd"
            );
        }
    }

    /// The summary lines every metric prints.
    pub fn print_summary(&self, s: &VdpSummary, tonemap: &str, seconds: f64) {
        if super::quiet() {
            return;
        }
        println!(
            "{} vs {}: {}×{} pixels at {:.1} pixels/degree, mean {:.3} cd/m² as displayed ({tonemap})",
            self.reference.display(),
            self.test.display(),
            s.width,
            s.height,
            s.pixels_per_degree,
            s.adaptation_luminance
        );
        println!("  P > 0.75   (1 JND): {:8.3} % of pixels", s.percent_above_threshold);
        println!("  P > 0.9375 (2 JND): {:8.3} % of pixels", s.percent_above_2jnd);
        println!(
            "  max P: {:.4}   fixating the most visible place: P {:.4}   whole image: P {:.4}, {:.3} JND   ({seconds:.3} s)",
            s.max_probability, s.fixation_probability, s.detection_probability, s.pooled_jnd
        );
    }

    /// Exit code 3 when `--fail-above` is exceeded.
    pub fn exit_code(&self, command: &str, s: &VdpSummary) -> ExitCode {
        match self.fail_above {
            Some(limit) if s.percent_above_threshold > limit => {
                eprintln!(
                    "jnd {command}: {:.3} % of pixels above one JND exceeds --fail-above {limit}",
                    s.percent_above_threshold
                );
                ExitCode::from(3)
            }
            _ => ExitCode::SUCCESS,
        }
    }
}

/// Flags of `jnd vdp`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The inputs, viewing conditions and outputs.
    #[command(flatten)]
    pub comparison: ComparisonArgs,
    /// Channel decomposition.
    #[arg(long, value_enum, default_value_t = DecompositionArg::Cortex)]
    pub decomposition: DecompositionArg,
    /// What the eye adapts to.
    #[arg(long, value_enum, default_value_t = AdaptationArg::Local)]
    pub adaptation: AdaptationArg,
    /// Local or global contrast.
    #[arg(long, value_enum, default_value_t = ContrastArg::Local)]
    pub contrast: ContrastArg,
    /// Mutual or mask-only masking.
    #[arg(long, value_enum, default_value_t = MaskingArg::Mutual)]
    pub masking: MaskingArg,
    /// Learning slope of the masking function, 0.65…1.
    #[arg(long, default_value_t = 1.0, conflicts_with = "per_band_slope")]
    pub learning_slope: f64,
    /// Learning slope per band: 0.7 baseband, 0.8 bands 4–5, 1.0 bands 1–3.
    #[arg(long)]
    pub per_band_slope: bool,
    /// Low-pass the threshold elevation maps (phase uncertainty).
    #[arg(long)]
    pub phase_uncertainty: bool,
}

impl Args {
    fn config(&self) -> Result<VdpConfig, Failure> {
        if !(0.65..=1.0).contains(&self.learning_slope) {
            return Err(usage(format!("--learning-slope must be within 0.65…1 (got {})", self.learning_slope)));
        }
        let viewing = self.comparison.validate()?;
        Ok(VdpConfig {
            viewing,
            csf: self.comparison.viewing.csf(),
            decomposition: match self.decomposition {
                DecompositionArg::Cortex => Decomposition::Cortex,
                DecompositionArg::Laplacian => Decomposition::LaplacianPyramid,
            },
            adaptation: match self.adaptation {
                AdaptationArg::Local => Adaptation::Local,
                AdaptationArg::Global => Adaptation::Global,
                AdaptationArg::Pixel => Adaptation::Pixel,
            },
            contrast: match self.contrast {
                ContrastArg::Local => Contrast::Local,
                ContrastArg::Global => Contrast::Global,
            },
            masking: match self.masking {
                MaskingArg::Mutual => Masking::Mutual,
                MaskingArg::MaskOnly => Masking::MaskOnly,
            },
            learning_slope: if self.per_band_slope {
                LearningSlope::PerBand
            } else {
                LearningSlope::Uniform(self.learning_slope)
            },
            phase_uncertainty: self.phase_uncertainty,
            pooling: self.comparison.pooling(),
            ..VdpConfig::default()
        })
    }
}

/// The command-line spelling of a choice.
fn spelling(choice: impl ValueEnum) -> String {
    choice.to_possible_value().map(|v| v.get_name().to_string()).unwrap_or_default()
}

/// Runs `jnd vdp`.
pub fn run(args: &Args, limits: &ReadLimits) -> Result<ExitCode, Failure> {
    let started = Instant::now();
    let config = args.config()?;
    let c = &args.comparison;
    let vdp = Vdp::new(config);
    // The metric plans for the size while the test image is still being decoded.
    let pair = c.load(&config.viewing, limits, |w, h| vdp.prepare(w, h))?;
    let out = vdp.compare(&pair.reference, &pair.test).map_err(|e| c.failure(e))?;
    let tonemap = pair.tonemap.clone();
    c.write_maps(&config.viewing, pair, &out)?;
    let s = &out.summary;
    let seconds = started.elapsed().as_secs_f64();
    c.note_viewing(s);
    if c.json {
        let mut v = c.summary_json(s, seconds);
        v["config"] = json!({
            "tonemap": tonemap,
            "decomposition": spelling(args.decomposition),
            "adaptation": spelling(args.adaptation),
            "contrast": spelling(args.contrast),
            "masking": spelling(args.masking),
            "learning_slope": if args.per_band_slope { json!("per-band") } else { json!(args.learning_slope) },
            "phase_uncertainty": config.phase_uncertainty,
            "adaptation_sigma_deg": config.adaptation_sigma_deg,
            "channel_pooling_exponent": config.pooling.channel_exponent,
            "spatial_pooling_exponent": config.pooling.exponent,
            "aperture_sigma_deg": config.pooling.aperture_sigma_deg,
        });
        println!("{v}");
    } else {
        c.print_summary(s, &tonemap, seconds);
    }
    Ok(c.exit_code("vdp", s))
}
