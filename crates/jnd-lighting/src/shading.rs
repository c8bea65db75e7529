//! What a ray sees: the surface interaction shared by the final pass, the illumination-map
//! preview and the sensors' gather, and the luminance of a surface shaded from the mesh
//! alone.
//!
//! A Lambertian point of diffuse reflectance ρ under mesh illuminance E has luminance
//! `ρ E / π`; perfect mirrors and dielectrics are followed; a glossy lobe is followed by one
//! sampled ray. The mesh is one-sided, so the back of an opaque surface shades black here.

use std::f32::consts::PI;

use glam::Vec3;
use jnd_image::Rgb;
use jnd_scene::{Hit, Kind, Material, Ray, Scene};
use rand::{Rng, RngExt};

use crate::mesh::LightingMesh;

/// Luminance split by where its light came from (cd/m², RGB).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Luminance {
    pub direct: Rgb,
    pub indirect: Rgb,
}

impl Luminance {
    pub fn total(&self) -> Rgb {
        std::array::from_fn(|k| self.direct[k] + self.indirect[k])
    }

    /// Adds `other` weighted per channel.
    pub fn add_weighted(&mut self, other: Luminance, weight: Rgb) {
        for k in 0..3 {
            self.direct[k] += weight[k] * other.direct[k];
            self.indirect[k] += weight[k] * other.indirect[k];
        }
    }
}

/// A ray's closest hit with everything shading needs.
#[derive(Debug, Clone)]
pub(crate) struct Interaction {
    pub hit: Hit,
    /// The material there, textures applied.
    pub material: Material,
    /// Emitted luminance towards the viewer (zero from the back).
    pub emission: Rgb,
    /// `true` when the ray arrives on the side the geometric normal faces.
    pub front: bool,
    /// Shading normal, on the viewer's side.
    pub normal: Vec3,
    /// Geometric normal, on the viewer's side.
    pub geometric: Vec3,
    /// Shading normal on the side the geometric normal faces (a dielectric's outside).
    pub outward: Vec3,
    /// Unit direction to the viewer.
    pub wo: Vec3,
}

impl Interaction {
    /// The closest hit along `ray`.
    pub fn find(scene: &Scene, ray: &Ray) -> Option<Self> {
        let hit = scene.bvh().closest_hit(ray)?;
        let surface = scene.material_of(hit.triangle);
        let (u, v) = hit.barycentrics;
        let material = surface.at(scene.triangles()[hit.triangle as usize].uv(u, v));
        let front = ray.direction.dot(hit.geometric_normal) < 0.0;
        let side = if front { 1.0 } else { -1.0 };
        let geometric = side * hit.geometric_normal;
        let outward =
            if hit.shading_normal.dot(hit.geometric_normal) < 0.0 { -hit.shading_normal } else { hit.shading_normal };
        let normal = side * outward;
        let emission = if front { surface.emission } else { [0.0; 3] };
        Some(Self { hit, material, emission, front, normal, geometric, outward, wo: -ray.direction })
    }

    /// A ray leaving the hit point in unit `direction`, pushed off the surface on the side
    /// it leaves by.
    pub fn spawn(&self, scene: &Scene, direction: Vec3) -> Ray {
        let side = if direction.dot(self.geometric) >= 0.0 { 1.0 } else { -1.0 };
        Ray::new(self.hit.point + side * scene.bvh().epsilon() * self.geometric, direction)
    }

    /// The lobe that is traced rather than taken from the mesh or from light sampling: the
    /// glossy part of a Phong material, or a measured BRDF minus its diffuse part (sampled
    /// cosine-weighted; the weight is then `π (f − k_d/π)`, clamped at zero).
    pub fn sample_glossy(&self, u: [f32; 3]) -> Option<(Vec3, Rgb)> {
        match &self.material {
            Material::Glossy { specular, exponent, .. } => {
                let lobe = Material::Glossy { diffuse: [0.0; 3], specular: *specular, exponent: *exponent };
                let s = lobe.sample(self.wo, self.normal, u)?;
                Some((s.direction, s.weight))
            }
            Material::Measured { diffuse, .. } => {
                let d = jnd_scene::sampling::cosine_hemisphere(self.normal, u[0], u[1]);
                let f = self.material.eval(self.wo, d, self.normal);
                Some((d, std::array::from_fn(|k| (PI * f[k] - diffuse[k]).max(0.0))))
            }
            _ => None,
        }
        .filter(|(d, _)| d.dot(self.geometric) > 0.0)
    }
}

/// The luminance along `ray` shaded from the mesh alone: emission (when `emission` is set;
/// always after a specular bounce), `ρ E / π` from the mesh's direct and indirect parts, and
/// specular and glossy reflections followed up to `depth` more bounces.
pub(crate) fn mesh_luminance(
    scene: &Scene,
    mesh: &LightingMesh,
    ray: &Ray,
    depth: u32,
    emission: bool,
    rng: &mut impl Rng,
) -> Luminance {
    let Some(it) = Interaction::find(scene, ray) else { return Luminance::default() };
    let mut out = Luminance::default();
    if emission {
        out.direct = it.emission;
    }
    if it.material.kind() == Kind::Specular {
        if depth > 0
            && let Some(s) = it.material.sample(it.wo, it.outward, [rng.random(), rng.random(), rng.random()])
        {
            let seen = mesh_luminance(scene, mesh, &it.spawn(scene, s.direction), depth - 1, true, rng);
            out.add_weighted(seen, s.weight);
        }
        return out;
    }
    if !it.front {
        return out;
    }
    let rho = it.material.diffuse_reflectance();
    let e = mesh.illuminance_at(it.hit.triangle, it.hit.barycentrics);
    for k in 0..3 {
        out.direct[k] += rho[k] * e.direct[k] / PI;
        out.indirect[k] += rho[k] * e.indirect[k] / PI;
    }
    if depth > 0
        && let Some((d, w)) = it.sample_glossy([rng.random(), rng.random(), rng.random()])
    {
        let seen = mesh_luminance(scene, mesh, &it.spawn(scene, d), depth - 1, true, rng).total();
        for k in 0..3 {
            out.indirect[k] += w[k] * seen[k];
        }
    }
    out
}
