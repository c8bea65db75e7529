//! Gaussian blur in the spatial domain, approximated by three box filters (Wells 1986):
//! the box widths are chosen so that their variances add up to σ². O(1) per pixel
//! whatever σ, separable, rows and blocks of columns in parallel.

use rayon::prelude::*;

/// What lies beyond the image's edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Edges {
    /// The edge pixel repeats (a field that continues).
    Clamp,
    /// Zero (nothing outside the image): the result is the Gaussian-weighted mean with the
    /// outside counted as zero.
    Zero,
}

/// Columns gathered per task for the vertical pass.
const COLUMN_BLOCK: usize = 16;

/// Blurs a `width × height` row-major image with a Gaussian of `sigma` pixels, in place.
pub(crate) fn gaussian_blur(data: &mut [f32], width: usize, height: usize, sigma: f64, edges: Edges) {
    if sigma <= 0.0 || data.is_empty() {
        return;
    }
    let radii = box_radii(sigma);
    data.par_chunks_mut(width).for_each_init(|| Scratch::new(width, &radii, edges), |scratch, row| scratch.blur(row));
    // Columns in blocks: gather a block transposed, blur each column, scatter back.
    let blocks: Vec<(usize, Vec<f32>)> = (0..width.div_ceil(COLUMN_BLOCK))
        .into_par_iter()
        .map(|b| {
            let x0 = b * COLUMN_BLOCK;
            let n = COLUMN_BLOCK.min(width - x0);
            let mut cols = vec![0f32; n * height];
            for y in 0..height {
                for (k, &v) in data[y * width + x0..][..n].iter().enumerate() {
                    cols[k * height + y] = v;
                }
            }
            let mut scratch = Scratch::new(height, &radii, edges);
            for col in cols.chunks_exact_mut(height) {
                scratch.blur(col);
            }
            (x0, cols)
        })
        .collect();
    data.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        for (x0, cols) in &blocks {
            let n = cols.len() / height;
            for k in 0..n {
                row[x0 + k] = cols[k * height + y];
            }
        }
    });
}

/// Line buffers for the three passes. With zero edges the line is padded by the three
/// radii, so that what a pass spreads beyond the edge still reaches the next pass.
struct Scratch {
    radii: [usize; 3],
    edges: Edges,
    margin: usize,
    line: Vec<f32>,
    out: Vec<f32>,
}

impl Scratch {
    fn new(n: usize, radii: &[usize; 3], edges: Edges) -> Self {
        let margin = if edges == Edges::Zero { radii.iter().sum() } else { 0 };
        Self { radii: *radii, edges, margin, line: vec![0.0; n + 2 * margin], out: vec![0.0; n + 2 * margin] }
    }

    fn blur(&mut self, data: &mut [f32]) {
        let m = self.margin;
        self.line.fill(0.0);
        self.line[m..m + data.len()].copy_from_slice(data);
        for &r in &self.radii {
            box_pass(&self.line, &mut self.out, r, self.edges);
            std::mem::swap(&mut self.line, &mut self.out);
        }
        data.copy_from_slice(&self.line[m..m + data.len()]);
    }
}

/// Radii of three boxes whose combined variance is σ² (a box of width 2r+1 has variance
/// ((2r+1)² − 1)/12).
fn box_radii(sigma: f64) -> [usize; 3] {
    let ideal = (12.0 * sigma * sigma / 3.0 + 1.0).sqrt();
    let mut wl = ideal.floor() as usize;
    if wl.is_multiple_of(2) {
        wl = wl.saturating_sub(1).max(1);
    }
    let wu = wl + 2;
    let wl_f = wl as f64;
    let m = ((12.0 * sigma * sigma - 3.0 * wl_f * wl_f - 12.0 * wl_f - 9.0) / (-4.0 * wl_f - 4.0)).round();
    let m = m.clamp(0.0, 3.0) as usize;
    std::array::from_fn(|i| if i < m { (wl - 1) / 2 } else { (wu - 1) / 2 })
}

/// A box mean of radius `r`, accumulated in f64.
fn box_pass(src: &[f32], dst: &mut [f32], r: usize, edges: Edges) {
    let n = src.len() as isize;
    let at = |i: isize| match edges {
        Edges::Clamp => f64::from(src[i.clamp(0, n - 1) as usize]),
        Edges::Zero if (0..n).contains(&i) => f64::from(src[i as usize]),
        Edges::Zero => 0.0,
    };
    let r = r as isize;
    let mut sum: f64 = (-r..=r).map(at).sum();
    let inv = 1.0 / (2 * r + 1) as f64;
    for (i, d) in dst.iter_mut().enumerate() {
        *d = (sum * inv) as f32;
        let i = i as isize;
        sum += at(i + r + 1) - at(i - r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_blur_keeps_the_mean_and_has_the_requested_width() {
        for edges in [Edges::Clamp, Edges::Zero] {
            let n = 201;
            let mut img = vec![0f32; n * n];
            img[100 * n + 100] = 1.0;
            gaussian_blur(&mut img, n, n, 6.0, edges);
            let sum: f64 = img.iter().map(|&v| f64::from(v)).sum();
            assert!((sum - 1.0).abs() < 1e-5, "{edges:?}: {sum}");
            let var: f64 = img.iter().enumerate().map(|(i, &v)| f64::from(v) * ((i % n) as f64 - 100.0).powi(2)).sum();
            assert!((var.sqrt() - 6.0).abs() < 0.3, "σ = {}", var.sqrt());
        }
    }

    #[test]
    fn a_constant_image_is_unchanged_with_clamped_edges_and_halved_at_a_zero_edge() {
        let (w, h) = (40, 30);
        let mut img = vec![3.5f32; w * h];
        gaussian_blur(&mut img, w, h, 4.0, Edges::Clamp);
        assert!(img.iter().all(|&v| (v - 3.5).abs() < 1e-5));
        let mut img = vec![1f32; 400 * 400];
        gaussian_blur(&mut img, 400, 400, 10.0, Edges::Zero);
        assert!((img[200 * 400 + 200] - 1.0).abs() < 1e-5);
        // On an edge, half the kernel lies outside; in a corner, three quarters.
        assert!((img[200 * 400] - 0.5).abs() < 0.03, "{}", img[200 * 400]);
        assert!((img[0] - 0.25).abs() < 0.03, "{}", img[0]);
    }
}
