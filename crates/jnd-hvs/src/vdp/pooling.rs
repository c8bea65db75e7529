//! The VDP's last stage: from per-pixel detection exponents to the local probability map
//! and the pooled answers.
//!
//! Two questions, two answers. *Where* would an observer see a difference? Daly's map: per
//! pixel the channels are pooled by probability summation,
//! `d(x) = (Σ_k |ΔC_k/T_e,k|^β_c)^(1/β_c)`, and `P_local(x) = 1 − exp(−d(x)^β)` with β = 3.5.
//! No spatial summation enters it, and two bounds keep it where the difference is and no
//! likelier than the region around it. The channels' impulse responses spread a small
//! difference's response over about a wavelength of the bands it falls in, so a pixel whose
//! own contrast `|ΔL| / L̄` is below the least contrast the observer detects at any frequency
//! (the CSF's peak with the calibration gain) is not marked. And an observer fixating x sees
//! a difference at x no more often than one anywhere around x: by probability summation
//! `P_local(x) ≤ P_fix(x)`, the fixation map below. Stopping rules, keyframe masks and
//! `--fail-above` read this map.
//!
//! *Would anyone notice?* Observers detect a pattern of larger area at lower contrast:
//! probability summation over space (Robson and Graham, "Probability summation and regional
//! variation in contrast sensitivity across the visual field", Vision Research 21, 1981),
//! which Watson and Ahumada ("A standard model for foveal detection of spatial contrast",
//! Journal of Vision 5(9), 2005) fit to the ModelFest thresholds as Minkowski pooling over
//! space with exponent `β_s` ([`Pooling::exponent`]). With an aperture `w` of σ_a degrees
//! ([`Pooling::aperture_sigma_deg`]) around a point of fixation x,
//!
//! `Q(x) = ( Σ_y w(x − y) d(y)^β_s ΔA / (2π σ_a²) )^(1/β_s)`,  `P_fix(x) = 1 − exp(−Q(x)^β)`
//!
//! with ΔA a pixel's area in deg², so the answer does not depend on resolution: a pattern
//! much smaller than the aperture is detected at a contrast that falls as its area to the
//! power `−1/β_s`, one much larger at the contrast of a uniform field. `P_fix(x)` is the
//! probability that an observer fixating x sees a difference somewhere around it; its
//! maximum ([`VdpSummary::fixation_probability`](super::VdpSummary)) is the answer of a
//! detection experiment, where the observer looks at the stimulus — the figure ModelFest
//! thresholds are predicted from. [`VdpSummary::detection_probability`](super::VdpSummary)
//! pools the whole image (an observer free to look everywhere):
//! `P = 1 − exp(−Q_image^β)` with `Q_image` the sum taken over every pixel, reported as
//! [`VdpSummary::pooled_jnd`](super::VdpSummary), the difference in JNDs, which unlike the
//! probabilities does not saturate above threshold. The fixation map itself is a layer on
//! request ([`Pooling::fixation_map`]).
//!
//! Pixels whose two input luminances agree to 10⁻⁴ (relative above 1 cd/m², absolute below)
//! contribute nothing, so identical images give P = 0 everywhere, exactly.

use jnd_image::GrayImage;
use rayon::prelude::*;

use crate::blur::{Edges, gaussian_blur};
use crate::psychometric::BETA;

/// Inputs that agree this closely are identical for the VDP.
const IDENTICAL: f32 = 1e-4;

/// How detection is pooled over channels and space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pooling {
    /// The Minkowski exponent `β_c` over channels at a pixel (Daly: β = 3.5, probability
    /// summation).
    pub channel_exponent: f64,
    /// The Minkowski exponent `β_s` over space (Watson and Ahumada 2005 fit 2 … 4).
    pub exponent: f64,
    /// σ of the Gaussian aperture over which a fixating observer pools, in degrees of
    /// visual angle; 0 pools nothing (the fixation answer is then the local map's).
    pub aperture_sigma_deg: f64,
    /// Also return the fixation map `P_fix(x)` at full resolution.
    pub fixation_map: bool,
}

/// The local map and the pooled answers.
pub(crate) struct Pooled {
    pub probability: GrayImage,
    pub fixation: Option<GrayImage>,
    pub fixation_probability: f64,
    pub detection_probability: f64,
    pub pooled_jnd: f64,
}

/// Pools the per-pixel exponents `exponent` (`Σ_k |ΔC_k/T_e,k|^β_c`, image-sized) in place
/// into the local probability map, and over space into the pooled answers; pixels fainter
/// than `least_visible_contrast` are not marked.
///
/// The aperture is at least a few pixels wide (σ_a = 1° is 16 pixels at 16 pixels/degree), so
/// `Q(x)` is smooth: it is pooled on a grid decimated by up to 8 that keeps σ_a at 4 cells or
/// more (box averages first, the Gaussian narrowed by their own spread), where `P_fix` is
/// evaluated, and sampled back bilinearly. Against pooling at full resolution this changes
/// `P_fix` by under 1 %.
pub(crate) fn pool(
    mut exponent: Vec<f32>,
    reference: &GrayImage,
    test: &GrayImage,
    ppd: f64,
    pooling: &Pooling,
    least_visible_contrast: f32,
) -> Pooled {
    let (w, h) = (reference.width(), reference.height());
    let q = (pooling.exponent / pooling.channel_exponent) as f32;
    // d^β_s = e^(β_s/β_c), zero where the inputs agree.
    let power = |e: f32| if q == 1.5 { e * e.sqrt() } else { e.powf(q) };
    exponent.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (r, t) = (reference.row(y), test.row(y));
        for ((e, &a), &b) in row.iter_mut().zip(r).zip(t) {
            let identical = (a - b).abs() <= IDENTICAL * a.abs().max(b.abs()).max(1.0);
            *e = if identical || *e <= 0.0 { 0.0 } else { power(*e) };
        }
    });
    let aperture_px = pooling.aperture_sigma_deg * ppd;
    // Σ d^β_s ΔA / (2π σ_a²): the whole image through a flat aperture.
    let pixel_share =
        if aperture_px > 0.0 { 1.0 / (2.0 * std::f64::consts::PI * aperture_px * aperture_px) } else { 1.0 };
    let rows: Vec<f64> = exponent.par_chunks(w).map(|row| row.iter().map(|&v| f64::from(v)).sum()).collect();
    let whole = rows.iter().sum::<f64>() * pixel_share;
    let pooled_jnd = whole.powf(1.0 / pooling.exponent);
    let detection_probability = 1.0 - (-pooled_jnd.powf(BETA)).exp();
    // P = 1 − exp(−(Q^β_s)^(β/β_s)).
    let back = (BETA / pooling.exponent) as f32;
    let probability = |v: f32| if v > 0.0 { 1.0 - (-v.powf(back)).exp() } else { 0.0 };
    // The fixation map at full resolution (without an aperture, the local map bounds itself).
    let fixation = (aperture_px > 0.0).then(|| {
        let f = ((aperture_px / 4.0) as usize).clamp(1, 8);
        let (cw, ch) = (w.div_ceil(f), h.div_ceil(f));
        let mut coarse = box_average(&exponent, w, f, cw, ch);
        let coarse_sigma = (aperture_px * aperture_px - ((f * f) as f64 - 1.0) / 12.0).sqrt() / f as f64;
        gaussian_blur(&mut coarse, cw, ch, coarse_sigma, Edges::Zero);
        coarse.par_iter_mut().for_each(|v| *v = probability(*v));
        let mut full = vec![0f32; w * h];
        upsample(&coarse, cw, ch, f, &mut full, w);
        full
    });
    exponent.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (r, t) = (reference.row(y), test.row(y));
        let bound = fixation.as_ref().map(|f| &f[y * w..][..w]);
        for (x, ((v, &a), &b)) in row.iter_mut().zip(r).zip(t).enumerate() {
            let contrast = (a - b).abs() / (0.5 * (a + b)).max(f32::MIN_POSITIVE);
            let local = if contrast < least_visible_contrast { 0.0 } else { probability(*v) };
            *v = bound.map_or(local, |f| local.min(f[x]));
        }
    });
    let probability = GrayImage::from_pixels(w, h, exponent).expect("the exponent map is image-sized");
    let fixation = fixation.map(|f| GrayImage::from_pixels(w, h, f).expect("the fixation map is image-sized"));
    let largest = |map: &GrayImage| f64::from(map.pixels().par_iter().copied().reduce(|| 0.0, f32::max));
    let fixation_probability = largest(fixation.as_ref().unwrap_or(&probability));
    let fixation = if pooling.fixation_map { Some(fixation.unwrap_or_else(|| probability.clone())) } else { None };
    Pooled { probability, fixation, fixation_probability, detection_probability, pooled_jnd }
}

/// Means of `f × f` boxes of a `width`-wide image (pixels beyond its edge count as zero).
fn box_average(image: &[f32], width: usize, f: usize, cw: usize, ch: usize) -> Vec<f32> {
    let mut coarse = vec![0f32; cw * ch];
    let inv = 1.0 / (f * f) as f32;
    coarse.par_chunks_mut(cw).enumerate().for_each(|(v, out)| {
        for line in image.chunks_exact(width).skip(v * f).take(f) {
            for (o, cell) in out.iter_mut().zip(line.chunks(f)) {
                *o += cell.iter().sum::<f32>();
            }
        }
        out.iter_mut().for_each(|o| *o *= inv);
    });
    coarse
}

/// Bilinear samples of a coarse map (cell u centred on pixel `f · u + (f − 1)/2`, held at
/// the edges) into the `width`-wide image `out`.
fn upsample(coarse: &[f32], cw: usize, ch: usize, f: usize, out: &mut [f32], width: usize) {
    let axis = |x: usize, n: usize| {
        let c = ((x as f32 - (f as f32 - 1.0) / 2.0) / f as f32).clamp(0.0, (n - 1) as f32);
        let a = (c as usize).min(n - 1);
        (a, (a + 1).min(n - 1), c - a as f32)
    };
    let xs: Vec<(usize, usize, f32)> = (0..width).map(|x| axis(x, cw)).collect();
    out.par_chunks_mut(width).enumerate().for_each_init(
        || vec![0f32; cw],
        |line, (y, row)| {
            let (v0, v1, tv) = axis(y, ch);
            let (r0, r1) = (&coarse[v0 * cw..][..cw], &coarse[v1 * cw..][..cw]);
            for ((l, &a), &b) in line.iter_mut().zip(r0).zip(r1) {
                *l = a + tv * (b - a);
            }
            for (o, &(a, b, t)) in row.iter_mut().zip(&xs) {
                *o = line[a] + t * (line[b] - line[a]);
            }
        },
    );
}
