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
        let values: Vec<f32> = bytes.iter().map(|&b| f32::from(b) / 255.0).collect();
        Self::from_srgb(width, height, channels, &values)
    }

    /// A texture from 16-bit sRGB texels in native byte order, as image decoders give them.
    pub fn from_srgb16(width: usize, height: usize, channels: usize, bytes: &[u8]) -> Option<Self> {
        if !bytes.len().is_multiple_of(2) {
            return None;
        }
        let values: Vec<f32> =
            bytes.chunks_exact(2).map(|b| f32::from(u16::from_ne_bytes([b[0], b[1]])) / 65535.0).collect();
        Self::from_srgb(width, height, channels, &values)
    }

    /// A texture from sRGB-encoded values in [0, 1], `channels` per texel (grey, grey and
    /// alpha, RGB or RGBA; alpha is ignored).
    fn from_srgb(width: usize, height: usize, channels: usize, values: &[f32]) -> Option<Self> {
        if width == 0 || height == 0 || !(1..=4).contains(&channels) || values.len() != width * height * channels {
            return None;
        }
        let texels = values
            .chunks_exact(channels)
            .map(|c| match channels {
                1 | 2 => [srgb_decode(c[0]); 3],
                _ => [srgb_decode(c[0]), srgb_decode(c[1]), srgb_decode(c[2])],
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

    #[test]
    fn sixteen_bit_texels_decode_like_eight_bit_ones() {
        let eight = Texture::from_srgb8(1, 1, 3, &[128, 64, 255]).unwrap();
        let wide: Vec<u8> = [128u16 * 257, 64 * 257, 65535].iter().flat_map(|v| v.to_ne_bytes()).collect();
        let sixteen = Texture::from_srgb16(1, 1, 3, &wide).unwrap();
        assert_eq!(eight.sample(Vec2::splat(0.5)), sixteen.sample(Vec2::splat(0.5)));
    }
}
