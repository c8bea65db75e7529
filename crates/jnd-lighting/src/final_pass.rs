//! The final pass (seed §1.4.2): the image ray traced from the camera over the mesh
//! solution, and the illumination-map preview.
//!
//! Every pixel takes `spp` camera rays, stratified over a `⌈√spp⌉`-wide grid of its area
//! and jittered inside each cell. At a diffuse or glossy hit the **direct** light is
//! recomputed for that sample with shadow rays (a fresh point on each area light, so soft
//! shadows converge with the samples), weighted by the BRDF,
//! `L_d = Σ_lights f(ω_o, ω_l) E⊥_l cos θ_l`: one ray per light up to 16 lights, and 16 lights
//! drawn by their unoccluded contribution beyond that. The **indirect** light is read from the mesh,
//! `L_i = ρ_d E_i / π`, the mesh's indirect illuminance interpolated at the hit. Mirrors and
//! dielectrics are traced recursively (their direct and indirect parts carried through
//! unchanged, so a mirror shows what it reflects as it is), and a glossy lobe by one sampled
//! ray per camera sample (distributed ray tracing); what a glossy ray brings back is
//! indirect, and emitters it happens to hit are left out because light sampling has
//! counted them.
//!
//! Layers: `beauty = direct + indirect`, `direct`, `indirect` (cd/m², RGB), and, from one
//! ray through each pixel centre, `depth` (metres along the ray, +∞ where it leaves the
//! scene) and `object_id` (the scene triangle's index plus one, 0 for the background; exact
//! in f32 below 2²⁴ triangles).
//!
//! The **preview** shades one ray per pixel from the mesh alone, `ρ (E_d + E_i) / π`, with
//! no light sampling: the illumination map, for feedback within a batch of photons.
//!
//! Pixels are rendered in 16 × 16 tiles, each with its own rand_pcg stream `(seed, tile)`,
//! so the image does not depend on the number of threads.

use std::f32::consts::PI;

use jnd_image::{GrayImage, Layer, Rgb, RgbImage, luminance};
use jnd_scene::{Camera, Kind, Light, Ray, Scene};
use rand::RngExt;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use crate::mesh::LightingMesh;
use crate::shading::{Interaction, Luminance, mesh_luminance};

const TILE: usize = 16;

/// What to render.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Camera rays per pixel.
    pub samples_per_pixel: u32,
    /// Seed of the pixel streams.
    pub seed: u64,
    /// Specular and glossy bounces followed.
    pub max_depth: u32,
}

/// A rendered image and its auxiliary layers.
#[derive(Debug, Clone)]
pub struct Rendering {
    /// Luminance reaching the camera (cd/m², RGB).
    pub beauty: RgbImage,
    /// Its part straight from the lights.
    pub direct: RgbImage,
    /// Its part after at least one reflection.
    pub indirect: RgbImage,
    /// Distance to the first hit through each pixel centre (m).
    pub depth: GrayImage,
    /// Scene triangle + 1 at each pixel centre, 0 for none.
    pub object_id: GrayImage,
}

impl Rendering {
    /// The EXR layers `beauty`, `direct`, `indirect`, `depth`, `object_id`.
    pub fn into_layers(self) -> Vec<Layer> {
        vec![
            Layer::rgb("beauty", self.beauty),
            Layer::rgb("direct", self.direct),
            Layer::rgb("indirect", self.indirect),
            Layer::gray("depth", self.depth),
            Layer::gray("object_id", self.object_id),
        ]
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Pixel {
    light: Luminance,
    depth: f32,
    id: f32,
}

/// Ray traces the image of `scene` seen by `camera` over the solution on `mesh`.
pub fn render(scene: &Scene, mesh: &LightingMesh, camera: &Camera, settings: &RenderSettings) -> Rendering {
    let spp = settings.samples_per_pixel.max(1);
    let columns = (spp as f32).sqrt().ceil() as u32;
    let rows = spp.div_ceil(columns);
    let (w, h) = (settings.width, settings.height);
    tiles(w, h, settings.seed, |x, y, rng| {
        let mut sum = Luminance::default();
        for s in 0..spp {
            let (cx, cy) = (s % columns, s / columns);
            let px = x as f32 + (cx as f32 + rng.random::<f32>()) / columns as f32;
            let py = y as f32 + (cy as f32 + rng.random::<f32>()) / rows as f32;
            let seen = radiance(scene, mesh, &camera.ray(px, py, w, h), settings.max_depth, true, rng);
            sum.add_weighted(seen, [1.0; 3]);
        }
        let mut light = Luminance::default();
        light.add_weighted(sum, [1.0 / spp as f32; 3]);
        centre(scene, camera, x, y, w, h, light)
    })
}

/// The illumination-map preview: one ray per pixel shaded from the mesh alone.
pub fn render_preview(scene: &Scene, mesh: &LightingMesh, camera: &Camera, width: usize, height: usize) -> Rendering {
    tiles(width, height, 0, |x, y, rng| {
        let ray = camera.ray(x as f32 + 0.5, y as f32 + 0.5, width, height);
        let light = mesh_luminance(scene, mesh, &ray, 4, true, rng);
        centre(scene, camera, x, y, width, height, light)
    })
}

fn centre(scene: &Scene, camera: &Camera, x: usize, y: usize, w: usize, h: usize, light: Luminance) -> Pixel {
    let hit = scene.bvh().closest_hit(&camera.ray(x as f32 + 0.5, y as f32 + 0.5, w, h));
    Pixel { light, depth: hit.map_or(f32::INFINITY, |h| h.distance), id: hit.map_or(0.0, |h| (h.triangle + 1) as f32) }
}

/// Renders `w × h` pixels in tiles, each tile with its own random stream.
fn tiles(w: usize, h: usize, seed: u64, pixel: impl Fn(usize, usize, &mut Pcg64) -> Pixel + Sync) -> Rendering {
    let (tx, ty) = (w.div_ceil(TILE), h.div_ceil(TILE));
    let state = crate::dept::state_of(seed ^ 0x6a09_e667_f3bc_c908);
    let done: Vec<Vec<Pixel>> = (0..tx * ty)
        .into_par_iter()
        .map(|t| {
            let mut rng = Pcg64::new(state, t as u128);
            let (x0, y0) = ((t % tx) * TILE, (t / tx) * TILE);
            let mut out = Vec::with_capacity(TILE * TILE);
            for y in y0..(y0 + TILE).min(h) {
                for x in x0..(x0 + TILE).min(w) {
                    out.push(pixel(x, y, &mut rng));
                }
            }
            out
        })
        .collect();
    let mut grid = vec![Pixel::default(); w * h];
    for (t, tile) in done.into_iter().enumerate() {
        let (x0, y0) = ((t % tx) * TILE, (t / tx) * TILE);
        let width = (x0 + TILE).min(w) - x0;
        for (i, p) in tile.into_iter().enumerate() {
            grid[(y0 + i / width) * w + x0 + i % width] = p;
        }
    }
    let layer = |f: &dyn Fn(&Pixel) -> Rgb| RgbImage::from_fn(w, h, |x, y| f(&grid[y * w + x]));
    Rendering {
        beauty: layer(&|p| p.light.total()),
        direct: layer(&|p| p.light.direct),
        indirect: layer(&|p| p.light.indirect),
        depth: GrayImage::from_fn(w, h, |x, y| grid[y * w + x].depth),
        object_id: GrayImage::from_fn(w, h, |x, y| grid[y * w + x].id),
    }
}

/// The luminance along a camera (or specular) ray: direct light by shadow rays, indirect
/// from the mesh, specular and glossy reflections traced.
fn radiance(scene: &Scene, mesh: &LightingMesh, ray: &Ray, depth: u32, emission: bool, rng: &mut Pcg64) -> Luminance {
    let Some(it) = Interaction::find(scene, ray) else { return Luminance::default() };
    let mut out = Luminance::default();
    if emission {
        out.direct = it.emission;
    }
    if it.material.kind() == Kind::Specular {
        if depth > 0
            && let Some(s) = it.material.sample(it.wo, it.outward, [rng.random(), rng.random(), rng.random()])
        {
            out.add_weighted(radiance(scene, mesh, &it.spawn(scene, s.direction), depth - 1, true, rng), s.weight);
        }
        return out;
    }
    out.direct = add(out.direct, direct_luminance(scene, &it, rng));
    if it.front {
        let rho = it.material.diffuse_reflectance();
        let e = mesh.illuminance_at(it.hit.triangle, it.hit.barycentrics).indirect;
        for k in 0..3 {
            out.indirect[k] += rho[k] * e[k] / PI;
        }
    }
    if depth > 0
        && let Some((d, w)) = it.sample_glossy([rng.random(), rng.random(), rng.random()])
    {
        let seen = radiance(scene, mesh, &it.spawn(scene, d), depth - 1, false, rng).total();
        for k in 0..3 {
            out.indirect[k] += w[k] * seen[k];
        }
    }
    out
}

fn add(a: Rgb, b: Rgb) -> Rgb {
    std::array::from_fn(|k| a[k] + b[k])
}

/// Up to this many lights every light gets a shadow ray per sample; beyond, the sample
/// picks this many of them.
const SHADOW_RAYS_PER_SAMPLE: usize = 16;

/// `Σ_lights f E⊥ cos θ`. With few lights, one shadow ray to each. With many (a theatre's
/// hundreds of downlights), [`SHADOW_RAYS_PER_SAMPLE`] lights drawn with probability
/// proportional to their unoccluded contribution `w_j`, each visible one adding its
/// contribution divided by `K p_j`: unbiased, and exact but for visibility when the
/// occlusion is uniform.
fn direct_luminance(scene: &Scene, it: &Interaction, rng: &mut Pcg64) -> Rgb {
    let p = it.hit.point;
    let lights = scene.lights();
    let mut candidates = Vec::with_capacity(lights.len());
    for (j, light) in lights.iter().enumerate() {
        let s = light.sample_towards(p, [rng.random(), rng.random()]);
        let cos = it.normal.dot(s.direction);
        if cos <= 0.0 || s.direction.dot(it.geometric) <= 0.0 || luminance(s.illuminance) <= 0.0 {
            continue;
        }
        let f = it.material.eval(it.wo, s.direction, it.normal);
        let contribution: Rgb = std::array::from_fn(|k| f[k] * s.illuminance[k] * cos);
        let weight = luminance(contribution);
        if weight > 0.0 {
            candidates.push((j, s, contribution, weight));
        }
    }
    let visible = |j: usize, s: &jnd_scene::LightSample| match lights[j] {
        Light::Directional { .. } => !scene.bvh().occluded_towards(p, it.geometric, s.direction, far(scene, p)),
        _ => !scene.bvh().occluded(p, it.geometric, s.point),
    };
    let mut out = [0.0f32; 3];
    if candidates.len() <= SHADOW_RAYS_PER_SAMPLE {
        for (j, s, c, _) in &candidates {
            if visible(*j, s) {
                out = add(out, *c);
            }
        }
        return out;
    }
    let total: f32 = candidates.iter().map(|c| c.3).sum();
    for _ in 0..SHADOW_RAYS_PER_SAMPLE {
        let mut target = rng.random::<f32>() * total;
        let pick = candidates
            .iter()
            .position(|c| {
                target -= c.3;
                target < 0.0
            })
            .unwrap_or(candidates.len() - 1);
        let (j, s, c, w) = &candidates[pick];
        if visible(*j, s) {
            let scale = total / (w * SHADOW_RAYS_PER_SAMPLE as f32);
            out = add(out, c.map(|x| x * scale));
        }
    }
    out
}

/// A distance from `p` beyond everything in the scene (m).
pub(crate) fn far(scene: &Scene, p: glam::Vec3) -> f32 {
    let b = scene.bounds();
    2.0 * b.size().length() + p.distance(b.centre()) + 1.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use jnd_scene::{Material, SurfaceMaterial, quad};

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
        let grey = SurfaceMaterial {
            name: "floor".into(),
            material: Material::Lambertian { reflectance: [0.5; 3] },
            emission: [0.0; 3],
            base_colour_texture: None,
        };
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
        let mean: f32 = (0..n).map(|_| direct_luminance(&scene, &it, &mut rng)[1]).sum::<f32>() / n as f32;
        assert!((mean / exact - 1.0).abs() < 0.02, "{mean} vs {exact}");
    }
}
