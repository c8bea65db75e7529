//! The VDP's sensitivity and detection: from the pair's luminance to normalised band
//! contrasts, threshold elevation and detection exponents (Daly 1993, steps 1, 2, 4–6).
//!
//! For a pixel x of band k the contrast is
//!
//! `C_k(x) = G · B_k(x) · ratio_k(L_a(x)) / (g(L_a(x)) · M(x))`
//!
//! - `B_k` the band of the response `R = 100 L / (L + 12.6 L_a^0.63)`, whose spectrum was
//!   weighted by the absolute CSF `S(ρ, θ; L̄)` at the pair's mean luminance L̄;
//! - `M(x)` the mean response around x (local contrast) or over the image (global contrast);
//! - `g(L_a) = d ln R / d ln L` at `L = L_a`, the contrast the nonlinearity passes, divided
//!   out so that a small contrast at the adaptation level is judged by the CSF alone;
//! - `ratio_k(L_a) = S(ρ_k; L_a) / S(ρ_k; L̄)` at the band's centre frequency ρ_k, so that
//!   with local adaptation a dark region is seen with the sensitivity of its own luminance
//!   and not with that of the image mean (without it, local contrast normalisation would
//!   cancel every effect of luminance on sensitivity);
//! - `G` the calibration gain ([`super::DETECTION_GAIN`]).
//!
//! `L_a` and `M` are Gaussian low-passes of a size fixed in visual degrees
//! ([`super::VdpConfig::adaptation_sigma_deg`]), so a pattern never adapts to itself.
//! Then `ΔC_k / T_e,k` with the threshold elevation `T_e` of [`crate::masking`], and the
//! exponent `Σ_k |ΔC_k / T_e,k|^β` (β = 3.5) that probability summation over channels adds up.

use rustfft::num_complex::Complex32;

use super::channels::{ChannelSink, Channels};
use super::plan::{Coarse, Plan, Workspace};
use super::{Contrast, DETECTION_GAIN, VdpConfig};
use crate::csf::{CsfConditions, CsfTable};
use crate::fft2::OutRows;
use crate::masking::{self, Masking, elevation_fast, elevation_squared};
use crate::nonlinearity::{Adaptation, contrast_gain, response, semi_saturation};
use jnd_image::GrayImage;
use rayon::prelude::*;

/// The field the CSF is evaluated for (Daly's `i²`, deg²): unbounded. Daly's field-size
/// term lowers low-frequency sensitivity for small fields, which is spatial summation; the
/// pooling stage models summation explicitly (and fits ModelFest 0.8 dB better without the
/// term), so the CSF is taken at its large-field limit.
const CSF_FIELD_DEG2: f64 = f64::INFINITY;

thread_local! {
    /// A piece of a row of a band's normaliser.
    static NORMALISER: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The VDP's sink: per-band normalisers on the coarse grid and the masking rule.
pub(crate) struct Detection {
    /// The factor from band value to normalised contrast (`G · ratio_k / (g · M)` for the
    /// VDP), on the coarse grid.
    pub normalisers: Vec<Coarse>,
    /// Which of `normalisers` each channel uses.
    pub normaliser_of_channel: Vec<usize>,
    /// The masking function's learning slope per band.
    pub slopes: Vec<f32>,
    pub channel_exponent: f32,
    pub mutual: bool,
    pub phase_uncertainty: bool,
    pub k1b: f32,
    pub k2: f32,
}

impl Detection {
    /// A sink with `normalisers` (one per `normaliser_of_channel` entry's target), the
    /// masking of `config` and no phase uncertainty unless `config` asks for it.
    pub fn new(config: &VdpConfig, plan: &Plan, normalisers: Vec<Coarse>, normaliser_of_channel: Vec<usize>) -> Self {
        Self {
            normalisers,
            normaliser_of_channel,
            slopes: plan.bands.iter().map(|b| config.learning_slope.for_band(b.band) as f32).collect(),
            channel_exponent: config.pooling.channel_exponent as f32,
            mutual: config.masking == Masking::Mutual,
            phase_uncertainty: config.phase_uncertainty,
            k1b: masking::k1().powf(masking::B) as f32,
            k2: masking::k2() as f32,
        }
    }
}

/// Prepares `ws.spectrum` (the CSF-weighted spectrum of both responses) and the sink that
/// turns the channels into detection exponents.
pub(crate) fn prepare(
    config: &VdpConfig,
    plan: &Plan,
    ws: &mut Workspace,
    (reference, test): (&GrayImage, &GrayImage),
    ppd: f64,
    mean_luminance: f64,
    band_sensitivities: &[LogTable],
) -> Detection {
    let spectrum = &mut ws.spectrum;
    plan.pad_pair(reference, test, spectrum);
    let level0 = &plan.levels[0];
    let sigma_px = config.adaptation_sigma_deg * ppd;

    // Step 1: the adaptation field and the amplitude nonlinearity.
    let adaptation = match config.adaptation {
        Adaptation::Local => {
            let mut la = plan.coarse_mean(spectrum);
            la.blur(sigma_px);
            la
        }
        Adaptation::Global | Adaptation::Pixel => plan.coarse_constant(mean_luminance as f32),
    };
    match config.adaptation {
        Adaptation::Pixel => spectrum.par_iter_mut().for_each(|z| {
            *z = Complex32::new(response(z.re, semi_saturation(z.re)), response(z.im, semi_saturation(z.im)));
        }),
        Adaptation::Global => {
            let s = semi_saturation(mean_luminance as f32);
            spectrum.par_iter_mut().for_each(|z| *z = Complex32::new(response(z.re, s), response(z.im, s)));
        }
        Adaptation::Local => {
            let semi =
                Coarse { values: adaptation.values.par_iter().map(|&l| semi_saturation(l)).collect(), ..adaptation };
            spectrum.par_chunks_mut(plan.pw).enumerate().for_each_init(
                || vec![0f32; plan.pw],
                |s_row, (y, row)| {
                    semi.sample_row(level0, y, 0, s_row);
                    for (z, &s) in row.iter_mut().zip(s_row.iter()) {
                        *z = Complex32::new(response(z.re, s), response(z.im, s));
                    }
                },
            );
        }
    }

    // Step 4, prepared here: the contrast normaliser of every band on the coarse grid.
    let image_mean_response = plan.image_mean(spectrum);
    let mean_response = match config.contrast {
        Contrast::Local => {
            let mut m = plan.coarse_mean(spectrum);
            m.blur(sigma_px);
            m
        }
        Contrast::Global => plan.coarse_constant(image_mean_response),
    };
    let floor = 1e-3 * image_mean_response.max(1e-6);
    let conditions = |l: f64| csf_conditions(config, l);
    // `G / (g · M)` once per coarse cell; with local adaptation each band adds its ratio.
    let base: Vec<f64> = adaptation
        .values
        .par_iter()
        .zip(&mean_response.values)
        .map(|(&la, &m)| {
            let gain = match config.adaptation {
                Adaptation::Pixel => contrast_gain(Adaptation::Pixel, mean_luminance),
                _ => contrast_gain(config.adaptation, f64::from(la)),
            };
            f64::from(DETECTION_GAIN) / (gain * f64::from(m.max(floor)))
        })
        .collect();
    // Each band's ratio is a table over log₁₀ L_a, taken once per cell.
    let log_adaptation: Vec<f32> = adaptation.values.par_iter().map(|&la| la.max(1e-30).log10()).collect();
    let normalisers = plan
        .bands
        .iter()
        .map(|band| {
            let values = if config.adaptation == Adaptation::Local {
                let rho_cpd = band.centre_cycles_per_pixel * ppd;
                let at_mean = config.csf.sensitivity(rho_cpd, 0.0, &conditions(mean_luminance)).max(1e-12);
                let sensitivity = &band_sensitivities[band.index];
                base.par_iter()
                    .zip(&log_adaptation)
                    .map(|(&b, &log_la)| (b * (sensitivity.at_log10(f64::from(log_la)) / at_mean)) as f32)
                    .collect()
            } else {
                base.iter().map(|&b| b as f32).collect()
            };
            Coarse { width: adaptation.width, height: adaptation.height, values }
        })
        .collect();

    // Step 2: one forward FFT for both images, weighted by the CSF at the mean luminance.
    csf_weighted_spectrum(config, plan, ws, ppd, mean_luminance);
    Detection::new(config, plan, normalisers, plan.channels.iter().map(|c| c.band).collect())
}

/// The lowest contrast `config`'s observer detects at any spatial frequency at adaptation
/// luminance `l` (cd/m²): `1 / (gain · max_ρ S(ρ))`, the CSF's peak with the model's
/// calibration gain. A pixel whose own difference is fainter than this cannot be where a
/// difference is seen, whatever the channels' responses spread there.
pub(crate) fn least_visible_contrast(config: &VdpConfig, l: f64) -> f32 {
    let conditions = csf_conditions(config, l);
    let peak = (0..=240)
        .map(|i| 10f64.powf(-1.0 + 3.0 * f64::from(i) / 240.0))
        .map(|rho| config.csf.sensitivity(rho, 0.0, &conditions))
        .fold(0.0, f64::max);
    (1.0 / (f64::from(DETECTION_GAIN) * peak.max(1e-9))) as f32
}

/// The conditions of `config`'s CSF at adaptation luminance `l` (cd/m²).
pub(crate) fn csf_conditions(config: &VdpConfig, l: f64) -> CsfConditions {
    CsfConditions {
        adaptation_luminance: l,
        image_area_deg2: CSF_FIELD_DEG2,
        viewing_distance_m: config.viewing.viewing_distance_m,
        eccentricity_deg: 0.0,
    }
}

/// Transforms the pair's responses in `ws.spectrum` (padded grid) forward, weighted by
/// `config`'s CSF at the mean luminance `mean_luminance` and normalised for the inverse
/// transforms.
pub(crate) fn csf_weighted_spectrum(
    config: &VdpConfig,
    plan: &Plan,
    ws: &mut Workspace,
    ppd: f64,
    mean_luminance: f64,
) {
    let level0 = &plan.levels[0];
    level0.fft.forward(&mut ws.spectrum, &mut ws.channel);
    let table = CsfTable::new(config.csf, csf_conditions(config, mean_luminance), 0.75 * ppd);
    let norm = 1.0 / (plan.pw * plan.ph) as f32;
    let ph = plan.ph;
    // The weight is even in fx and in fy (it depends on fx², fy²): spectrum columns kx and
    // pw − kx share it, and so do bins ky and ph − ky, so each weight is evaluated once for
    // four bins. Both sizes are even.
    let pairs: Vec<_> = crate::fft2::mirrored_rows(&mut ws.spectrum, ph).collect();
    pairs.into_par_iter().for_each_init(
        || vec![0f32; ph / 2 + 1],
        |weights, (kx, column, mirror)| {
            let fx2 = plan.fx2(level0, kx);
            for (w, &fy2) in weights.iter_mut().zip(&level0.fy2) {
                let rho2 = fx2 + fy2;
                let cos4 = if rho2 > 0.0 { 1.0 - 8.0 * fx2 * fy2 / (rho2 * rho2) } else { 1.0 };
                *w = table.sensitivity_f32(rho2.sqrt() * ppd as f32, cos4) * norm;
            }
            for column in std::iter::once(column).chain(mirror) {
                let (low, high) = column.split_at_mut(ph / 2 + 1);
                low.iter_mut().zip(weights.iter()).for_each(|(z, &w)| *z *= w);
                high.iter_mut().zip(weights[1..ph / 2].iter().rev()).for_each(|(z, &w)| *z *= w);
            }
        },
    );
}

/// A positive function tabulated over log₁₀ of its argument, interpolated linearly and held
/// at the ends: the per-band sensitivities, evaluated once per coarse cell.
#[derive(Debug)]
pub(crate) struct LogTable {
    log_min: f64,
    log_max: f64,
    values: Vec<f64>,
}

impl LogTable {
    /// `f` at `steps + 1` points from 10^`log_min` to 10^`log_max`.
    pub fn new(log_min: f64, log_max: f64, steps: usize, f: impl Fn(f64) -> f64) -> Self {
        let values =
            (0..=steps).map(|i| f(10f64.powf(log_min + (log_max - log_min) * i as f64 / steps as f64))).collect();
        Self { log_min, log_max, values }
    }

    /// The table at `x` (> 0).
    pub fn at(&self, x: f64) -> f64 {
        self.at_log10(x.max(1e-30).log10())
    }

    /// The table at `10^log_x`.
    pub fn at_log10(&self, log_x: f64) -> f64 {
        let steps = self.values.len() - 1;
        let u = ((log_x - self.log_min) / (self.log_max - self.log_min) * steps as f64).clamp(0.0, steps as f64);
        let i = (u as usize).min(steps - 1);
        let t = u - i as f64;
        self.values[i] * (1.0 - t) + self.values[i + 1] * t
    }
}

/// `S(ρ_k; L_a)` of every band of `plan` at its centre frequency, over L_a from 10⁻⁴ to
/// 10⁶ cd/m²: the numerators of the bands' ratios. They depend on the size only through the
/// pixels per degree `ppd`, so a [`super::Vdp`] keeps them per size.
pub(crate) fn band_sensitivities(config: &VdpConfig, plan: &Plan, ppd: f64) -> Vec<LogTable> {
    plan.bands
        .par_iter()
        .map(|band| {
            let rho_cpd = band.centre_cycles_per_pixel * ppd;
            LogTable::new(-4.0, 6.0, 500, |l| config.csf.sensitivity(rho_cpd, 0.0, &csf_conditions(config, l)))
        })
        .collect()
}

impl ChannelSink for Detection {
    fn accumulate_rows(&self, channels: Channels<'_>, y: usize, lines: &[&[Complex32]], x0: usize, out: &mut [f32]) {
        let Channels { first, band, level } = channels;
        let slope = self.slopes[band.index];
        let (k1b, k2) = (self.k1b, self.k2);
        // Row by row, the normaliser is sampled in pieces into a buffer kept per thread (a
        // zeroed one per call would cost more than the sampling), once for the channels that
        // share it; each piece of `out` takes every channel's exponents while in cache.
        const PIECE: usize = 256;
        let p = self.channel_exponent;
        NORMALISER.with_borrow_mut(|g| {
            g.resize(PIECE, 0.0);
            for (start, outs) in out.chunks_mut(PIECE).enumerate() {
                let from = x0 + start * PIECE;
                let g = &mut g[..outs.len()];
                let mut sampled = None;
                for (k, line) in lines.iter().enumerate() {
                    let normaliser = self.normaliser_of_channel[first + k];
                    if sampled != Some(normaliser) {
                        self.normalisers[normaliser].sample_row(level, y, from, g);
                        sampled = Some(normaliser);
                    }
                    let vals = &line[from..from + outs.len()];
                    // Monomorphised on the masking rule, a unit slope and the common exponents.
                    macro_rules! run {
                        ($mutual:literal, $power:literal) => {
                            if slope == 1.0 {
                                let unit = Elevation { slope: 1.0, k1b, k2 };
                                accumulate::<$mutual, $power>(vals, g, outs, unit, p)
                            } else {
                                accumulate::<$mutual, $power>(vals, g, outs, Elevation { slope, k1b, k2 }, p)
                            }
                        };
                    }
                    match (self.mutual, Power::of(p)) {
                        (true, Power::One) => run!(true, 1),
                        (true, Power::Two) => run!(true, 2),
                        (true, Power::ThreeAndAHalf) => run!(true, 3),
                        (true, Power::Other) => run!(true, 0),
                        (false, Power::One) => run!(false, 1),
                        (false, Power::Two) => run!(false, 2),
                        (false, Power::ThreeAndAHalf) => run!(false, 3),
                        (false, Power::Other) => run!(false, 0),
                    }
                }
            }
        });
    }

    fn needs_whole_band(&self) -> bool {
        self.phase_uncertainty
    }

    fn accumulate_band(&self, channel: Channels<'_>, values: &[Complex32], out: OutRows<'_, f32>, x0: usize) {
        let Channels { first: channel, band, level } = channel;
        let OutRows { values: out, width: out_width, first_row: y0 } = out;
        let (qw, qh) = (level.fft.width, level.fft.height);
        let norm = &self.normalisers[self.normaliser_of_channel[channel]];
        let slope = self.slopes[band.index];
        let (k1b, k2) = (self.k1b, self.k2);
        let mut c_ref = vec![0f32; qw * qh];
        let mut c_test = vec![0f32; qw * qh];
        let mut g = vec![0f32; qw];
        for y in 0..qh {
            norm.sample_row(level, y, 0, &mut g);
            for x in 0..qw {
                let z = values[y * qw + x];
                c_ref[y * qw + x] = z.re * g[x];
                c_test[y * qw + x] = z.im * g[x];
            }
        }
        // Phase uncertainty: the elevation maps are low-passed before the mutual minimum.
        let elevation = |c: &[f32]| -> Vec<f32> {
            let mut t: Vec<f32> = c.iter().map(|&m| elevation_fast(m, slope, k1b, k2)).collect();
            crate::blur::gaussian_blur(&mut t, qw, qh, band.phase_uncertainty_sigma, crate::blur::Edges::Clamp);
            t
        };
        let t_ref = elevation(&c_ref);
        let t_test = if self.mutual { elevation(&c_test) } else { Vec::new() };
        for (row, out_row) in out.chunks_exact_mut(out_width).enumerate() {
            let y = row + y0;
            if y >= qh {
                break;
            }
            for (col, e) in out_row.iter_mut().enumerate() {
                let i = y * qw + col + x0;
                let t = if t_test.is_empty() { t_ref[i] } else { t_ref[i].min(t_test[i]) }.max(1.0);
                *e += ((c_test[i] - c_ref[i]).abs() / t).powf(self.channel_exponent);
            }
        }
    }
}

/// Channel exponents with a fast form.
enum Power {
    One,
    Two,
    ThreeAndAHalf,
    Other,
}

impl Power {
    fn of(p: f32) -> Self {
        match p {
            1.0 => Self::One,
            2.0 => Self::Two,
            3.5 => Self::ThreeAndAHalf,
            _ => Self::Other,
        }
    }
}

/// A band's threshold elevation: its masking slope `s` and the model's `k1^b` and `k2`
/// ([`elevation_fast`]).
#[derive(Debug, Clone, Copy)]
struct Elevation {
    slope: f32,
    k1b: f32,
    k2: f32,
}

/// The inner loop, monomorphised on the masking rule and the channel exponent (1, 2, 3 for
/// 3.5, 0 for any other `p`) so it vectorises.
#[inline(always)]
fn accumulate<const MUTUAL: bool, const POWER: u8>(
    band: &[Complex32],
    g: &[f32],
    exponent: &mut [f32],
    elevation: Elevation,
    p: f32,
) {
    let Elevation { slope, k1b, k2 } = elevation;
    for ((z, &g), e) in band.iter().zip(g).zip(exponent.iter_mut()) {
        let (c_ref, c_test) = (z.re * g, z.im * g);
        // T_e grows with |m|, so the smaller elevation is that of the smaller contrast.
        let m = if MUTUAL { c_ref.abs().min(c_test.abs()) } else { c_ref };
        let difference = c_test - c_ref;
        *e += if POWER == 2 {
            // (ΔC / T_e)² with T_e² = √(1 + k1^b (k2 |m|)^(s b)): one root fewer.
            difference * difference / elevation_squared(m, slope, k1b, k2)
        } else {
            let x = difference.abs() / elevation_fast(m, slope, k1b, k2);
            match POWER {
                1 => x,
                3 => x * x * x * x.sqrt(),
                _ => x.powf(p),
            }
        };
    }
}
