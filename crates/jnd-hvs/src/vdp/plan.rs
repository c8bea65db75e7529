//! The VDP's first stage: everything that depends only on the image size and the
//! decomposition, computed once per size and shared by every comparison (and by any metric
//! that runs the same channels, such as the animation quality metric).
//!
//! - **Padding.** Each image is padded by a mirrored margin to a size with factors 2, 3, 5
//!   and 7, so the periodic FFT sees no edge at the border.
//! - **Levels.** A band whose spectrum stops well below Nyquist is transformed on a grid
//!   decimated by 2, 4 or 8, sampled at 1.5× the band's highest frequency, so that the
//!   nonlinear detection exponent computed there can be upsampled bilinearly.
//! - **Filters.** The square roots of the decomposition's filters (a tight frame: a pattern's
//!   energy is shared among the channels it falls in, so a grating between two bands is as
//!   visible as one on a band's centre once channels are pooled by energy). The radial part
//!   of each band is a 1-D table over the squared frequency across the band's support (no
//!   square root per bin), the fan (orientation) weights one packed table over half the
//!   spectrum that every level indexes (computed for fy ≥ 0, reflected for fy < 0). Each
//!   channel knows, for every spectrum row and sign of the column frequency, the span of
//!   bins its filter touches: the inverse transform skips the rows it does not touch, and
//!   filling a row visits only its spans. The filters are even, so rows kx and −kx are
//!   filled together from one evaluation of the weights.
//! - **Coarse maps.** Smooth per-pixel fields (adaptation luminance, local mean response,
//!   per-band sensitivity) live on a grid decimated by [`COARSE`] and are sampled bilinearly
//!   on each level's grid.

use std::sync::Mutex;

use rayon::prelude::*;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex32;

use crate::blur::{Edges, gaussian_blur};
use crate::decomposition::{Band, Channel, Decomposition, ORIENTED_BANDS};
use crate::fft2::{Fft2, fft_friendly};
use jnd_image::GrayImage;

/// Margin of mirrored pixels around the image (and the FFT grid's divisibility).
const MARGIN: usize = 32;
const DECIMATIONS: [usize; 4] = [1, 2, 4, 8];
/// The largest padded grid (bins) whose channels are transformed in pairs: 8 MiB of second
/// channel buffer, about a 1000 × 1000 image.
const PAIRED_BINS: usize = 1 << 20;
/// Smooth maps are kept on a grid decimated by this factor.
pub(crate) const COARSE: usize = 4;
/// Entries of a radial filter table (over the band's support in ρ²), read without
/// interpolation: the largest error is under 10⁻⁴ of the filter.
const RADIAL_TABLE: usize = 16384;
/// The largest ρ² (cycles/pixel, squared) of the full grid: its corners.
const RHO2_MAX: f64 = 0.5 * 1.0001;
/// Steps of the scan that finds a band's support.
const SUPPORT_SCAN: usize = 8192;
/// Fan weights are stored in 13 bits beside a 3-bit orientation index.
const FAN_WEIGHT_BITS: u32 = 13;
const FAN_WEIGHT_SCALE: f32 = ((1 << FAN_WEIGHT_BITS) - 1) as f32;

/// Per-size precomputation and the work buffers of the last run.
#[derive(Debug)]
pub(crate) struct Plan {
    pub width: usize,
    pub height: usize,
    /// Padded grid.
    pub pw: usize,
    pub ph: usize,
    /// Offset of the image in the padded grid.
    pub mx: usize,
    pub my: usize,
    pub levels: Vec<Level>,
    pub bands: Vec<BandPlan>,
    pub channels: Vec<ChannelPlan>,
    /// Orientation pair of every bin of the full spectrum's columns kx ≤ pw/2 (transposed
    /// layout; bin −f has the pair of bin f): fan index in the top 3 bits, the weight of that
    /// fan in the low 13 (the next fan has `1 − w`).
    fans: Vec<u16>,
    /// `√(w)` for every stored fan weight `w`, so the orientation weights cost a lookup.
    sqrt_fan_weight: Vec<f32>,
    orientations: usize,
    /// Whether channels are transformed two at a time: where the second channel buffer this
    /// takes is small ([`PAIRED_BINS`]), so that it costs less than reading and writing the
    /// exponents once more per channel; larger images keep to one buffer, for memory.
    pub pairs: bool,
    workspace: Mutex<Option<Workspace>>,
}

/// A grid decimated by `d`.
#[derive(Debug)]
pub(crate) struct Level {
    pub d: usize,
    pub fft: Fft2,
    /// `fy²` (cycles/pixel of the full grid, squared) for each column bin ky.
    pub fy2: Vec<f32>,
    /// Bilinear sampling of coarse maps on this level's grid.
    pub axis_x: Axis,
    pub axis_y: Axis,
}

/// A radial band: its table, its level, and the frequency it is centred on.
#[derive(Debug)]
pub(crate) struct BandPlan {
    /// Its index in `Plan::bands`.
    pub index: usize,
    pub band: Band,
    pub level: usize,
    /// The square root of the radial filter at the centres of `RADIAL_TABLE` equal steps of
    /// ρ² (`1 / radial_scale` wide) from `support2.0`.
    radial: Vec<f32>,
    radial_scale: f32,
    /// The squared radii (cycles/pixel of the full grid) outside which the filter is 0.
    support2: (f32, f32),
    /// Centre of mass of the radial filter below Nyquist, cycles/pixel.
    pub centre_cycles_per_pixel: f64,
    /// σ (level pixels) of the phase-uncertainty low-pass: half amplitude at the band's
    /// upper edge.
    pub phase_uncertainty_sigma: f64,
}

/// A channel: its band (an index into `Plan::bands`) and the spectrum rows (fixed kx) of
/// its level's grid where its filter has any non-zero bin; the others are skipped.
#[derive(Debug)]
pub(crate) struct ChannelPlan {
    pub channel: Channel,
    pub band: usize,
    pub rows: Vec<bool>,
    /// Per row, the signed column frequencies `sy` (bins) between which its non-zero bins
    /// lie, inclusive: among the non-negative ones, then among the negative ones (a fan
    /// across the fy axis and the hole of an annulus leave a gap around sy = 0). Empty spans
    /// have `lo > hi`.
    spans: Vec<RowSpans>,
}

thread_local! {
    /// A row's filter weights while its mirror row is filled.
    static WEIGHTS: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
    /// A coarse map's two rows blended, while a level's row is sampled from them.
    static BLENDED: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A row's spans of signed column frequencies (inclusive): non-negative, then negative.
type RowSpans = [(i32, i32); 2];

/// The buffers of one comparison, kept between runs of one size.
#[derive(Debug)]
pub(crate) struct Workspace {
    /// The pair's spectrum on the padded grid (reference real, test imaginary).
    pub spectrum: Vec<Complex32>,
    /// One channel's transform; every level uses a prefix of it.
    pub channel: Vec<Complex32>,
    /// The second channel's transform where the plan pairs channels, else empty.
    pub second_channel: Vec<Complex32>,
    /// Detection exponents of the decimated levels (level 0 writes the image directly).
    pub coarse_exponent: Vec<Vec<f32>>,
}

impl Plan {
    pub fn new(decomposition: Decomposition, width: usize, height: usize) -> Self {
        let pw = fft_friendly(width + 2 * MARGIN, 8);
        let ph = fft_friendly(height + 2 * MARGIN, 8);
        let (mx, my) = ((pw - width) / 2, (ph - height) / 2);
        let mut planner = FftPlanner::new();
        let bands_wanted: Vec<Band> = (1..=ORIENTED_BANDS).map(Band::Oriented).chain([Band::Base]).collect();
        let decimation = |band: Band| {
            let limit = decomposition.band_limit(band).unwrap_or(f64::INFINITY);
            DECIMATIONS.iter().rev().copied().find(|&d| 0.5 / d as f64 >= 1.5 * limit).unwrap_or(1)
        };
        let mut used: Vec<usize> = bands_wanted.iter().map(|&b| decimation(b)).collect();
        used.push(1);
        used.sort_unstable();
        used.dedup();
        let (cw, ch) = (pw / COARSE, ph / COARSE);
        let levels: Vec<Level> = used
            .iter()
            .map(|&d| {
                let (qw, qh) = (pw / d, ph / d);
                let fy2 = (0..qh).map(|ky| (signed(ky, qh) as f32 / ph as f32).powi(2)).collect();
                Level {
                    d,
                    fft: Fft2::new(&mut planner, qw, qh),
                    fy2,
                    axis_x: Axis::new(qw, d, cw),
                    axis_y: Axis::new(qh, d, ch),
                }
            })
            .collect();
        let orientations = decomposition.orientations();
        // A bin's weight belongs to two distinct fans (see `sqrt_orientation_weight`).
        debug_assert!(orientations >= 2);
        let fans = fan_table(decomposition, pw, ph);
        let sqrt_fan_weight = (0..=FAN_WEIGHT_SCALE as u32).map(|q| (q as f32 / FAN_WEIGHT_SCALE).sqrt()).collect();
        let bands: Vec<BandPlan> = bands_wanted
            .into_iter()
            .enumerate()
            .map(|(index, band)| {
                let d = decimation(band);
                let level = used.iter().position(|&u| u == d).expect("decimation is in the level list");
                // The support: scanned, then its edges bisected, so that no table cell
                // straddles an edge (the cortex baseband steps down to 0 at its edge).
                let rho_max = RHO2_MAX.sqrt();
                let scan = |i: usize| rho_max * i as f64 / SUPPORT_SCAN as f64;
                let nonzero = |rho: f64| decomposition.radial(band, rho) > 0.0;
                let flags: Vec<bool> = (0..=SUPPORT_SCAN).map(|i| nonzero(scan(i))).collect();
                let first = flags.iter().position(|&n| n).unwrap_or(SUPPORT_SCAN);
                let last = flags.iter().rposition(|&n| n).unwrap_or(0);
                let edge = |mut inside: f64, mut outside: f64| {
                    for _ in 0..60 {
                        let mid = 0.5 * (inside + outside);
                        if nonzero(mid) {
                            inside = mid;
                        } else {
                            outside = mid;
                        }
                    }
                    inside
                };
                let lo = if first == 0 { 0.0 } else { edge(scan(first), scan(first - 1)) };
                let hi = if last == SUPPORT_SCAN { rho_max } else { edge(scan(last), scan(last + 1)) };
                let (lo2, hi2) = (lo * lo, (hi * hi).max(lo * lo + 1e-12));
                let step2 = (hi2 - lo2) / RADIAL_TABLE as f64;
                let radial: Vec<f32> = (0..RADIAL_TABLE)
                    .map(|i| decomposition.radial(band, (lo2 + step2 * (i as f64 + 0.5)).sqrt()).sqrt() as f32)
                    .collect();
                let support2 = (lo2 as f32, hi2 as f32);
                let (mut moment, mut mass) = (0.0, 0.0);
                for i in 0..1000 {
                    let rho = 0.5 * (i as f64 + 0.5) / 1000.0;
                    let r = decomposition.radial(band, rho);
                    moment += rho * r;
                    mass += r;
                }
                let edge = match band {
                    Band::Oriented(j) => 0.5f64.powi(j as i32 - 1),
                    Band::Base => 1.0 / 24.0,
                };
                let sigma = (std::f64::consts::LN_2 / 2.0).sqrt() / (std::f64::consts::PI * edge) / d as f64;
                BandPlan {
                    index,
                    band,
                    level,
                    radial,
                    radial_scale: (1.0 / step2) as f32,
                    support2,
                    centre_cycles_per_pixel: moment / mass,
                    phase_uncertainty_sigma: sigma,
                }
            })
            .collect();
        let mut plan = Self {
            width,
            height,
            pw,
            ph,
            mx,
            my,
            levels,
            bands,
            channels: Vec::new(),
            fans,
            sqrt_fan_weight,
            orientations,
            pairs: pw * ph <= PAIRED_BINS,
            workspace: Mutex::new(None),
        };
        plan.channels = plan.channel_plans(decomposition);
        plan
    }

    /// Which bins of each spectrum row each channel touches: one pass per band over its
    /// level's bins, keeping per row, orientation and sign the span of signed column
    /// frequencies with a non-zero weight (the baseband counts as orientation 0).
    fn channel_plans(&self, decomposition: Decomposition) -> Vec<ChannelPlan> {
        const EMPTY: (i32, i32) = (i32::MAX, i32::MIN);
        let spans: Vec<Vec<Vec<RowSpans>>> = self
            .bands
            .iter()
            .map(|b| {
                let level = &self.levels[b.level];
                let (qw, qh) = (level.fft.width, level.fft.height);
                (0..qw)
                    .into_par_iter()
                    .map(|kx| {
                        let fx2 = self.fx2(level, kx);
                        let mut spans = vec![[EMPTY; 2]; self.orientations];
                        let mut widen = |l: usize, sy: i32| {
                            let s = &mut spans[l][usize::from(sy < 0)];
                            *s = (s.0.min(sy), s.1.max(sy));
                        };
                        let Some(column) = self.source_column(level, kx) else { return spans };
                        for ky in self.support_rows(b, level, fx2) {
                            if b.radial_at2(fx2 + level.fy2[ky]) == 0.0 {
                                continue;
                            }
                            let Some(ky_full) = self.source_row(level, ky) else { continue };
                            let sy = signed(ky, qh) as i32;
                            if b.band == Band::Base {
                                widen(0, sy);
                                continue;
                            }
                            let packed = self.packed_fan(column, ky_full);
                            let (lo, q) =
                                (usize::from(packed >> FAN_WEIGHT_BITS), packed & ((1 << FAN_WEIGHT_BITS) - 1));
                            // The lower fan has weight q / SCALE, the upper one the rest.
                            if q > 0 {
                                widen(lo, sy);
                            }
                            if q < FAN_WEIGHT_SCALE as u16 {
                                widen(if lo + 1 == self.orientations { 0 } else { lo + 1 }, sy);
                            }
                        }
                        spans
                    })
                    .collect()
            })
            .collect();
        decomposition
            .channels()
            .into_iter()
            .map(|channel| {
                let band = self.bands.iter().position(|b| b.band == channel.band).expect("every band is planned");
                let l = channel.orientation.unwrap_or(0);
                let spans: Vec<RowSpans> = spans[band].iter().map(|row| row[l]).collect();
                let rows = spans.iter().map(|halves| halves.iter().any(|&(lo, hi)| lo <= hi)).collect();
                ChannelPlan { channel, band, rows, spans }
            })
            .collect()
    }

    /// `fx²` (cycles/pixel of the full grid, squared) of spectrum row kx of `level`.
    pub fn fx2(&self, level: &Level, kx: usize) -> f32 {
        (signed(kx, level.fft.width) as f32 / self.pw as f32).powi(2)
    }

    /// The column bins ky of `level` whose radius may fall within `band`'s support on the row
    /// at `fx2`: the signed frequencies whose |sy| lies between the support's edges, one bin
    /// wider on each side for rounding (the caller tests each bin).
    fn support_rows(&self, band: &BandPlan, level: &Level, fx2: f32) -> impl Iterator<Item = usize> {
        let qh = level.fft.height;
        let (lo2, hi2) = band.support2;
        let edge = |r2: f32| (r2.max(0.0).sqrt() * self.ph as f32) as usize;
        let (inner, outer) = if hi2 < fx2 { (1, 0) } else { (edge(lo2 - fx2).saturating_sub(1), edge(hi2 - fx2) + 1) };
        // Non-negative sy = ky up to qh/2; negative sy = ky − qh from ky = qh/2 + 1.
        let positive = inner..=outer.min(qh / 2);
        let negative = (qh - outer.min(qh - qh / 2 - 1))..=(qh - inner.max(1));
        positive.chain(negative.filter(move |_| outer >= 1))
    }

    /// The full spectrum's column (kx) of row kx of `level`; `None` for a decimated grid's
    /// Nyquist row, which is left empty.
    #[inline]
    fn source_column(&self, level: &Level, kx: usize) -> Option<usize> {
        source_bin(kx, level.fft.width, self.pw, level.d)
    }

    /// The full spectrum's row (ky) of column bin ky of `level`; `None` for a decimated
    /// grid's Nyquist bin, which is left empty.
    #[inline]
    fn source_row(&self, level: &Level, ky: usize) -> Option<usize> {
        source_bin(ky, level.fft.height, self.ph, level.d)
    }

    /// The packed orientation pair (see `fans`) of the full spectrum's bin (column, ky).
    #[inline]
    fn packed_fan(&self, column: usize, ky: usize) -> u16 {
        if column <= self.pw / 2 {
            self.fans[column * self.ph + ky]
        } else {
            self.fans[(self.pw - column) * self.ph + if ky == 0 { 0 } else { self.ph - ky }]
        }
    }

    /// The square root of the orientation weight of a bin whose packed fan pair is `packed`,
    /// for the channel of fan `own` (whose lower neighbour is fan `below`: the bins where
    /// `own` is the upper fan of the pair have `below` as their lower one).
    #[inline(always)]
    fn sqrt_orientation_weight(&self, packed: u16, own: u16, below: u16) -> f32 {
        let (lo, q) = (packed >> FAN_WEIGHT_BITS, packed & ((1 << FAN_WEIGHT_BITS) - 1));
        let top = FAN_WEIGHT_SCALE as u16;
        let q = if lo == own {
            q
        } else if lo == below {
            top - q
        } else {
            0
        };
        self.sqrt_fan_weight[usize::from(q)]
    }

    /// Writes rows kx (`row`) and qw − kx (`mirror`) of the channel's filtered spectrum on
    /// its level's grid, for kx ≤ qw/2: the spectrum times the square root of the radial
    /// filter and of the orientation weight, which is `w` where fan `l` is the bin's lower fan
    /// and `1 − w` where it is the upper one. The decomposition's filters add up to one; their
    /// square roots make a tight frame, whose channels' energies add up to the image's. The
    /// filters are even (bin −f has the weight of bin f), so the mirror row takes row kx's
    /// weights, reversed: each weight is evaluated once for two bins.
    pub fn fill_rows(
        &self,
        channel: &ChannelPlan,
        kx: usize,
        row: Option<&mut [Complex32]>,
        mirror: Option<&mut [Complex32]>,
        spectrum: &[Complex32],
    ) {
        let level = &self.levels[self.bands[channel.band].level];
        let (qw, qh) = (level.fft.width, level.fft.height);
        debug_assert!(2 * kx <= qw);
        let column = |kx: usize| self.column_start(level, kx);
        WEIGHTS.with_borrow_mut(|weights| {
            if weights.len() < qh {
                weights.resize(qh, 0.0);
            }
            self.row_weights(channel, kx, weights);
            if let Some(row) = row {
                self.each_span(channel.spans[kx], column(kx), qh, row, |ky, src, out| {
                    let values = &spectrum[src..src + out.len()];
                    for ((o, &v), &w) in out.iter_mut().zip(values).zip(&weights[ky..]) {
                        *o = v * w;
                    }
                });
            }
            if let Some(mirror) = mirror {
                // Bin ky of row qw − kx has the weight of bin (qh − ky) mod qh of row kx.
                self.each_span(channel.spans[qw - kx], column(qw - kx), qh, mirror, |ky, src, out| {
                    let values = &spectrum[src..src + out.len()];
                    let skip = usize::from(ky == 0);
                    if skip == 1 {
                        out[0] = values[0] * weights[0];
                    }
                    let from = ky + skip;
                    let reversed = weights[qh + 1 - (ky + out.len())..qh + 1 - from].iter().rev();
                    for ((o, &v), &w) in out[skip..].iter_mut().zip(&values[skip..]).zip(reversed) {
                        *o = v * w;
                    }
                });
            }
        });
    }

    /// The channel's weights at the bins of row kx ≤ qw/2 that its spans cover, into
    /// `weights[ky]`; the others are left as they were.
    fn row_weights(&self, channel: &ChannelPlan, kx: usize, weights: &mut [f32]) {
        let band = &self.bands[channel.band];
        let level = &self.levels[band.level];
        let fx2 = self.fx2(level, kx);
        // Row kx ≤ qw/2 lies in the full spectrum's columns ≤ pw/2, which the fan table holds.
        let column = self.column_start(level, kx);
        for (ky, src, n) in self.span_bins(channel.spans[kx], column, level.fft.height) {
            let (weights, fy2) = (&mut weights[ky..ky + n], &level.fy2[ky..ky + n]);
            match channel.channel.orientation {
                Some(l) => {
                    // Fan l is the lower fan of its own bins and the upper fan of fan l − 1's.
                    let (own, below) = (l as u16, ((l + self.orientations - 1) % self.orientations) as u16);
                    let fans = &self.fans[src..src + n];
                    for ((w, &f), &packed) in weights.iter_mut().zip(fy2).zip(fans) {
                        *w = band.radial_at2(fx2 + f) * self.sqrt_orientation_weight(packed, own, below);
                    }
                }
                None => {
                    for (w, &f) in weights.iter_mut().zip(fy2) {
                        *w = band.radial_at2(fx2 + f);
                    }
                }
            }
        }
    }

    /// Zeroes `out` (a row of a level's grid whose full-spectrum column starts at `column`)
    /// outside the spans `halves`, and hands each span to `fill(ky, src, bins)`: its first
    /// bin on the level's grid, its first in the full spectrum, and its part of `out`.
    /// Non-negative frequencies sit at the start of both columns, negative ones at the end.
    fn each_span(
        &self,
        halves: RowSpans,
        column: usize,
        qh: usize,
        out: &mut [Complex32],
        mut fill: impl FnMut(usize, usize, &mut [Complex32]),
    ) {
        let mut zeroed = 0;
        for (ky, src, n) in self.span_bins(halves, column, qh) {
            out[zeroed..ky].fill(Complex32::default());
            zeroed = ky + n;
            fill(ky, src, &mut out[ky..ky + n]);
        }
        out[zeroed..].fill(Complex32::default());
    }

    /// The non-empty spans of `halves` on a row of a level's grid (`qh` bins) whose
    /// full-spectrum column starts at `column`: each one's first bin on the level's grid, its
    /// first in the full spectrum, and its length. Non-negative frequencies sit at the start
    /// of both columns, negative ones at the end.
    fn span_bins(&self, halves: RowSpans, column: usize, qh: usize) -> impl Iterator<Item = (usize, usize, usize)> {
        let ph = self.ph as isize;
        halves.into_iter().filter(|&(a, b)| a <= b).map(move |(a, b)| {
            let (a, n) = (a as isize, (b - a + 1) as usize);
            (a.rem_euclid(qh as isize) as usize, column + a.rem_euclid(ph) as usize, n)
        })
    }

    /// Where row kx of `level` starts in the full spectrum (transposed layout). A row with a
    /// non-empty span is never a decimated level's Nyquist row, and its spans never reach
    /// the level's Nyquist column.
    fn column_start(&self, level: &Level, kx: usize) -> usize {
        signed(kx, level.fft.width).rem_euclid(self.pw as isize) as usize * self.ph
    }

    pub fn take_workspace(&self) -> Workspace {
        let kept = self.workspace.lock().unwrap_or_else(|e| e.into_inner()).take();
        kept.unwrap_or_else(|| Workspace {
            spectrum: vec![Complex32::default(); self.pw * self.ph],
            channel: vec![Complex32::default(); self.pw * self.ph],
            second_channel: if self.pairs { vec![Complex32::default(); self.pw * self.ph] } else { Vec::new() },
            coarse_exponent: self.levels.iter().skip(1).map(|l| vec![0.0; l.fft.len()]).collect(),
        })
    }

    pub fn return_workspace(&self, ws: Workspace) {
        *self.workspace.lock().unwrap_or_else(|e| e.into_inner()) = Some(ws);
    }

    /// Both images on the padded grid, mirrored into the margins, negatives clamped to 0.
    pub fn pad_pair(&self, reference: &GrayImage, test: &GrayImage, out: &mut [Complex32]) {
        let (mx, w) = (self.mx, self.width);
        let source = |x: usize| mirror(x as isize - mx as isize, w);
        let (left, right): (Vec<usize>, Vec<usize>) =
            ((0..mx).map(source).collect(), (mx + w..self.pw).map(source).collect());
        out.par_chunks_mut(self.pw).enumerate().for_each(|(y, row)| {
            let sy = mirror(y as isize - self.my as isize, self.height);
            let (r, t) = (reference.row(sy), test.row(sy));
            let pair = |sx: usize| Complex32::new(r[sx].max(0.0), t[sx].max(0.0));
            // The image's own columns in one run, the margins through their mirrored columns.
            let (margin, rest) = row.split_at_mut(mx);
            let (image, right_margin) = rest.split_at_mut(w);
            for (z, x) in image.iter_mut().zip(0..) {
                *z = pair(x);
            }
            for (z, &sx) in margin.iter_mut().zip(&left).chain(right_margin.iter_mut().zip(&right)) {
                *z = pair(sx);
            }
        });
    }

    /// Mean over the image region of the average of the two images.
    pub fn image_mean(&self, pair: &[Complex32]) -> f32 {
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
    pub fn coarse_mean(&self, pair: &[Complex32]) -> Coarse {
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

    /// `image` (any sign) box-averaged onto the coarse grid, mirrored into the margins.
    pub fn coarse_of(&self, image: &GrayImage) -> Coarse {
        let (cw, ch) = (self.pw / COARSE, self.ph / COARSE);
        let mut values = vec![0f32; cw * ch];
        values.par_chunks_mut(cw).enumerate().for_each(|(v, row)| {
            for (u, out) in row.iter_mut().enumerate() {
                let mut sum = 0.0;
                for dy in 0..COARSE {
                    let line = image.row(mirror((v * COARSE + dy) as isize - self.my as isize, self.height));
                    for dx in 0..COARSE {
                        sum += line[mirror((u * COARSE + dx) as isize - self.mx as isize, self.width)];
                    }
                }
                *out = sum / (COARSE * COARSE) as f32;
            }
        });
        Coarse { width: cw, height: ch, values }
    }

    /// A coarse map of the constant `value`.
    pub fn coarse_constant(&self, value: f32) -> Coarse {
        let (cw, ch) = (self.pw / COARSE, self.ph / COARSE);
        Coarse { width: cw, height: ch, values: vec![value; cw * ch] }
    }
}

impl BandPlan {
    /// The square root of the radial filter at ρ² (cycles/pixel of the full grid, squared);
    /// 0 outside the band's support.
    #[inline(always)]
    fn radial_at2(&self, rho2: f32) -> f32 {
        let (lo2, hi2) = self.support2;
        if !(lo2..=hi2).contains(&rho2) {
            return 0.0;
        }
        self.radial[(((rho2 - lo2) * self.radial_scale) as usize).min(RADIAL_TABLE - 1)]
    }
}

/// The packed orientation pair of the full spectrum's columns kx ≤ pw/2 (transposed layout).
/// Fans are taken modulo 180°, so bin −f has the pair of bin f: the columns of negative kx
/// are read from their mirror images, which halves the table and makes the fans exactly
/// even (what lets one inverse transform carry both images) away from the Nyquist column.
fn fan_table(decomposition: Decomposition, pw: usize, ph: usize) -> Vec<u16> {
    let mut fans = vec![0u16; (pw / 2 + 1) * ph];
    let last = decomposition.orientations() as u16 - 1;
    let top = FAN_WEIGHT_SCALE as u16;
    fans.par_chunks_mut(ph).enumerate().for_each(|(kx, col)| {
        let fx = signed(kx, pw) as f32 / pw as f32;
        let (low, high) = col.split_at_mut(ph / 2 + 1);
        for (ky, f) in low.iter_mut().enumerate() {
            let fy = ky as f32 / ph as f32;
            let (lo, w) = decomposition.orientation_pair(f64::from(fy.atan2(fx)));
            *f = ((lo as u16) << FAN_WEIGHT_BITS) | (w as f32 * FAN_WEIGHT_SCALE).round() as u16;
        }
        // Bin −fy is bin fy reflected in the fx axis, which takes fan l to fan n − l: the
        // pair (lo, w) becomes (n − 1 − lo, 1 − w), exactly.
        for (f, &m) in high.iter_mut().zip(low[1..ph / 2].iter().rev()) {
            let (lo, q) = (m >> FAN_WEIGHT_BITS, m & top);
            *f = ((last - lo) << FAN_WEIGHT_BITS) | (top - q);
        }
    });
    fans
}

/// The bin of a full grid of `n` that bin `k` of the same axis decimated by `d` (to `q` bins)
/// stands for: the same signed frequency. `None` for the decimated axis's Nyquist bin.
#[inline]
fn source_bin(k: usize, q: usize, n: usize, d: usize) -> Option<usize> {
    if d == 1 {
        return Some(k);
    }
    let s = signed(k, q);
    (2 * s.unsigned_abs() < q).then(|| s.rem_euclid(n as isize) as usize)
}

fn mirror(i: isize, n: usize) -> usize {
    let period = 2 * n as isize;
    let m = i.rem_euclid(period);
    (if m < n as isize { m } else { period - 1 - m }) as usize
}

/// The signed frequency of DFT bin `k` of `n`.
fn signed(k: usize, n: usize) -> isize {
    if k <= n / 2 { k as isize } else { k as isize - n as isize }
}

/// A smooth map on the grid decimated by [`COARSE`].
#[derive(Debug, Clone)]
pub(crate) struct Coarse {
    pub width: usize,
    pub height: usize,
    pub values: Vec<f32>,
}

impl Coarse {
    /// Gaussian blur of `sigma` full-resolution pixels (less the box average's own spread).
    pub fn blur(&mut self, sigma: f64) {
        let box_variance = ((COARSE * COARSE) as f64 - 1.0) / 12.0;
        let coarse_sigma = (sigma * sigma - box_variance).max(0.0).sqrt() / COARSE as f64;
        gaussian_blur(&mut self.values, self.width, self.height, coarse_sigma, Edges::Clamp);
    }

    /// Bilinear samples of row `y` of a level's grid, columns `x0..x0 + out.len()`. The two
    /// coarse rows are blended once per coarse cell. At full resolution the samples between
    /// the centres of cells u and u + 1 are the four from `COARSE · u + 2`, at fixed weights:
    /// they are written four at a time; the rest (other levels, the clamped edges)
    /// interpolate the blended cells per sample.
    pub fn sample_row(&self, level: &Level, y: usize, x0: usize, out: &mut [f32]) {
        const PIECE: usize = 256;
        const QUARTER: [f32; COARSE] = [0.125, 0.375, 0.625, 0.875];
        let (xs, ys) = (&level.axis_x, &level.axis_y);
        let row = |v: u32| &self.values[v as usize * self.width..][..self.width];
        let (r0, r1, tv) = (row(ys.i0[y]), row(ys.i1[y]), ys.t[y]);
        // A level is decimated by at most 8, so a piece spans at most 2 · PIECE + 2 cells;
        // the buffer is kept per thread, since zeroing one per call costs more than sampling.
        BLENDED.with_borrow_mut(|line| {
            line.resize(2 * PIECE + 2, 0.0);
            for (start, out) in (x0..x0 + out.len()).step_by(PIECE).zip(out.chunks_mut(PIECE)) {
                let (i0, i1, t) =
                    (&xs.i0[start..][..out.len()], &xs.i1[start..][..out.len()], &xs.t[start..][..out.len()]);
                let (first, last) = (i0[0] as usize, i1[out.len() - 1] as usize);
                let line = &mut line[..=last - first];
                for ((l, &a), &b) in line.iter_mut().zip(&r0[first..=last]).zip(&r1[first..=last]) {
                    *l = a + tv * (b - a);
                }
                let n = out.len();
                let mut k = 0;
                if level.d == 1 {
                    // Cell u's run starts at the first sample past its centre.
                    const OFFSET: usize = COARSE / 2;
                    let regular = start.max(OFFSET);
                    let regular = regular + (COARSE - (regular - OFFSET) % COARSE) % COARSE;
                    let skip = (regular - start).min(n);
                    let u = (regular - OFFSET) / COARSE;
                    let whole = ((n - skip) / COARSE).min((self.width - 1).saturating_sub(u));
                    for k in 0..skip {
                        let (a, b) = (line[i0[k] as usize - first], line[i1[k] as usize - first]);
                        out[k] = a + t[k] * (b - a);
                    }
                    if whole > 0 {
                        let cells = &line[u - first..=u - first + whole];
                        let runs = out[skip..skip + whole * COARSE].chunks_exact_mut(COARSE);
                        for (o, pair) in runs.zip(cells.windows(2)) {
                            for (o, w) in o.iter_mut().zip(QUARTER) {
                                *o = pair[0] + w * (pair[1] - pair[0]);
                            }
                        }
                    }
                    k = skip + whole * COARSE;
                }
                for k in k..n {
                    let (a, b) = (line[i0[k] as usize - first], line[i1[k] as usize - first]);
                    out[k] = a + t[k] * (b - a);
                }
            }
        });
    }
}

/// Bilinear interpolation along one axis of a coarse map: for each sample, the two coarse
/// cells and the weight of the second. Coarse cell u is centred on `COARSE · u + (COARSE − 1)/2`.
#[derive(Debug)]
pub(crate) struct Axis {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coarse_rows_sample_as_the_bilinear_interpolation_of_the_cell_centres() {
        let plan = Plan::new(Decomposition::Cortex, 300, 190);
        let (cw, ch) = (plan.pw / COARSE, plan.ph / COARSE);
        let values = (0..cw * ch).map(|i| ((i * 7919) % 1013) as f32 / 101.3).collect();
        let coarse = Coarse { width: cw, height: ch, values };
        // Cell u is centred on sample (COARSE · u + (COARSE − 1)/2) · / d of a level decimated by d.
        let at = |level: &Level, x: usize, y: usize| {
            let centre = |k: usize, n: usize| {
                let f =
                    (((k * level.d) as f64 - (COARSE as f64 - 1.0) / 2.0) / COARSE as f64).clamp(0.0, (n - 1) as f64);
                let a = f.floor() as usize;
                (a, (a + 1).min(n - 1), f - a as f64)
            };
            let ((u0, u1, tu), (v0, v1, tv)) = (centre(x, cw), centre(y, ch));
            let v = |u: usize, v: usize| f64::from(coarse.values[v * cw + u]);
            let top = v(u0, v0) + tu * (v(u1, v0) - v(u0, v0));
            let bottom = v(u0, v1) + tu * (v(u1, v1) - v(u0, v1));
            top + tv * (bottom - top)
        };
        for level in &plan.levels {
            let (qw, qh) = (level.fft.width, level.fft.height);
            for (x0, len) in [(0, qw), (1, qw - 1), (3, 5), (qw / 3, qw / 2), (qw - 7, 7)] {
                for y in [0, 1, qh / 2, qh - 1] {
                    let mut out = vec![0f32; len];
                    coarse.sample_row(level, y, x0, &mut out);
                    for (k, &o) in out.iter().enumerate() {
                        let expected = at(level, x0 + k, y);
                        assert!(
                            (f64::from(o) - expected).abs() < 1e-4,
                            "d = {}, x = {}, y = {y}: {o} vs {expected}",
                            level.d,
                            x0 + k
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn every_channel_filter_is_even_and_the_bank_is_a_tight_frame() {
        let plan = Plan::new(Decomposition::Cortex, 120, 90);
        let (pw, ph) = (plan.pw, plan.ph);
        // One spectrum of ones through every channel: Σ_k |filter_k|² over the full grid.
        let spectrum = vec![Complex32::new(1.0, 0.0); pw * ph];
        let mut energy = vec![0f64; pw * ph];
        for cp in &plan.channels {
            let band = &plan.bands[cp.band];
            let level = &plan.levels[band.level];
            let (qw, qh) = (level.fft.width, level.fft.height);
            let mut row = vec![Complex32::default(); qh];
            let mut filter = vec![0f32; qw * qh];
            let mut mirror = vec![Complex32::default(); qh];
            for kx in 0..=qw / 2 {
                let mirrored = kx != 0 && 2 * kx != qw;
                plan.fill_rows(cp, kx, Some(&mut row), mirrored.then_some(&mut mirror[..]), &spectrum);
                for (ky, z) in row.iter().enumerate() {
                    filter[kx * qh + ky] = z.re;
                }
                if mirrored {
                    for (ky, z) in mirror.iter().enumerate() {
                        filter[(qw - kx) * qh + ky] = z.re;
                    }
                }
            }
            for kx in 1..qw {
                for ky in 1..qh {
                    if 2 * kx != qw && 2 * ky != qh {
                        let mirrored = filter[(qw - kx) * qh + (qh - ky)];
                        assert_eq!(filter[kx * qh + ky], mirrored, "{:?} at ({kx}, {ky})", cp.channel);
                    }
                }
            }
            for kx in 0..qw {
                for ky in 0..qh {
                    let (sx, sy) = (signed(kx, qw), signed(ky, qh));
                    let src = sx.rem_euclid(pw as isize) as usize * ph + sy.rem_euclid(ph as isize) as usize;
                    energy[src] += f64::from(filter[kx * qh + ky]).powi(2);
                }
            }
        }
        for (i, &e) in energy.iter().enumerate() {
            let (kx, ky) = (i / ph, i % ph);
            // Bins a decimated level leaves empty (its Nyquist row and column) are excluded.
            let (fx, fy) = (signed(kx, pw) as f64 / pw as f64, signed(ky, ph) as f64 / ph as f64);
            // The cortex baseband steps from 0.011 to 0 at 1/24 cycles/pixel, which the
            // tables smooth over one step.
            let near_step = (fx.hypot(fy) - 1.0 / 24.0).abs() < 5e-4;
            if fx.abs().max(fy.abs()) < 0.45 {
                let tolerance = if near_step { 1e-2 } else { 2e-3 };
                assert!((e - 1.0).abs() < tolerance, "Σ|H_k|² = {e} at ({fx:.3}, {fy:.3})");
            }
        }
    }
    #[test]
    fn support_rows_hold_every_non_zero_bin_of_a_band() {
        for (w, h) in [(300, 190), (37, 53), (1920, 1080)] {
            let plan = Plan::new(Decomposition::Cortex, w, h);
            for b in &plan.bands {
                let level = &plan.levels[b.level];
                let (qw, qh) = (level.fft.width, level.fft.height);
                for kx in 0..qw {
                    let fx2 = plan.fx2(level, kx);
                    let rows: Vec<usize> = plan.support_rows(b, level, fx2).collect();
                    assert!(rows.iter().all(|&ky| ky < qh));
                    for ky in (0..qh).filter(|&ky| b.radial_at2(fx2 + level.fy2[ky]) != 0.0) {
                        assert!(rows.contains(&ky), "{w}×{h}, {:?}, kx = {kx}, ky = {ky}", b.band);
                    }
                }
            }
        }
    }
}
