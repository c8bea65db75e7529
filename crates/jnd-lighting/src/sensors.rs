//! Illuminance at sensor points: what a lux meter at a point, facing a direction, reads.
//!
//! **Direct** illuminance is computed exactly, not from the mesh ([`crate::direct`]): a
//! shadow ray per point-like light and per image of one in a planar mirror, Lambert's
//! polygon formula times the visible share for area lights.
//!
//! **Indirect** illuminance is a local gather over the mesh solution:
//! `E_i = ∫ L(ω) cos θ dω`, estimated with stratified cosine-weighted rays (`E_i = π · mean L`),
//! where `L` is the luminance of what each ray hits: on a Lambertian surface its direct
//! illuminance recomputed there as a sensor's is (exact, with a few stratified shadow rays
//! per area light) and its indirect illuminance from the mesh, `ρ (E_d + E_i) / π`; on
//! others the mesh's; mirrors followed, emitters excluded at the first hit. A gather rather
//! than the mesh's value at the point because sensors usually float in space (a work plane
//! above a floor) where no mesh vertex is, and because a gather reads the mesh over the whole
//! visible hemisphere, so its error is the mesh's error averaged rather than one vertex's
//! filter noise and blur. Recomputing the direct light where the rays land keeps the mesh's
//! blur of sharp direct light (shadow edges, a spot's reflected beam) out of the reading: on
//! the validation office it halves the mesh's bias against Radiance (0.25 % → 0.12 % mean),
//! at a shadow ray per point-like light and a few per area light, for every gather ray.
//!
//! A reading is RGB; [`Reading::lux`] is its luminous part (luminance `Y` of the RGB
//! illuminance). The `jnd lux` command reads and writes sensors as CSV.

use glam::Vec3;
use jnd_image::{Rgb, luminance};
use jnd_scene::{Ray, Scene};
use rand::RngExt;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use crate::mesh::LightingMesh;
use crate::shading::{DirectLight, Emission, Path, Tracer};

/// A sensor: a position and the unit normal of its sensing surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    /// Position (m).
    pub position: Vec3,
    /// Unit normal.
    pub normal: Vec3,
}

/// What a sensor reads (lux, RGB).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Reading {
    /// Straight from the lights.
    pub direct: Rgb,
    /// After at least one reflection.
    pub indirect: Rgb,
}

impl Reading {
    /// Direct plus indirect luminous illuminance (lux).
    pub fn lux(&self) -> f32 {
        luminance(self.direct) + luminance(self.indirect)
    }
}

/// How sensors are evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSettings {
    /// Shadow rays per area-light triangle (a square number is stratified fully).
    pub area_light_rays: u32,
    /// Gather rays per sensor for the indirect part.
    pub gather_rays: u32,
    /// Seed of the gather streams (one per sensor).
    pub seed: u64,
}

impl Default for SensorSettings {
    fn default() -> Self {
        Self { area_light_rays: 64, gather_rays: 1024, seed: 0 }
    }
}

/// A sensor's reading and its error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorEstimate {
    /// The reading (a mean over replicates, or one solution's).
    pub reading: Reading,
    /// Half-width of the 95 % confidence interval of the total illuminance (lux).
    pub lux_error: f32,
}

/// The largest sensor's 95 % error relative to its reading.
pub fn largest_relative_error(estimates: &[SensorEstimate]) -> f64 {
    estimates.iter().map(|e| f64::from(e.lux_error) / f64::from(e.reading.lux()).max(1e-12)).fold(0.0f64, f64::max)
}

/// The two-sided 95 % quantile of the normal distribution.
const NORMAL_975: f64 = 1.959_964;

/// Reads every sensor: exact direct light, indirect gathered over `mesh`.
pub fn read_sensors(scene: &Scene, mesh: &LightingMesh, sensors: &[Sensor], settings: &SensorSettings) -> Vec<Reading> {
    read_sensors_with_errors(scene, mesh, sensors, settings).into_iter().map(|e| e.reading).collect()
}

/// [`read_sensors`] with each reading's 95 % error as far as one solution can know it: the
/// gather's own, `1.96 σ/√N` of its rays' readings (independent rays' variance, which
/// stratification only lowers). The noise of the photons behind `mesh` is fixed in it and
/// not seen; replicate solutions (the `accuracy` module) see it.
pub fn read_sensors_with_errors(
    scene: &Scene,
    mesh: &LightingMesh,
    sensors: &[Sensor],
    settings: &SensorSettings,
) -> Vec<SensorEstimate> {
    let state = crate::streams::sensor_state(settings.seed);
    sensors
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let mut rng = Pcg64::new(state, i as u128);
            let gathered = gathered_indirect(scene, mesh, s, settings.gather_rays, &mut rng);
            SensorEstimate {
                reading: Reading {
                    direct: direct_illuminance(scene, s, settings.area_light_rays),
                    indirect: gathered.illuminance,
                },
                lux_error: (NORMAL_975 * gathered.variance.sqrt()) as f32,
            }
        })
        .collect()
}

/// A gather's indirect illuminance and the variance of its luminous part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Gathered {
    /// `π · mean L` (lux, RGB).
    pub illuminance: Rgb,
    /// The variance of the mean's luminance (lux²), from the rays' spread.
    pub variance: f64,
}

/// Direct illuminance at a sensor from every light (lux, RGB).
pub fn direct_illuminance(scene: &Scene, sensor: &Sensor, area_light_rays: u32) -> Rgb {
    crate::direct::direct_illuminance_refined(scene, sensor.position, sensor.normal, area_light_rays, area_light_rays).0
}

/// `π · mean L` over stratified cosine-weighted rays, `L` the exact direct light and the
/// mesh's indirect light where each ray lands.
pub(crate) fn gathered_indirect(
    scene: &Scene,
    mesh: &LightingMesh,
    sensor: &Sensor,
    rays: u32,
    rng: &mut Pcg64,
) -> Gathered {
    let side = (rays.max(1) as f32).sqrt().ceil() as u32;
    let origin = sensor.position + scene.bvh().epsilon() * sensor.normal;
    let tracer = Tracer { scene, mesh };
    // Emitters are direct light, which the sensor computes exactly.
    let gather = Path { depth: 8, emission: Emission::LeftOut, direct: DirectLight::Exact, strata: None };
    let mut sum = [0.0f64; 3];
    let mut squares = 0.0f64;
    for i in 0..side {
        for j in 0..side {
            let (r1, r2) =
                ((i as f32 + rng.random::<f32>()) / side as f32, (j as f32 + rng.random::<f32>()) / side as f32);
            let d = jnd_scene::sampling::cosine_hemisphere(sensor.normal, r1, r2);
            let ray = Ray::new(origin, d);
            let seen = tracer.luminance_along(&ray, gather, rng).total();
            for k in 0..3 {
                sum[k] += f64::from(seen[k]);
            }
            squares += (std::f64::consts::PI * f64::from(luminance(seen))).powi(2);
        }
    }
    let count = f64::from(side * side);
    let illuminance = sum.map(|s| (std::f64::consts::PI * s / count) as f32);
    let mean = f64::from(luminance(illuminance));
    let variance = if count > 1.0 { (squares / count - mean * mean).max(0.0) / (count - 1.0) } else { 0.0 };
    Gathered { illuminance, variance }
}
