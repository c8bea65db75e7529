//! The VDP against psychophysics: predicted detection thresholds of the ModelFest stimuli
//! against the thresholds measured by 16 observers.
//!
//! ModelFest (T. Carney et al., "Modelfest: year one results and plans for future years",
//! Proc. SPIE 3959, 2000; A. B. Watson and A. J. Ahumada, "A standard model for foveal
//! detection of spatial contrast", Journal of Vision 5(9):6, 2005) is a set of 43 stimuli
//! shown on a 30 cd/m² field at 120 pixels/degree, 256 × 256 pixels, whose contrast
//! thresholds were measured in several laboratories. `data/modelfest.csv` holds the
//! calibration subset used here (stimuli 1–14 and 26–30): Gabor patches of fixed size and of
//! fixed bandwidth, Gaussian blobs and an edge, with the mean of log₁₀ sensitivity over
//! 16 observers × 4 thresholds each, as published.
//!
//! The predicted threshold is the peak contrast at which the VDP's fixation
//! probability — an observer looking at the stimulus, as in the experiment — reaches 0.75,
//! found by bisection on log contrast. Thresholds are compared in dB (`20 log₁₀ c`), after
//! one offset common to all stimuli (the experiment's 2IFC criterion and duration are not the
//! model's): the RMS error that remains measures the model's shape across frequency, size
//! and form, which is what calibration can get wrong.

use jnd_hvs::{Aqm, AqmConfig, ImageSize, ImageVelocity, Vdp, VdpConfig, VdpError, ViewingConditions};
use jnd_image::GrayImage;

use crate::ValidationError;

/// ModelFest's display: pixels per degree, image size, background luminance (cd/m²).
pub const PIXELS_PER_DEGREE: f64 = 120.0;
/// Image width and height, pixels.
pub const IMAGE_SIZE: usize = 256;
/// Background luminance, cd/m².
pub const BACKGROUND: f64 = 30.0;

const DATA: &str = include_str!("../data/modelfest.csv");

/// The form of a stimulus: `L = L0 (1 + c p(x, y))` with `max |p| = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Form {
    /// `p = cos(2π f x) exp(−(x²/2σx² + y²/2σy²))`, f in cycles/degree.
    Gabor {
        /// Carrier frequency, cycles/degree.
        frequency_cpd: f64,
    },
    /// `p = exp(−(x²/2σx² + y²/2σy²))`.
    Gaussian,
    /// `p = sgn(x) exp(−(x²/2σx² + y²/2σy²))`.
    Edge,
}

/// One ModelFest stimulus and its measured threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct Stimulus {
    /// ModelFest's number.
    pub number: u32,
    /// ModelFest's name.
    pub name: String,
    /// The pattern.
    pub form: Form,
    /// Envelope σ along x and y, degrees.
    pub sigma_deg: (f64, f64),
    /// Mean measured threshold (peak contrast), dB.
    pub measured_db: f64,
    /// Spread of log₁₀ sensitivity across observers, as dB.
    pub observer_sd_db: f64,
}

impl Stimulus {
    /// The stimulus at peak contrast `contrast` on ModelFest's background, at 120 pixels/degree.
    pub fn image(&self, contrast: f64) -> GrayImage {
        let n = IMAGE_SIZE;
        let c = n as f64 / 2.0;
        let (sx, sy) = (self.sigma_deg.0 * PIXELS_PER_DEGREE, self.sigma_deg.1 * PIXELS_PER_DEGREE);
        GrayImage::from_fn(n, n, |x, y| {
            let (dx, dy) = (x as f64 + 0.5 - c, y as f64 + 0.5 - c);
            let envelope = (-(dx * dx / (2.0 * sx * sx) + dy * dy / (2.0 * sy * sy))).exp();
            let p = match self.form {
                Form::Gabor { frequency_cpd } => {
                    (2.0 * std::f64::consts::PI * frequency_cpd * dx / PIXELS_PER_DEGREE).cos() * envelope
                }
                Form::Gaussian => envelope,
                Form::Edge => dx.signum() * envelope,
            };
            (BACKGROUND * (1.0 + contrast * p)) as f32
        })
    }
}

/// The calibration subset, parsed from the bundled CSV.
pub fn stimuli() -> Result<Vec<Stimulus>, ValidationError> {
    let bad = |line: usize, what: &str| ValidationError::Data {
        path: "data/modelfest.csv".into(),
        line,
        reason: what.to_string(),
    };
    let mut out = Vec::new();
    for (i, line) in DATA.lines().enumerate().filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty()).skip(1) {
        let fields = split_csv(line);
        if fields.len() != 11 {
            return Err(bad(i + 1, "expected 11 columns"));
        }
        let (head, tail) = (&fields[..6], &fields[7..]);
        let number = |s: &String| s.trim().parse::<f64>().map_err(|_| bad(i + 1, &format!("not a number: {s:?}")));
        let form = match head[2].as_str() {
            "gabor" => Form::Gabor { frequency_cpd: number(&head[3])? },
            "gaussian" => Form::Gaussian,
            "edge" => Form::Edge,
            other => return Err(bad(i + 1, &format!("unknown kind {other:?}"))),
        };
        out.push(Stimulus {
            number: number(&head[0])? as u32,
            name: head[1].to_string(),
            form,
            sigma_deg: (number(&head[4])?, number(&head[5])?),
            measured_db: number(&tail[3])?,
            observer_sd_db: 20.0 * number(&tail[1])?,
        });
    }
    Ok(out)
}

/// Splits one CSV line at commas outside double quotes.
fn split_csv(line: &str) -> Vec<String> {
    let mut fields = vec![String::new()];
    let mut quoted = false;
    for ch in line.chars() {
        match ch {
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(String::new()),
            c => fields.last_mut().expect("one field at least").push(c),
        }
    }
    fields
}

/// Viewing distance, metres: ModelFest prescribes 0.5-arcmin pixels, which on the
/// 0.25–0.3 mm dot pitch of the laboratories' monitors is a distance near 1.9 m (an
/// estimate; the model uses the distance only in Daly's accommodation term `r_a`).
pub const VIEWING_DISTANCE_M: f64 = 1.9;

/// The VDP configuration for ModelFest's display: `base` at 120 pixels/degree from 1.9 m.
pub fn viewing(base: VdpConfig) -> VdpConfig {
    VdpConfig {
        viewing: ViewingConditions {
            size: ImageSize::PixelsPerDegree(PIXELS_PER_DEGREE),
            viewing_distance_m: VIEWING_DISTANCE_M,
            ..base.viewing
        },
        ..base
    }
}

/// The peak contrast at which `vdp`'s fixation probability reaches 0.75.
pub fn predicted_threshold(vdp: &Vdp, stimulus: &Stimulus) -> Result<f64, VdpError> {
    threshold_of(stimulus, |background, test| Ok(vdp.compare(background, test)?.summary.fixation_probability))
}

/// The peak contrast at which `largest_probability(background, stimulus)` — a metric's
/// largest pooled probability — reaches 0.75, by bisection on log contrast.
pub fn threshold_of(
    stimulus: &Stimulus,
    largest_probability: impl Fn(&GrayImage, &GrayImage) -> Result<f64, VdpError>,
) -> Result<f64, VdpError> {
    let background = stimulus.image(0.0);
    let (mut lo, mut hi) = (1e-4f64.ln(), 1f64.ln());
    for _ in 0..16 {
        let mid = 0.5 * (lo + hi);
        if largest_probability(&background, &stimulus.image(mid.exp()))? >= 0.75 { hi = mid } else { lo = mid }
    }
    Ok((0.5 * (lo + hi)).exp())
}

/// One stimulus's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The stimulus.
    pub stimulus: Stimulus,
    /// Predicted threshold, dB.
    pub predicted_db: f64,
    /// Predicted minus measured after the common offset, dB.
    pub error_db: f64,
}

/// The predicted thresholds and the fit's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// One row per stimulus.
    pub rows: Vec<Row>,
    /// The common offset (mean of predicted − measured), dB.
    pub offset_db: f64,
    /// RMS of the errors after the offset, dB.
    pub rmse_db: f64,
}

/// Predicts the thresholds of `stimuli` with `config` (at ModelFest's viewing conditions).
pub fn fit(config: VdpConfig, stimuli: &[Stimulus]) -> Result<Fit, ValidationError> {
    let vdp = Vdp::new(viewing(config));
    fit_with(stimuli, |s| predicted_threshold(&vdp, s))
}

/// Predicts the thresholds of `stimuli` with the animation quality metric `config` at zero
/// image velocity (at ModelFest's viewing conditions): the static limit of the
/// spatiovelocity model against the observers.
pub fn fit_aqm(config: AqmConfig, stimuli: &[Stimulus]) -> Result<Fit, ValidationError> {
    let aqm = Aqm::new(AqmConfig {
        viewing: viewing(VdpConfig { viewing: config.viewing, ..VdpConfig::default() }).viewing,
        ..config
    });
    let still = ImageVelocity::uniform(IMAGE_SIZE, IMAGE_SIZE, (0.0, 0.0));
    fit_with(stimuli, |s| threshold_of(s, |b, t| Ok(aqm.compare(b, t, &still)?.summary.fixation_probability)))
}

fn fit_with(
    stimuli: &[Stimulus],
    threshold: impl Fn(&Stimulus) -> Result<f64, VdpError>,
) -> Result<Fit, ValidationError> {
    let predicted = stimuli.iter().map(|s| Ok(20.0 * threshold(s)?.log10())).collect::<Result<Vec<f64>, VdpError>>()?;
    let n = stimuli.len() as f64;
    let offset_db = stimuli.iter().zip(&predicted).map(|(s, p)| p - s.measured_db).sum::<f64>() / n;
    let rows: Vec<Row> = stimuli
        .iter()
        .zip(predicted)
        .map(|(s, p)| Row { stimulus: s.clone(), predicted_db: p, error_db: p - s.measured_db - offset_db })
        .collect();
    let rmse_db = (rows.iter().map(|r| r.error_db * r.error_db).sum::<f64>() / n).sqrt();
    Ok(Fit { rows, offset_db, rmse_db })
}

/// The calibration target: RMS error after the common offset, dB.
pub const TARGET_RMSE_DB: f64 = 2.5;

/// The quick subset: a Gabor at low, peak and high frequency, a small fixed-bandwidth one,
/// the large Gaussian and the edge.
pub const QUICK_SUBSET: [u32; 6] = [1, 4, 8, 12, 26, 30];

/// The quick subset's RMS error when the calibration was made (dB); a run more than 1 dB
/// above it has regressed.
pub const QUICK_BASELINE_RMSE_DB: f64 = 1.24;

/// Whether a fit passes: within the target, and for the quick subset within 1 dB of its
/// baseline.
pub fn passes(fit: &Fit, quick: bool) -> bool {
    let limit = if quick { QUICK_BASELINE_RMSE_DB + 1.0 } else { TARGET_RMSE_DB };
    fit.rmse_db <= limit
}

/// The Gabor patches (stimuli 1–10), on which the animation quality metric is checked at
/// rest; the quick run takes the low, peak and high frequency ones.
pub fn gabor_stimuli(quick: bool) -> Result<Vec<Stimulus>, ValidationError> {
    let wanted = |n: u32| if quick { [1, 4, 8].contains(&n) } else { n <= 10 };
    Ok(stimuli()?.into_iter().filter(|s| wanted(s.number)).collect())
}

/// The stimuli of the quick subset.
pub fn quick_stimuli() -> Result<Vec<Stimulus>, ValidationError> {
    Ok(stimuli()?.into_iter().filter(|s| QUICK_SUBSET.contains(&s.number)).collect())
}
