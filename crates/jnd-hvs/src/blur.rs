//! Gaussian blur in the spatial domain, approximated by three box filters (Wells 1986):
//! the box widths are chosen so that their variances add up to σ². O(1) per pixel
//! whatever σ, separable, with edges clamped.

/// Blurs a `width × height` row-major image with a Gaussian of `sigma` pixels, in place.
pub(crate) fn gaussian_blur(data: &mut [f32], width: usize, height: usize, sigma: f64) {
    if sigma <= 0.0 || data.is_empty() {
        return;
    }
    let radii = box_radii(sigma);
    let mut line = vec![0f32; width.max(height)];
    let mut out = vec![0f32; width.max(height)];
    for y in 0..height {
        let row = &mut data[y * width..(y + 1) * width];
        for &r in &radii {
            box_pass(row, &mut out[..width], r);
            row.copy_from_slice(&out[..width]);
        }
    }
    for x in 0..width {
        for y in 0..height {
            line[y] = data[y * width + x];
        }
        for &r in &radii {
            box_pass(&line[..height], &mut out[..height], r);
            line[..height].copy_from_slice(&out[..height]);
        }
        for y in 0..height {
            data[y * width + x] = line[y];
        }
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

/// A box mean of radius `r` with clamped edges, accumulated in f64.
fn box_pass(src: &[f32], dst: &mut [f32], r: usize) {
    let n = src.len();
    let at = |i: isize| src[i.clamp(0, n as isize - 1) as usize] as f64;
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
        let (w, h) = (201, 1);
        let mut img = vec![0f32; w * h];
        img[100] = 1.0;
        gaussian_blur(&mut img, w, h, 6.0);
        let sum: f64 = img.iter().map(|&v| f64::from(v)).sum();
        assert!((sum - 1.0).abs() < 1e-5);
        let var: f64 = img.iter().enumerate().map(|(i, &v)| f64::from(v) * (i as f64 - 100.0).powi(2)).sum();
        assert!((var.sqrt() - 6.0).abs() < 0.3, "σ = {}", var.sqrt());
    }

    #[test]
    fn a_constant_image_is_unchanged() {
        let mut img = vec![3.5f32; 40 * 30];
        gaussian_blur(&mut img, 40, 30, 4.0);
        assert!(img.iter().all(|&v| (v - 3.5).abs() < 1e-5));
    }
}
