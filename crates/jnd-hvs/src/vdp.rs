//! Daly's Visible Differences Predictor (Daly 1993; the seed's §1.3; ALGORITHMS.md §2).
//!
//! Given a reference (mask) and a test (target) image in cd/m², the VDP predicts for every
//! pixel the probability that an observer sees a difference:
//!
//! 1. **Amplitude nonlinearity** `R = 100 L / (L + 12.6 L_a^0.63)` with the chosen
//!    [`Adaptation`]; both images share the adaptation field (the observer looks at one
//!    scene), except in the per-pixel variant.
//! 2. **CSF**: the spectrum of R is multiplied by the absolute sensitivity S(ρ, θ) of the
//!    chosen [`CsfModel`] for the mean luminance of the two images, the image's area in
//!    degrees² and the viewing distance, so that band values become multiples of threshold.
//! 3. **Decomposition** into channels ([`Decomposition`]): per channel, one filtered
//!    inverse FFT.
//! 4. **Contrast**: each band value divided by the mean response around the pixel (a
//!    Gaussian of the baseband's spatial width, σ = 72/2π ≈ 11.5 pixels) or by the global
//!    mean ([`Contrast`]). The contrast gain of the nonlinearity at the adaptation
//!    luminance, `d ln R / d ln L`, is divided out, so that a grating at the adaptation
//!    luminance reaches threshold where the CSF says; a calibration gain
//!    ([`DETECTION_GAIN`]) makes a grating at the CSF's threshold contrast detected with
//!    P ≈ 0.75, averaged over frequencies that fall on a band's centre and between bands.
//! 5. **Masking**: threshold elevation `T_e` of each image's contrast, mask-only or mutual
//!    ([`Masking`]), optionally low-passed for phase uncertainty.
//! 6. **Psychometric function and probability summation**:
//!    `P = 1 − exp(−Σ_k (|C_test,k − C_ref,k| / T_e,k)^3.5)`; P = 0 where the two input
//!    luminances agree to 10⁻⁴ (relative above 1 cd/m², absolute below).
//!
//! Cost is bound by FFTs. Both images travel through one complex FFT (reference in the real
//! part, test in the imaginary part: the filters are real and even, so each inverse FFT
//! returns both images' band at once). Each image is padded by a mirrored margin to a size
//! with factors 2, 3, 5 and 7 so borders do not ring. Bands whose spectrum stops well below
//! Nyquist are transformed on a grid decimated by 2, 4 or 8 (sampled at 1.5× the band's
//! highest frequency), their detection exponents summed there and upsampled bilinearly.
//! Channels are streamed in parallel: each thread holds one channel's buffers and its own
//! accumulators, so peak memory is a few image-sized buffers.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use jnd_image::{GrayImage, NonFinite, THRESHOLD_1JND, THRESHOLD_2JND};
use rayon::prelude::*;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex32;

use crate::blur::gaussian_blur;
use crate::csf::{CsfConditions, CsfModel, CsfTable};
use crate::decomposition::{Band, Channel, Decomposition};
use crate::fft2::{Fft2, fft_friendly};
use crate::masking::{self, LearningSlope, Masking, elevation_fast};
use crate::nonlinearity::{Adaptation, amplitude_nonlinearity, contrast_gain};
use crate::psychometric::beta_power;
use crate::viewing::ViewingConditions;

/// How band values become contrasts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Contrast {
    /// Relative to the local mean response around each pixel (the seed's variant).
    #[default]
    Local,
    /// Relative to the mean response over the image (Daly's original).
    Global,
}

/// Every choice the VDP offers. `Default` is the configuration the seed settled on:
/// Daly's CSF, the cortex transform, local adaptation and contrast, mutual masking.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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
    /// Mask-only or mutual masking.
    pub masking: Masking,
    /// The masking function's learning slope.
    pub learning_slope: LearningSlope,
    /// Low-pass the threshold elevation maps (phase uncertainty).
    pub phase_uncertainty: bool,
}

/// Scales normalised contrasts so that a Gabor patch at the CSF's threshold contrast is seen
/// with P ≈ 0.75. Without it, a grating on a band's centre frequency reaches P = 0.75 at
/// 1.13× the CSF threshold, and one between two bands (its energy split over two channels,
/// which probability summation with β = 3.5 only partly recovers) at 1.85×; the gain is
/// their geometric mean, so the model's threshold stays within ±30 % of the CSF's at every
/// frequency (`examples/gabor_thresholds.rs` prints the curve; a test keeps it there).
pub const DETECTION_GAIN: f32 = 1.45;

/// σ (pixels) of the local mean for adaptation and contrast: the baseband's spatial width,
/// `1 / (2π · 1/72 c/p)`.
pub const LOCAL_MEAN_SIGMA_PX: f64 = 72.0 / (2.0 * std::f64::consts::PI);

/// Inputs that agree this closely are identical for the VDP.
const IDENTICAL: f32 = 1e-4;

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
    /// The adaptation luminance the CSF was evaluated for (cd/m²).
    pub adaptation_luminance: f64,
    /// Percent of pixels with P > 0.75 (one JND).
    pub percent_above_threshold: f64,
    /// Percent of pixels with P > 0.9375 (two JND).
    pub percent_above_2jnd: f64,
    /// Percent of pixels with P > 0.95, as the classic VDP reports.
    pub percent_above_95: f64,
    /// The largest probability.
    pub max_probability: f64,
    /// Wall time of the run, seconds.
    pub seconds: f64,
}

/// A probability map and its summary.
#[derive(Debug, Clone, PartialEq)]
pub struct VdpOutput {
    /// Probability of detection per pixel, 0…1.
    pub probability: GrayImage,
    /// The summary.
    pub summary: VdpSummary,
}

/// The VDP: a configuration and the FFT plans it has made, reused across runs.
#[derive(Debug)]
pub struct Vdp {
    config: VdpConfig,
    plans: Mutex<HashMap<(usize, usize), Arc<Plan>>>,
}

impl Vdp {
    /// A VDP with `config`.
    pub fn new(config: VdpConfig) -> Self {
        Self { config, plans: Mutex::new(HashMap::new()) }
    }

    /// The configuration.
    pub fn config(&self) -> &VdpConfig {
        &self.config
    }

    fn plan(&self, width: usize, height: usize) -> Arc<Plan> {
        let mut plans = self.plans.lock().unwrap_or_else(|e| e.into_inner());
        plans
            .entry((width, height))
            .or_insert_with(|| Arc::new(Plan::new(self.config.decomposition, width, height)))
            .clone()
    }

    /// Compares `reference` and `test`, both luminance in cd/m².
    pub fn compare(&self, reference: &GrayImage, test: &GrayImage) -> Result<VdpOutput, VdpError> {
        let start = Instant::now();
        validate(reference, test)?;
        self.config.viewing.validate().map_err(VdpError::Viewing)?;
        let (w, h) = (reference.width(), reference.height());
        let plan = self.plan(w, h);
        let ppd = self.config.viewing.pixels_per_degree(w, h);
        let mean = |img: &GrayImage| img.pixels().iter().map(|&l| f64::from(l.max(0.0))).sum::<f64>() / (w * h) as f64;
        let adaptation_luminance = (0.5 * (mean(reference) + mean(test))).max(1e-3);

        let y = self.detection_exponent(&plan, reference, test, ppd, adaptation_luminance);

        let mut probability = GrayImage::new(w, h, 0.0);
        for yy in 0..h {
            let src = &y[(yy + plan.my) * plan.pw + plan.mx..][..w];
            for x in 0..w {
                let (a, b) = (reference[(x, yy)], test[(x, yy)]);
                let identical = (a - b).abs() <= IDENTICAL * a.abs().max(b.abs()).max(1.0);
                probability[(x, yy)] = if identical { 0.0 } else { 1.0 - (-src[x]).exp() };
            }
        }
        let n = (w * h) as f64;
        let share = |t: f32| 100.0 * probability.pixels().iter().filter(|&&p| p > t).count() as f64 / n;
        let summary = VdpSummary {
            width: w,
            height: h,
            pixels_per_degree: ppd,
            adaptation_luminance,
            percent_above_threshold: share(THRESHOLD_1JND),
            percent_above_2jnd: share(THRESHOLD_2JND),
            percent_above_95: share(0.95),
            max_probability: f64::from(probability.pixels().iter().copied().fold(0.0, f32::max)),
            seconds: start.elapsed().as_secs_f64(),
        };
        Ok(VdpOutput { probability, summary })
    }

    /// Σ_k (|ΔC_k| / T_e,k)^β over all channels, on the padded full-resolution grid.
    fn detection_exponent(
        &self,
        plan: &Plan,
        reference: &GrayImage,
        test: &GrayImage,
        ppd: f64,
        adaptation_luminance: f64,
    ) -> Vec<f32> {
        let cfg = &self.config;
        let (pw, ph) = (plan.pw, plan.ph);
        let l_ref = plan.pad(reference);
        let l_test = plan.pad(test);

        // 1. Amplitude nonlinearity with a shared adaptation field.
        let adapt: Vec<f32> = match cfg.adaptation {
            Adaptation::Pixel => Vec::new(),
            Adaptation::Global => vec![adaptation_luminance as f32; pw * ph],
            Adaptation::Local => {
                let mut a: Vec<f32> = l_ref.iter().zip(&l_test).map(|(r, t)| 0.5 * (r + t)).collect();
                gaussian_blur(&mut a, pw, ph, LOCAL_MEAN_SIGMA_PX);
                a
            }
        };
        let response = |l: &[f32]| -> Vec<f32> {
            if adapt.is_empty() {
                l.par_iter().map(|&v| amplitude_nonlinearity(v, v)).collect()
            } else {
                l.par_iter().zip(&adapt).map(|(&v, &a)| amplitude_nonlinearity(v, a)).collect()
            }
        };
        let (r_ref, r_test) = (response(&l_ref), response(&l_test));
        drop((l_ref, l_test, adapt));

        // 4. (prepared here) the contrast normaliser, sampled on every level's grid.
        let gain = DETECTION_GAIN / contrast_gain(cfg.adaptation, adaptation_luminance) as f32;
        let mut mean_response: Vec<f32> = r_ref.iter().zip(&r_test).map(|(r, t)| 0.5 * (r + t)).collect();
        match cfg.contrast {
            Contrast::Local => gaussian_blur(&mut mean_response, pw, ph, LOCAL_MEAN_SIGMA_PX),
            Contrast::Global => {
                let m = plan.image_mean(&mean_response);
                mean_response.iter_mut().for_each(|v| *v = m);
            }
        }
        let floor = 1e-3 * plan.image_mean(&mean_response).max(1e-6);
        let normaliser: Vec<Vec<f32>> = plan
            .levels
            .iter()
            .map(|lv| {
                let mut out = vec![0f32; lv.fft.len()];
                for v in 0..lv.fft.height {
                    for u in 0..lv.fft.width {
                        out[v * lv.fft.width + u] = gain / mean_response[(v * lv.d) * pw + u * lv.d].max(floor);
                    }
                }
                out
            })
            .collect();
        drop(mean_response);

        // 2. One forward FFT for both images, weighted by the CSF and normalised.
        let mut spectrum: Vec<Complex32> = r_ref.iter().zip(&r_test).map(|(&r, &t)| Complex32::new(r, t)).collect();
        drop((r_ref, r_test));
        let mut spare = vec![Complex32::default(); pw * ph];
        plan.levels[0].fft.forward(&mut spectrum, &mut spare, true);
        drop(spare);
        let conditions = CsfConditions {
            adaptation_luminance,
            image_area_deg2: (plan.width as f64 / ppd) * (plan.height as f64 / ppd),
            viewing_distance_m: cfg.viewing.viewing_distance_m,
            eccentricity_deg: 0.0,
        };
        let table = CsfTable::new(cfg.csf, conditions, 0.75 * ppd);
        let norm = 1.0 / (pw * ph) as f64;
        spectrum.par_chunks_mut(ph).enumerate().for_each(|(kx, col)| {
            let fx = signed(kx, pw) as f64 / pw as f64;
            for (ky, z) in col.iter_mut().enumerate() {
                let fy = signed(ky, ph) as f64 / ph as f64;
                let rho2 = fx * fx + fy * fy;
                let cos4 = if rho2 > 0.0 { 1.0 - 8.0 * fx * fx * fy * fy / (rho2 * rho2) } else { 1.0 };
                *z *= (table.sensitivity(rho2.sqrt() * ppd, cos4) * norm) as f32;
            }
        });

        // 3.–6. Channels, streamed in parallel, each thread with its own accumulators.
        let channels = cfg.decomposition.channels();
        let slope_for = |c: &Channel| cfg.learning_slope.for_band(c.band) as f32;
        let accumulated = channels
            .par_iter()
            .fold(
                || Accumulators::new(plan),
                |mut acc, c| {
                    let band = plan.band(c.band);
                    let level = &plan.levels[band.level];
                    let Accumulators { exponent, buffers } = &mut acc;
                    let (buf, spare) = buffers[band.level].get_or_insert_with(|| {
                        (vec![Complex32::default(); level.fft.len()], vec![Complex32::default(); level.fft.len()])
                    });
                    level.fill(buf, &spectrum, &band.radial, c.orientation);
                    level.fft.inverse(buf, spare, false);
                    let pu_sigma = cfg.phase_uncertainty.then(|| band.phase_uncertainty_sigma_px / level.d as f64);
                    evaluate_channel(
                        buf,
                        &normaliser[band.level],
                        &mut exponent[band.level],
                        (level.fft.width, level.fft.height),
                        slope_for(c),
                        cfg.masking,
                        pu_sigma,
                    );
                    acc
                },
            )
            .reduce_with(Accumulators::merge)
            .expect("every decomposition has channels");

        let mut levels = accumulated.exponent.into_iter();
        let mut total = levels.next().expect("level 0 exists");
        for (lv, coarse) in plan.levels.iter().skip(1).zip(levels) {
            upsample_add(&coarse, lv, &mut total, pw, ph);
        }
        total
    }
}

fn validate(reference: &GrayImage, test: &GrayImage) -> Result<(), VdpError> {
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
        if let Some(report) = img.non_finite() {
            return Err(VdpError::NonFinite { image: which, report });
        }
    }
    Ok(())
}

/// The signed frequency of DFT bin `k` of `n`.
fn signed(k: usize, n: usize) -> isize {
    if k <= n / 2 { k as isize } else { k as isize - n as isize }
}

/// Per-size precomputation: padding, FFT plans per decimation level, filters.
#[derive(Debug)]
struct Plan {
    width: usize,
    height: usize,
    pw: usize,
    ph: usize,
    mx: usize,
    my: usize,
    levels: Vec<Level>,
    bands: Vec<BandPlan>,
}

/// A grid decimated by `d`, with what is needed to fill a band's spectrum on it.
#[derive(Debug)]
struct Level {
    d: usize,
    fft: Fft2,
    /// For each bin of this grid (transposed layout), its bin in the full spectrum;
    /// `u32::MAX` for this grid's Nyquist bins. Empty for the full grid.
    source: Vec<u32>,
    /// Orientation pair per bin: fan index and its weight (the next fan has `1 − w`).
    fan_lo: Vec<u8>,
    fan_w: Vec<f32>,
}

#[derive(Debug)]
struct BandPlan {
    band: Band,
    level: usize,
    radial: Vec<f32>,
    phase_uncertainty_sigma_px: f64,
}

/// Margin of mirrored pixels around the image (and the FFT grid's divisibility).
const MARGIN: usize = 32;
const DECIMATIONS: [usize; 4] = [1, 2, 4, 8];

impl Plan {
    fn new(decomposition: Decomposition, width: usize, height: usize) -> Self {
        let pw = fft_friendly(width + 2 * MARGIN, 8);
        let ph = fft_friendly(height + 2 * MARGIN, 8);
        let (mx, my) = ((pw - width) / 2, (ph - height) / 2);
        let mut planner = FftPlanner::new();
        let bands_wanted: Vec<Band> =
            (1..=crate::decomposition::ORIENTED_BANDS).map(Band::Oriented).chain([Band::Base]).collect();
        // Sample each band at ≥ 1.5× its highest frequency.
        let decimation = |band: Band| {
            let limit = decomposition.band_limit(band).unwrap_or(f64::INFINITY);
            DECIMATIONS.iter().rev().copied().find(|&d| 0.5 / d as f64 >= 1.5 * limit).unwrap_or(1)
        };
        let mut used: Vec<usize> = bands_wanted.iter().map(|&b| decimation(b)).collect();
        used.push(1);
        used.sort_unstable();
        used.dedup();
        let levels: Vec<Level> = used.iter().map(|&d| Level::new(&mut planner, decomposition, pw, ph, d)).collect();
        let bands = bands_wanted
            .into_iter()
            .map(|band| {
                let d = decimation(band);
                let level = used.iter().position(|&u| u == d).expect("decimation is in the level list");
                let lv = &levels[level];
                let (qw, qh) = (lv.fft.width, lv.fft.height);
                let mut radial = vec![0f32; qw * qh];
                for kx in 0..qw {
                    let fx = signed(kx, qw) as f64 / pw as f64;
                    for ky in 0..qh {
                        let fy = signed(ky, qh) as f64 / ph as f64;
                        radial[kx * qh + ky] = decomposition.radial(band, fx.hypot(fy)) as f32;
                    }
                }
                // Phase uncertainty low-passes with the band's upper mesa: a Gaussian with
                // half amplitude at the band's upper edge frequency.
                let edge = match band {
                    Band::Oriented(j) => 0.5f64.powi(j as i32 - 1),
                    Band::Base => 1.0 / 24.0,
                };
                let sigma = (std::f64::consts::LN_2 / 2.0).sqrt() / (std::f64::consts::PI * edge);
                BandPlan { band, level, radial, phase_uncertainty_sigma_px: sigma }
            })
            .collect();
        Self { width, height, pw, ph, mx, my, levels, bands }
    }

    fn band(&self, band: Band) -> &BandPlan {
        self.bands.iter().find(|b| b.band == band).expect("every band is planned")
    }

    /// The image on the padded grid, mirrored into the margins, negatives clamped to 0.
    fn pad(&self, img: &GrayImage) -> Vec<f32> {
        let mirror = |i: isize, n: usize| {
            let period = 2 * n as isize;
            let m = i.rem_euclid(period);
            (if m < n as isize { m } else { period - 1 - m }) as usize
        };
        let mut out = vec![0f32; self.pw * self.ph];
        for y in 0..self.ph {
            let sy = mirror(y as isize - self.my as isize, self.height);
            let row = img.row(sy);
            for x in 0..self.pw {
                out[y * self.pw + x] = row[mirror(x as isize - self.mx as isize, self.width)].max(0.0);
            }
        }
        out
    }

    /// Mean of a padded-grid map over the image region.
    fn image_mean(&self, map: &[f32]) -> f32 {
        let sum: f64 = (0..self.height)
            .map(|y| map[(y + self.my) * self.pw + self.mx..][..self.width].iter().map(|&v| f64::from(v)).sum::<f64>())
            .sum();
        (sum / (self.width * self.height) as f64) as f32
    }
}

impl Level {
    fn new(planner: &mut FftPlanner<f32>, decomposition: Decomposition, pw: usize, ph: usize, d: usize) -> Self {
        let (qw, qh) = (pw / d, ph / d);
        let fft = Fft2::new(planner, qw, qh);
        let mut source = Vec::new();
        if d > 1 {
            source = vec![u32::MAX; qw * qh];
            for kx in 0..qw {
                let sx = signed(kx, qw);
                if 2 * sx.unsigned_abs() >= qw {
                    continue;
                }
                let fx_full = sx.rem_euclid(pw as isize) as usize;
                for ky in 0..qh {
                    let sy = signed(ky, qh);
                    if 2 * sy.unsigned_abs() >= qh {
                        continue;
                    }
                    let fy_full = sy.rem_euclid(ph as isize) as usize;
                    source[kx * qh + ky] = (fx_full * ph + fy_full) as u32;
                }
            }
        }
        let mut fan_lo = vec![0u8; qw * qh];
        let mut fan_w = vec![0f32; qw * qh];
        for kx in 0..qw {
            let fx = signed(kx, qw) as f64 / pw as f64;
            for ky in 0..qh {
                let fy = signed(ky, qh) as f64 / ph as f64;
                let (lo, w) = decomposition.orientation_pair(fy.atan2(fx));
                fan_lo[kx * qh + ky] = lo as u8;
                fan_w[kx * qh + ky] = w as f32;
            }
        }
        Self { d, fft, source, fan_lo, fan_w }
    }

    /// Writes the channel's filtered spectrum on this grid into `buf`.
    fn fill(&self, buf: &mut [Complex32], spectrum: &[Complex32], radial: &[f32], orientation: Option<usize>) {
        let n_orient = self.fan_lo.iter().copied().max().map_or(1, |m| usize::from(m) + 1);
        let weight = |i: usize| -> f32 {
            match orientation {
                None => 1.0,
                Some(l) => {
                    let lo = usize::from(self.fan_lo[i]);
                    if lo == l {
                        self.fan_w[i]
                    } else if (lo + 1) % n_orient == l {
                        1.0 - self.fan_w[i]
                    } else {
                        0.0
                    }
                }
            }
        };
        for (i, out) in buf.iter_mut().enumerate() {
            let r = radial[i];
            *out = if r == 0.0 {
                Complex32::default()
            } else {
                let src = if self.source.is_empty() { i } else { self.source[i] as usize };
                if src == u32::MAX as usize { Complex32::default() } else { spectrum[src] * (r * weight(i)) }
            };
        }
    }
}

/// One thread's buffers and its detection exponents per level.
struct Accumulators {
    exponent: Vec<Vec<f32>>,
    buffers: Vec<Option<(Vec<Complex32>, Vec<Complex32>)>>,
}

impl Accumulators {
    fn new(plan: &Plan) -> Self {
        Self {
            exponent: plan.levels.iter().map(|l| vec![0f32; l.fft.len()]).collect(),
            buffers: plan.levels.iter().map(|_| None).collect(),
        }
    }

    fn merge(mut self, other: Self) -> Self {
        for (a, b) in self.exponent.iter_mut().zip(other.exponent) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
        self
    }
}

/// Adds `(|ΔC| / T_e)^β` of one channel to `exponent`.
fn evaluate_channel(
    band: &[Complex32],
    normaliser: &[f32],
    exponent: &mut [f32],
    (w, h): (usize, usize),
    slope: f32,
    masking: Masking,
    phase_uncertainty_sigma: Option<f64>,
) {
    let k1b = masking::k1().powf(masking::B) as f32;
    let k2 = masking::k2() as f32;
    if let Some(sigma) = phase_uncertainty_sigma {
        let contrast = |part: fn(&Complex32) -> f32| -> Vec<f32> {
            band.iter().zip(normaliser).map(|(z, &g)| part(z) * g).collect()
        };
        let (c_ref, c_test) = (contrast(|z| z.re), contrast(|z| z.im));
        let elevation = |c: &[f32]| -> Vec<f32> {
            let mut t: Vec<f32> = c.iter().map(|&m| elevation_fast(m, slope, k1b, k2)).collect();
            gaussian_blur(&mut t, w, h, sigma);
            t
        };
        let t_ref = elevation(&c_ref);
        let t_test = if masking == Masking::Mutual { elevation(&c_test) } else { Vec::new() };
        for i in 0..exponent.len() {
            let t = if t_test.is_empty() { t_ref[i] } else { t_ref[i].min(t_test[i]) }.max(1.0);
            exponent[i] += beta_power((c_test[i] - c_ref[i]).abs() / t);
        }
        return;
    }
    match (masking, slope == 1.0) {
        (Masking::Mutual, true) => accumulate::<true>(band, normaliser, exponent, 1.0, k1b, k2),
        (Masking::Mutual, false) => accumulate::<true>(band, normaliser, exponent, slope, k1b, k2),
        (Masking::MaskOnly, true) => accumulate::<false>(band, normaliser, exponent, 1.0, k1b, k2),
        (Masking::MaskOnly, false) => accumulate::<false>(band, normaliser, exponent, slope, k1b, k2),
    }
}

/// The inner loop, monomorphised on the masking rule so it vectorises.
#[inline(always)]
fn accumulate<const MUTUAL: bool>(
    band: &[Complex32],
    normaliser: &[f32],
    exponent: &mut [f32],
    slope: f32,
    k1b: f32,
    k2: f32,
) {
    for ((z, &g), e) in band.iter().zip(normaliser).zip(exponent.iter_mut()) {
        let (c_ref, c_test) = (z.re * g, z.im * g);
        let t_ref = elevation_fast(c_ref, slope, k1b, k2);
        let t = if MUTUAL { t_ref.min(elevation_fast(c_test, slope, k1b, k2)) } else { t_ref };
        *e += beta_power((c_test - c_ref).abs() / t.max(1.0));
    }
}

/// Adds the bilinear (periodic) upsampling of a level's exponents to the full grid.
fn upsample_add(coarse: &[f32], level: &Level, full: &mut [f32], pw: usize, ph: usize) {
    let (qw, qh, d) = (level.fft.width, level.fft.height, level.d);
    let inv = 1.0 / d as f32;
    full.par_chunks_mut(pw).enumerate().for_each(|(y, row)| {
        let (v0, fv) = (y / d, (y % d) as f32 * inv);
        let v1 = (v0 + 1) % qh;
        let (r0, r1) = (&coarse[v0 * qw..][..qw], &coarse[v1 * qw..][..qw]);
        for (x, out) in row.iter_mut().enumerate() {
            let (u0, fu) = (x / d, (x % d) as f32 * inv);
            let u1 = (u0 + 1) % qw;
            let top = r0[u0] + fu * (r0[u1] - r0[u0]);
            let bottom = r1[u0] + fu * (r1[u1] - r1[u0]);
            *out += top + fv * (bottom - top);
        }
    });
    debug_assert_eq!(full.len(), pw * ph);
}
