//! DEPT: density-estimation photon tracing onto the lighting mesh (Myszkowski 2002, §1.4.1; Walter,
//! Hubbard, Shirley and Greenberg 1997; Volevich, Myszkowski, Khodulev and Kopylov 2000).
//!
//! Photons leave every light in proportion to its luminous flux (light `j` is chosen with
//! probability `p_j = Φ_j / Φ`, and its own [`jnd_scene::Light::emit`] distributes them like
//! its flux, goniometric diagrams included), so each of the `N` photons of a batch carries
//! `Φ / N` lumens. At every surface a photon reaches from the front, its flux is added to the
//! bucket of the mesh element it lands in: the **DDEPT** bucket when it comes straight from a
//! light, the **IDEPT** bucket after at least one reflection or transmission. It then
//! scatters by its material's sampling (diffuse, mirror, glossy, dielectric) and survives
//! Russian roulette with probability `q = min(1, max_k w_k)` of its scattering weight `w`
//! (the reflectance, for a Lambertian surface), its flux multiplied by `w / q`. A photon
//! reaching the back of an opaque surface is absorbed there: the mesh is one-sided.
//!
//! Batches are independent estimates. After every batch the buckets hold the mean over
//! batches, and the vertices the [filtered density estimate](crate::density) of them: after
//! every batch when called directly ([`Dept::run_batch`]), at the pace
//! [`PHOTONS_PER_VERTEX_ESTIMATE`] sets when run by a solver (which ends the run with an
//! estimate over every batch), so the mesh is always a valid solution. The variance of every bucket comes from the spread between
//! batches, and with it the RMS error of the indirect solution (the energy stopping test of
//! Myszkowski 2002, §1.4.3).
//!
//! Determinism: a batch is traced in chunks of [`CHUNK_PHOTONS`], each with its own
//! rand_pcg stream `(seed, batch · 2²⁰ + chunk)`; deposits are merged in chunk order. The
//! result does not depend on the number of threads; it depends on time only through how
//! many batches a time budget allows.

use std::sync::Arc;

use jnd_image::{Rgb, luminance};
use jnd_scene::{Extent, Light, Material, Photon, Ray, Scene};
use rand::RngExt;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use crate::LightingError;
use crate::density::{Bucket, DensityFilter, ElementBuckets, Fit, Neighbourhoods};
use crate::ids::{ElementId, VertexId};
use crate::mesh::{Estimate, LightingMesh, Split};
use crate::method::{Components, LightingMethod, MethodMesh, PhotonTracing, StepReport};

/// Photons per random stream.
pub const CHUNK_PHOTONS: u32 = 4096;

/// Elements per photon of a batch, at least: a batch's sums are a pass over every element,
/// so a mesh of millions of elements gets batches large enough for tracing to take most of
/// the time.
pub const ELEMENTS_PER_PHOTON: usize = 32;

/// Photons traced per mesh vertex before a solver's run estimates the vertices again. On a
/// floor of a million triangles one vertex's estimate costs about a tenth of a photon's
/// tracing, so the estimate then takes at most about a fifth of the photon time; a mesh of
/// up to 131 072 vertices (every bundled scene) is estimated after every batch of 2¹⁶. The
/// cadence counts photons, not seconds, so a run's bits do not depend on the clock.
pub const PHOTONS_PER_VERTEX_ESTIMATE: f64 = 0.5;

/// Parameters of the photon tracer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeptConfig {
    /// Seed of all random streams.
    pub seed: u64,
    /// Photons per batch.
    pub photons_per_batch: u32,
    /// Bounces after which a photon is dropped (a safety net for mirror enclosures; Russian
    /// roulette ends paths long before it in any absorbing scene).
    pub max_bounces: u32,
    /// The density-estimation filter.
    pub filter: DensityFilter,
}

impl DeptConfig {
    /// Defaults for a mesh: 2¹⁶ photons per batch, or one per [`ELEMENTS_PER_PHOTON`]
    /// elements in multiples of 2¹⁶ on a larger mesh; 100 bounces; the mesh's default filter.
    pub fn for_mesh(mesh: &LightingMesh, seed: u64) -> Self {
        let photons = (mesh.elements().len() / ELEMENTS_PER_PHOTON).next_multiple_of(1 << 16).max(1 << 16);
        Self {
            seed,
            photons_per_batch: photons.min(1 << 24) as u32,
            max_bounces: 100,
            filter: DensityFilter::for_element_size(mesh.element_size()),
        }
    }
}

/// What one batch deposited: per element, direct and indirect buckets apart.
#[derive(Debug, Clone, PartialEq)]
pub struct TracedBatch {
    /// The batch's number in its run.
    pub index: u64,
    /// Rays it cast.
    pub rays: u64,
    /// Direct buckets, by element.
    pub direct: Vec<BucketSum>,
    /// Indirect buckets, by element.
    pub indirect: Vec<BucketSum>,
}

/// One element's bucket in one batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BucketSum {
    /// The element.
    pub element: ElementId,
    /// The photons' flux, summed in the order they were traced (lm, RGB).
    pub flux: [f64; 3],
    /// How many photons.
    pub photons: u64,
}

/// Per-element sums over batches of one kind of bucket.
#[derive(Debug, Clone, Default)]
struct Accumulator {
    sum: Vec<[f64; 3]>,
    sum_sq: Vec<f64>,
    photons: Vec<u64>,
    batch: Vec<[f64; 3]>,
    batch_photons: Vec<u64>,
}

impl Accumulator {
    fn new(elements: usize) -> Self {
        Self {
            sum: vec![[0.0; 3]; elements],
            sum_sq: vec![0.0; elements],
            photons: vec![0; elements],
            batch: vec![[0.0; 3]; elements],
            batch_photons: vec![0; elements],
        }
    }

    fn add(&mut self, element: ElementId, flux: Rgb) {
        let e = element.index();
        for (b, f) in self.batch[e].iter_mut().zip(flux) {
            *b += f64::from(f);
        }
        self.batch_photons[e] += 1;
    }

    /// An accumulator for one batch's deposits only.
    fn one_batch(elements: usize) -> Self {
        Self { batch: vec![[0.0; 3]; elements], batch_photons: vec![0; elements], ..Self::default() }
    }

    /// The current batch's sums, element by element where it deposited.
    fn batch_sums(&self) -> Vec<BucketSum> {
        (0..self.batch.len())
            .filter(|&e| self.batch_photons[e] > 0)
            .map(|e| BucketSum {
                element: ElementId::from_index(e),
                flux: self.batch[e],
                photons: self.batch_photons[e],
            })
            .collect()
    }

    /// Makes `sums` the current batch (it was empty).
    fn set_batch(&mut self, sums: &[BucketSum]) {
        for s in sums {
            let e = s.element.index();
            self.batch[e] = s.flux;
            self.batch_photons[e] = s.photons;
        }
    }

    /// Folds the current batch into the sums.
    fn close_batch(&mut self) {
        self.sum
            .par_iter_mut()
            .zip(&mut self.sum_sq)
            .zip(&mut self.photons)
            .zip(&mut self.batch)
            .zip(&mut self.batch_photons)
            .for_each(|((((sum, sum_sq), photons), batch), batch_photons)| {
                let b = std::mem::take(batch);
                for k in 0..3 {
                    sum[k] += b[k];
                }
                let y = f64::from(luminance(b.map(|x| x as f32)));
                *sum_sq += y * y;
                *photons += std::mem::take(batch_photons);
            });
    }

    /// Gives each new child a share of its parent's sums in proportion to its area (the
    /// photons spread evenly over the parent), and empties the parent, which no longer
    /// receives photons.
    fn follow_splits(&mut self, mesh: &LightingMesh, splits: &[Split]) {
        let n = mesh.elements().len();
        self.sum.resize(n, [0.0; 3]);
        self.sum_sq.resize(n, 0.0);
        self.photons.resize(n, 0);
        self.batch.resize(n, [0.0; 3]);
        self.batch_photons.resize(n, 0);
        for split in splits {
            let p = split.parent.index();
            let parent_area = f64::from(mesh.elements()[p].area).max(f64::MIN_POSITIVE);
            let (sum, sum_sq, photons) = (self.sum[p], self.sum_sq[p], self.photons[p]);
            let mut given = 0;
            for (k, &c) in split.children.iter().enumerate() {
                let share = f64::from(mesh.elements()[c.index()].area) / parent_area;
                let c = c.index();
                self.sum[c] = sum.map(|x| x * share);
                self.sum_sq[c] = sum_sq * share * share;
                // Whole photons, the remainder to the last child, so the count is kept.
                let count = if k == 3 { photons - given } else { (photons as f64 * share).round() as u64 };
                let count = count.min(photons - given);
                self.photons[c] = count;
                given += count;
            }
            self.sum[p] = [0.0; 3];
            self.sum_sq[p] = 0.0;
            self.photons[p] = 0;
        }
    }
}

/// An accumulator's buckets after `batches` batches: the mean flux per batch and the
/// variance of that mean, per element.
struct Means<'a> {
    accumulator: &'a Accumulator,
    batches: u64,
}

impl ElementBuckets for Means<'_> {
    fn bucket(&self, e: usize) -> Bucket {
        let (batches, b) = (self.batches, self.batches.max(1) as f64);
        let (sum, sum_sq) = (self.accumulator.sum[e], self.accumulator.sum_sq[e]);
        let variance = if batches < 2 {
            0.0
        } else {
            let m = f64::from(luminance(sum.map(|x| (x / b) as f32)));
            ((sum_sq / b - m * m).max(0.0) * b / (b - 1.0)) / b
        };
        Bucket { flux: sum.map(|x| x / b), variance, photons: self.accumulator.photons[e] }
    }
}

/// The lights photons leave from, with their selection probabilities.
#[derive(Debug, Clone)]
struct Emitters {
    lights: Vec<(usize, f64)>,
    cdf: Vec<f64>,
    total: f64,
    extent: Extent,
}

/// Whether any light in `scene` emits.
pub(crate) fn emits(scene: &Scene) -> bool {
    Emitters::new(scene).is_ok()
}

impl Emitters {
    fn new(scene: &Scene) -> Result<Self, LightingError> {
        let extent = scene.extent();
        let mut lights = Vec::new();
        for (i, light) in scene.lights().iter().enumerate() {
            let flux = light.photon_flux(&extent);
            if flux > 0.0 && flux.is_finite() {
                lights.push((i, flux));
            }
        }
        if lights.is_empty() {
            return Err(LightingError::NoLights);
        }
        let mut cdf = Vec::with_capacity(lights.len());
        let mut acc = 0.0;
        for &(_, f) in &lights {
            acc += f;
            cdf.push(acc);
        }
        Ok(Self { lights, cdf, total: acc, extent })
    }

    /// A photon carrying `1/p_j` times its light's flux, from five uniform numbers, and
    /// whether its light is point-like (has images in planar mirrors).
    fn emit(&self, scene: &Scene, u: [f32; 5]) -> Option<(Photon, bool)> {
        let target = f64::from(u[0]) * self.total;
        let pick = self.cdf.partition_point(|&c| c <= target).min(self.lights.len() - 1);
        let (index, flux) = self.lights[pick];
        let p = flux / self.total;
        let light = &scene.lights()[index];
        let photon = light.emit(&self.extent, [u[1], u[2], u[3], u[4]])?;
        let point_like = !matches!(light, Light::Area { .. });
        Some((Photon { flux: photon.flux.map(|f| (f64::from(f) / p) as f32), ..photon }, point_like))
    }
}

/// A photon's flux landing in an element.
#[derive(Debug, Clone, Copy)]
struct Deposit {
    element: ElementId,
    indirect: bool,
    flux: Rgb,
}

/// The photon tracer: DDEPT and IDEPT, writing the direct and indirect components of the
/// mesh it traces onto (both by default, the indirect one alone when another method owns
/// the direct one).
#[derive(Debug)]
pub struct Dept<'s> {
    scene: &'s Scene,
    config: DeptConfig,
    writes: Components,
    emitters: Emitters,
    /// Shared by replicates of one mesh until refinement makes this one's its own.
    neighbourhoods: Arc<Neighbourhoods>,
    direct: Accumulator,
    indirect: Accumulator,
    batches: u64,
    /// The batches the vertices' values were last estimated from.
    estimated: u64,
    rays: u64,
    errors: (f32, f32),
}

impl<'s> Dept<'s> {
    /// A tracer for `scene` depositing onto `mesh`, writing both components.
    ///
    /// # Errors
    /// [`LightingError::NoLights`] when no light in the scene emits.
    pub fn new(scene: &'s Scene, mesh: &LightingMesh, config: DeptConfig) -> Result<Self, LightingError> {
        Self::sharing(scene, mesh, config, Arc::new(Neighbourhoods::new(mesh, config.filter.max_radius)))
    }

    /// [`Dept::new`] with the filter's neighbourhoods already found (for `mesh`, within
    /// `config.filter.max_radius`): replicates of one solution share them.
    ///
    /// # Errors
    /// [`LightingError::NoLights`] when no light in the scene emits.
    pub fn sharing(
        scene: &'s Scene,
        mesh: &LightingMesh,
        config: DeptConfig,
        neighbourhoods: Arc<Neighbourhoods>,
    ) -> Result<Self, LightingError> {
        let emitters = Emitters::new(scene)?;
        let elements = mesh.elements().len();
        Ok(Self {
            scene,
            config,
            writes: Components::BOTH,
            emitters,
            neighbourhoods,
            direct: Accumulator::new(elements),
            indirect: Accumulator::new(elements),
            batches: 0,
            estimated: 0,
            rays: 0,
            errors: (f32::INFINITY, f32::INFINITY),
        })
    }

    /// The tracer writing only `writes` (IDEPT alone is `Components::INDIRECT`).
    pub fn writing(mut self, writes: Components) -> Self {
        self.writes = writes;
        self
    }

    /// The parameters.
    pub fn config(&self) -> &DeptConfig {
        &self.config
    }

    /// Luminous flux (lm) in all DDEPT and all IDEPT buckets: what the surfaces received,
    /// straight from the lights and after reflection.
    pub fn received_flux(&self) -> (f64, f64) {
        let b = self.batches.max(1) as f64;
        let total = |a: &Accumulator| a.sum.iter().map(|s| f64::from(luminance(s.map(|x| x as f32)))).sum::<f64>() / b;
        (total(&self.direct), total(&self.indirect))
    }

    /// The area-mean indirect illuminance of each surface of `mesh` (lux, luminance) from
    /// the IDEPT buckets themselves, unfiltered: the flux each surface received after
    /// reflection over its area, free of the density filter's blur.
    pub fn indirect_by_surface(&self, mesh: &LightingMesh) -> Vec<f64> {
        let b = self.batches.max(1) as f64;
        let mut sums = vec![(0.0f64, 0.0f64); mesh.surface_count() as usize];
        for (id, e) in mesh.leaves() {
            let s = &mut sums[e.surface.index()];
            s.0 += f64::from(luminance(self.indirect.sum[id.index()].map(|x| x as f32))) / b;
            s.1 += f64::from(e.area);
        }
        sums.into_iter().map(|(flux, area)| flux / area.max(f64::MIN_POSITIVE)).collect()
    }

    /// Traces one batch onto `mesh` and updates the components it writes; returns the
    /// photons traced.
    pub fn run_batch(&mut self, mesh: &mut LightingMesh) -> u64 {
        self.trace_and_add(mesh);
        self.write_vertices(&mut MethodMesh::new(mesh, self.writes));
        u64::from(self.config.photons_per_batch)
    }

    /// One batch, its estimate written at the pace [`PHOTONS_PER_VERTEX_ESTIMATE`] sets.
    fn paced_batch(&mut self, mesh: &mut MethodMesh<'_>) -> u64 {
        self.trace_and_add(mesh);
        let since = (self.batches - self.estimated) as f64 * f64::from(self.config.photons_per_batch);
        if since >= PHOTONS_PER_VERTEX_ESTIMATE * mesh.vertices().len() as f64 {
            self.write_vertices(mesh);
        }
        u64::from(self.config.photons_per_batch)
    }

    /// Traces the next batch and adds its deposits to the sums.
    fn trace_and_add(&mut self, mesh: &LightingMesh) {
        let (deposits, rays) = self.deposits(mesh, self.batches);
        self.rays += rays;
        for d in deposits.iter().flatten() {
            if d.indirect { self.indirect.add(d.element, d.flux) } else { self.direct.add(d.element, d.flux) }
        }
        self.direct.close_batch();
        self.indirect.close_batch();
        self.batches += 1;
    }

    /// Traces batch `batch` alone, as [`Dept::run_batch`] would as its `batch`-th, and
    /// returns what it deposits: a shard of a run across machines.
    pub fn trace_batch(&self, mesh: &LightingMesh, batch: u64) -> TracedBatch {
        let (deposits, rays) = self.deposits(mesh, batch);
        let mut direct = Accumulator::one_batch(mesh.elements().len());
        let mut indirect = Accumulator::one_batch(mesh.elements().len());
        for d in deposits.iter().flatten() {
            if d.indirect { indirect.add(d.element, d.flux) } else { direct.add(d.element, d.flux) }
        }
        TracedBatch { index: batch, rays, direct: direct.batch_sums(), indirect: indirect.batch_sums() }
    }

    /// Folds a batch traced by [`Dept::trace_batch`] into the sums, as [`Dept::run_batch`]
    /// does, without updating the vertices: the same additions in the same order, so
    /// batches folded in their order give the sums of one run.
    ///
    /// # Panics
    /// When `traced` is not the next batch of the run.
    pub fn add_traced(&mut self, traced: &TracedBatch) {
        assert_eq!(traced.index, self.batches, "batches are folded in their order");
        self.direct.set_batch(&traced.direct);
        self.indirect.set_batch(&traced.indirect);
        self.direct.close_batch();
        self.indirect.close_batch();
        self.rays += traced.rays;
        self.batches += 1;
    }

    /// Batch `batch`'s deposits, chunk by chunk in photon order, and the rays it cast.
    fn deposits(&self, mesh: &LightingMesh, batch: u64) -> (Vec<Vec<Deposit>>, u64) {
        let n = self.config.photons_per_batch;
        let chunks = n.div_ceil(CHUNK_PHOTONS);
        let scale = 1.0 / n as f32;
        let traced: Vec<(Vec<Deposit>, u64)> = (0..chunks)
            .into_par_iter()
            .map(|chunk| {
                let mut rng = Pcg64::new(
                    crate::streams::photon_state(self.config.seed),
                    u128::from(batch << 20 | u64::from(chunk)),
                );
                let count = CHUNK_PHOTONS.min(n - chunk * CHUNK_PHOTONS);
                let mut out = Vec::with_capacity(count as usize * 3);
                let mut rays = 0;
                for _ in 0..count {
                    let u = [rng.random(), rng.random(), rng.random(), rng.random(), rng.random()];
                    if let Some((photon, point_like)) = self.emitters.emit(self.scene, u) {
                        let photon = Photon { flux: photon.flux.map(|f| f * scale), ..photon };
                        let max_bounces = self.config.max_bounces;
                        rays += trace(self.scene, mesh, photon, point_like, max_bounces, &mut rng, &mut out);
                    }
                }
                (out, rays)
            })
            .collect();
        let rays = traced.iter().map(|d| d.1).sum();
        (traced.into_iter().map(|d| d.0).collect(), rays)
    }

    /// Recomputes the estimates of the components it writes from the buckets (each batch
    /// ends with it).
    pub fn update_vertices(&mut self, mesh: &mut LightingMesh) {
        self.write_vertices(&mut MethodMesh::new(mesh, self.writes));
    }

    fn write_vertices(&mut self, mesh: &mut MethodMesh<'_>) {
        self.estimated = self.batches;
        if !self.neighbourhoods.covers(mesh) {
            Arc::make_mut(&mut self.neighbourhoods).extend(mesh);
        }
        let filter = &self.config.filter;
        let estimate = |accumulator: &Accumulator, batches: u64, fit: Fit| {
            self.neighbourhoods.estimate(mesh, &Means { accumulator, batches }, filter, fit)
        };
        let direct = self.writes.direct.then(|| estimate(&self.direct, self.batches, Fit::Level));
        let indirect = estimate(&self.indirect, self.batches, Fit::Plane);
        self.errors = indirect_error(mesh, &indirect);
        if let Some(direct) = direct {
            for (v, d) in direct.into_iter().enumerate() {
                mesh.set_direct(VertexId::from_index(v), d);
            }
        }
        if self.writes.indirect {
            for (v, i) in indirect.into_iter().enumerate() {
                mesh.set_indirect(VertexId::from_index(v), i);
            }
        }
    }
}

impl LightingMethod for Dept<'_> {
    fn name(&self) -> &'static str {
        if self.writes.direct { "dept" } else { "idept" }
    }

    fn writes(&self) -> Components {
        self.writes
    }

    fn step(&mut self, mesh: &mut MethodMesh<'_>) -> StepReport {
        StepReport { photons: self.paced_batch(mesh), ..StepReport::default() }
    }

    fn finish(&mut self, mesh: &mut MethodMesh<'_>) {
        if self.estimated < self.batches {
            self.write_vertices(mesh);
        }
    }

    fn follow_splits(&mut self, mesh: &LightingMesh, splits: &[Split]) {
        self.direct.follow_splits(mesh, splits);
        self.indirect.follow_splits(mesh, splits);
    }

    fn indirect_error(&self) -> Option<(f32, f32)> {
        Some(self.indirect_rms_error())
    }
}

impl PhotonTracing for Dept<'_> {
    fn batches(&self) -> u64 {
        self.batches
    }

    fn rays(&self) -> u64 {
        self.rays
    }

    /// The RMS error after the last batch; infinite before two batches.
    fn indirect_rms_error(&self) -> (f32, f32) {
        if self.batches < 2 { (f32::INFINITY, f32::INFINITY) } else { self.errors }
    }

    fn hand_over_direct(&mut self) {
        self.writes = Components { direct: false, ..self.writes };
    }
}

/// RMS error of the vertices' indirect estimates, absolute and relative, weighted by the
/// exposed area round them: the floor under a block is seen by no one, and its vertices'
/// estimates, made from the few photons at the block's foot, say nothing of the view's.
fn indirect_error(mesh: &LightingMesh, indirect: &[Estimate]) -> (f32, f32) {
    let (mut var, mut mean, mut area) = (0.0f64, 0.0f64, 0.0f64);
    for (_, e) in mesh.leaves() {
        let a = f64::from(e.area * e.exposed) / 3.0;
        for &v in &e.vertices {
            let s = &indirect[v.index()];
            var += a * f64::from(s.variance);
            mean += a * f64::from(luminance(s.lux));
            area += a;
        }
    }
    let rms = if area > 0.0 { (var / area).sqrt() } else { 0.0 };
    let relative = if mean > 0.0 {
        rms / (mean / area)
    } else if rms == 0.0 {
        0.0
    } else {
        f64::INFINITY
    };
    (rms as f32, relative as f32)
}

/// Follows one photon, recording where its flux lands; returns the rays it took. A photon
/// from a point-like light that so far has only been reflected by planar mirrors, no more
/// often than mirror images are followed, is still direct light: the images
/// ([`jnd_scene::mirror_images`]) are how direct lighting computes it exactly.
fn trace(
    scene: &Scene,
    mesh: &LightingMesh,
    photon: Photon,
    point_like: bool,
    max_bounces: u32,
    rng: &mut Pcg64,
    out: &mut Vec<Deposit>,
) -> u64 {
    let bvh = scene.bvh();
    let eps = bvh.epsilon();
    let Photon { mut origin, mut direction, mut flux } = photon;
    let mirrors = scene.planar_mirrors();
    let (mut via_images, mut reflections) = (point_like, 0);
    let mut t_min = eps;
    for bounce in 0..max_bounces {
        let ray = Ray { origin, direction, t_min, t_max: f32::INFINITY };
        let rays = u64::from(bounce) + 1;
        let Some(hit) = bvh.closest_hit(&ray) else { return rays };
        let ng = hit.geometric_normal;
        let surface = scene.material_of(hit.triangle);
        let front = direction.dot(ng) < 0.0;
        let transmissive = matches!(surface.material, Material::Dielectric { .. });
        if front {
            let direct = bounce == 0 || (via_images && mirrors.carries_image(reflections));
            out.push(Deposit { element: mesh.locate(hit.triangle, hit.barycentrics), indirect: !direct, flux });
        } else if !transmissive {
            return rays;
        }
        if front && mirrors.is_imaging(hit.triangle) {
            reflections += 1;
        } else {
            via_images = false;
        }
        let (u, v) = hit.barycentrics;
        let material = surface.at(scene.triangles()[hit.triangle as usize].uv(u, v));
        let n = if hit.shading_normal.dot(ng) < 0.0 { -hit.shading_normal } else { hit.shading_normal };
        let wo = -direction;
        let Some(s) = material.sample(wo, n, [rng.random(), rng.random(), rng.random()]) else { return rays };
        let q = s.weight.iter().fold(0.0f32, |m, &w| m.max(w)).min(1.0);
        if q <= 0.0 || rng.random::<f32>() >= q {
            return rays;
        }
        let side = s.direction.dot(ng);
        // A reflection that shading normals bend below the geometric surface is absorbed.
        if side == 0.0 || (!transmissive && side * wo.dot(ng) < 0.0) {
            return rays;
        }
        flux = std::array::from_fn(|k| flux[k] * s.weight[k] / q);
        origin = hit.point + eps * side.signum() * ng;
        direction = s.direction;
        t_min = 0.0;
    }
    u64::from(max_bounces)
}
