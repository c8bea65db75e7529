//! Base-colour and emissive textures: sRGB-decoded to linear values, sampled bilinearly
//! with the sampler's wrap mode per axis (repeat, clamp to edge, mirrored repeat; glTF 2.0
//! §5.26) after the texture-coordinate transform of KHR_texture_transform. Filter modes are
//! not read: sampling is always bilinear, which a physically based renderer that takes many
//! samples per pixel needs, not mipmaps.
//!
//! The transform is `uv' = T R S uv` with offset T, scale S and the rotation
//! `u' = cos r u + sin r v`, `v' = −sin r u + cos r v`: counter-clockwise in UV space,
//! whose v axis points down. This is the matrix the extension's worked example ("the lower
//! left quadrant, rotated clockwise 90°") and its implementations (Blender, Babylon.js,
//! the sample model) agree on; the GLSL listing in the extension has the transpose
//! (KhronosGroup/glTF#1563).

use glam::{Affine2, Mat2, Vec2};
use jnd_image::{Rgb, srgb_decode};

/// How coordinates outside [0, 1] are mapped onto the texture, per axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wrap {
    /// The texture tiles (glTF's default).
    #[default]
    Repeat,
    /// The edge texels extend outwards.
    ClampToEdge,
    /// The texture tiles, every other copy mirrored.
    MirroredRepeat,
}

impl Wrap {
    /// Texel index `i` of an axis of `n` texels, mapped into `0..n`.
    fn index(self, i: isize, n: usize) -> usize {
        let n = n as isize;
        let k = match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::ClampToEdge => i.clamp(0, n - 1),
            Wrap::MirroredRepeat => {
                let m = i.rem_euclid(2 * n);
                if m < n { m } else { 2 * n - 1 - m }
            }
        };
        k as usize
    }
}

/// The KHR_texture_transform of a texture reference: offset, rotation (radians) and scale.
pub fn texture_transform(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Affine2 {
    let (sin, cos) = rotation.sin_cos();
    let rotate = Mat2::from_cols(Vec2::new(cos, -sin), Vec2::new(sin, cos));
    Affine2::from_mat2_translation(rotate * Mat2::from_diagonal(Vec2::from(scale)), Vec2::from(offset))
}

/// A linear RGB texture with its sampler and texture-coordinate transform.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    width: usize,
    height: usize,
    texels: Vec<Rgb>,
    wrap: [Wrap; 2],
    transform: Affine2,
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
        Some(Self { width, height, texels, wrap: [Wrap::Repeat; 2], transform: Affine2::IDENTITY })
    }

    /// The texture sampled with wrap modes `(s, t)` after the coordinate `transform`.
    pub fn with_sampling(self, wrap: [Wrap; 2], transform: Affine2) -> Self {
        Self { wrap, transform, ..self }
    }

    /// The bilinearly interpolated colour at texture coordinates `uv`.
    pub fn sample(&self, uv: Vec2) -> Rgb {
        let uv = self.transform.transform_point2(uv);
        // Far outside the texture, f32 cannot tell texels apart: fold repeats in first.
        let fold = |c: f32, wrap: Wrap| match wrap {
            Wrap::Repeat => c.rem_euclid(1.0),
            Wrap::MirroredRepeat => c.rem_euclid(2.0),
            Wrap::ClampToEdge => c.clamp(-1.0, 2.0),
        };
        let x = fold(uv.x, self.wrap[0]) * self.width as f32 - 0.5;
        let y = fold(uv.y, self.wrap[1]) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (tx, ty) = (x - x0, y - y0);
        let at = |i: f32, j: f32| {
            let (i, j) = (self.wrap[0].index(i as isize, self.width), self.wrap[1].index(j as isize, self.height));
            self.texels[j * self.width + i]
        };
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
    fn wrap_modes_map_each_axis_as_the_sampler_says() {
        // 2 × 1: linear 0 and 1 (sRGB 0 and 255).
        let t = Texture::from_srgb8(2, 1, 3, &[0, 0, 0, 255, 255, 255]).unwrap();
        let at = |t: &Texture, u: f32| t.sample(Vec2::new(u, 0.5))[0];
        // Repeat: u = 1.25 is u = 0.25, the first texel's centre.
        assert!(at(&t, 1.25).abs() < 1e-6);
        let clamp = t.clone().with_sampling([Wrap::ClampToEdge; 2], Affine2::IDENTITY);
        assert!((at(&clamp, 1.25) - 1.0).abs() < 1e-6 && at(&clamp, -3.0).abs() < 1e-6);
        // Mirrored: u = 1.25 reflects to 0.75, the second texel's centre.
        let mirrored = t.with_sampling([Wrap::MirroredRepeat; 2], Affine2::IDENTITY);
        assert!((at(&mirrored, 1.25) - 1.0).abs() < 1e-6);
        assert_eq!((0..6).map(|i| Wrap::MirroredRepeat.index(i - 2, 2)).collect::<Vec<_>>(), [1, 0, 0, 1, 1, 0]);
    }

    /// The extension's worked example: offset (0, 1), rotation π/2 and scale ½ use the
    /// lower left quadrant of the image (u in [0, ½], v in [½, 1]), rotated.
    #[test]
    fn the_texture_transform_maps_the_extensions_example() {
        let m = texture_transform([0.0, 1.0], std::f32::consts::FRAC_PI_2, [0.5, 0.5]);
        for (uv, expected) in [([0.0, 0.0], [0.0, 1.0]), ([1.0, 0.0], [0.0, 0.5]), ([0.0, 1.0], [0.5, 1.0])] {
            let got = m.transform_point2(Vec2::from(uv));
            assert!((got - Vec2::from(expected)).length() < 1e-6, "{uv:?} → {got}");
        }
    }

    #[test]
    fn sixteen_bit_texels_decode_like_eight_bit_ones() {
        let eight = Texture::from_srgb8(1, 1, 3, &[128, 64, 255]).unwrap();
        let wide: Vec<u8> = [128u16 * 257, 64 * 257, 65535].iter().flat_map(|v| v.to_ne_bytes()).collect();
        let sixteen = Texture::from_srgb16(1, 1, 3, &wide).unwrap();
        assert_eq!(eight.sample(Vec2::splat(0.5)), sixteen.sample(Vec2::splat(0.5)));
    }
}
