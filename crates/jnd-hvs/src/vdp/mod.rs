//! Daly's Visible Differences Predictor (S. Daly, "The Visible Differences Predictor: an
//! algorithm for the assessment of image fidelity", in *Digital Images and Human Vision*,
//! 1993), as K. Myszkowski's "Perception-based global illumination, rendering, and animation
//! techniques" (2002, §1.3) uses it, with spatial pooling added (Watson and Ahumada 2005).
//!
//! Given a reference (mask) and a test (target) image in cd/m², the VDP predicts for every
//! pixel the probability that an observer sees a difference there (the local map), and
//! pooled over space whether an observer would notice one at all. Three stages, each a
//! module:
//!
//! 1. `plan` — per image size: padding, decimated FFT grids, the decomposition's filters.
//! 2. `detection` and `channels` — the amplitude nonlinearity with the chosen
//!    [`Adaptation`]; the CSF on the spectrum; per channel ([`Decomposition`]) one inverse
//!    FFT, normalised contrast, threshold elevation by masking ([`Masking`]) and the
//!    psychometric exponent `Σ_k |ΔC_k / T_e,k|^3.5`, summed over channels.
//! 3. `pooling` — the local map (channels pooled per pixel), and Minkowski pooling over
//!    space for the fixation and whole-image answers.
//!
//! Cost is bound by FFTs. Both images travel through one complex FFT (reference in the real
//! part, test in the imaginary part: the filters are real and even, so each inverse FFT
//! returns both images' band at once).

pub(crate) mod channels;
pub(crate) mod detection;
pub(crate) mod plan;
pub(crate) mod pooling;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use jnd_image::{GrayImage, NonFinite, THRESHOLD_1JND, THRESHOLD_2JND};
use rayon::prelude::*;
use rustfft::num_complex::Complex32;

use self::detection::LogTable;
use self::plan::Plan;
pub use self::pooling::Pooling;
use crate::csf::CsfModel;
use crate::decomposition::Decomposition;
use crate::masking::{LearningSlope, Masking};
use crate::nonlinearity::Adaptation;
use crate::viewing::ViewingConditions;

/// How band values become contrasts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Contrast {
    /// Relative to the local mean response around each pixel (Myszkowski's variant, 2002 §1.3.1).
    #[default]
    Local,
    /// Relative to the mean response over the image (Daly's original).
    Global,
}

/// Every choice the VDP offers. `Default` is the configuration Myszkowski (2002) settled on —
/// Daly's CSF, the cortex transform, local adaptation and contrast, mutual masking — with
/// the sizes of adaptation and pooling calibrated on the ModelFest thresholds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdpConfig {
    /// Display and observer.
    pub viewing: ViewingConditions,
    /// The contrast sensitivity function.
    pub csf: CsfModel,
    /// The channel decomposition.
    pub decomposition: Decomposition,
    /// What the nonlinearity adapts to.
    pub adaptation: Adaptation,
    /// Global or local contrast.
    pub contrast: Contrast,
    /// σ (degrees of visual angle) of the Gaussian low-pass that gives the local adaptation
    /// luminance and the local mean response.
    pub adaptation_sigma_deg: f64,
    /// Mask-only or mutual masking.
    pub masking: Masking,
    /// The masking function's learning slope.
    pub learning_slope: LearningSlope,
    /// Low-pass the threshold elevation maps (phase uncertainty).
    pub phase_uncertainty: bool,
    /// Pooling over space.
    pub pooling: Pooling,
}

impl Default for VdpConfig {
    fn default() -> Self {
        Self {
            viewing: ViewingConditions::default(),
            csf: CsfModel::default(),
            decomposition: Decomposition::default(),
            adaptation: Adaptation::default(),
            contrast: Contrast::default(),
            adaptation_sigma_deg: ADAPTATION_SIGMA_DEG,
            masking: Masking::default(),
            learning_slope: LearningSlope::default(),
            phase_uncertainty: false,
            pooling: Pooling {
                channel_exponent: CHANNEL_EXPONENT,
                exponent: POOLING_EXPONENT,
                aperture_sigma_deg: APERTURE_SIGMA_DEG,
                fixation_map: false,
            },
        }
    }
}

/// Scales normalised contrasts so that the predicted thresholds of the ModelFest stimuli
/// (Watson and Ahumada 2005) agree with the measured ones on average (P = 0.75 of the
/// fixation probability taken as threshold).
pub const DETECTION_GAIN: f32 = 1.98;

/// Default σ of the adaptation low-pass, degrees.
pub const ADAPTATION_SIGMA_DEG: f64 = 1.0;

/// Default Minkowski exponent of pooling over channels.
pub const CHANNEL_EXPONENT: f64 = 2.0;

/// Default Minkowski exponent of pooling over space.
pub const POOLING_EXPONENT: f64 = 3.0;

/// Default σ of the pooling aperture, degrees.
pub const APERTURE_SIGMA_DEG: f64 = 1.0;

/// Which of the two inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    /// The reference (mask).
    Reference,
    /// The test (target).
    Test,
}

impl std::fmt::Display for Which {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Reference => "reference",
            Self::Test => "test",
        })
    }
}

/// Why the VDP cannot compare two images.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VdpError {
    /// The images differ in size.
    #[error("the images differ in size: reference {}×{}, test {}×{}", reference.0, reference.1, test.0, test.1)]
    SizeMismatch {
        /// Reference width and height.
        reference: (usize, usize),
        /// Test width and height.
        test: (usize, usize),
    },
    /// An image has no pixels.
    #[error("the {0} image has no pixels")]
    Empty(Which),
    /// An image holds NaN or infinite luminance.
    #[error("the {image} image has {report}")]
    NonFinite {
        /// Which image.
        image: Which,
        /// Counts and the first position.
        report: NonFinite,
    },
    /// The animation quality metric's velocity does not fit the frames.
    #[error("invalid image velocity: {0}")]
    Velocity(String),
    /// The viewing conditions are impossible.
    #[error("invalid viewing conditions: {0}")]
    Viewing(String),
}

/// The summary a VDP run reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdpSummary {
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Pixels per degree of visual angle.
    pub pixels_per_degree: f64,
    /// The mean luminance of the pair, where the CSF is evaluated (cd/m²).
    pub adaptation_luminance: f64,
    /// Percent of pixels whose local probability exceeds 0.75 (one JND): the figure
    /// stopping rules use.
    pub percent_above_threshold: f64,
    /// Percent of pixels with local P > 0.9375 (two JND).
    pub percent_above_2jnd: f64,
    /// Percent of pixels with local P > 0.95, as the classic VDP reports.
    pub percent_above_95: f64,
    /// The largest probability of the local map.
    pub max_probability: f64,
    /// The probability that an observer fixating where the difference is most visible sees
    /// it, pooling over the aperture around the point of fixation: the answer of a
    /// detection experiment (ModelFest thresholds are predicted from it).
    pub fixation_probability: f64,
    /// The probability that an observer free to look over the whole image sees a
    /// difference (pooling over all of it).
    pub detection_probability: f64,
    /// The whole image's difference in JNDs: the response pooled over every pixel, 1 at the
    /// threshold of an observer free to look everywhere (`detection_probability` =
    /// `1 − exp(−pooled_jnd^3.5)`). It keeps falling as a difference shrinks where the
    /// probabilities have saturated at 1.
    pub pooled_jnd: f64,
}

/// A probability map and its summary.
#[derive(Debug, Clone, PartialEq)]
pub struct VdpOutput {
    /// Probability of detection per pixel (the local map), 0…1.
    pub probability: GrayImage,
    /// The probability of detection for an observer fixating each pixel (pooled over the
    /// aperture), when [`Pooling::fixation_map`] asks for it.
    pub fixation: Option<GrayImage>,
    /// The summary.
    pub summary: VdpSummary,
}

/// Bytes the VDP (and the AQM, on its channels) holds per pixel of the images it compares:
/// both images, the FFT plans, the channel and threshold buffers and the output maps, the
/// fixation map included. Measured as the peak resident memory of `jnd vdp` on 512² to
/// 2048² pairs (58 bytes per pixel without the fixation map, 82 with it, at 2048²), with
/// a margin.
pub const VDP_BYTES_PER_PIXEL: u64 = 100;

/// The VDP: a configuration and the FFT plans it has made, reused across runs.
///
/// Plans and work buffers are kept per image size, so repeated comparisons of one size (a
/// convergence study, a stopping test) allocate only their output after the first.
#[derive(Debug)]
pub struct Vdp {
    config: VdpConfig,
    plans: PerSize<Plan>,
    /// The bands' sensitivities over adaptation luminance (local adaptation only).
    band_sensitivities: PerSize<Vec<LogTable>>,
}

/// What is kept per image size.
pub(crate) type PerSize<T> = Mutex<HashMap<(usize, usize), Arc<T>>>;

impl Vdp {
    /// A VDP with `config`.
    pub fn new(config: VdpConfig) -> Self {
        Self { config, plans: Mutex::new(HashMap::new()), band_sensitivities: Mutex::new(HashMap::new()) }
    }

    /// The configuration.
    pub fn config(&self) -> &VdpConfig {
        &self.config
    }

    pub(crate) fn plan(&self, width: usize, height: usize) -> Arc<Plan> {
        let mut plans = self.plans.lock().unwrap_or_else(|e| e.into_inner());
        plans
            .entry((width, height))
            .or_insert_with(|| Arc::new(Plan::new(self.config.decomposition, width, height)))
            .clone()
    }

    /// Makes what comparisons of `width × height` images need before their pixels (FFT
    /// plans, filter and sensitivity tables), which the first comparison of a size otherwise
    /// makes itself: a caller that learns the size before its images are ready (a command
    /// still decoding them) can overlap the two.
    pub fn prepare(&self, width: usize, height: usize) {
        if width > 0 && height > 0 && self.config.viewing.validate().is_ok() {
            let plan = self.plan(width, height);
            self.band_sensitivities(&plan, self.config.viewing.pixels_per_degree(width, height));
        }
    }

    /// The bands' sensitivities over adaptation luminance for `plan`'s size (empty unless
    /// adaptation is local).
    fn band_sensitivities(&self, plan: &Plan, ppd: f64) -> Arc<Vec<LogTable>> {
        if self.config.adaptation != Adaptation::Local {
            return Arc::default();
        }
        let mut tables = self.band_sensitivities.lock().unwrap_or_else(|e| e.into_inner());
        let tables = tables
            .entry((plan.width, plan.height))
            .or_insert_with(|| Arc::new(detection::band_sensitivities(&self.config, plan, ppd)));
        tables.clone()
    }

    /// Runs only the Fourier transforms a comparison of `width × height` images performs
    /// (the forward transform and every channel's inverse, on the same grids, skipping the
    /// same empty rows), on scratch data: the floor against which the VDP's own work is
    /// measured.
    pub fn run_transforms_only(&self, width: usize, height: usize) {
        let plan = self.plan(width, height);
        let mut ws = plan.take_workspace();
        ws.spectrum.iter_mut().for_each(|z| *z = Complex32::new(1.0, 0.5));
        plan.levels[0].fft.forward(&mut ws.spectrum, &mut ws.channel);
        let mut sink = vec![0f32; plan.pw * plan.ph];
        for group in channels::channel_groups(&plan, plan.pairs) {
            let level = &plan.levels[plan.bands[plan.channels[group.start].band].level];
            let (out, out_width, first) = if level.d == 1 {
                (&mut sink[..width * height], width, plan.my)
            } else {
                (&mut sink[..level.fft.len()], level.fft.width, 0)
            };
            let buffers = [&mut ws.channel[..], &mut ws.second_channel[..]];
            let none = |_, _, _: Option<&mut [Complex32]>, _: Option<&mut [Complex32]>| {};
            let rows = crate::fft2::OutRows { values: out, width: out_width, first_row: first };
            channels::inverse_group(&plan, group, buffers, none, rows, |_, _, _| {});
        }
        plan.return_workspace(ws);
    }

    /// Compares scene-referred `reference` and `test` (cd/m²) as the display shows them
    /// through `operator`, both with the reference's adaptation
    /// ([`jnd_image::displayed_luminance`]).
    pub fn compare_displayed(
        &self,
        operator: &dyn jnd_image::ToneMap,
        reference: &GrayImage,
        test: &GrayImage,
    ) -> Result<VdpOutput, VdpError> {
        let (reference, test) = jnd_image::displayed_luminance(operator, reference, test);
        self.compare(&reference, &test)
    }

    /// Compares `reference` and `test`, both luminance in cd/m².
    pub fn compare(&self, reference: &GrayImage, test: &GrayImage) -> Result<VdpOutput, VdpError> {
        validate(reference, test)?;
        self.config.viewing.validate().map_err(VdpError::Viewing)?;
        let (w, h) = (reference.width(), reference.height());
        let plan = self.plan(w, h);
        let ppd = self.config.viewing.pixels_per_degree(w, h);
        let mean_luminance = mean_luminance(reference, test);

        let sensitivities = self.band_sensitivities(&plan, ppd);
        let mut ws = plan.take_workspace();
        let sink =
            detection::prepare(&self.config, &plan, &mut ws, (reference, test), ppd, mean_luminance, &sensitivities);
        let mut exponent = vec![0f32; w * h];
        channels::run_channels(&plan, &mut ws, &mut exponent, &sink);
        plan.return_workspace(ws);

        let gate = detection::least_visible_contrast(&self.config, mean_luminance);
        let pooled = pooling::pool(exponent, reference, test, ppd, &self.config.pooling, gate);
        Ok(output(pooled, ppd, mean_luminance))
    }
}

/// The mean luminance of a pair (negatives as 0, at least 10⁻³ cd/m²), where the CSF is
/// evaluated.
pub(crate) fn mean_luminance(reference: &GrayImage, test: &GrayImage) -> f64 {
    // Row sums in parallel, added in row order: the same bits at any thread count.
    let mean = |img: &GrayImage| {
        let rows: Vec<f64> =
            img.pixels().par_chunks(img.width()).map(|row| row.iter().map(|&l| f64::from(l.max(0.0))).sum()).collect();
        rows.iter().sum::<f64>() / img.pixels().len() as f64
    };
    (0.5 * (mean(reference) + mean(test))).max(1e-3)
}

/// The map and its summary from the pooled result.
pub(crate) fn output(pooled: pooling::Pooled, ppd: f64, mean_luminance: f64) -> VdpOutput {
    let probability = pooled.probability;
    let (w, h) = (probability.width(), probability.height());
    let n = (w * h) as f64;
    // Counts above the three levels and the maximum, in one parallel pass.
    let (above, max) = probability
        .pixels()
        .par_chunks(w)
        .map(|row| {
            let mut above = [0usize; 3];
            let mut max = 0f32;
            for &p in row {
                for (count, t) in above.iter_mut().zip([THRESHOLD_1JND, THRESHOLD_2JND, 0.95]) {
                    *count += usize::from(p > t);
                }
                max = max.max(p);
            }
            (above, max)
        })
        .reduce(|| ([0; 3], 0.0), |(a, m), (b, n)| ([a[0] + b[0], a[1] + b[1], a[2] + b[2]], m.max(n)));
    let share = |count: usize| 100.0 * count as f64 / n;
    let summary = VdpSummary {
        width: w,
        height: h,
        pixels_per_degree: ppd,
        adaptation_luminance: mean_luminance,
        percent_above_threshold: share(above[0]),
        percent_above_2jnd: share(above[1]),
        percent_above_95: share(above[2]),
        max_probability: f64::from(max),
        fixation_probability: pooled.fixation_probability,
        detection_probability: pooled.detection_probability,
        pooled_jnd: pooled.pooled_jnd,
    };
    VdpOutput { probability, fixation: pooled.fixation, summary }
}

pub(crate) fn validate(reference: &GrayImage, test: &GrayImage) -> Result<(), VdpError> {
    if !reference.same_size(test) {
        return Err(VdpError::SizeMismatch {
            reference: (reference.width(), reference.height()),
            test: (test.width(), test.height()),
        });
    }
    for (img, which) in [(reference, Which::Reference), (test, Which::Test)] {
        if img.is_empty() {
            return Err(VdpError::Empty(which));
        }
        // The report counts and locates; find out in parallel first whether one is needed.
        if !img.pixels().par_iter().all(|l| l.is_finite())
            && let Some(report) = img.non_finite()
        {
            return Err(VdpError::NonFinite { image: which, report });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_in_pairs_or_alone_and_a_plan_made_ahead_give_the_same_bits() {
        let (w, h) = (120, 90);
        let reference = GrayImage::from_fn(w, h, |x, y| 30.0 + 10.0 * (x as f32 * 0.3).sin() * (y as f32 * 0.2).cos());
        let test = GrayImage::from_fn(w, h, |x, y| {
            reference.row(y)[x] * (1.0 + 0.01 * (((x * 31 + y * 17) % 13) as f32 / 6.0 - 1.0))
        });
        let config = VdpConfig::default();
        let paired = Vdp::new(config).compare(&reference, &test).unwrap();
        let alone = Vdp::new(config);
        let mut plan = Plan::new(config.decomposition, w, h);
        assert!(plan.pairs, "a small grid pairs its channels");
        plan.pairs = false;
        alone.plans.lock().unwrap().insert((w, h), Arc::new(plan));
        let ahead = Vdp::new(config);
        ahead.prepare(w, h);
        assert!(paired.summary.pooled_jnd > 0.1, "{}", paired.summary.pooled_jnd);
        for other in [alone.compare(&reference, &test).unwrap(), ahead.compare(&reference, &test).unwrap()] {
            assert_eq!(other.summary, paired.summary);
            assert!(
                other
                    .probability
                    .pixels()
                    .iter()
                    .zip(paired.probability.pixels())
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
        }
    }
}
