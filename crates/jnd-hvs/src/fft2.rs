//! Two-dimensional complex FFTs over rustfft, planned once per size.
//!
//! The forward transform is a batch of row FFTs, a cache-blocked transpose, and a second
//! batch of row FFTs; the spectrum is kept **transposed** (index `kx · height + ky`). The
//! inverse runs the column transforms in place on that layout and then gathers sixteen spatial
//! rows at a time straight from it, so no second transpose is written. Rows and transposes run in parallel;
//! each value is computed by exactly one task, so results do not depend on the thread count.
//! Transforms are unnormalised.

use std::sync::Arc;

use rayon::prelude::*;
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

/// Forward and inverse plans for one `width × height` grid.
pub(crate) struct Fft2 {
    pub width: usize,
    pub height: usize,
    row_forward: Arc<dyn Fft<f32>>,
    column_forward: Arc<dyn Fft<f32>>,
    row_inverse: Arc<dyn Fft<f32>>,
    column_inverse: Arc<dyn Fft<f32>>,
}

impl std::fmt::Debug for Fft2 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Fft2({}×{})", self.width, self.height)
    }
}

/// Of transform g, a spectrum row kx ≤ width/2 and its mirror row width − kx, where flagged.
type RowPair<'a> = (usize, usize, Option<&'a mut [Complex32]>, Option<&'a mut [Complex32]>);

/// Rows per parallel task: enough to amortise scheduling.
const ROWS_PER_TASK: usize = 8;
/// Blocks of gathered rows a task of the inverse transform runs at least.
const TASK_BLOCKS: usize = 4;
/// Transpose block edge.
const BLOCK: usize = 32;

impl Fft2 {
    pub fn new(planner: &mut FftPlanner<f32>, width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            row_forward: planner.plan_fft_forward(width),
            column_forward: planner.plan_fft_forward(height),
            row_inverse: planner.plan_fft_inverse(width),
            column_inverse: planner.plan_fft_inverse(height),
        }
    }

    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// Spatial (row-major, `height` rows of `width`) → transposed spectrum.
    /// `data` and `spare` must both hold `width · height` values; the result is in `data`.
    pub fn forward(&self, data: &mut Vec<Complex32>, spare: &mut Vec<Complex32>) {
        batch(&*self.row_forward, data);
        transpose(data, spare, self.width, self.height);
        batch(&*self.column_forward, spare);
        std::mem::swap(data, spare);
    }

    /// Transposed spectra → spatial (row-major), `G` at a time, fused with the work before
    /// and after so each row is touched while it is in cache. Spectrum rows (fixed kx, all
    /// ky) are written into `data[g]` in mirrored pairs, for filters that weigh bins f and −f
    /// alike: `prepare(g, kx, row, mirror)` for kx ≤ width/2 writes row kx and row width − kx
    /// (`None` where it is row kx itself or not flagged); only the rows flagged in `rows[g]`
    /// are handed over, the others are zero and skipped (their part of `data[g]` is left as
    /// it was). Then blocks of sixteen spatial rows of `first_row..first_row + out.len() /
    /// out_width` are gathered straight from the flagged column transforms (sixteen
    /// consecutive values of a column are two cache lines of one page, so no full transpose
    /// is written and each page of a column is visited half as often as with one line: at
    /// 1080p the columns are 9 KB apart and every visit misses the TLB), transformed, and
    /// handed to `finish(y, lines, out_row)`: the `G` transforms' row y and the matching
    /// row of `out`, which is thus read and written once for all `G`. Rows outside that
    /// range (a padding margin) are never transformed.
    pub fn inverse_fused<T: Send, const G: usize>(
        &self,
        mut data: [&mut [Complex32]; G],
        rows: [&[bool]; G],
        prepare: impl Fn(usize, usize, Option<&mut [Complex32]>, Option<&mut [Complex32]>) + Sync,
        out: OutRows<'_, T>,
        finish: impl Fn(usize, [&[Complex32]; G], &mut [T]) + Sync,
    ) {
        const GATHER: usize = 16;
        let OutRows { values: out, width: out_width, first_row } = out;
        let (w, h) = (self.width, self.height);
        let column = &*self.column_inverse;
        // An unflagged row is zero, and stays zero through its transform: it is neither
        // written nor read, the gather below puts the zeros in.
        let mut pairs: Vec<RowPair<'_>> = Vec::new();
        for (g, (data, rows)) in data.iter_mut().zip(rows).enumerate() {
            pairs.extend(mirrored_rows(&mut data[..w * h], h).filter_map(|(kx, row, mirror)| {
                let (row, mirror) = (rows[kx].then_some(row), mirror.filter(|_| rows[w - kx]));
                (row.is_some() || mirror.is_some()).then_some((g, kx, row, mirror))
            }));
        }
        pairs.into_par_iter().with_min_len(ROWS_PER_TASK / 2).for_each_init(
            || vec![Complex32::default(); column.get_inplace_scratch_len()],
            |scratch, (g, kx, mut row, mut mirror)| {
                prepare(g, kx, row.as_deref_mut(), mirror.as_deref_mut());
                for row in row.into_iter().chain(mirror) {
                    column.process_with_scratch(row, scratch);
                }
            },
        );
        let data_of: [&[Complex32]; G] = std::array::from_fn(|g| &data[g][..w * h]);
        let row_fft = &*self.row_inverse;
        // The unflagged columns, in runs: only they are zeroed in the gathered lines.
        let gaps: [Vec<std::ops::Range<usize>>; G] = std::array::from_fn(|g| {
            let mut gaps: Vec<std::ops::Range<usize>> = Vec::new();
            for kx in (0..w).filter(|&kx| !rows[g][kx]) {
                match gaps.last_mut() {
                    Some(gap) if gap.end == kx => gap.end += 1,
                    _ => gaps.push(kx..kx + 1),
                }
            }
            gaps
        });
        let lines_len = w * GATHER;
        // Whole runs of blocks per task, so few tasks hold a line buffer at once.
        out.par_chunks_mut(out_width * GATHER).enumerate().with_min_len(TASK_BLOCKS).for_each_init(
            || {
                (
                    vec![Complex32::default(); G * lines_len],
                    vec![Complex32::default(); row_fft.get_inplace_scratch_len()],
                )
            },
            |(lines, scratch), (block, out_block)| {
                let y0 = first_row + block * GATHER;
                let ny = out_block.len() / out_width;
                for (g, lines) in lines.chunks_exact_mut(lines_len).enumerate() {
                    for line in lines[..ny * w].chunks_exact_mut(w) {
                        gaps[g].iter().for_each(|gap| line[gap.clone()].fill(Complex32::default()));
                    }
                    for kx in (0..w).filter(|&kx| rows[g][kx]) {
                        let column = &data_of[g][kx * h + y0..][..ny];
                        for (k, &v) in column.iter().enumerate() {
                            lines[k * w + kx] = v;
                        }
                    }
                }
                for (k, out_row) in out_block.chunks_exact_mut(out_width).enumerate() {
                    for g in 0..G {
                        row_fft.process_with_scratch(&mut lines[g * lines_len + k * w..][..w], scratch);
                    }
                    finish(y0 + k, std::array::from_fn(|g| &lines[g * lines_len + k * w..][..w]), out_row);
                }
            },
        );
    }
}

/// Rows of an output grid that a transform's spatial rows are written into: `values` holds
/// rows of `width` values, the first of them for the transform's row `first_row`.
#[derive(Debug)]
pub(crate) struct OutRows<'a, T> {
    /// The rows, one after another.
    pub values: &'a mut [T],
    /// Values per row.
    pub width: usize,
    /// The transform's row that the first row holds.
    pub first_row: usize,
}

/// The rows (`len` values each) of `data` in mirrored pairs: row k ≤ n/2 of n with row
/// n − k, which is `None` where it is row k itself (k = 0, and k = n/2 for even n).
pub(crate) fn mirrored_rows(
    data: &mut [Complex32],
    len: usize,
) -> impl Iterator<Item = (usize, &mut [Complex32], Option<&mut [Complex32]>)> {
    let n = data.len() / len;
    let (low, high) = data.split_at_mut((n / 2 + 1) * len);
    let mut mirrors = high.chunks_exact_mut(len).rev();
    low.chunks_exact_mut(len).enumerate().map(move |(k, row)| {
        let mirror = if k == 0 || 2 * k == n { None } else { mirrors.next() };
        (k, row, mirror)
    })
}

/// Runs `fft` over every consecutive run of `fft.len()` values.
fn batch(fft: &dyn Fft<f32>, data: &mut [Complex32]) {
    data.par_chunks_mut(fft.len() * ROWS_PER_TASK).for_each_init(
        || vec![Complex32::default(); fft.get_inplace_scratch_len()],
        |scratch, rows| fft.process_with_scratch(rows, scratch),
    );
}

/// `src` holds `rows` rows of `cols`; `dst` receives `cols` rows of `rows`. Blocked, with
/// contiguous writes of eight values gathered from eight source rows sliced once (so the
/// inner loop has no bounds checks), in parallel over blocks of destination rows.
fn transpose(src: &[Complex32], dst: &mut [Complex32], cols: usize, rows: usize) {
    dst.par_chunks_mut(rows * BLOCK).enumerate().for_each(|(block, out)| {
        let c0 = block * BLOCK;
        let cb = out.len() / rows;
        let mut r0 = 0;
        while r0 + 8 <= rows {
            let s: [&[Complex32]; 8] = std::array::from_fn(|k| &src[(r0 + k) * cols + c0..][..cb]);
            for dc in 0..cb {
                let d = &mut out[dc * rows + r0..][..8];
                for k in 0..8 {
                    d[k] = s[k][dc];
                }
            }
            r0 += 8;
        }
        for r in r0..rows {
            for dc in 0..cb {
                out[dc * rows + r] = src[r * cols + c0 + dc];
            }
        }
    });
}

/// A transform size ≥ `n` that `multiple` divides and whose prime factors are 2, 3, 5 and 7:
/// the smallest of the form 2^a·3^b (rustfft's fastest kernels, about 1.2 ns per point
/// against 1.7–2.1 for sizes with factors 5 and 7 at n ≈ 2000), unless a 5- or 7-smooth
/// size is more than 10 % smaller.
pub(crate) fn fft_friendly(n: usize, multiple: usize) -> usize {
    let smooth = |mut v: usize, primes: &[usize]| {
        for &p in primes {
            while v.is_multiple_of(p) {
                v /= p;
            }
        }
        v == 1
    };
    let smallest = |primes: &[usize]| {
        let mut m = n.div_ceil(multiple) * multiple;
        while !smooth(m / multiple, primes) {
            m += multiple;
        }
        m
    };
    let (fast, any) = (smallest(&[2, 3]), smallest(&[2, 3, 5, 7]));
    if (fast as f64) <= 1.1 * any as f64 { fast } else { any }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_then_inverse_is_the_identity_times_n() {
        let mut planner = FftPlanner::new();
        let (w, h) = (40, 70);
        let f = Fft2::new(&mut planner, w, h);
        let orig: Vec<Complex32> =
            (0..w * h).map(|i| Complex32::new((i as f32 * 0.37).sin(), (i % 7) as f32)).collect();
        let mut data = orig.clone();
        let mut spare = vec![Complex32::default(); w * h];
        f.forward(&mut data, &mut spare);
        // DC of the transposed spectrum is the sum.
        let sum: Complex32 = orig.iter().sum();
        assert!((data[0] - sum).norm() < 1e-2);
        let spectrum = data.clone();
        let mut re = vec![0f32; w * h];
        f.inverse_fused(
            [&mut data],
            [&vec![true; w]],
            |_, kx, row, mirror| {
                row.into_iter().for_each(|r| r.copy_from_slice(&spectrum[kx * h..][..h]));
                mirror.into_iter().for_each(|m| m.copy_from_slice(&spectrum[(w - kx) * h..][..h]));
            },
            OutRows { values: &mut re, width: w, first_row: 0 },
            |_, [row], out| out.iter_mut().zip(row).for_each(|(o, z)| *o = z.re),
        );
        for (a, b) in orig.iter().zip(&re) {
            assert!((a.re * (w * h) as f32 - b).abs() < 1e-2);
        }
    }

    #[test]
    fn a_pure_frequency_lands_in_its_transposed_bin_and_skipped_rows_stay_zero() {
        let (w, h) = (48, 40);
        let mut planner = FftPlanner::new();
        let f = Fft2::new(&mut planner, w, h);
        let (kx, ky) = (3, 2);
        let wave: Vec<Complex32> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let phase =
                    2.0 * std::f32::consts::PI * (kx as f32 * x as f32 / w as f32 + ky as f32 * y as f32 / h as f32);
                Complex32::from_polar(1.0, phase)
            })
            .collect();
        let mut data = wave.clone();
        let mut spare = vec![Complex32::default(); w * h];
        f.forward(&mut data, &mut spare);
        assert!((data[kx * h + ky].re - (w * h) as f32).abs() < 1e-2);
        let flags: Vec<bool> = (0..w).map(|k| k == kx).collect();
        let spectrum = data.clone();
        let mut im = vec![0f32; w * h];
        f.inverse_fused(
            [&mut data],
            [&flags],
            |_, k, row, mirror| {
                row.into_iter().for_each(|r| r.copy_from_slice(&spectrum[k * h..][..h]));
                mirror.into_iter().for_each(|m| m.copy_from_slice(&spectrum[(w - k) * h..][..h]));
            },
            OutRows { values: &mut im, width: w, first_row: 0 },
            |_, [row], out| out.iter_mut().zip(row).for_each(|(o, z)| *o = z.im),
        );
        for (a, b) in wave.iter().zip(&im) {
            assert!((a.im * (w * h) as f32 - b).abs() < 1e-2);
        }
    }

    #[test]
    fn two_transforms_at_once_equal_each_alone() {
        let (w, h) = (24, 18);
        let mut planner = FftPlanner::new();
        let f = Fft2::new(&mut planner, w, h);
        let spectra: [Vec<Complex32>; 2] = std::array::from_fn(|g| {
            (0..w * h).map(|i| Complex32::new(((i * (3 + g)) % 11) as f32, ((i * 7) % (5 + g)) as f32)).collect()
        });
        // Different rows flagged in each, kept mirror-symmetric as the VDP's are.
        let flags: [Vec<bool>; 2] = std::array::from_fn(|g| (0..w).map(|kx| kx.min(w - kx) % (2 + g) != 1).collect());
        let prepare = |g: usize, kx: usize, row: Option<&mut [Complex32]>, mirror: Option<&mut [Complex32]>| {
            row.into_iter().for_each(|r| r.copy_from_slice(&spectra[g][kx * h..][..h]));
            mirror.into_iter().for_each(|m| m.copy_from_slice(&spectra[g][(w - kx) * h..][..h]));
        };
        let alone: Vec<Vec<Complex32>> = (0..2)
            .map(|g| {
                let (mut data, mut out) = (vec![Complex32::default(); w * h], vec![Complex32::default(); w * h]);
                let one = |_: usize, kx, row: Option<&mut [Complex32]>, mirror: Option<&mut [Complex32]>| {
                    prepare(g, kx, row, mirror)
                };
                let rows = OutRows { values: &mut out[..], width: w, first_row: 0 };
                f.inverse_fused([&mut data], [&flags[g]], one, rows, |_, [row], o| o.copy_from_slice(row));
                out
            })
            .collect();
        let (mut a, mut b) = (vec![Complex32::default(); w * h], vec![Complex32::default(); w * h]);
        let mut both = vec![[Complex32::default(); 2]; w * h];
        let rows = OutRows { values: &mut both[..], width: w, first_row: 0 };
        f.inverse_fused([&mut a, &mut b], [&flags[0], &flags[1]], prepare, rows, |_, [x, y], o| {
            for ((o, &x), &y) in o.iter_mut().zip(x).zip(y) {
                *o = [x, y];
            }
        });
        for (i, pair) in both.iter().enumerate() {
            assert_eq!(pair[0], alone[0][i]);
            assert_eq!(pair[1], alone[1][i]);
        }
    }

    #[test]
    fn friendly_sizes() {
        assert_eq!(fft_friendly(576, 8), 576);
        assert_eq!(fft_friendly(1984, 8), 2048);
        assert_eq!(fft_friendly(1144, 8), 1152);
        assert_eq!(fft_friendly(11 * 8, 8), 12 * 8);
        // 2^a·3^b (1728) would be 10.2 % larger than 8 · 7² · 4 = 1568.
        assert_eq!(fft_friendly(1545, 8), 1568);
    }
}
