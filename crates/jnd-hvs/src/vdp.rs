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
//! Channels are streamed one after another, each one's transform and pixel loop spread over
//! the threads row by row, so peak memory is a few image-sized buffers and the exponents are
//! summed in a fixed order (the same bits at any thread count).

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
use crate::nonlinearity::{Adaptation, contrast_gain, response, semi_saturation};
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
/// their geometric mean, so the model's threshold stays between 0.77× and 1.52× the CSF's
/// from 1 to 16 cpd (`examples/gabor_thresholds.rs` prints the curve; a test keeps it within
/// a factor 1.6).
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
///
/// Plans and work buffers are kept per image size, so repeated comparisons of one size (a
/// convergence study, a stopping test) allocate nothing after the first.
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

    /// Runs only the Fourier transforms a comparison of `width × height` images performs
    /// (the forward transform and every channel's inverse, on the same grids, skipping the
    /// same empty rows), on scratch data: the floor against which the VDP's own work is
    /// measured.
    pub fn run_transforms_only(&self, width: usize, height: usize) {
        let plan = self.plan(width, height);
        let mut ws = plan.take_workspace();
        ws.spectrum.iter_mut().for_each(|z| *z = Complex32::new(1.0, 0.5));
        plan.levels[0].fft.forward(&mut ws.spectrum, &mut ws.spare[0]);
        for cp in &plan.channels {
            let level = plan.bands[cp.band].level;
            let Workspace { channel, exponent, .. } = &mut ws;
            plan.levels[level].fft.inverse_fused(
                &mut channel[level],
                &cp.rows,
                |_, _| {},
                &mut exponent[level],
                |_, _, _| {},
            );
        }
        plan.return_workspace(ws);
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

        let mut ws = plan.take_workspace();
        self.detection_exponent(&plan, &mut ws, reference, test, ppd, adaptation_luminance);

        let exponent = &ws.exponent[0];
        let mut probability = GrayImage::new(w, h, 0.0);
        probability.pixels_mut().par_chunks_mut(w).enumerate().for_each(|(y, out)| {
            let src = &exponent[(y + plan.my) * plan.pw + plan.mx..][..w];
            for (x, p) in out.iter_mut().enumerate() {
                let (a, b) = (reference[(x, y)], test[(x, y)]);
                let identical = (a - b).abs() <= IDENTICAL * a.abs().max(b.abs()).max(1.0);
                *p = if identical { 0.0 } else { 1.0 - (-src[x]).exp() };
            }
        });
        plan.return_workspace(ws);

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

    /// Leaves Σ_k (|ΔC_k| / T_e,k)^β over all channels in `ws.exponent[0]` (padded grid).
    fn detection_exponent(
        &self,
        plan: &Plan,
        ws: &mut Workspace,
        reference: &GrayImage,
        test: &GrayImage,
        ppd: f64,
        adaptation_luminance: f64,
    ) {
        let cfg = &self.config;
        let (pw, ph) = (plan.pw, plan.ph);
        let spectrum = &mut ws.spectrum;

        // Both images on the padded grid: the reference in the real part, the test in the
        // imaginary part.
        plan.pad_pair(reference, test, spectrum);

        // 1. Amplitude nonlinearity, R = 100 L / (L + 12.6 L_a^0.63), with a shared adaptation.
        match cfg.adaptation {
            Adaptation::Pixel => spectrum.par_iter_mut().for_each(|z| {
                *z = Complex32::new(response(z.re, semi_saturation(z.re)), response(z.im, semi_saturation(z.im)));
            }),
            Adaptation::Global => {
                let s = semi_saturation(adaptation_luminance as f32);
                spectrum.par_iter_mut().for_each(|z| *z = Complex32::new(response(z.re, s), response(z.im, s)));
            }
            Adaptation::Local => {
                let mut coarse = plan.coarse_mean(spectrum);
                coarse.blur(LOCAL_MEAN_SIGMA_PX);
                coarse.values.iter_mut().for_each(|la| *la = semi_saturation(*la));
                let (xs, ys) = (coarse.axis_x(pw, 1), coarse.axis_y(ph, 1));
                spectrum.par_chunks_mut(pw).enumerate().for_each(|(y, row)| {
                    let mut s_row = vec![0f32; pw];
                    coarse.sample_row(&xs, &ys, y, &mut s_row);
                    for (z, &s) in row.iter_mut().zip(&s_row) {
                        *z = Complex32::new(response(z.re, s), response(z.im, s));
                    }
                });
            }
        }

        // 4. (prepared here) the contrast normaliser, sampled on every level's grid.
        let gain = DETECTION_GAIN / contrast_gain(cfg.adaptation, adaptation_luminance) as f32;
        let mut mean_response = plan.coarse_mean(spectrum);
        match cfg.contrast {
            Contrast::Local => mean_response.blur(LOCAL_MEAN_SIGMA_PX),
            Contrast::Global => {
                let m = plan.image_mean(spectrum);
                mean_response.values.iter_mut().for_each(|v| *v = m);
            }
        }
        let floor = 1e-3 * plan.image_mean(spectrum).max(1e-6);
        for (lv, out) in plan.levels.iter().zip(ws.normaliser.iter_mut()) {
            let (qw, qh) = (lv.fft.width, lv.fft.height);
            let (xs, ys) = (mean_response.axis_x(qw, lv.d), mean_response.axis_y(qh, lv.d));
            out.par_chunks_mut(qw).enumerate().for_each(|(v, row)| {
                mean_response.sample_row(&xs, &ys, v, row);
                row.iter_mut().for_each(|g| *g = gain / g.max(floor));
            });
        }

        // 2. One forward FFT for both images, weighted by the CSF and normalised.
        plan.levels[0].fft.forward(spectrum, &mut ws.spare[0]);
        let conditions = CsfConditions {
            adaptation_luminance,
            image_area_deg2: (plan.width as f64 / ppd) * (plan.height as f64 / ppd),
            viewing_distance_m: cfg.viewing.viewing_distance_m,
            eccentricity_deg: 0.0,
        };
        let table = CsfTable::new(cfg.csf, conditions, 0.75 * ppd);
        let norm = 1.0 / (pw * ph) as f32;
        let fy2: Vec<f32> = (0..ph).map(|ky| (signed(ky, ph) as f32 / ph as f32).powi(2)).collect();
        spectrum.par_chunks_mut(ph).enumerate().for_each(|(kx, col)| {
            let fx2 = (signed(kx, pw) as f32 / pw as f32).powi(2);
            for (z, &fy2) in col.iter_mut().zip(&fy2) {
                let rho2 = fx2 + fy2;
                let cos4 = if rho2 > 0.0 { 1.0 - 8.0 * fx2 * fy2 / (rho2 * rho2) } else { 1.0 };
                *z *= table.sensitivity_f32(rho2.sqrt() * ppd as f32, cos4) * norm;
            }
        });

        // 3.–6. Channels one after another (a fixed order of summation, so the result does
        // not depend on the thread count), each transform and pixel loop in parallel.
        ws.exponent.iter_mut().for_each(|e| e.fill(0.0));
        let Workspace { spectrum, channel, spare, exponent, normaliser } = ws;
        let k1b = masking::k1().powf(masking::B) as f32;
        let k2 = masking::k2() as f32;
        for cp in &plan.channels {
            let band = &plan.bands[cp.band];
            let lv = band.level;
            let level = &plan.levels[lv];
            let (qw, qh) = (level.fft.width, level.fft.height);
            let slope = cfg.learning_slope.for_band(band.band) as f32;
            let orientation = cp.channel.orientation;
            let prepare =
                |kx: usize, row: &mut [Complex32]| level.fill_row(kx, row, spectrum, &band.radial, orientation);
            let norm = &normaliser[lv];
            if cfg.phase_uncertainty {
                // The whole band is needed to low-pass the elevation maps: keep it in `spare`.
                level.fft.inverse_fused(&mut channel[lv], &cp.rows, prepare, &mut spare[lv], |_, row, out| {
                    out.copy_from_slice(row)
                });
                let sigma = band.phase_uncertainty_sigma_px / level.d as f64;
                accumulate_phase_uncertain(&spare[lv], norm, &mut exponent[lv], (qw, qh), slope, cfg.masking, sigma);
            } else {
                let mutual = cfg.masking == Masking::Mutual;
                level.fft.inverse_fused(&mut channel[lv], &cp.rows, prepare, &mut exponent[lv], |y, row, e| {
                    let g = &norm[y * qw..][..qw];
                    match (mutual, slope == 1.0) {
                        (true, true) => accumulate::<true>(row, g, e, 1.0, k1b, k2),
                        (true, false) => accumulate::<true>(row, g, e, slope, k1b, k2),
                        (false, true) => accumulate::<false>(row, g, e, 1.0, k1b, k2),
                        (false, false) => accumulate::<false>(row, g, e, slope, k1b, k2),
                    }
                });
            }
        }
        let (full, coarse) = exponent.split_at_mut(1);
        for (lv, e) in plan.levels.iter().skip(1).zip(coarse.iter()) {
            upsample_add(e, lv, &mut full[0], pw);
        }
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

/// Per-size precomputation: padding, FFT plans per decimation level, filters, and the
/// work buffers of the last run.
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
    channels: Vec<ChannelPlan>,
    workspace: Mutex<Option<Workspace>>,
}

/// A channel: its band (an index into `Plan::bands`) and the spectrum rows (fixed kx) of
/// its level's grid where its filter has any non-zero bin; the others are skipped.
#[derive(Debug)]
struct ChannelPlan {
    channel: Channel,
    band: usize,
    rows: Vec<bool>,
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
    orientations: usize,
}

#[derive(Debug)]
struct BandPlan {
    band: Band,
    level: usize,
    radial: Vec<f32>,
    phase_uncertainty_sigma_px: f64,
}

/// The buffers of one comparison, kept between runs of one size.
#[derive(Debug)]
struct Workspace {
    spectrum: Vec<Complex32>,
    channel: Vec<Vec<Complex32>>,
    spare: Vec<Vec<Complex32>>,
    exponent: Vec<Vec<f32>>,
    normaliser: Vec<Vec<f32>>,
}

/// Margin of mirrored pixels around the image (and the FFT grid's divisibility).
const MARGIN: usize = 32;
const DECIMATIONS: [usize; 4] = [1, 2, 4, 8];
/// The local means are computed on a grid decimated by this factor: they are smooth.
const COARSE: usize = 4;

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
                radial.par_chunks_mut(qh).enumerate().for_each(|(kx, row)| {
                    let fx = signed(kx, qw) as f64 / pw as f64;
                    for (ky, r) in row.iter_mut().enumerate() {
                        let fy = signed(ky, qh) as f64 / ph as f64;
                        *r = decomposition.radial(band, (fx * fx + fy * fy).sqrt()) as f32;
                    }
                });
                // Phase uncertainty low-passes with the band's upper mesa: a Gaussian with
                // half amplitude at the band's upper edge frequency.
                let edge = match band {
                    Band::Oriented(j) => 0.5f64.powi(j as i32 - 1),
                    Band::Base => 1.0 / 24.0,
                };
                let sigma = (std::f64::consts::LN_2 / 2.0).sqrt() / (std::f64::consts::PI * edge);
                BandPlan { band, level, radial, phase_uncertainty_sigma_px: sigma }
            })
            .collect::<Vec<_>>();
        // Which orientations have weight in each spectrum row of each band, as a bit mask
        // (bit 0 alone for the baseband): one pass per band rather than per channel.
        let masks: Vec<Vec<u8>> = bands
            .iter()
            .map(|b| {
                let level = &levels[b.level];
                let qh = level.fft.height;
                b.radial
                    .par_chunks(qh)
                    .enumerate()
                    .map(|(kx, row)| {
                        let mut mask = 0u8;
                        for (ky, _) in row.iter().enumerate().filter(|(_, r)| **r != 0.0) {
                            if b.band == Band::Base {
                                return 1;
                            }
                            let i = kx * qh + ky;
                            let lo = usize::from(level.fan_lo[i]);
                            if level.fan_w[i] > 0.0 {
                                mask |= 1 << lo;
                            }
                            if level.fan_w[i] < 1.0 {
                                mask |= 1 << ((lo + 1) % level.orientations);
                            }
                        }
                        mask
                    })
                    .collect()
            })
            .collect();
        let channels = decomposition
            .channels()
            .into_iter()
            .map(|channel| {
                let band = bands.iter().position(|b: &BandPlan| b.band == channel.band).expect("every band is planned");
                let bit = 1u8 << channel.orientation.unwrap_or(0);
                let rows = masks[band].iter().map(|m| m & bit != 0).collect();
                ChannelPlan { channel, band, rows }
            })
            .collect();
        Self { width, height, pw, ph, mx, my, levels, bands, channels, workspace: Mutex::new(None) }
    }

    fn take_workspace(&self) -> Workspace {
        let kept = self.workspace.lock().unwrap_or_else(|e| e.into_inner()).take();
        kept.unwrap_or_else(|| {
            let complex = |n: usize| vec![Complex32::default(); n];
            Workspace {
                spectrum: complex(self.pw * self.ph),
                channel: self.levels.iter().map(|l| complex(l.fft.len())).collect(),
                spare: self.levels.iter().map(|l| complex(l.fft.len())).collect(),
                exponent: self.levels.iter().map(|l| vec![0.0; l.fft.len()]).collect(),
                normaliser: self.levels.iter().map(|l| vec![0.0; l.fft.len()]).collect(),
            }
        })
    }

    fn return_workspace(&self, ws: Workspace) {
        *self.workspace.lock().unwrap_or_else(|e| e.into_inner()) = Some(ws);
    }

    /// Both images on the padded grid, mirrored into the margins, negatives clamped to 0.
    fn pad_pair(&self, reference: &GrayImage, test: &GrayImage, out: &mut [Complex32]) {
        let mirror = |i: isize, n: usize| {
            let period = 2 * n as isize;
            let m = i.rem_euclid(period);
            (if m < n as isize { m } else { period - 1 - m }) as usize
        };
        out.par_chunks_mut(self.pw).enumerate().for_each(|(y, row)| {
            let sy = mirror(y as isize - self.my as isize, self.height);
            let (r, t) = (reference.row(sy), test.row(sy));
            for (x, z) in row.iter_mut().enumerate() {
                let sx = mirror(x as isize - self.mx as isize, self.width);
                *z = Complex32::new(r[sx].max(0.0), t[sx].max(0.0));
            }
        });
    }

    /// Mean over the image region of the average of the two images.
    fn image_mean(&self, pair: &[Complex32]) -> f32 {
        // Row sums in parallel, added in row order: the same bits at any thread count.
        let rows: Vec<f64> = (0..self.height)
            .into_par_iter()
            .map(|y| {
                pair[(y + self.my) * self.pw + self.mx..][..self.width]
                    .iter()
                    .map(|z| 0.5 * f64::from(z.re + z.im))
                    .sum::<f64>()
            })
            .collect();
        let sum: f64 = rows.iter().sum();
        (sum / (self.width * self.height) as f64) as f32
    }

    /// The average of the two images, box-averaged onto the coarse grid.
    fn coarse_mean(&self, pair: &[Complex32]) -> Coarse {
        let (cw, ch) = (self.pw / COARSE, self.ph / COARSE);
        let mut values = vec![0f32; cw * ch];
        values.par_chunks_mut(cw).enumerate().for_each(|(v, row)| {
            for (u, out) in row.iter_mut().enumerate() {
                let mut sum = 0.0;
                for dy in 0..COARSE {
                    let line = &pair[(v * COARSE + dy) * self.pw + u * COARSE..][..COARSE];
                    sum += line.iter().map(|z| z.re + z.im).sum::<f32>();
                }
                *out = 0.5 * sum / (COARSE * COARSE) as f32;
            }
        });
        Coarse { width: cw, height: ch, values }
    }
}

/// A smooth map on the grid decimated by [`COARSE`].
struct Coarse {
    width: usize,
    height: usize,
    values: Vec<f32>,
}

impl Coarse {
    /// Gaussian blur of `sigma` full-resolution pixels (less the box average's own spread).
    fn blur(&mut self, sigma: f64) {
        let box_variance = ((COARSE * COARSE) as f64 - 1.0) / 12.0;
        let coarse_sigma = (sigma * sigma - box_variance).max(0.0).sqrt() / COARSE as f64;
        gaussian_blur(&mut self.values, self.width, self.height, coarse_sigma);
    }

    /// Interpolation indices and weights along x for `n` samples `step` pixels apart.
    fn axis_x(&self, n: usize, step: usize) -> Axis {
        Axis::new(n, step, self.width)
    }

    /// The same along y.
    fn axis_y(&self, n: usize, step: usize) -> Axis {
        Axis::new(n, step, self.height)
    }

    /// Bilinear samples of row `y` of the sampling grid described by `xs`, `ys`.
    fn sample_row(&self, xs: &Axis, ys: &Axis, y: usize, out: &mut [f32]) {
        let row = |v: u32| &self.values[v as usize * self.width..][..self.width];
        let (r0, r1, tv) = (row(ys.i0[y]), row(ys.i1[y]), ys.t[y]);
        for (k, o) in out.iter_mut().enumerate() {
            let (a, b, tu) = (xs.i0[k] as usize, xs.i1[k] as usize, xs.t[k]);
            let top = r0[a] + tu * (r0[b] - r0[a]);
            let bottom = r1[a] + tu * (r1[b] - r1[a]);
            *o = top + tv * (bottom - top);
        }
    }
}

/// Bilinear interpolation along one axis of a coarse map: for each sample, the two coarse
/// cells and the weight of the second. Coarse cell u is centred on `COARSE · u + (COARSE − 1)/2`.
struct Axis {
    i0: Vec<u32>,
    i1: Vec<u32>,
    t: Vec<f32>,
}

impl Axis {
    fn new(n: usize, step: usize, coarse_len: usize) -> Self {
        let half = (COARSE as f64 - 1.0) / 2.0;
        let (mut i0, mut i1, mut t) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        for k in 0..n {
            let f = (((k * step) as f64 - half) / COARSE as f64).max(0.0);
            let a = (f as usize).min(coarse_len - 1);
            i0.push(a as u32);
            i1.push((a + 1).min(coarse_len - 1) as u32);
            t.push((f - a as f64).min(1.0) as f32);
        }
        Self { i0, i1, t }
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
        fan_lo.par_chunks_mut(qh).zip(fan_w.par_chunks_mut(qh)).enumerate().for_each(|(kx, (lo_row, w_row))| {
            let fx = signed(kx, qw) as f64 / pw as f64;
            for (ky, (lo, w)) in lo_row.iter_mut().zip(w_row.iter_mut()).enumerate() {
                let fy = signed(ky, qh) as f64 / ph as f64;
                let (l, weight) = decomposition.orientation_pair(fy.atan2(fx));
                *lo = l as u8;
                *w = weight as f32;
            }
        });
        Self { d, fft, source, fan_lo, fan_w, orientations: decomposition.orientations() }
    }

    /// Writes row kx (all ky) of the channel's filtered spectrum on this grid: the spectrum
    /// times the radial filter times the orientation weight, which is `w` where fan `l` is
    /// the bin's lower fan and `1 − w` where it is the upper one.
    fn fill_row(
        &self,
        kx: usize,
        out: &mut [Complex32],
        spectrum: &[Complex32],
        radial: &[f32],
        orientation: Option<usize>,
    ) {
        let n = out.len();
        let base = kx * n;
        let (radial, lo, w) = (&radial[base..base + n], &self.fan_lo[base..base + n], &self.fan_w[base..base + n]);
        // Fan l is the upper fan of bins whose lower fan is l − 1.
        let (own, below) = match orientation {
            Some(l) => (l as u8, ((l + self.orientations - 1) % self.orientations) as u8),
            None => (u8::MAX, u8::MAX),
        };
        let weight = |ky: usize| -> f32 {
            if orientation.is_none() {
                return radial[ky];
            }
            let (is_own, is_upper) = (f32::from(u8::from(lo[ky] == own)), f32::from(u8::from(lo[ky] == below)));
            radial[ky] * (is_own * w[ky] + is_upper * (1.0 - w[ky]))
        };
        if self.source.is_empty() {
            for (ky, (o, z)) in out.iter_mut().zip(&spectrum[base..base + n]).enumerate() {
                *o = z * weight(ky);
            }
        } else {
            for (ky, (o, &src)) in out.iter_mut().zip(&self.source[base..base + n]).enumerate() {
                *o = if src == u32::MAX { Complex32::default() } else { spectrum[src as usize] * weight(ky) };
            }
        }
    }
}

/// Adds `(|ΔC| / T_e)^β` of one channel to `exponent`, with the elevation maps low-passed
/// for phase uncertainty before the mutual minimum.
fn accumulate_phase_uncertain(
    band: &[Complex32],
    normaliser: &[f32],
    exponent: &mut [f32],
    (w, h): (usize, usize),
    slope: f32,
    masking: Masking,
    sigma: f64,
) {
    let k1b = masking::k1().powf(masking::B) as f32;
    let k2 = masking::k2() as f32;
    let contrast =
        |part: fn(&Complex32) -> f32| -> Vec<f32> { band.iter().zip(normaliser).map(|(z, &g)| part(z) * g).collect() };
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
        // T_e grows with |m|, so the smaller elevation is that of the smaller contrast.
        let m = if MUTUAL { c_ref.abs().min(c_test.abs()) } else { c_ref };
        *e += beta_power((c_test - c_ref).abs() / elevation_fast(m, slope, k1b, k2));
    }
}

/// Adds the bilinear (periodic) upsampling of a level's exponents to the full grid.
fn upsample_add(coarse: &[f32], level: &Level, full: &mut [f32], pw: usize) {
    let (qw, qh, d) = (level.fft.width, level.fft.height, level.d);
    let inv = 1.0 / d as f32;
    let xs: Vec<(usize, usize, f32)> = (0..pw).map(|x| (x / d, (x / d + 1) % qw, (x % d) as f32 * inv)).collect();
    full.par_chunks_mut(pw).enumerate().for_each(|(y, row)| {
        let (v0, fv) = (y / d, (y % d) as f32 * inv);
        let v1 = (v0 + 1) % qh;
        let (r0, r1) = (&coarse[v0 * qw..][..qw], &coarse[v1 * qw..][..qw]);
        for (out, &(u0, u1, fu)) in row.iter_mut().zip(&xs) {
            let top = r0[u0] + fu * (r0[u1] - r0[u0]);
            let bottom = r1[u0] + fu * (r1[u1] - r1[u0]);
            *out += top + fv * (bottom - top);
        }
    });
}
