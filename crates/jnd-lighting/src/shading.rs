//! What a ray sees: the surface interaction and the tracer shared by the final pass, the
//! illumination-map preview and the sensors' gather, which differ only in whether direct
//! light comes from the mesh or from shadow rays.
//!
//! A Lambertian point of diffuse reflectance ρ under mesh illuminance E has luminance
//! `ρ E / π`; perfect mirrors and dielectrics are followed; a glossy lobe is followed by one
//! sampled ray. The mesh is one-sided, so the back of an opaque surface shades black here.

use std::f32::consts::PI;

use glam::Vec3;
use jnd_image::{Rgb, luminance};
use jnd_scene::{Hit, Kind, Material, Ray, Scene};
use rand::{Rng, RngExt};

use crate::lightcuts::{CutSize, Lit, Pick, direct_from_tree};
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
        let uv = scene.triangles()[hit.triangle as usize].uv(u, v);
        let material = surface.at(uv);
        let front = ray.direction.dot(hit.geometric_normal) < 0.0;
        let side = if front { 1.0 } else { -1.0 };
        let geometric = side * hit.geometric_normal;
        let outward =
            if hit.shading_normal.dot(hit.geometric_normal) < 0.0 { -hit.shading_normal } else { hit.shading_normal };
        let normal = side * outward;
        let emission = if front { surface.emission_at(uv) } else { [0.0; 3] };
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

/// A camera sample's stratified points in the unit square for its first diffuse or glossy
/// hit: where on each area light its shadow rays go, and one per final-gather ray, which
/// picks the ray's cosine-weighted direction.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Strata<'a> {
    /// The point on each area light.
    pub light: [f32; 2],
    /// The gather rays' directions (fewer than the rays: the rest drawn at random).
    pub gather: &'a [[f32; 2]],
}

/// How a diffuse or glossy hit finds its light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum DirectLight {
    /// Direct and indirect from the mesh, `ρ (E_d + E_i) / π`: the illumination map
    /// (preview, sensor gathers).
    FromMesh,
    /// Direct recomputed with shadow rays, indirect from the mesh: the final pass.
    Sampled,
    /// At the front of a Lambertian surface, the exact direct illuminance (as at sensors:
    /// point-like lights and their images by shadow rays, area lights by Lambert's formula
    /// times their visible share) and the indirect from the mesh; elsewhere as
    /// [`DirectLight::FromMesh`]: the sensors' gather.
    Exact,
    /// Direct with shadow rays, indirect by a final gather into the mesh (see
    /// [`Tracer::final_gather`]).
    Gathered(Gather),
}

/// A final gather's size: rays per hit, and the distance within which a ray's hit gathers
/// again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Gather {
    /// Gather rays per hit.
    pub rays: u32,
    /// Distance (m) within which a gather ray's hit gathers again instead of reading the
    /// mesh's indirect light.
    pub near: f32,
}

/// What a path carries from one hit to the next: how many bounces it may still take, whether
/// the next hit's emission counts, where its light comes from, and the first diffuse or
/// glossy hit's stratified points.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Path<'a> {
    /// Bounces still allowed after the next hit.
    pub depth: u32,
    /// Whether the next hit's emission is seen (the camera's first hit; always after a
    /// specular bounce) or left out (light sampling or a gather counts it already).
    pub emission: Emission,
    /// Where diffuse and glossy hits find their light.
    pub direct: DirectLight,
    /// A camera sample's share of its pixel's strata; `None` draws the points from the rng.
    pub strata: Option<Strata<'a>>,
}

/// Whether a hit's own emission is part of what a path sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Emission {
    /// Seen.
    Seen,
    /// Left out: counted elsewhere.
    LeftOut,
}

impl Path<'_> {
    /// A camera ray's path: emission seen, `depth` bounces, points drawn from the rng.
    pub fn camera(depth: u32, direct: DirectLight) -> Self {
        Self { depth, emission: Emission::Seen, direct, strata: None }
    }
}

/// The scene and the lighting solution a path reads.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tracer<'a> {
    pub scene: &'a Scene,
    pub mesh: &'a LightingMesh,
}

impl Tracer<'_> {
    /// The luminance along `ray`: emission (when the path sees it), direct light from the
    /// mesh or by shadow rays, `ρ E_i / π` from the mesh, and specular and glossy
    /// reflections followed up to `path.depth` more bounces. What a glossy ray brings back is
    /// indirect; with sampled direct light it leaves out the emitters it hits, which light
    /// sampling has counted. The path's strata, when given, are its first diffuse or glossy
    /// hit's stratified points; otherwise its points are drawn from `rng`.
    pub fn luminance_along(&self, ray: &Ray, path: Path<'_>, rng: &mut impl Rng) -> Luminance {
        let Some(it) = Interaction::find(self.scene, ray) else { return Luminance::default() };
        self.shade(&it, path, rng)
    }

    /// [`Tracer::luminance_along`] from the hit `it` on.
    fn shade(&self, it: &Interaction, path: Path<'_>, rng: &mut impl Rng) -> Luminance {
        let (scene, mesh) = (self.scene, self.mesh);
        let Path { depth, emission, direct, strata } = path;
        let lambertian_front = it.front && matches!(it.material, jnd_scene::Material::Lambertian { .. });
        let direct = if direct == DirectLight::Exact && !lambertian_front { DirectLight::FromMesh } else { direct };
        let mut out = Luminance::default();
        if emission == Emission::Seen {
            out.direct = it.emission;
        }
        if it.material.kind() == Kind::Specular {
            if depth > 0
                && let Some(s) = it.material.sample(it.wo, it.outward, [rng.random(), rng.random(), rng.random()])
            {
                let ray = it.spawn(scene, s.direction);
                let onward = Path { depth: depth - 1, emission: Emission::Seen, direct, strata };
                out.add_weighted(self.luminance_along(&ray, onward, rng), s.weight);
            }
            return out;
        }
        match direct {
            DirectLight::Sampled | DirectLight::Gathered(_) => {
                let d = direct_luminance(scene, it, strata.map(|s| s.light), rng);
                for k in 0..3 {
                    out.direct[k] += d[k];
                }
            }
            DirectLight::Exact => {
                let (e, _) = crate::direct::direct_illuminance_drawn(
                    scene,
                    it.hit.point,
                    it.geometric,
                    EXACT_RAYS.0,
                    EXACT_RAYS.1,
                    rng,
                );
                let rho = it.material.diffuse_reflectance();
                for k in 0..3 {
                    out.direct[k] += rho[k] * e[k] / PI;
                }
            }
            // The mesh knows nothing of a surface's back.
            DirectLight::FromMesh if !it.front => return out,
            DirectLight::FromMesh => {}
        }
        let rho = it.material.diffuse_reflectance();
        match direct {
            DirectLight::Gathered(gather) => {
                let e = self.final_gather(it, gather, strata.map_or(&[], |s| s.gather), depth, rng);
                for k in 0..3 {
                    out.indirect[k] += rho[k] * e[k] / PI;
                }
            }
            _ if it.front => {
                let e = mesh.illuminance_at(it.hit.triangle, it.hit.barycentrics);
                for k in 0..3 {
                    if direct == DirectLight::FromMesh {
                        out.direct[k] += rho[k] * e.direct[k] / PI;
                    }
                    out.indirect[k] += rho[k] * e.indirect[k] / PI;
                }
            }
            _ => {}
        }
        if depth > 0
            && let Some((d, w)) = it.sample_glossy([rng.random(), rng.random(), rng.random()])
        {
            let ray = it.spawn(scene, d);
            // A glossy ray's own hit reads the mesh: one gather per camera sample is enough.
            let onward = Path {
                depth: depth - 1,
                emission: if direct == DirectLight::FromMesh { Emission::Seen } else { Emission::LeftOut },
                direct: if matches!(direct, DirectLight::Gathered(_)) { DirectLight::Sampled } else { direct },
                strata: None,
            };
            let seen = self.luminance_along(&ray, onward, rng).total();
            for k in 0..3 {
                out.indirect[k] += w[k] * seen[k];
            }
        }
        out
    }

    /// The final gather (Jensen 1996, "Global illumination using photon maps"; Christensen,
    /// "Faster photon map global illumination", 1999; the "one bounce of gather rays into the
    /// solution" that Radiance's ambient calculation also makes): the indirect illuminance at
    /// a hit, `E_i = ∫ L(ω) cos θ dω ≈ π · mean L` over `gather.rays` cosine-weighted rays,
    /// `L` the outgoing luminance where each ray lands, emitters left out (light sampling has
    /// counted them) and mirrors followed. At each landing point the direct light is computed
    /// by shadow rays, so the mesh's blurred shadow edges do not show through, and the
    /// indirect light is read from the mesh: its bias (blur at concave edges and contacts,
    /// where its filter reaches across) is seen only through a second bounce and averaged
    /// over the hemisphere. A ray landing nearer than `gather.near`, where that bias would
    /// still show (the floor beside a block, seen from the block's foot), gathers once more
    /// with one ray, up to `depth` times. `strata` give the directions of the first rays.
    fn final_gather(
        &self,
        it: &Interaction,
        gather: Gather,
        strata: &[[f32; 2]],
        depth: u32,
        rng: &mut impl Rng,
    ) -> Rgb {
        let scene = self.scene;
        let mut sum = [0.0f32; 3];
        for i in 0..gather.rays as usize {
            let [u, v] = strata.get(i).copied().unwrap_or_else(|| [rng.random(), rng.random()]);
            let d = jnd_scene::sampling::cosine_hemisphere(it.normal, u, v);
            if d.dot(it.geometric) <= 0.0 {
                continue;
            }
            let Some(hit) = Interaction::find(scene, &it.spawn(scene, d)) else { continue };
            let direct = if hit.hit.distance < gather.near && depth > 0 {
                DirectLight::Gathered(Gather { rays: 1, near: gather.near })
            } else {
                DirectLight::Sampled
            };
            let onward = Path { depth: depth.saturating_sub(1), emission: Emission::LeftOut, direct, strata: None };
            let seen = self.shade(&hit, onward, rng).total();
            for k in 0..3 {
                sum[k] += seen[k];
            }
        }
        sum.map(|s| PI * s / gather.rays.max(1) as f32)
    }
}

/// Shadow rays per area light at a gather hit in [`DirectLight::Exact`], and where it is
/// partly hidden.
const EXACT_RAYS: (u32, u32) = (4, 16);

/// Up to this many lights every light gets a shadow ray per sample; beyond, the sample
/// reads them through a lightcut.
const EVERY_LIGHT_PER_SAMPLE_UP_TO: usize = 16;

/// The final pass's cut: drawn representatives (unbiased), Walter et al.'s 2 %, at most 64
/// nodes (on the theatre's 581 lights, 16 samples per pixel: the noise of a sample that
/// weighs every light, in three quarters of its time; at 16 nodes four times the noise).
const SAMPLE_CUT: CutSize = CutSize { relative_error: 0.02, max_clusters: 64 };

/// `Σ_lights f E⊥ cos θ`, over the lights and their images in planar mirrors, a shadow ray
/// (path) to each. Beyond [`EVERY_LIGHT_PER_SAMPLE_UP_TO`] lights with a position (a theatre's
/// hundreds of downlights, a building's thousand luminaires), those come from a lightcut
/// whose representatives are drawn ([`crate::lightcuts`]): unbiased, and exact where the
/// lights near the point are resolved one by one.
fn direct_luminance(scene: &Scene, it: &Interaction, light_sample: Option<[f32; 2]>, rng: &mut impl Rng) -> Rgb {
    let p = it.hit.point;
    let lights = scene.lights();
    let mirrors = scene.planar_mirrors();
    let tree = scene.light_tree();
    let mut out = [0.0f32; 3];
    // f E⊥ cos θ for a light or image seen along `direction`, when it is in front.
    let reflected = |direction: Vec3, illuminance: Rgb| -> Option<(Rgb, f32)> {
        let cos = it.normal.dot(direction);
        if cos <= 0.0 || direction.dot(it.geometric) <= 0.0 || luminance(illuminance) <= 0.0 {
            return None;
        }
        let f = it.material.eval(it.wo, direction, it.normal);
        Some((std::array::from_fn(|k| f[k] * illuminance[k] * cos), luminance(illuminance) * cos))
    };
    let mut add = |x: Rgb| out = std::array::from_fn(|k| out[k] + x[k]);
    let many = tree.len() > EVERY_LIGHT_PER_SAMPLE_UP_TO;
    let mut point = || light_sample.unwrap_or_else(|| [rng.random(), rng.random()]);
    let from_tree = |light: u32, u: [f32; 2]| {
        let light = &lights[light as usize];
        let s = light.sample_towards(p, u);
        match reflected(s.direction, s.illuminance) {
            Some((value, illuminance)) if scene.reaches(p, it.geometric, &s) => Lit { value, illuminance },
            _ => Lit { value: [0.0; 3], illuminance: 0.0 },
        }
    };
    for light in lights {
        let in_tree = light.bounds().is_some();
        if !(many && in_tree) {
            let s = light.sample_towards(p, point());
            if let Some((c, _)) = reflected(s.direction, s.illuminance)
                && scene.reaches(p, it.geometric, &s)
            {
                add(c);
            }
        }
        mirrors.images(scene, p, light, |image| {
            if let Some((c, _)) = reflected(image.direction, image.illuminance)
                && mirrors.visible(scene, p, it.geometric, &image)
            {
                add(c);
            }
        });
    }
    if many {
        let u = point();
        let mut draw = || rng.random::<f32>();
        add(direct_from_tree(tree, p, it.geometric, SAMPLE_CUT, Pick::Drawn(&mut draw), |j| from_tree(j, u)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use jnd_scene::{Light, SurfaceMaterial, quad};
    use rand_pcg::Pcg64;

    #[test]
    fn choosing_among_many_lights_is_unbiased() {
        // A grey floor under 40 point lights of different intensities and heights.
        let floor = quad(
            Vec3::new(-5.0, 0.0, -5.0),
            Vec3::new(-5.0, 0.0, 5.0),
            Vec3::new(5.0, 0.0, 5.0),
            Vec3::new(5.0, 0.0, -5.0),
            0,
        );
        let grey = SurfaceMaterial::lambertian("floor", [0.5; 3], [0.0; 3]);
        let lights: Vec<Light> = (0..40)
            .map(|i| {
                let a = i as f32 * 0.9;
                let position = Vec3::new(3.0 * a.cos(), 1.0 + (i % 5) as f32, 3.0 * a.sin());
                Light::Point { position, intensity: [10.0 + 5.0 * (i % 7) as f32; 3] }
            })
            .collect();
        // A small roof over the shaded point hides some of them.
        let roof = quad(
            Vec3::new(0.0, 0.8, 0.0),
            Vec3::new(1.5, 0.8, 0.0),
            Vec3::new(1.5, 0.8, 1.5),
            Vec3::new(0.0, 0.8, 1.5),
            0,
        );
        let scene = Scene::new([floor, roof].concat(), vec![grey], lights, Vec::new());
        let ray = Ray::new(Vec3::new(0.5, 0.5, 0.6), Vec3::NEG_Y);
        let it = Interaction::find(&scene, &ray).unwrap();
        // Exact: ρ/π Σ I cos θ / d² over the lights the roof leaves visible.
        let p = it.hit.point;
        let mut hidden = 0;
        let exact: f32 = scene
            .lights()
            .iter()
            .map(|l| {
                let s = l.sample_towards(p, [0.5, 0.5]);
                if scene.bvh().occluded(p, Vec3::Y, s.point) {
                    hidden += 1;
                    return 0.0;
                }
                0.5 / PI * s.illuminance[1] * s.direction.y
            })
            .sum();
        assert!(hidden > 3 && hidden < 30, "{hidden} lights hidden");
        let mut rng = Pcg64::new(7, 1);
        let n = 4000;
        let mean: f32 = (0..n).map(|_| direct_luminance(&scene, &it, None, &mut rng)[1]).sum::<f32>() / n as f32;
        assert!((mean / exact - 1.0).abs() < 0.02, "{mean} vs {exact}");
    }
}
