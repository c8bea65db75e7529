//! Two-dimensional complex FFTs over rustfft, planned once per size.
//!
//! A 2D transform is a batch of row FFTs, a cache-blocked transpose, and a second batch of
//! row FFTs. The spectrum is kept **transposed** (index `kx · height + ky`), so the forward
//! and inverse transforms each need a single transpose. Transforms are unnormalised.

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

/// Row chunk size for parallel batches: enough rows to amortise scheduling.
const ROWS_PER_TASK: usize = 16;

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
    pub fn forward(&self, data: &mut Vec<Complex32>, spare: &mut Vec<Complex32>, parallel: bool) {
        batch(&*self.row_forward, data, parallel);
        transpose(data, spare, self.width, self.height);
        batch(&*self.column_forward, spare, parallel);
        std::mem::swap(data, spare);
    }

    /// Transposed spectrum → spatial (row-major). The result is in `data`.
    pub fn inverse(&self, data: &mut Vec<Complex32>, spare: &mut Vec<Complex32>, parallel: bool) {
        batch(&*self.column_inverse, data, parallel);
        transpose(data, spare, self.height, self.width);
        batch(&*self.row_inverse, spare, parallel);
        std::mem::swap(data, spare);
    }
}

/// Runs `fft` over every consecutive run of `fft.len()` values.
fn batch(fft: &dyn Fft<f32>, data: &mut [Complex32], parallel: bool) {
    let n = fft.len();
    if parallel {
        data.par_chunks_mut(n * ROWS_PER_TASK).for_each_init(
            || vec![Complex32::default(); fft.get_inplace_scratch_len()],
            |scratch, rows| fft.process_with_scratch(rows, scratch),
        );
    } else {
        let mut scratch = vec![Complex32::default(); fft.get_inplace_scratch_len()];
        fft.process_with_scratch(data, &mut scratch);
    }
}

/// `src` holds `rows` rows of `cols`; `dst` receives `cols` rows of `rows`.
fn transpose(src: &[Complex32], dst: &mut [Complex32], cols: usize, rows: usize) {
    const BLOCK: usize = 32;
    for r0 in (0..rows).step_by(BLOCK) {
        for c0 in (0..cols).step_by(BLOCK) {
            for r in r0..(r0 + BLOCK).min(rows) {
                for c in c0..(c0 + BLOCK).min(cols) {
                    dst[c * rows + r] = src[r * cols + c];
                }
            }
        }
    }
}

/// The smallest size ≥ `n` whose prime factors are 2, 3, 5 and 7 and that `multiple` divides.
pub(crate) fn fft_friendly(n: usize, multiple: usize) -> usize {
    let smooth = |mut v: usize| {
        for p in [2, 3, 5, 7] {
            while v.is_multiple_of(p) {
                v /= p;
            }
        }
        v == 1
    };
    let mut m = n.div_ceil(multiple) * multiple;
    while !smooth(m / multiple) {
        m += multiple;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_then_inverse_is_the_identity_times_n() {
        let mut planner = FftPlanner::new();
        let f = Fft2::new(&mut planner, 12, 10);
        let orig: Vec<Complex32> = (0..120).map(|i| Complex32::new((i as f32 * 0.37).sin(), (i % 7) as f32)).collect();
        let mut data = orig.clone();
        let mut spare = vec![Complex32::default(); 120];
        f.forward(&mut data, &mut spare, true);
        // DC of the transposed spectrum is the sum.
        let sum: Complex32 = orig.iter().sum();
        assert!((data[0] - sum).norm() < 1e-3);
        f.inverse(&mut data, &mut spare, false);
        for (a, b) in orig.iter().zip(&data) {
            assert!((a * 120.0 - b).norm() < 1e-3);
        }
    }

    #[test]
    fn a_pure_frequency_lands_in_its_transposed_bin() {
        let (w, h) = (16, 8);
        let mut planner = FftPlanner::new();
        let f = Fft2::new(&mut planner, w, h);
        let (kx, ky) = (3, 2);
        let mut data: Vec<Complex32> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let phase =
                    2.0 * std::f32::consts::PI * (kx as f32 * x as f32 / w as f32 + ky as f32 * y as f32 / h as f32);
                Complex32::from_polar(1.0, phase)
            })
            .collect();
        let mut spare = vec![Complex32::default(); w * h];
        f.forward(&mut data, &mut spare, false);
        assert!((data[kx * h + ky].re - (w * h) as f32).abs() < 1e-2);
    }

    #[test]
    fn friendly_sizes() {
        assert_eq!(fft_friendly(576, 8), 576);
        assert_eq!(fft_friendly(1984, 8), 2000);
        assert_eq!(fft_friendly(1144, 8), 1152);
        assert_eq!(fft_friendly(11 * 8, 8), 12 * 8);
    }
}
