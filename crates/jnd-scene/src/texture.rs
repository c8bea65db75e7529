//! Base-colour textures: sRGB-decoded to linear reflectance, sampled bilinearly with
//! repeat wrapping (glTF's default sampler).

use glam::Vec2;
use jnd_image::{Rgb, srgb_decode};

/// A linear RGB texture.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    width: usize,
    height: usize,
    texels: Vec<Rgb>,
}

impl Texture {
    /// A texture from 8-bit sRGB texels (row-major, first row at v = 0).
    pub fn from_srgb8(width: usize, height: usize, channels: usize, bytes: &[u8]) -> Option<Self> {
        if width == 0 || height == 0 || channels == 0 || bytes.len() != width * height * channels {
            return None;
        }
        let decode = |b: u8| srgb_decode(f32::from(b) / 255.0);
        let texels = bytes
            .chunks_exact(channels)
            .map(|c| match channels {
                1 | 2 => [decode(c[0]); 3],
                _ => [decode(c[0]), decode(c[1]), decode(c[2])],
            })
            .collect();
        Some(Self { width, height, texels })
    }

    /// The bilinearly interpolated colour at texture coordinates `uv` (repeat wrapping).
    pub fn sample(&self, uv: Vec2) -> Rgb {
        let x = uv.x.rem_euclid(1.0) * self.width as f32 - 0.5;
        let y = uv.y.rem_euclid(1.0) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (tx, ty) = (x - x0, y - y0);
        let wrap = |i: f32, n: usize| (i as isize).rem_euclid(n as isize) as usize;
        let at = |i: f32, j: f32| self.texels[wrap(j, self.height) * self.width + wrap(i, self.width)];
        let (a, b, c, d) = (at(x0, y0), at(x0 + 1.0, y0), at(x0, y0 + 1.0), at(x0 + 1.0, y0 + 1.0));
        std::array::from_fn(|k| {
            let top = a[k] + tx * (b[k] - a[k]);
            let bottom = c[k] + tx * (d[k] - c[k]);
            top + ty * (bottom - top)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texels_are_srgb_decoded_and_interpolated() {
        // 2 × 1: black and sRGB 128 (linear 0.2159).
        let t = Texture::from_srgb8(2, 1, 3, &[0, 0, 0, 128, 128, 128]).unwrap();
        assert!((t.sample(Vec2::new(0.75, 0.5))[0] - 0.215_861).abs() < 1e-5);
        assert!(t.sample(Vec2::new(0.25, 0.5))[0].abs() < 1e-7);
        // Half-way between the texel centres, and wrapped around the edge.
        assert!((t.sample(Vec2::new(0.5, 0.5))[1] - 0.5 * 0.215_861).abs() < 1e-5);
        assert!((t.sample(Vec2::new(1.0, 0.5))[1] - 0.5 * 0.215_861).abs() < 1e-5);
        assert!(Texture::from_srgb8(2, 2, 3, &[0; 5]).is_none());
    }
}
