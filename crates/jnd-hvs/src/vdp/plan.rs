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
//!   of each band is a 1-D table over frequency, the fan (orientation) weights one packed
//!   table over the full spectrum that every level indexes;
//!   each channel knows which spectrum rows its filter touches, so the inverse transform skips
//!   the others.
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
/// Smooth maps are kept on a grid decimated by this factor.
pub(crate) const COARSE: usize = 4;
/// Entries of a radial filter table (over 0 … √½ cycles/pixel).
const RADIAL_TABLE: usize = 4096;
const RADIAL_MAX: f32 = std::f32::consts::FRAC_1_SQRT_2 * 1.0001;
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
    /// Orientation pair of every bin of the full spectrum (transposed layout): fan index in
    /// the top 3 bits, the weight of that fan in the low 13 (the next fan has `1 − w`).
    fans: Vec<u16>,
    /// `√(w)` for every stored fan weight `w`, so the orientation weights cost a lookup.
    sqrt_fan_weight: Vec<f32>,
    orientations: usize,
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
    radial: Vec<f32>,
    /// The squared radii (cycles/pixel of the full grid) outside which `radial` is 0.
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
}

/// The buffers of one comparison, kept between runs of one size.
#[derive(Debug)]
pub(crate) struct Workspace {
    /// The pair's spectrum on the padded grid (reference real, test imaginary).
    pub spectrum: Vec<Complex32>,
    /// One channel's transform; every level uses a prefix of it.
    pub channel: Vec<Complex32>,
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
        let fans = fan_table(decomposition, pw, ph);
        let sqrt_fan_weight = (0..=FAN_WEIGHT_SCALE as u32).map(|q| (q as f32 / FAN_WEIGHT_SCALE).sqrt()).collect();
        let bands: Vec<BandPlan> = bands_wanted
            .into_iter()
            .enumerate()
            .map(|(index, band)| {
                let d = decimation(band);
                let level = used.iter().position(|&u| u == d).expect("decimation is in the level list");
                let radial: Vec<f32> = (0..RADIAL_TABLE)
                    .map(|i| {
                        let rho = f64::from(RADIAL_MAX) * i as f64 / (RADIAL_TABLE - 1) as f64;
                        decomposition.radial(band, rho).sqrt() as f32
                    })
                    .collect();
                let step = RADIAL_MAX / (RADIAL_TABLE - 1) as f32;
                let first = radial.iter().position(|&r| r > 0.0).unwrap_or(RADIAL_TABLE);
                let last = radial.iter().rposition(|&r| r > 0.0).unwrap_or(0);
                // One table step of margin on each side: `radial_at` interpolates.
                let lo = first.saturating_sub(1) as f32 * step;
                let hi = if last + 1 >= RADIAL_TABLE { f32::INFINITY } else { (last + 1) as f32 * step };
                let support2 = (lo * lo, hi * hi);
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
            workspace: Mutex::new(None),
        };
        plan.channels = plan.channel_plans(decomposition);
        plan
    }

    /// Which spectrum rows each channel touches: one pass per band over its level's bins.
    fn channel_plans(&self, decomposition: Decomposition) -> Vec<ChannelPlan> {
        let masks: Vec<Vec<u8>> = self
            .bands
            .iter()
            .map(|b| {
                let level = &self.levels[b.level];
                let (qw, qh) = (level.fft.width, level.fft.height);
                (0..qw)
                    .into_par_iter()
                    .map(|kx| {
                        let fx2 = self.fx2(level, kx);
                        let mut mask = 0u8;
                        for ky in 0..qh {
                            let Some(src) = self.source(level, kx, ky) else { continue };
                            if b.radial_at((fx2 + level.fy2[ky]).sqrt()) == 0.0 {
                                continue;
                            }
                            if b.band == Band::Base {
                                return 1;
                            }
                            let (lo, w) = self.fan(src);
                            if w > 0.0 {
                                mask |= 1 << lo;
                            }
                            if w < 1.0 {
                                mask |= 1 << ((lo + 1) % self.orientations);
                            }
                        }
                        mask
                    })
                    .collect()
            })
            .collect();
        decomposition
            .channels()
            .into_iter()
            .map(|channel| {
                let band = self.bands.iter().position(|b| b.band == channel.band).expect("every band is planned");
                let bit = 1u8 << channel.orientation.unwrap_or(0);
                let rows = masks[band].iter().map(|m| m & bit != 0).collect();
                ChannelPlan { channel, band, rows }
            })
            .collect()
    }

    /// `fx²` (cycles/pixel of the full grid, squared) of spectrum row kx of `level`.
    pub fn fx2(&self, level: &Level, kx: usize) -> f32 {
        (signed(kx, level.fft.width) as f32 / self.pw as f32).powi(2)
    }

    /// The full-spectrum bin (transposed layout) of bin (kx, ky) of `level`; `None` for the
    /// decimated grid's Nyquist bins, which are left empty.
    #[inline]
    fn source(&self, level: &Level, kx: usize, ky: usize) -> Option<usize> {
        if level.d == 1 {
            return Some(kx * self.ph + ky);
        }
        let (qw, qh) = (level.fft.width, level.fft.height);
        let (sx, sy) = (signed(kx, qw), signed(ky, qh));
        if 2 * sx.unsigned_abs() >= qw || 2 * sy.unsigned_abs() >= qh {
            return None;
        }
        Some(sx.rem_euclid(self.pw as isize) as usize * self.ph + sy.rem_euclid(self.ph as isize) as usize)
    }

    /// Orientation pair of full-spectrum bin `src`: the lower fan and its weight.
    fn fan(&self, src: usize) -> (usize, f32) {
        let packed = self.fans[src];
        (usize::from(packed >> FAN_WEIGHT_BITS), f32::from(packed & ((1 << FAN_WEIGHT_BITS) - 1)) / FAN_WEIGHT_SCALE)
    }

    /// The square root of the orientation weight of full-spectrum bin `src` for the
    /// channel of fan `own` (whose upper neighbour in the bin's pair is fan `below`).
    #[inline]
    fn sqrt_orientation_weight(&self, src: usize, own: usize, below: usize) -> f32 {
        let packed = self.fans[src];
        let (lo, q) = (usize::from(packed >> FAN_WEIGHT_BITS), usize::from(packed & ((1 << FAN_WEIGHT_BITS) - 1)));
        let top = FAN_WEIGHT_SCALE as usize;
        if lo == own {
            self.sqrt_fan_weight[q] + if lo == below { self.sqrt_fan_weight[top - q] } else { 0.0 }
        } else if lo == below {
            self.sqrt_fan_weight[top - q]
        } else {
            0.0
        }
    }

    /// Writes row kx (all ky) of the channel's filtered spectrum on its level's grid: the
    /// spectrum times the square root of the radial filter and of the orientation weight,
    /// which is `w` where fan `l` is the bin's lower fan and `1 − w` where it is the upper
    /// one. The decomposition's filters add up to one; their square roots make a tight frame,
    /// whose channels' energies add up to the image's.
    pub fn fill_row(&self, channel: &ChannelPlan, kx: usize, out: &mut [Complex32], spectrum: &[Complex32]) {
        let band = &self.bands[channel.band];
        let level = &self.levels[band.level];
        let fx2 = self.fx2(level, kx);
        // Fan l is the lower fan of its own bins and the upper fan of fan l − 1's.
        let fans = channel.channel.orientation.map(|l| (l, (l + self.orientations - 1) % self.orientations));
        let (lo2, hi2) = band.support2;
        // The full spectrum's column of this row, and where the level's Nyquist bins lie
        // (left empty).
        let (qw, qh) = (level.fft.width, level.fft.height);
        let sx = signed(kx, qw);
        if level.d > 1 && 2 * sx.unsigned_abs() >= qw {
            out.fill(Complex32::default());
            return;
        }
        let column = sx.rem_euclid(self.pw as isize) as usize * self.ph;
        for ((ky, o), &fy2) in out.iter_mut().enumerate().zip(&level.fy2) {
            let rho2 = fx2 + fy2;
            // Most bins of a level lie outside its band's annulus.
            if rho2 < lo2 || rho2 > hi2 || (level.d > 1 && 2 * ky == qh) {
                *o = Complex32::default();
                continue;
            }
            let src = column + if 2 * ky < qh { ky } else { self.ph + ky - qh };
            let mut weight = band.radial_at(rho2.sqrt());
            if let Some((own, below)) = fans {
                weight *= self.sqrt_orientation_weight(src, own, below);
            }
            *o = spectrum[src] * weight;
        }
    }

    pub fn take_workspace(&self) -> Workspace {
        let kept = self.workspace.lock().unwrap_or_else(|e| e.into_inner()).take();
        kept.unwrap_or_else(|| Workspace {
            spectrum: vec![Complex32::default(); self.pw * self.ph],
            channel: vec![Complex32::default(); self.pw * self.ph],
            coarse_exponent: self.levels.iter().skip(1).map(|l| vec![0.0; l.fft.len()]).collect(),
        })
    }

    pub fn return_workspace(&self, ws: Workspace) {
        *self.workspace.lock().unwrap_or_else(|e| e.into_inner()) = Some(ws);
    }

    /// Both images on the padded grid, mirrored into the margins, negatives clamped to 0.
    pub fn pad_pair(&self, reference: &GrayImage, test: &GrayImage, out: &mut [Complex32]) {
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
    /// The radial filter at ρ cycles/pixel (of the full grid).
    #[inline]
    fn radial_at(&self, rho: f32) -> f32 {
        let x = (rho * ((RADIAL_TABLE - 1) as f32 / RADIAL_MAX)).min((RADIAL_TABLE - 1) as f32);
        let i = (x as usize).min(RADIAL_TABLE - 2);
        let t = x - i as f32;
        self.radial[i] + t * (self.radial[i + 1] - self.radial[i])
    }
}

/// The packed orientation pair of every full-spectrum bin (transposed layout).
fn fan_table(decomposition: Decomposition, pw: usize, ph: usize) -> Vec<u16> {
    let mut fans = vec![0u16; pw * ph];
    fans.par_chunks_mut(ph).enumerate().for_each(|(kx, col)| {
        let fx = signed(kx, pw) as f64 / pw as f64;
        for (ky, f) in col.iter_mut().enumerate() {
            let fy = signed(ky, ph) as f64 / ph as f64;
            let (lo, w) = decomposition.orientation_pair(fy.atan2(fx));
            *f = ((lo as u16) << FAN_WEIGHT_BITS) | (w as f32 * FAN_WEIGHT_SCALE).round() as u16;
        }
    });
    fans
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

    /// Bilinear samples of row `y` of a level's grid, columns `x0..x0 + out.len()`.
    #[inline]
    pub fn sample_row(&self, level: &Level, y: usize, x0: usize, out: &mut [f32]) {
        let (xs, ys) = (&level.axis_x, &level.axis_y);
        let row = |v: u32| &self.values[v as usize * self.width..][..self.width];
        let (r0, r1, tv) = (row(ys.i0[y]), row(ys.i1[y]), ys.t[y]);
        for (k, o) in out.iter_mut().enumerate() {
            let (a, b, tu) = (xs.i0[x0 + k] as usize, xs.i1[x0 + k] as usize, xs.t[x0 + k]);
            let top = r0[a] + tu * (r0[b] - r0[a]);
            let bottom = r1[a] + tu * (r1[b] - r1[a]);
            *o = top + tv * (bottom - top);
        }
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
