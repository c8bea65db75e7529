//! The final pass (Myszkowski 2002, §1.4.2): the image ray traced from the camera over the mesh
//! solution, and the illumination-map preview.
//!
//! Every pixel takes `spp` camera rays, stratified over a `⌈√spp⌉`-wide grid of its area
//! and jittered inside each cell. At a diffuse or glossy hit the **direct** light is
//! recomputed for that sample with shadow rays (a fresh point on each area light, the
//! points stratified over the pixel's samples on the same grid, shuffled, so soft shadows
//! converge with the samples), weighted by the BRDF,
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
//! scene; written to EXR as a finite [`jnd_image::MISS_DEPTH`]), `object_id` (the object's
//! index plus one, an object being a mesh instance, 0 for the background), `triangle_id`
//! (the scene triangle's index plus one; ids are exact in f32 below 2²⁴) and `material_id`
//! (the material's index plus one): the item buffer of image-based rendering; and
//! `illuminance`, `direct_illuminance` (lux on the surface the centre ray meets, facing
//! the camera, photometric: what a lux meter laid on that surface would read; in a render
//! the direct part exact by shadow rays as at a sensor and the indirect part the mesh's, in
//! the mesh previews both the mesh's). The same centre ray **unfolded** through planar mirrors
//! (reflected at each, up to `max_depth` of them, none met more obliquely than
//! [`UNFOLD_MIN_COSINE`]) gives `unfolded_depth` and
//! `unfolded_material_id`: on a planar mirror, the distance along the unfolded ray to the
//! surface the mirror shows and that surface's material, elsewhere `depth` and
//! `material_id`. What a planar mirror shows is a virtual scene behind it, a rigid copy of
//! the scene reflected in the mirror's plane, so a point of it moves across the image as
//! the point at that unfolded distance along the centre ray does: image-based rendering
//! warps reflections with it as it warps the rest.
//!
//! With a **final gather** (`final_gather_rays` > 0) the indirect light at a camera hit is
//! not read from the mesh there but gathered from it one bounce away: cosine-weighted rays,
//! stratified over the pixel, whose hits get their direct light by shadow rays and their
//! indirect light from the mesh, those landing within [`GATHER_NEAR_ELEMENTS`] element
//! sizes gathering once more. The mesh's bias at shadow edges, concave edges and contacts,
//! which a converged image would otherwise keep, is averaged away, at the cost of gather
//! rays.
//!
//! The **preview** shades one ray per pixel from the mesh alone, `ρ (E_d + E_i) / π`, with
//! no light sampling: the illumination map, for feedback within a batch of photons.
//!
//! Pixels are rendered in 16 × 16 tiles spread over the threads, each pixel with its own
//! rand_pcg stream `(seed, y · width + x)`, so the image does not depend on the number of
//! threads, and a pixel traced alone ([`render_pixels`]) has the same bits as in the whole
//! image: a walkthrough traces only the pixels image-based rendering cannot derive.

use jnd_image::{GrayImage, Layer, Rgb, RgbImage};
use jnd_scene::{Camera, Hit, Ray, Scene};
use rand::RngExt;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use crate::mesh::LightingMesh;
use crate::shading::{DirectLight, Gather, Luminance, Path, Strata, Tracer};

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
    /// Final-gather rays per camera sample at diffuse and glossy hits (0: indirect light
    /// read from the mesh).
    pub final_gather_rays: u32,
    /// Compute the `illuminance` and `direct_illuminance` layers (shadow rays at every
    /// pixel centre); without them both layers are 0 (a walkthrough shows only the image).
    pub illuminance_layers: bool,
}

impl Default for RenderSettings {
    /// The default view: 512 × 512 pixels, 16 samples per pixel, seed 1, eight
    /// specular or glossy bounces, indirect light read from the mesh, the illuminance
    /// layers computed.
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            samples_per_pixel: 16,
            seed: 1,
            max_depth: 8,
            final_gather_rays: 0,
            illuminance_layers: true,
        }
    }
}

/// Gather rays landing within this many element sizes gather once more.
pub const GATHER_NEAR_ELEMENTS: f32 = 3.0;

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
    /// Object (mesh instance) + 1 at each pixel centre, 0 for none.
    pub object_id: GrayImage,
    /// Scene triangle + 1 at each pixel centre, 0 for none.
    pub triangle_id: GrayImage,
    /// Material + 1 at each pixel centre, 0 for none.
    pub material_id: GrayImage,
    /// Illuminance on the surface seen through each pixel centre (lux; its direct part by
    /// shadow rays in a render, from the mesh in a preview), 0 for none or when not asked for
    /// ([`RenderSettings::illuminance_layers`]).
    pub illuminance: GrayImage,
    /// Its part straight from the lights (lux).
    pub direct_illuminance: GrayImage,
    /// Distance along the centre ray unfolded through planar mirrors to the first surface
    /// that is not one (m); `depth` where the centre does not see a planar mirror.
    pub unfolded_depth: GrayImage,
    /// Material + 1 of that surface, 0 for none; `material_id` where the centre does not
    /// see a planar mirror.
    pub unfolded_material_id: GrayImage,
}

impl Rendering {
    /// The EXR layers `beauty`, `direct`, `indirect`, `depth`, `object_id`, `triangle_id`,
    /// `material_id`, `illuminance`, `direct_illuminance`.
    pub fn into_layers(self) -> Vec<Layer> {
        vec![
            Layer::rgb("beauty", self.beauty),
            Layer::rgb("direct", self.direct),
            Layer::rgb("indirect", self.indirect),
            Layer::gray("depth", self.depth),
            Layer::gray("object_id", self.object_id),
            Layer::gray("triangle_id", self.triangle_id),
            Layer::gray("material_id", self.material_id),
            Layer::gray("illuminance", self.illuminance),
            Layer::gray("direct_illuminance", self.direct_illuminance),
        ]
    }
}

/// One pixel of a rendering.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Pixel {
    light: Luminance,
    /// Distance to the first hit through the pixel centre (m), +∞ for none.
    pub depth: f32,
    /// Object (mesh instance) + 1 at the centre, 0 for none.
    pub object_id: f32,
    /// Scene triangle + 1 at the centre, 0 for none.
    pub triangle_id: f32,
    /// Material + 1 at the centre, 0 for none.
    pub material_id: f32,
    /// Illuminance (lux) and its direct part on the surface the centre ray meets.
    pub illuminance: (f32, f32),
    /// Distance along the centre ray unfolded through planar mirrors (m), `depth` where the
    /// centre does not see a planar mirror.
    pub unfolded_depth: f32,
    /// Material + 1 at the end of the unfolded centre ray, 0 for none.
    pub unfolded_material_id: f32,
}

impl Pixel {
    /// Luminance reaching the camera (cd/m², RGB).
    pub fn beauty(&self) -> Rgb {
        self.light.total()
    }
}

/// Ray traces the image of `scene` seen by `camera` over the solution on `mesh`.
pub fn render(scene: &Scene, mesh: &LightingMesh, camera: &Camera, settings: &RenderSettings) -> Rendering {
    render_with_progress(scene, mesh, camera, settings, &|_, _| {})
}

/// [`render`], calling `progress(done, total)` (in pixel tiles, from any thread) as tiles
/// finish.
pub fn render_with_progress(
    scene: &Scene,
    mesh: &LightingMesh,
    camera: &Camera,
    settings: &RenderSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Rendering {
    tiles(settings.width, settings.height, settings.seed, progress, |x, y, rng| {
        traced_pixel(scene, mesh, camera, settings, x, y, rng)
    })
}

/// The pixels at `indices` (`y · width + x`) of the image [`render`] makes, each with the
/// same bits as there, in the order given.
pub fn render_pixels(
    scene: &Scene,
    mesh: &LightingMesh,
    camera: &Camera,
    settings: &RenderSettings,
    indices: &[usize],
) -> Vec<Pixel> {
    let state = crate::streams::pixel_state(settings.seed);
    indices
        .par_iter()
        .map(|&i| {
            let (x, y) = (i % settings.width, i / settings.width);
            let mut rng = Pcg64::new(state, i as u128);
            traced_pixel(scene, mesh, camera, settings, x, y, &mut rng)
        })
        .collect()
}

fn traced_pixel(
    scene: &Scene,
    mesh: &LightingMesh,
    camera: &Camera,
    settings: &RenderSettings,
    x: usize,
    y: usize,
    rng: &mut Pcg64,
) -> Pixel {
    let spp = settings.samples_per_pixel.max(1) as usize;
    let (w, h) = (settings.width, settings.height);
    let shading = match settings.final_gather_rays {
        0 => DirectLight::Sampled,
        rays => DirectLight::Gathered(Gather { rays, near: GATHER_NEAR_ELEMENTS * mesh.element_size() }),
    };
    // The camera's samples are stratified over the pixel by a near-square grid. The points
    // on the lights are stratified over the same grid, its cells shuffled so that they are
    // not tied to where in the pixel the sample is; so are the gather rays' directions, over
    // all the pixel's gather rays: a pixel's hits lie close together, and its hemisphere is
    // covered evenly.
    let lights = ShuffledGrid::new(spp, rng);
    let (columns, rows) = (lights.columns, lights.rows);
    let gather_rays = settings.final_gather_rays as usize;
    let gather_grid = ShuffledGrid::new(spp * gather_rays, rng);
    let gather: Vec<[f32; 2]> = (0..spp * gather_rays).map(|i| gather_grid.point(i, rng)).collect();
    let tracer = Tracer { scene, mesh };
    let mut sum = Luminance::default();
    for s in 0..spp {
        let (cx, cy) = (s % columns, s / columns);
        let px = x as f32 + (cx as f32 + rng.random::<f32>()) / columns as f32;
        let py = y as f32 + (cy as f32 + rng.random::<f32>()) / rows as f32;
        let ray = camera.ray(px, py, w, h);
        let light = lights.point(s, rng);
        let strata = Strata { light, gather: &gather[s * gather_rays..(s + 1) * gather_rays] };
        let path = Path { strata: Some(strata), ..Path::camera(settings.max_depth, shading) };
        let seen = tracer.luminance_along(&ray, path, rng);
        sum.add_weighted(seen, [1.0; 3]);
    }
    let mut light = Luminance::default();
    light.add_weighted(sum, [1.0 / spp as f32; 3]);
    let ray = camera.ray(x as f32 + 0.5, y as f32 + 0.5, w, h);
    let at = if settings.illuminance_layers { IlluminanceAt::ExactDirect } else { IlluminanceAt::NotAsked };
    centre(scene, mesh, ray, light, settings.max_depth, at)
}

/// A near-square grid of at least `n` cells over the unit square, its cells in random order
/// (Shirley, "Discrepancy as a quality measure for sample distributions", 1991; pbrt's
/// stratified sampler).
struct ShuffledGrid {
    columns: usize,
    rows: usize,
    cells: Vec<usize>,
}

impl ShuffledGrid {
    fn new(n: usize, rng: &mut Pcg64) -> Self {
        let columns = (n as f64).sqrt().ceil() as usize;
        let rows = if columns == 0 { 0 } else { n.div_ceil(columns) };
        let mut cells: Vec<usize> = (0..columns * rows).collect();
        for i in (1..cells.len()).rev() {
            cells.swap(i, rng.random_range(0..=i));
        }
        Self { columns, rows, cells }
    }

    /// A point drawn in the `i`-th cell of the shuffled order.
    fn point(&self, i: usize, rng: &mut Pcg64) -> [f32; 2] {
        let c = self.cells[i];
        [
            ((c % self.columns) as f32 + rng.random::<f32>()) / self.columns as f32,
            ((c / self.columns) as f32 + rng.random::<f32>()) / self.rows as f32,
        ]
    }
}

/// The illumination-map preview: one ray per pixel shaded from the mesh alone.
pub fn render_preview(scene: &Scene, mesh: &LightingMesh, camera: &Camera, width: usize, height: usize) -> Rendering {
    pixel_centres(scene, mesh, camera, width, height, DirectLight::FromMesh)
}

/// The view with the exact direct light at each pixel centre (point-like lights by shadow
/// rays, area lights by Lambert's formula times their visible share, as at a sensor) and the
/// mesh's indirect light: the image that refining the mesh of the direct light tends to.
pub fn render_exact_direct(
    scene: &Scene,
    mesh: &LightingMesh,
    camera: &Camera,
    width: usize,
    height: usize,
) -> Rendering {
    pixel_centres(scene, mesh, camera, width, height, DirectLight::Exact)
}

/// One ray through each pixel's centre, its hit's direct light found as `direct` says.
fn pixel_centres(
    scene: &Scene,
    mesh: &LightingMesh,
    camera: &Camera,
    width: usize,
    height: usize,
    direct: DirectLight,
) -> Rendering {
    tiles(width, height, 0, &|_, _| {}, |x, y, rng| {
        let ray = camera.ray(x as f32 + 0.5, y as f32 + 0.5, width, height);
        let light = Tracer { scene, mesh }.luminance_along(&ray, Path::camera(4, direct), rng);
        centre(scene, mesh, ray, light, 4, IlluminanceAt::Mesh)
    })
}

/// The refinement level of the mesh element seen through each pixel centre (0 for the
/// uniform mesh, one more per split; −1 where the ray leaves the scene): a picture of where
/// the mesh was refined.
pub fn element_levels(scene: &Scene, mesh: &LightingMesh, camera: &Camera, width: usize, height: usize) -> GrayImage {
    let levels: Vec<f32> = (0..width * height)
        .into_par_iter()
        .map(|i| {
            let ray = camera.ray((i % width) as f32 + 0.5, (i / width) as f32 + 0.5, width, height);
            scene.bvh().closest_hit(&ray).map_or(-1.0, |hit| {
                f32::from(mesh.elements()[(mesh.locate(hit.triangle, hit.barycentrics)).index()].level)
            })
        })
        .collect();
    GrayImage::from_pixels(width, height, levels).expect("one level per pixel")
}

/// The pixel of `light` whose centre ray is `ray`, with the item buffers at its first hit
/// (and where it lands through planar mirrors, up to `max_depth` of them).
fn centre(scene: &Scene, mesh: &LightingMesh, ray: Ray, light: Luminance, max_depth: u32, at: IlluminanceAt) -> Pixel {
    let hit = scene.bvh().closest_hit(&ray);
    let illuminance = hit.filter(|_| at != IlluminanceAt::NotAsked).map_or((0.0, 0.0), |h| {
        let e = mesh.illuminance_at(h.triangle, h.barycentrics);
        let direct = match at {
            IlluminanceAt::Mesh | IlluminanceAt::NotAsked => jnd_image::luminance(e.direct),
            IlluminanceAt::ExactDirect => {
                let n = scene.triangles()[h.triangle as usize].geometric_normal();
                let facing = if n.dot(ray.direction) > 0.0 { -n } else { n };
                let p = ray.origin + h.distance * ray.direction;
                let (direct, _) = crate::direct::direct_illuminance_refined(
                    scene,
                    p,
                    facing,
                    ILLUMINANCE_AREA_LIGHT_RAYS,
                    ILLUMINANCE_AREA_LIGHT_RAYS,
                );
                jnd_image::luminance(direct)
            }
        };
        (direct + jnd_image::luminance(e.indirect), direct)
    });
    let material = |h: &Hit| (scene.triangles()[h.triangle as usize].material + 1) as f32;
    let (depth, material_id) = hit.map_or((f32::INFINITY, 0.0), |h| (h.distance, material(&h)));
    let (unfolded_depth, unfolded_material_id) = match hit.and_then(|h| unfold(scene, ray, h, max_depth)) {
        Some((distance, end)) => (distance, end.map_or(0.0, |h| material(&h))),
        None => (depth, material_id),
    };
    Pixel {
        light,
        depth,
        object_id: hit.map_or(0.0, |h| (scene.triangles()[h.triangle as usize].object + 1) as f32),
        triangle_id: hit.map_or(0.0, |h| (h.triangle + 1) as f32),
        material_id,
        illuminance,
        unfolded_depth,
        unfolded_material_id,
    }
}

/// Where the `illuminance` layers' direct part comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum IlluminanceAt {
    /// The mesh's solution (previews: no extra rays).
    Mesh,
    /// Shadow rays at the centre hit, as at a sensor.
    ExactDirect,
    /// Not computed: both layers 0.
    NotAsked,
}

/// Shadow rays per area-light triangle for the `illuminance` layer's direct part.
const ILLUMINANCE_AREA_LIGHT_RAYS: u32 = 16;

/// Mirrors met more obliquely than this (cos θ, about 75.5°) are not unfolded: they squeeze
/// what they show by 1/cos θ across the image, more than image-based rendering can resample
/// from another view, so a walkthrough traces them.
pub const UNFOLD_MIN_COSINE: f32 = 0.25;

/// Follows `ray`, whose first hit is `first`, through the planar mirrors it meets from their
/// front (within [`UNFOLD_MIN_COSINE`]), up to `max_depth` of them: the unfolded distance to the first surface that is not
/// one and that hit (+∞ and `None` where the path leaves the scene). `None` when `first` is
/// not a planar mirror seen from its front, or the path is still in mirrors after
/// `max_depth` or meets one too obliquely.
fn unfold(scene: &Scene, mut ray: Ray, first: Hit, max_depth: u32) -> Option<(f32, Option<Hit>)> {
    let mirrors = scene.planar_mirrors();
    let is_mirror = |ray: &Ray, h: &Hit| {
        mirrors.is_imaging(h.triangle) && -ray.direction.dot(h.geometric_normal) >= UNFOLD_MIN_COSINE
    };
    if !is_mirror(&ray, &first) {
        return None;
    }
    let (mut hit, mut distance) = (first, 0.0);
    for _ in 0..max_depth {
        distance += hit.distance;
        let n = hit.geometric_normal;
        ray = Ray::new(hit.point + scene.bvh().epsilon() * n, ray.direction - 2.0 * ray.direction.dot(n) * n);
        match scene.bvh().closest_hit(&ray) {
            None => return Some((f32::INFINITY, None)),
            Some(next) if is_mirror(&ray, &next) => hit = next,
            Some(next) if mirrors.is_imaging(next.triangle) => return None,
            Some(end) => return Some((distance + end.distance, Some(end))),
        }
    }
    None
}

/// Renders `w × h` pixels in tiles, each pixel with its own random stream.
fn tiles(
    w: usize,
    h: usize,
    seed: u64,
    progress: &(dyn Fn(usize, usize) + Sync),
    pixel: impl Fn(usize, usize, &mut Pcg64) -> Pixel + Sync,
) -> Rendering {
    let (tx, ty) = (w.div_ceil(TILE), h.div_ceil(TILE));
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let state = crate::streams::pixel_state(seed);
    let done: Vec<Vec<Pixel>> = (0..tx * ty)
        .into_par_iter()
        .map(|t| {
            let (x0, y0) = ((t % tx) * TILE, (t / tx) * TILE);
            let mut out = Vec::with_capacity(TILE * TILE);
            for y in y0..(y0 + TILE).min(h) {
                for x in x0..(x0 + TILE).min(w) {
                    let mut rng = Pcg64::new(state, (y * w + x) as u128);
                    out.push(pixel(x, y, &mut rng));
                }
            }
            progress(finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, tx * ty);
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
        object_id: GrayImage::from_fn(w, h, |x, y| grid[y * w + x].object_id),
        triangle_id: GrayImage::from_fn(w, h, |x, y| grid[y * w + x].triangle_id),
        material_id: GrayImage::from_fn(w, h, |x, y| grid[y * w + x].material_id),
        illuminance: GrayImage::from_fn(w, h, |x, y| grid[y * w + x].illuminance.0),
        direct_illuminance: GrayImage::from_fn(w, h, |x, y| grid[y * w + x].illuminance.1),
        unfolded_depth: GrayImage::from_fn(w, h, |x, y| grid[y * w + x].unfolded_depth),
        unfolded_material_id: GrayImage::from_fn(w, h, |x, y| grid[y * w + x].unfolded_material_id),
    }
}
