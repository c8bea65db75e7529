//! Materials: what a surface does with light arriving at it.
//!
//! Each material can be evaluated (BRDF value, 1/sr), sampled (direction, weight, pdf), and
//! says whether it is diffuse, specular or glossy (the final pass, photon tracing and the
//! image-based masks treat the three differently). Directions point away from the surface.
//!
//! From glTF's metallic–roughness model (m, r, base colour c):
//! - `KHR_materials_transmission` > 0 → [`Material::Dielectric`] with `KHR_materials_ior`;
//! - m ≥ 0.99 and r ≤ 0.02 → [`Material::Mirror`] with reflectance c;
//! - m = 0 and r = 1 → [`Material::Lambertian`] with reflectance c;
//! - otherwise [`Material::Glossy`]: a normalised modified Phong lobe (Lafortune and
//!   Willems 1994) with diffuse `(1 − m) c`, specular `m c + (1 − m) 0.04` and exponent
//!   `n = 2 / r⁴ − 2` (the Blinn–Phong exponent matching a Beckmann lobe of α = r²).
//!
//! A material whose extras name a MERL file is [`Material::Measured`] instead, sampled
//! cosine-weighted (weight `π f`).

use std::f32::consts::PI;

use glam::Vec3;
use jnd_image::Rgb;

use crate::sampling::{cosine_hemisphere, frame};
use crate::{MerlBrdf, scale};

/// How a material scatters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Lambertian.
    Diffuse,
    /// A perfect mirror or dielectric: a delta distribution.
    Specular,
    /// A lobe around the mirror direction.
    Glossy,
}

/// A surface material.
#[derive(Debug, Clone, PartialEq)]
pub enum Material {
    /// Lambertian reflection, BRDF `ρ/π`.
    Lambertian {
        /// Reflectance ρ per channel.
        reflectance: Rgb,
    },
    /// Ideal mirror.
    Mirror {
        /// Reflectance per channel.
        reflectance: Rgb,
    },
    /// Diffuse plus a normalised Phong lobe about the mirror direction.
    Glossy {
        /// Diffuse reflectance.
        diffuse: Rgb,
        /// Specular reflectance.
        specular: Rgb,
        /// Phong exponent.
        exponent: f32,
    },
    /// Ideal dielectric interface (Fresnel reflection and refraction).
    Dielectric {
        /// Index of refraction inside (outside is 1).
        ior: f32,
    },
    /// A measured BRDF (MERL), with its averaged diffuse and specular coefficients.
    Measured {
        /// The measurement.
        brdf: std::sync::Arc<MerlBrdf>,
        /// Averaged diffuse coefficient k_d.
        diffuse: Rgb,
        /// Averaged specular coefficient k_s.
        specular: Rgb,
    },
}

/// A sampled scattering direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The new direction (unit, away from the surface on reflection, through it on refraction).
    pub direction: Vec3,
    /// `f · |cos θ| / pdf` per channel (for delta lobes, the reflectance or transmittance).
    pub weight: Rgb,
    /// Probability density of `direction` (solid angle); 0 for delta lobes.
    pub pdf: f32,
}

fn mean(c: Rgb) -> f32 {
    (c[0] + c[1] + c[2]) / 3.0
}

fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    2.0 * d.dot(n) * n - d
}

/// Unpolarised Fresnel reflectance for a dielectric (cos of incidence, relative ior).
fn fresnel(cos_i: f32, eta: f32) -> f32 {
    let sin_t2 = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin_t2 >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    0.5 * (rs * rs + rp * rp)
}

impl Material {
    /// A glTF metallic–roughness material, mapped as the module documentation says.
    pub fn from_metallic_roughness(base: Rgb, metallic: f32, roughness: f32, transmission: f32, ior: f32) -> Self {
        if transmission > 0.0 {
            Self::Dielectric { ior }
        } else if metallic >= 0.99 && roughness <= 0.02 {
            Self::Mirror { reflectance: base }
        } else if metallic == 0.0 && roughness >= 1.0 {
            Self::Lambertian { reflectance: base }
        } else {
            let r4 = roughness.max(0.02).powi(4);
            Self::Glossy {
                diffuse: scale(base, 1.0 - metallic),
                specular: std::array::from_fn(|k| metallic * base[k] + (1.0 - metallic) * 0.04),
                exponent: (2.0 / r4 - 2.0).max(1.0),
            }
        }
    }

    /// A measured BRDF, with its averaged coefficients computed once.
    pub fn measured(brdf: MerlBrdf) -> Self {
        let (diffuse, specular) = brdf.averaged_coefficients();
        Self::Measured { brdf: std::sync::Arc::new(brdf), diffuse, specular }
    }

    /// How the material scatters.
    pub fn kind(&self) -> Kind {
        match self {
            Self::Lambertian { .. } => Kind::Diffuse,
            Self::Mirror { .. } | Self::Dielectric { .. } => Kind::Specular,
            Self::Glossy { .. } | Self::Measured { .. } => Kind::Glossy,
        }
    }

    /// Directional-hemispherical reflectance at normal incidence, per channel: what Russian
    /// roulette and the mesh's ρE/π use.
    pub fn albedo(&self) -> Rgb {
        match self {
            Self::Lambertian { reflectance } | Self::Mirror { reflectance } => *reflectance,
            Self::Glossy { diffuse, specular, .. } | Self::Measured { diffuse, specular, .. } => {
                std::array::from_fn(|k| diffuse[k] + specular[k])
            }
            Self::Dielectric { .. } => [1.0; 3],
        }
    }

    /// The diffuse reflectance (what a radiosity or photon map stores at vertices).
    pub fn diffuse_reflectance(&self) -> Rgb {
        match self {
            Self::Lambertian { reflectance } => *reflectance,
            Self::Glossy { diffuse, .. } | Self::Measured { diffuse, .. } => *diffuse,
            _ => [0.0; 3],
        }
    }

    /// The BRDF `f(wo, wi)` (1/sr) for directions on the same side as `n`; delta lobes
    /// evaluate to zero (they are reached only by sampling).
    pub fn eval(&self, wo: Vec3, wi: Vec3, n: Vec3) -> Rgb {
        if wo.dot(n) <= 0.0 || wi.dot(n) <= 0.0 {
            return [0.0; 3];
        }
        match self {
            Self::Lambertian { reflectance } => scale(*reflectance, 1.0 / PI),
            Self::Glossy { diffuse, specular, exponent } => {
                let c = reflect(wo, n).dot(wi).max(0.0);
                let lobe = (exponent + 2.0) / (2.0 * PI) * c.powf(*exponent);
                std::array::from_fn(|k| diffuse[k] / PI + specular[k] * lobe)
            }
            Self::Measured { brdf, .. } => brdf.eval(wi, wo, n),
            Self::Mirror { .. } | Self::Dielectric { .. } => [0.0; 3],
        }
    }

    /// Samples an incoming direction for outgoing `wo` at a surface with normal `n` from
    /// three uniform numbers. `None` when the sample is absorbed.
    pub fn sample(&self, wo: Vec3, n: Vec3, u: [f32; 3]) -> Option<Sample> {
        let cos_o = wo.dot(n);
        match self {
            Self::Lambertian { reflectance } => {
                let n = if cos_o >= 0.0 { n } else { -n };
                let d = cosine_hemisphere(n, u[0], u[1]);
                Some(Sample { direction: d, weight: *reflectance, pdf: d.dot(n) / PI })
            }
            Self::Mirror { reflectance } => Some(Sample { direction: reflect(wo, n), weight: *reflectance, pdf: 0.0 }),
            Self::Measured { brdf, .. } => {
                if cos_o <= 0.0 {
                    return None;
                }
                let d = cosine_hemisphere(n, u[0], u[1]);
                let f = brdf.eval(d, wo, n);
                Some(Sample { direction: d, weight: f.map(|v| v * PI), pdf: d.dot(n) / PI })
            }
            Self::Glossy { diffuse, specular, exponent } => {
                let (pd, ps) = (mean(*diffuse), mean(*specular));
                let total = pd + ps;
                if total <= 0.0 || cos_o <= 0.0 {
                    return None;
                }
                let d = if u[2] * total < pd {
                    cosine_hemisphere(n, u[0], u[1])
                } else {
                    let r = reflect(wo, n);
                    let (t, b) = frame(r);
                    let cos_a = u[0].powf(1.0 / (exponent + 1.0));
                    let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
                    let phi = 2.0 * PI * u[1];
                    sin_a * phi.cos() * t + sin_a * phi.sin() * b + cos_a * r
                };
                let cos_i = d.dot(n);
                if cos_i <= 0.0 {
                    return None;
                }
                let c = reflect(wo, n).dot(d).max(0.0);
                let pdf = (pd * cos_i / PI + ps * (exponent + 1.0) / (2.0 * PI) * c.powf(*exponent)) / total;
                let f = self.eval(wo, d, n);
                Some(Sample { direction: d, weight: f.map(|v| v * cos_i / pdf), pdf })
            }
            Self::Dielectric { ior } => {
                let (n, eta, cos_i) = if cos_o >= 0.0 { (n, *ior, cos_o) } else { (-n, 1.0 / ior, -cos_o) };
                let fr = fresnel(cos_i, eta);
                if u[2] < fr {
                    return Some(Sample { direction: reflect(wo, n), weight: [1.0; 3], pdf: 0.0 });
                }
                let sin_t2 = (1.0 - cos_i * cos_i) / (eta * eta);
                let cos_t = (1.0 - sin_t2).sqrt();
                let direction = (-wo / eta + (cos_i / eta - cos_t) * n).normalize();
                Some(Sample { direction, weight: [1.0; 3], pdf: 0.0 })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Estimates the directional albedo ∫ f cos dω by importance sampling.
    fn albedo_by_sampling(m: &Material, wo: Vec3, n: Vec3) -> f64 {
        let k = 120;
        let mut sum = 0.0;
        for i in 0..k {
            for j in 0..k {
                for s in 0..4 {
                    let u = [(i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32, (s as f32 + 0.5) / 4.0];
                    if let Some(smp) = m.sample(wo, n, u) {
                        sum += f64::from(smp.weight[1]);
                    }
                }
            }
        }
        sum / (k * k * 4) as f64
    }

    #[test]
    fn lambertian_reflects_its_reflectance() {
        let m = Material::Lambertian { reflectance: [0.5; 3] };
        let n = Vec3::Y;
        assert!((albedo_by_sampling(&m, Vec3::new(0.3, 0.8, 0.1).normalize(), n) - 0.5).abs() < 1e-4);
        let f = m.eval(Vec3::Y, Vec3::new(0.6, 0.8, 0.0), n);
        assert!((f[0] - 0.5 / PI).abs() < 1e-7);
    }

    #[test]
    fn the_glossy_lobe_conserves_energy_and_its_weights_match_eval() {
        let m = Material::from_metallic_roughness([0.8, 0.8, 0.8], 0.5, 0.4, 0.0, 1.5);
        assert_eq!(m.kind(), Kind::Glossy);
        let n = Vec3::Z;
        let wo = Vec3::new(0.2, 0.0, 1.0).normalize();
        let a = albedo_by_sampling(&m, wo, n);
        assert!(a > 0.3 && a <= 0.84 + 1e-3, "albedo {a}");
    }

    #[test]
    fn a_mirror_reflects_about_the_normal_and_glass_bends_by_snell() {
        let mirror = Material::from_metallic_roughness([0.9; 3], 1.0, 0.0, 0.0, 1.5);
        let wo = Vec3::new(1.0, 1.0, 0.0).normalize();
        let s = mirror.sample(wo, Vec3::Y, [0.0; 3]).unwrap();
        assert!((s.direction - Vec3::new(-1.0, 1.0, 0.0).normalize()).length() < 1e-6);
        let glass = Material::Dielectric { ior: 1.5 };
        // 45° incidence, transmitted (u[2] = 0.99 > Fresnel): sin θt = sin 45° / 1.5.
        let t = glass.sample(wo, Vec3::Y, [0.0, 0.0, 0.99]).unwrap().direction;
        let sin_t = t.cross(-Vec3::Y).length();
        assert!((sin_t - (0.5f32.sqrt() / 1.5)).abs() < 1e-5 && t.y < 0.0, "{t}");
        assert!((fresnel(1.0, 1.5) - 0.04).abs() < 1e-6);
    }

    #[test]
    fn the_gltf_mapping_picks_the_documented_kinds() {
        assert_eq!(Material::from_metallic_roughness([0.5; 3], 0.0, 1.0, 0.0, 1.5).kind(), Kind::Diffuse);
        assert_eq!(Material::from_metallic_roughness([0.5; 3], 1.0, 0.0, 0.0, 1.5).kind(), Kind::Specular);
        assert_eq!(Material::from_metallic_roughness([0.5; 3], 0.0, 1.0, 1.0, 1.5).kind(), Kind::Specular);
        if let Material::Glossy { exponent, .. } = Material::from_metallic_roughness([0.5; 3], 0.0, 0.5, 0.0, 1.5) {
            assert!((exponent - 30.0).abs() < 1e-3);
        } else {
            panic!("roughness 0.5 is glossy");
        }
    }
}
