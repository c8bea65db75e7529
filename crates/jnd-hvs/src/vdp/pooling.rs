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

/// Pools the per-pixel exponents `exponent` (`Σ_k |ΔC_k/T_e,k|^β_c`, image-sized) into the
/// local probability map, and over space into the pooled answers; pixels fainter than
/// `least_visible_contrast` are not marked.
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
    let local_power = (BETA / pooling.channel_exponent) as f32;
    // d^β_s = e^(β_s/β_c) and d^β = e^(β/β_c); the defaults (β_c = 2, β_s = 3, β = 3.5) need
    // only square roots: e^1.5 = e·√e, e^1.75 = e·√e·∜e.
    let defaults = q == 1.5 && local_power == 1.75;
    let powers = |e: f32| {
        if defaults {
            let root = e.sqrt();
            let spatial = e * root;
            (spatial, spatial * root.sqrt())
        } else {
            (e.powf(q), e.powf(local_power))
        }
    };
    // One pass: the spatial terms in place, the gated local map beside them; both zero where
    // the inputs agree.
    let mut local = vec![0f32; w * h];
    exponent.par_chunks_mut(w).zip(local.par_chunks_mut(w)).enumerate().for_each(|(y, (row, local_row))| {
        let (r, t) = (reference.row(y), test.row(y));
        for (((e, p), &a), &b) in row.iter_mut().zip(local_row).zip(r).zip(t) {
            let difference = (a - b).abs();
            if difference <= IDENTICAL * a.abs().max(b.abs()).max(1.0) || *e <= 0.0 {
                *e = 0.0;
                continue;
            }
            let (spatial, d_beta) = powers(*e);
            *e = spatial;
            let contrast = difference / (0.5 * (a + b)).max(f32::MIN_POSITIVE);
            if contrast >= least_visible_contrast {
                *p = 1.0 - (-d_beta).exp();
            }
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
    let probability = GrayImage::from_pixels(w, h, local).expect("the local map is image-sized");
    if aperture_px <= 0.0 {
        // Without an aperture the fixation answer is the local map's own.
        let fixation_probability = f64::from(probability.pixels().par_iter().copied().reduce(|| 0.0, f32::max));
        let fixation = pooling.fixation_map.then(|| probability.clone());
        return Pooled { probability, fixation, fixation_probability, detection_probability, pooled_jnd };
    }
    // P = 1 − exp(−(Q^β_s)^(β/β_s)), on the decimated grid.
    let back = (BETA / pooling.exponent) as f32;
    let f = ((aperture_px / 4.0) as usize).clamp(1, 8);
    let (cw, ch) = (w.div_ceil(f), h.div_ceil(f));
    let mut coarse = box_average(&exponent, w, f, cw, ch);
    let coarse_sigma = (aperture_px * aperture_px - ((f * f) as f64 - 1.0) / 12.0).sqrt() / f as f64;
    gaussian_blur(&mut coarse, cw, ch, coarse_sigma, Edges::Zero);
    coarse.par_iter_mut().for_each(|v| *v = if *v > 0.0 { 1.0 - (-v.powf(back)).exp() } else { 0.0 });
    // The fixation map sampled back row by row bounds the local map; kept only on request.
    let mut fixation = if pooling.fixation_map { exponent } else { Vec::new() };
    let mut probability = probability;
    let upsampler = Upsampler::new(&coarse, cw, ch, f, w);
    let row_max = |y: usize, local_row: &mut [f32], fixation_row: &mut [f32]| {
        upsampler.row(y, fixation_row);
        let mut max = 0f32;
        for (p, &bound) in local_row.iter_mut().zip(fixation_row.iter()) {
            *p = p.min(bound);
            max = max.max(bound);
        }
        max
    };
    let largest: Vec<f32> = if pooling.fixation_map {
        probability
            .pixels_mut()
            .par_chunks_mut(w)
            .zip(fixation.par_chunks_mut(w))
            .enumerate()
            .map(|(y, (local_row, fixation_row))| row_max(y, local_row, fixation_row))
            .collect()
    } else {
        probability
            .pixels_mut()
            .par_chunks_mut(w)
            .enumerate()
            .map_init(|| vec![0f32; w], |line, (y, local_row)| row_max(y, local_row, line))
            .collect()
    };
    let fixation_probability = f64::from(largest.into_iter().fold(0.0, f32::max));
    let fixation =
        pooling.fixation_map.then(|| GrayImage::from_pixels(w, h, fixation).expect("the fixation map is image-sized"));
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
/// the edges), a `width`-wide row at a time.
struct Upsampler<'a> {
    coarse: &'a [f32],
    cw: usize,
    ch: usize,
    f: usize,
    /// Per output column: the two coarse columns and the weight of the second.
    columns: Vec<(usize, usize, f32)>,
}

impl<'a> Upsampler<'a> {
    fn new(coarse: &'a [f32], cw: usize, ch: usize, f: usize, width: usize) -> Self {
        let columns = (0..width).map(|x| Self::axis(f, x, cw)).collect();
        Self { coarse, cw, ch, f, columns }
    }

    fn axis(f: usize, x: usize, n: usize) -> (usize, usize, f32) {
        let c = ((x as f32 - (f as f32 - 1.0) / 2.0) / f as f32).clamp(0.0, (n - 1) as f32);
        let a = (c as usize).min(n - 1);
        (a, (a + 1).min(n - 1), c - a as f32)
    }

    /// Row `y` of the upsampled map into `out`.
    fn row(&self, y: usize, out: &mut [f32]) {
        let (v0, v1, tv) = Self::axis(self.f, y, self.ch);
        let cw = self.cw;
        let (r0, r1) = (&self.coarse[v0 * cw..][..cw], &self.coarse[v1 * cw..][..cw]);
        for (o, &(a, b, t)) in out.iter_mut().zip(&self.columns) {
            let (la, lb) = (r0[a] + tv * (r1[a] - r0[a]), r0[b] + tv * (r1[b] - r0[b]));
            *o = la + t * (lb - la);
        }
    }
}
