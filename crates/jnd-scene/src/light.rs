//! Light sources in photometric units.
//!
//! - [`Light::Point`], [`Light::Spot`]: KHR_lights_punctual, intensity in candela; the
//!   spot's angular falloff is the extension's: with `s = 1 / (cos θ_inner − cos θ_outer)`,
//!   attenuation `clamp((cos θ − cos θ_outer) · s, 0, 1)²`.
//! - [`Light::Directional`]: illuminance in lux on a surface facing it.
//! - [`Light::Area`]: an emissive triangle of luminance L (cd/m²), Lambertian, emitting on
//!   the side its normal faces.
//! - [`Light::Goniometric`]: a point light whose intensity follows an IES diagram.
//!
//! glTF gives a light colour and an intensity. As the Khronos clarification of
//! KHR_lights_punctual says (KhronosGroup/glTF#2215), the intensity is what the light would
//! emit were it pure white, and `color` (clamped to [0, 1]) multiplies it per channel: a
//! pure blue light of 100 cd has 7.22 cd of luminous intensity. EXT_lights_ies's `color`
//! works the same way.
//!
//! Every light reports its flux (lm), samples a point on itself as seen from a receiver (for
//! shadow rays), and emits photons distributed like its flux.

use std::f32::consts::PI;
use std::sync::Arc;

use glam::{Mat3, Vec3};
use jnd_image::{Rgb, luminance};

use crate::ies::IesProfile;
use crate::sampling::{frame, uniform_cone, uniform_sphere};
use crate::{Triangle, scale};

/// A light source.
#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// Isotropic point light.
    Point {
        /// Position (m).
        position: Vec3,
        /// Luminous intensity (cd) per colour channel.
        intensity: Rgb,
    },
    /// Spot light.
    Spot {
        /// Position (m).
        position: Vec3,
        /// Unit axis of the cone.
        direction: Vec3,
        /// Luminous intensity on the axis (cd) per channel.
        intensity: Rgb,
        /// Cosine of the inner cone angle.
        cos_inner: f32,
        /// Cosine of the outer cone angle.
        cos_outer: f32,
    },
    /// Light from infinitely far away.
    Directional {
        /// Unit direction the light travels in.
        direction: Vec3,
        /// Illuminance (lux) on a surface facing the light, per channel.
        illuminance: Rgb,
    },
    /// Emissive triangle.
    Area {
        /// The scene triangle it is.
        triangle: u32,
        /// Corners (m).
        vertices: [Vec3; 3],
        /// Luminance (cd/m²) per channel.
        luminance: Rgb,
    },
    /// Point light with an IES intensity distribution.
    Goniometric {
        /// Position (m).
        position: Vec3,
        /// Local-to-world rotation (the profile's nadir is local −Z, C = 0° along local +X).
        orientation: Mat3,
        /// The diagram.
        profile: Arc<IesProfile>,
        /// The file's colour times its multiplier.
        tint: Rgb,
    },
}

/// A point on a light as seen from a receiver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightSample {
    /// The point on the light (for directional lights, far along `direction`).
    pub point: Vec3,
    /// Unit direction from the receiver to the light.
    pub direction: Vec3,
    /// Distance to the light (m); infinite for directional lights.
    pub distance: f32,
    /// Unbiased estimate of the illuminance (lux) the light gives the receiver on a surface
    /// perpendicular to `direction`; multiply by the receiver's cos θ. Zero when the light
    /// faces away.
    pub illuminance: Rgb,
}

/// The sphere a scene fits in: photons from a light at infinity enter through its disc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extent {
    /// Its centre (m).
    pub centre: Vec3,
    /// Its radius (m).
    pub radius: f32,
}

/// A photon leaving a light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Photon {
    /// Where it starts (m).
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
    /// Its share of the light's flux (lm per colour channel) if it is the only photon;
    /// divide by the number of photons shot.
    pub flux: Rgb,
}

/// A uniform point on an emissive triangle, its unit normal and its area.
fn area_sample(vertices: &[Vec3; 3], r1: f32, r2: f32) -> (Vec3, Vec3, f32) {
    let t = Triangle::flat(*vertices, 0);
    (t.sample_uniform(r1, r2), t.geometric_normal(), t.area())
}

/// The KHR_lights_punctual spot attenuation for `cos_theta` off the axis.
pub fn spot_attenuation(cos_theta: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    let s = 1.0 / (cos_inner - cos_outer).max(1e-3);
    ((cos_theta - cos_outer) * s).clamp(0.0, 1.0).powi(2)
}

/// A light's colour as glTF defines it: each channel clamped to [0, 1] (NaN as 0).
pub fn light_colour(colour: Rgb) -> Rgb {
    colour.map(|c| if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) })
}

impl Light {
    /// Total luminous flux (lm); `None` for directional lights, whose flux depends on the
    /// area they fall on.
    pub fn flux(&self) -> Option<f64> {
        let y = |c: &Rgb| f64::from(luminance(*c));
        match self {
            Self::Point { intensity, .. } => Some(4.0 * std::f64::consts::PI * y(intensity)),
            Self::Spot { intensity, cos_inner, cos_outer, .. } => {
                // ∫ att dω = 2π [(1 − cos_i) + (cos_i − cos_o)/3] for the quadratic ramp in cos θ.
                let (ci, co) = (f64::from(*cos_inner), f64::from(*cos_outer));
                let ramp = (ci - co).max(1e-3);
                Some(2.0 * std::f64::consts::PI * y(intensity) * ((1.0 - ci) + ramp / 3.0))
            }
            Self::Directional { .. } => None,
            Self::Area { vertices, luminance: l, .. } => {
                Some(std::f64::consts::PI * y(l) * f64::from(Triangle::flat(*vertices, 0).area()))
            }
            Self::Goniometric { profile, tint, .. } => Some(profile.flux() * y(tint)),
        }
    }

    /// The box the light shines from: its position, or its triangle's box; `None` for a
    /// directional light.
    pub fn bounds(&self) -> Option<crate::Bounds> {
        match self {
            Self::Point { position, .. } | Self::Spot { position, .. } | Self::Goniometric { position, .. } => {
                Some(crate::Bounds { min: *position, max: *position })
            }
            Self::Area { vertices, .. } => crate::Bounds::around(*vertices),
            Self::Directional { .. } => None,
        }
    }

    /// The largest luminous intensity (cd, luminance) in any direction: the axial
    /// intensity of a point or spot light, an IES profile's largest candela times its tint,
    /// `L A` (along the normal) for a Lambertian triangle; 0 for a directional light.
    pub fn max_intensity(&self) -> f32 {
        match self {
            Self::Point { intensity, .. } | Self::Spot { intensity, .. } => luminance(*intensity),
            Self::Goniometric { profile, tint, .. } => profile.max_candela() as f32 * luminance(*tint),
            Self::Area { vertices, luminance: l, .. } => luminance(*l) * Triangle::flat(*vertices, 0).area(),
            Self::Directional { .. } => 0.0,
        }
    }

    /// Luminous intensity (cd per channel) of a point light towards unit `d`.
    pub(crate) fn intensity_towards(&self, d: Vec3) -> Rgb {
        match self {
            Self::Point { intensity, .. } => *intensity,
            Self::Spot { direction, intensity, cos_inner, cos_outer, .. } => {
                scale(*intensity, spot_attenuation(direction.dot(d), *cos_inner, *cos_outer))
            }
            Self::Goniometric { orientation, profile, tint, .. } => {
                let local = orientation.transpose() * d;
                scale(*tint, profile.candela_towards(local) as f32)
            }
            Self::Directional { .. } | Self::Area { .. } => [0.0; 3],
        }
    }

    /// A point on the light for the receiver at `p`, from two uniform numbers: the shadow
    /// ray's target and the illuminance it carries.
    pub fn sample_towards(&self, p: Vec3, u: [f32; 2]) -> LightSample {
        match self {
            Self::Point { position, .. } | Self::Spot { position, .. } | Self::Goniometric { position, .. } => {
                let to = *position - p;
                let d2 = to.length_squared().max(1e-12);
                let distance = d2.sqrt();
                let direction = to / distance;
                let illuminance = scale(self.intensity_towards(-direction), 1.0 / d2);
                LightSample { point: *position, direction, distance, illuminance }
            }
            Self::Directional { direction, illuminance } => LightSample {
                point: p - 1e9 * *direction,
                direction: -*direction,
                distance: f32::INFINITY,
                illuminance: *illuminance,
            },
            Self::Area { vertices, luminance: l, .. } => {
                let (q, n, area) = area_sample(vertices, u[0], u[1]);
                let to = q - p;
                let d2 = to.length_squared().max(1e-12);
                let distance = d2.sqrt();
                let direction = to / distance;
                // E⊥ = L cos θ_light A / d² for a uniform point on the triangle.
                let cos_l = (-direction).dot(n).max(0.0);
                LightSample { point: q, direction, distance, illuminance: scale(*l, cos_l * area / d2) }
            }
        }
    }

    /// The luminous flux (lm) its photons carry into a scene of `extent`: its own, or for a
    /// directional light what falls on the extent's disc across its direction.
    pub fn photon_flux(&self, extent: &Extent) -> f64 {
        match self {
            Self::Directional { illuminance, .. } => {
                f64::from(luminance(*illuminance)) * std::f64::consts::PI * f64::from(extent.radius).powi(2)
            }
            other => other.flux().unwrap_or(0.0),
        }
    }

    /// A photon into a scene of `extent` from four uniform numbers, distributed like the
    /// light's flux; a directional light's leave a disc across its direction, covering the
    /// extent from outside it.
    pub fn emit(&self, extent: &Extent, u: [f32; 4]) -> Option<Photon> {
        match self {
            Self::Point { position, intensity } => Some(Photon {
                origin: *position,
                direction: uniform_sphere(u[0], u[1]),
                flux: scale(*intensity, 4.0 * PI),
            }),
            Self::Spot { position, direction, intensity, cos_inner, cos_outer } => {
                let d = uniform_cone(*direction, *cos_outer, u[0], u[1]);
                let solid_angle = 2.0 * PI * (1.0 - cos_outer);
                let att = spot_attenuation(direction.dot(d), *cos_inner, *cos_outer);
                Some(Photon { origin: *position, direction: d, flux: scale(*intensity, att * solid_angle) })
            }
            Self::Goniometric { position, orientation, profile, tint } => {
                let (local, flux) = profile.sample_direction([u[0], u[1], u[2]]);
                Some(Photon {
                    origin: *position,
                    direction: (*orientation * local).normalize(),
                    flux: scale(*tint, flux as f32),
                })
            }
            Self::Area { vertices, luminance: l, .. } => {
                let (origin, n, area) = area_sample(vertices, u[0], u[1]);
                let (t, b) = frame(n);
                let phi = 2.0 * PI * u[2];
                let r = u[3].sqrt();
                let direction = (r * phi.cos() * t + r * phi.sin() * b + (1.0 - u[3]).max(0.0).sqrt() * n).normalize();
                Some(Photon { origin, direction, flux: scale(*l, PI * area) })
            }
            Self::Directional { direction, illuminance } => {
                let (t, b) = frame(*direction);
                let r = extent.radius * u[0].sqrt();
                let phi = 2.0 * PI * u[1];
                let origin = extent.centre - 2.0 * extent.radius * *direction + r * (phi.cos() * t + phi.sin() * b);
                let area = PI * extent.radius * extent.radius;
                Some(Photon { origin, direction: *direction, flux: illuminance.map(|e| e * area) })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_lights_flux_is_four_pi_intensity_and_its_illuminance_inverse_square() {
        let l = Light::Point { position: Vec3::ZERO, intensity: [100.0; 3] };
        assert!((l.flux().unwrap() - 400.0 * std::f64::consts::PI).abs() < 1e-6);
        let s = l.sample_towards(Vec3::new(0.0, -2.0, 0.0), [0.5, 0.5]);
        assert!((s.illuminance[1] - 25.0).abs() < 1e-5 && (s.distance - 2.0).abs() < 1e-6);
    }

    #[test]
    fn the_spot_falloff_is_the_extensions() {
        let (ci, co) = (20f32.to_radians().cos(), 40f32.to_radians().cos());
        assert_eq!(spot_attenuation(1.0, ci, co), 1.0);
        assert_eq!(spot_attenuation(ci, ci, co), 1.0);
        assert_eq!(spot_attenuation(co, ci, co), 0.0);
        let mid = 0.5 * (ci + co);
        assert!((spot_attenuation(mid, ci, co) - 0.25).abs() < 1e-6);
        // The flux formula against a numerical integral of the falloff.
        let l = Light::Spot {
            position: Vec3::ZERO,
            direction: Vec3::NEG_Y,
            intensity: [50.0; 3],
            cos_inner: ci,
            cos_outer: co,
        };
        let n = 100_000;
        let numeric: f64 = (0..n)
            .map(|i| {
                let c = -1.0 + 2.0 * (i as f64 + 0.5) / n as f64;
                f64::from(spot_attenuation(c as f32, ci, co)) * 2.0 / n as f64
            })
            .sum::<f64>()
            * 2.0
            * std::f64::consts::PI
            * 50.0;
        assert!((l.flux().unwrap() - numeric).abs() / numeric < 1e-3, "{} vs {numeric}", l.flux().unwrap());
    }

    #[test]
    fn a_directional_lights_photons_cross_the_extent_from_outside_carrying_its_flux() {
        let extent = Extent { centre: Vec3::new(1.0, 2.0, 3.0), radius: 2.0 };
        let direction = Vec3::new(0.3, -1.0, 0.2).normalize();
        let light = Light::Directional { direction, illuminance: [50.0; 3] };
        // E · π r² falls on the disc across the light's direction.
        let expected = 50.0 * std::f64::consts::PI * 4.0;
        assert!((light.photon_flux(&extent) - expected).abs() < 1e-6 * expected);
        let k = 32;
        let mut sum = 0.0;
        for i in 0..k {
            for j in 0..k {
                let u = [(i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32, 0.0, 0.0];
                let photon = light.emit(&extent, u).unwrap();
                assert_eq!(photon.direction, direction);
                let from_centre = photon.origin - extent.centre;
                assert!(from_centre.length() > extent.radius, "{photon:?} starts inside the extent");
                let miss = (from_centre - from_centre.dot(direction) * direction).length();
                assert!(miss <= extent.radius * (1.0 + 1e-5), "{photon:?} passes {miss} m from the centre");
                sum += f64::from(luminance(photon.flux));
            }
        }
        let mean = sum / (k * k) as f64;
        assert!((mean - expected).abs() < 1e-4 * expected, "{mean} vs {expected}");
    }

    #[test]
    fn photons_carry_the_flux_on_average() {
        let lights = [
            Light::Point { position: Vec3::ZERO, intensity: [10.0; 3] },
            Light::Spot {
                position: Vec3::ZERO,
                direction: Vec3::X,
                intensity: [10.0; 3],
                cos_inner: 0.9,
                cos_outer: 0.7,
            },
            Light::Area { triangle: 0, vertices: [Vec3::ZERO, Vec3::X, Vec3::Z], luminance: [1000.0; 3] },
        ];
        let extent = Extent { centre: Vec3::ZERO, radius: 3.0 };
        for l in lights {
            let k = 64;
            let mut sum = 0.0;
            for i in 0..k {
                for j in 0..k {
                    let u = [(i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32, 0.3, 0.6];
                    sum += f64::from(luminance(l.emit(&extent, u).unwrap().flux));
                }
            }
            let mean = sum / (k * k) as f64;
            let flux = l.flux().unwrap();
            assert!((mean - flux).abs() / flux < 0.01, "{l:?}: {mean} vs {flux}");
        }
    }

    #[test]
    fn an_area_light_seen_head_on_from_far_is_a_point_of_intensity_la() {
        let l =
            Light::Area { triangle: 0, vertices: [Vec3::ZERO, Vec3::X * 0.01, Vec3::Z * 0.01], luminance: [2e4; 3] };
        // Normal is −Y (right-hand rule over X then Z); receiver below at 5 m.
        let s = l.sample_towards(Vec3::new(0.0, -5.0, 0.0), [0.3, 0.3]);
        let expect = 2e4 * 0.5 * 0.01 * 0.01 / 25.0;
        assert!((s.illuminance[0] - expect).abs() / expect < 1e-3, "{:?}", s.illuminance);
    }
}
