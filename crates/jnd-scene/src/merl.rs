//! Measured isotropic BRDFs in the MERL format (Matusik et al., "A Data-Driven Reflectance
//! Model", SIGGRAPH 2003).
//!
//! A `.binary` file holds three little-endian `i32` dimensions (90, 90, 180) and then
//! 90 · 90 · 180 `f64` values per colour channel (red, green, blue), indexed by the
//! Rusinkiewicz half/difference angles: θ_h (non-linearly, `√(θ_h / 90°) · 90`), θ_d
//! (linearly over 0–90°) and φ_d (over 0–180°, reciprocity folding the rest). Channels are
//! scaled by 1/1500, 1.15/1500 and 1.66/1500 to give the BRDF in 1/sr.
//!
//! [`MerlBrdf::averaged_coefficients`] reduces the measurement to the diffuse and specular
//! coefficients of the "KDKS" comparison in Myszkowski (2002, §3.1.2): `k_d = π ·` the mean BRDF over
//! half-angles θ_h ≥ 45° (away from the specular peak, where a glossy BRDF is flat), and
//! `k_s` the directional albedo at normal incidence minus `k_d`.

use std::f32::consts::{FRAC_PI_2, PI};
use std::path::Path;

use glam::Vec3;
use jnd_image::Rgb;

use crate::sampling::{cosine_hemisphere, frame};

const THETA_H: usize = 90;
const THETA_D: usize = 90;
const PHI_D: usize = 180;
const PER_CHANNEL: usize = THETA_H * THETA_D * PHI_D;
const SCALE: [f32; 3] = [1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0];

/// Why a MERL file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MerlError {
    /// The file could not be read.
    #[error("cannot read the file")]
    Read(#[source] std::io::Error),
    /// The header does not declare 90 × 90 × 180.
    #[error("dimensions {0} × {1} × {2}, expected 90 × 90 × 180")]
    Dimensions(i32, i32, i32),
    /// The file is shorter than its header promises.
    #[error("{0} bytes, expected {1}")]
    Length(usize, usize),
}

/// A measured BRDF.
#[derive(Clone, PartialEq)]
pub struct MerlBrdf {
    /// Scaled values, channel-major, then θ_h, θ_d, φ_d.
    values: Vec<f32>,
}

impl std::fmt::Debug for MerlBrdf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "MerlBrdf(90 × 90 × 180)")
    }
}

impl MerlBrdf {
    /// Reads a `.binary` file.
    pub fn load(path: &Path) -> Result<Self, MerlError> {
        Self::from_bytes(&std::fs::read(path).map_err(MerlError::Read)?)
    }

    /// Parses the bytes of a `.binary` file.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, MerlError> {
        let expected = 12 + 3 * PER_CHANNEL * 8;
        if bytes.len() < 12 {
            return Err(MerlError::Length(bytes.len(), expected));
        }
        let dim = |k: usize| i32::from_le_bytes([bytes[4 * k], bytes[4 * k + 1], bytes[4 * k + 2], bytes[4 * k + 3]]);
        let dims = (dim(0), dim(1), dim(2));
        if dims != (THETA_H as i32, THETA_D as i32, PHI_D as i32) {
            return Err(MerlError::Dimensions(dims.0, dims.1, dims.2));
        }
        if bytes.len() != expected {
            return Err(MerlError::Length(bytes.len(), expected));
        }
        let values = bytes[12..]
            .chunks_exact(8)
            .enumerate()
            .map(|(i, c)| {
                let v = f64::from_le_bytes(c.try_into().expect("chunks of 8")) as f32;
                (v * SCALE[i / PER_CHANNEL]).max(0.0)
            })
            .collect();
        Ok(Self { values })
    }

    /// The BRDF (1/sr) for unit directions in the surface's local frame (normal +z).
    pub fn eval_local(&self, wi: Vec3, wo: Vec3) -> Rgb {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return [0.0; 3];
        }
        let h = (wi + wo).normalize();
        let theta_h = h.z.clamp(-1.0, 1.0).acos();
        let phi_h = h.y.atan2(h.x);
        // Rotate wi by −φ_h about z, then by −θ_h about y: the difference vector.
        let (s, c) = (-phi_h).sin_cos();
        let t = Vec3::new(c * wi.x - s * wi.y, s * wi.x + c * wi.y, wi.z);
        let (s, c) = (-theta_h).sin_cos();
        let d = Vec3::new(c * t.x + s * t.z, t.y, -s * t.x + c * t.z);
        let theta_d = d.z.clamp(-1.0, 1.0).acos();
        let mut phi_d = d.y.atan2(d.x);
        if phi_d < 0.0 {
            phi_d += PI;
        }
        let ih = (((theta_h / FRAC_PI_2).max(0.0).sqrt() * THETA_H as f32) as usize).min(THETA_H - 1);
        let id = ((theta_d / FRAC_PI_2 * THETA_D as f32) as usize).min(THETA_D - 1);
        let ip = ((phi_d / PI * PHI_D as f32) as usize).min(PHI_D - 1);
        let i = ip + PHI_D * (id + THETA_D * ih);
        [self.values[i], self.values[i + PER_CHANNEL], self.values[i + 2 * PER_CHANNEL]]
    }

    /// The BRDF for world directions at a surface of normal `n`.
    pub fn eval(&self, wi: Vec3, wo: Vec3, n: Vec3) -> Rgb {
        let (t, b) = frame(n);
        let local = |v: Vec3| Vec3::new(v.dot(t), v.dot(b), v.dot(n));
        self.eval_local(local(wi), local(wo))
    }

    /// `(k_d, k_s)` per channel, as the module documentation defines them.
    pub fn averaged_coefficients(&self) -> (Rgb, Rgb) {
        let first = ((0.5f32).sqrt() * THETA_H as f32) as usize;
        let mut sum = [0f64; 3];
        let count = ((THETA_H - first) * THETA_D * PHI_D) as f64;
        for (c, s) in sum.iter_mut().enumerate() {
            *s = self.values[c * PER_CHANNEL + first * THETA_D * PHI_D..(c + 1) * PER_CHANNEL]
                .iter()
                .map(|&v| f64::from(v))
                .sum::<f64>();
        }
        let kd: Rgb = sum.map(|s| (std::f64::consts::PI * s / count) as f32);
        // Directional albedo for wo = n: ∫ f cos dω = E[f π] over cosine-distributed wi.
        let k = 64;
        let mut albedo = [0f64; 3];
        for i in 0..k {
            for j in 0..k {
                let wi = cosine_hemisphere(Vec3::Z, (i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
                let f = self.eval_local(wi, Vec3::Z);
                for c in 0..3 {
                    albedo[c] += f64::from(f[c]) * std::f64::consts::PI / (k * k) as f64;
                }
            }
        }
        let ks = std::array::from_fn(|c| (albedo[c] as f32 - kd[c]).max(0.0));
        (kd, ks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A MERL file of a constant BRDF: Lambertian with reflectance `rho` per channel.
    fn lambertian_file(rho: Rgb) -> Vec<u8> {
        let mut bytes = Vec::with_capacity(12 + 3 * PER_CHANNEL * 8);
        for d in [90i32, 90, 180] {
            bytes.extend_from_slice(&d.to_le_bytes());
        }
        for c in 0..3 {
            let raw = f64::from(rho[c] / PI / SCALE[c]);
            for _ in 0..PER_CHANNEL {
                bytes.extend_from_slice(&raw.to_le_bytes());
            }
        }
        bytes
    }

    #[test]
    fn a_constant_measurement_is_lambertian_with_its_coefficients() {
        let brdf = MerlBrdf::from_bytes(&lambertian_file([0.5, 0.3, 0.1])).unwrap();
        let f = brdf.eval(Vec3::new(0.3, 0.9, 0.1).normalize(), Vec3::Y, Vec3::Y);
        assert!((f[0] - 0.5 / PI).abs() < 1e-6 && (f[2] - 0.1 / PI).abs() < 1e-6);
        assert_eq!(brdf.eval(-Vec3::Y, Vec3::Y, Vec3::Y), [0.0; 3]);
        let (kd, ks) = brdf.averaged_coefficients();
        assert!((kd[0] - 0.5).abs() < 1e-4 && (kd[1] - 0.3).abs() < 1e-4, "{kd:?}");
        assert!(ks.iter().all(|&s| s < 1e-3), "{ks:?}");
    }

    #[test]
    fn half_difference_angles_index_the_table() {
        // A table that is 1 only in the θ_h bin of the mirror direction (θ_h = 0).
        let mut bytes = lambertian_file([0.0; 3]);
        for (c, scale) in SCALE.iter().enumerate() {
            for i in 0..THETA_D * PHI_D {
                let at = 12 + 8 * (c * PER_CHANNEL + i);
                bytes[at..at + 8].copy_from_slice(&f64::from(1.0 / scale).to_le_bytes());
            }
        }
        let brdf = MerlBrdf::from_bytes(&bytes).unwrap();
        let wo = Vec3::new(0.5, 0.0, 0.866).normalize();
        let mirror = Vec3::new(-wo.x, -wo.y, wo.z);
        assert!((brdf.eval_local(mirror, wo)[1] - 1.0).abs() < 1e-6);
        assert_eq!(brdf.eval_local(Vec3::Z, wo)[1], 0.0);
    }

    #[test]
    fn bad_headers_and_lengths_are_refused() {
        let mut bytes = lambertian_file([0.5; 3]);
        bytes[0] = 91;
        assert!(matches!(MerlBrdf::from_bytes(&bytes), Err(MerlError::Dimensions(91, 90, 180))));
        bytes[0] = 90;
        bytes.truncate(1000);
        assert!(matches!(MerlBrdf::from_bytes(&bytes), Err(MerlError::Length(1000, _))));
    }
}
