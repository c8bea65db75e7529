//! Density estimation onto the vertices: the filtered illumination map of Myszkowski (2002, §1.4.1,
//! Fig. 1.8; Zareski, Walter et al.'s density-estimation photon tracing).
//!
//! Photons are bucketed per element; the illuminance at a vertex `v` is estimated from the
//! buckets of the elements of its own surface whose centroids lie within a radius `r`:
//!
//! ```text
//! E(v) = Σ_e w_e Φ_e / Σ_e w_e A_e,    w_e = 1 − (d_e / r)²,
//! Var E(v) = Σ_e w_e² Var Φ_e / (Σ_e w_e A_e)²
//! ```
//!
//! with `Φ_e` the flux in element `e`'s bucket, `A_e` the area of it light can reach (see
//! the mesh's exposed share: the floor under a block is not counted) and `d_e` the distance
//! from `v` to its centroid. The ratio form is exact for uniform illuminance whatever the
//! element sizes, and at the border of a surface (where the kernel is cut off) it does not
//! darken.
//!
//! **Boundary correction.** Where the support is cut off — at a surface's edge, or where an
//! object stands on it — a kernel average is the illuminance at the support's centroid, not
//! at the vertex: under a gradient, the bright lines along a room's concave edges and the
//! bands where furniture meets the floor. For indirect light the filter therefore fits a
//! plane there instead, `E(x) ≈ a + b·(x − v)` in the tangent plane, by weighted least
//! squares: local linear density estimation (Walter, Hubbard, Shirley & Greenberg, "Global
//! illumination using local linear density estimation", *ACM TOG* 16(3), 1997; Hastie &
//! Loader, "Local regression: automatic kernel carpentry", *Statistical Science* 8(2), 1993),
//! whose bias at a boundary is of the same order as inside:
//!
//! ```text
//! minimise Σ_e w_e A_e (Φ_e / A_e − a − b·u_e)²,    E(v) = a = Σ_e ℓ_e Φ_e,
//! ℓ_e = w_e (1 − g·u_e) / (S₀ − g·S₁),    g = (S₂ + λ I)⁻¹ S₁,
//! ```
//!
//! with `u_e` the centroid's offset in the tangent plane and `S₀, S₁, S₂` the zeroth, first
//! and second moments of `w_e A_e` over it; `Var E(v) = Σ_e ℓ_e² Var Φ_e`. A symmetric
//! support has `S₁ = 0` and gives the kernel average, so the plane is fitted only where an
//! edge lies within `r`. A one-sided support weighs its far side negatively and is noisier;
//! its radius grows until the fit has at least half the effective photons
//! `(Σ ℓ N)² / Σ ℓ² N` of the kernel average. Direct light keeps the kernel average: its
//! shadow edges and inverse-square peaks curve too sharply within a kernel for a plane,
//! and the final pass recomputes it anyway. Fully covered elements are left out of every
//! support: flux that reaches them came through a hairline gap and lights nothing visible.
//!
//! The radius trades noise for blur and shrinks as photons accumulate, as in the original:
//! it is the distance within which the buckets hold `K = 1/ε²` photons for a target relative
//! error `ε` (Poisson statistics), clamped to `[r_min, r_max]` — wide early, so the first
//! images are smooth and meaningful, narrow late, so the estimate loses its blur as it
//! converges. `r_min = r_max` gives a fixed filter.

use rustc_hash::FxHashMap as HashMap;

use glam::{DVec3, Vec3};
use jnd_image::Rgb;
use rayon::prelude::*;

use crate::LightingError;
use crate::ids::{ElementId, SurfaceId, VertexId};
use crate::mesh::{Estimate, FINE_ELEMENT, LightingMesh, MeshVertex, is_fine};

/// The ridge of the local-linear fit, relative to the largest variance of the support's
/// centroids about their mean.
const RIDGE: f64 = 0.01;

/// How much a plane's support widens at a time until it holds enough photons.
const RADIUS_STEP: f32 = 1.25;

/// The share of the kernel average's effective photons a plane must have.
const PLANE_PHOTON_SHARE: f64 = 0.5;

/// The filter's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DensityFilter {
    /// Target relative error ε of a vertex's estimate: the support grows until it holds
    /// `1/ε²` photons (within the radius limits).
    pub target_relative_error: f32,
    /// Smallest radius (m); at least the reach of a vertex's own elements.
    pub min_radius: f32,
    /// Largest radius (m).
    pub max_radius: f32,
}

impl DensityFilter {
    /// The defaults for a mesh of element size `h`: ε = 5 %, radii 1.5 h to 8 h.
    pub fn for_element_size(h: f32) -> Self {
        Self { target_relative_error: 0.05, min_radius: 1.5 * h, max_radius: 8.0 * h }
    }

    fn photons_wanted(&self) -> f64 {
        1.0 / f64::from(self.target_relative_error.max(1e-4)).powi(2)
    }
}

/// What the filter fits to the buckets around a vertex.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fit {
    /// A constant: the kernel average, for direct light, whose shadow edges and
    /// inverse-square peaks curve too sharply within the kernel for a plane to follow.
    Level,
    /// A plane, where the support is cut off by the surface's edge or a contact: the
    /// boundary-corrected estimate, for indirect light, smooth at the kernel's scale.
    Plane,
}

/// One element's bucket, or the sum of several: what the filter reads of the photons of one
/// kind (direct or indirect) that landed there.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Bucket {
    /// Luminous flux (lm, RGB): the mean over batches.
    pub flux: [f64; 3],
    /// Variance of that mean's luminous flux (lm²).
    pub variance: f64,
    /// Photons, all batches.
    pub photons: u64,
}

impl Bucket {
    fn add(&mut self, other: &Bucket) {
        for k in 0..3 {
            self.flux[k] += other.flux[k];
        }
        self.variance += other.variance;
        self.photons += other.photons;
    }
}

/// The buckets of every element (leaves and split elements alike), read one at a time, so
/// that a tracer's running sums need no copy per estimate.
pub trait ElementBuckets: Sync {
    /// Element `element`'s bucket.
    fn bucket(&self, element: usize) -> Bucket;
}

/// Buckets given as one slice per quantity.
#[derive(Debug, Clone, Copy)]
pub struct Buckets<'a> {
    /// Flux per element (lm, RGB): the mean over batches.
    pub flux: &'a [[f64; 3]],
    /// Photons per element, all batches.
    pub photons: &'a [u64],
    /// Variance of each element's mean luminous flux (lm²).
    pub variance: &'a [f64],
}

impl ElementBuckets for Buckets<'_> {
    fn bucket(&self, e: usize) -> Bucket {
        Bucket { flux: self.flux[e], variance: self.variance[e], photons: self.photons[e] }
    }
}

/// For every vertex, the *clusters* of its surface within the largest radius, nearest first:
/// the buckets the filter reads.
///
/// A cluster is one element of the uniform mesh (level 0) or, where the model's triangles
/// are *fine* (at most [`FINE_ELEMENT`] `= ½` element size `h` long), all the fine elements
/// of one surface whose centroids share a grid cell of that size, read as one bucket at
/// their area-weighted centroid. The filter's support is at least `1.5 h` wide, so
/// it never resolves detail within a cell; a finely tessellated vase is then a few buckets,
/// not a few thousand, and what a vertex stores is bounded by the radius in element sizes
/// (about `2π (r/h)²` entries on a flat surface, fewer on a small object) whatever the
/// model's tessellation. A cluster keeps a linear field exact: its flux `Σ A_e (a + b·c_e)`
/// is `A (a + b·c)` at its area-weighted centroid `c`. A uniform element never joins a
/// cluster (it is at least `h/2` long when its triangle was subdivided), so a model made of
/// large triangles is filtered element by element, as before clusters.
///
/// Photons are bucketed in the leaves ([`Buckets`] are per element, summed up the split tree
/// and into the clusters by [`Neighbourhoods::estimate`]). Vertices that splits add are
/// taken in by [`Neighbourhoods::extend`].
#[derive(Debug, Clone)]
pub struct Neighbourhoods {
    /// Every vertex's (cluster, distance) pairs, vertex `v`'s at `near[starts[v]..starts[v + 1]]`.
    near: Vec<(u32, f32)>,
    starts: Vec<usize>,
    /// Per vertex, the distance to the nearest centroid of a cluster at its surface's edge
    /// (or partly covered); +∞ when none is within the radius.
    edge_distance: Vec<f32>,
    clusters: Vec<Cluster>,
    /// The level-0 elements of every cluster, ascending, cluster `c`'s at
    /// `members[member_starts[c]..member_starts[c + 1]]`.
    members: Vec<ElementId>,
    member_starts: Vec<u32>,
    radius: f32,
    grid: CentroidGrid,
    /// The clusters of the surfaces that have at most [`SMALL_SURFACE`] (an object's), by
    /// surface: a vertex scans them all rather than the grid's 27 cells round it.
    small: HashMap<SurfaceId, Vec<(u32, Vec3)>>,
}

/// What the filter reads of a cluster besides its buckets.
#[derive(Debug, Clone, Copy)]
struct Cluster {
    centroid: Vec3,
    /// The area light can reach (m²).
    exposed_area: f32,
    /// A member lies at its surface's edge or is partly covered.
    at_edge: bool,
}

/// Clusters' ids and centroids by surface and grid cell: a vertex only ever looks at its own
/// surface's.
type CentroidGrid = HashMap<(SurfaceId, [i32; 3]), Vec<(u32, Vec3)>>;

/// The most clusters a surface has to be scanned whole.
const SMALL_SURFACE: usize = 32;

/// Vertices whose neighbours are found at once: bounds the temporary lists (a chunk of
/// vertices of 800 neighbours each holds about 100 MB while it is copied in).
const VERTEX_CHUNK: usize = 1 << 13;

/// Bytes a vertex holds besides its neighbours: its list's start and its edge distance.
const VERTEX_ENTRY_BYTES: f64 = (size_of::<usize>() + size_of::<f32>()) as f64;

/// Vertices whose neighbours are counted to estimate the lists' size.
const SAMPLED_VERTICES: usize = 2048;

impl Neighbourhoods {
    /// Clusters the uniform elements of `mesh` and finds the neighbours within `radius` of
    /// every vertex.
    pub fn new(mesh: &LightingMesh, radius: f32) -> Self {
        let mut n = Self::clustered(mesh, radius);
        n.extend(mesh);
        n
    }

    /// [`Neighbourhoods::new`] when the lists fit in what is left of `budget` (bytes) beside
    /// the `held` bytes the run holds already: their size is estimated from the neighbours
    /// of an even sample of the vertices, once the clusters are known and before any list
    /// is built.
    ///
    /// # Errors
    /// [`LightingError::OverBudget`] when they would not fit.
    pub fn within(mesh: &LightingMesh, radius: f32, budget: Option<u64>, held: u64) -> Result<Self, LightingError> {
        let mut n = Self::clustered(mesh, radius);
        if let Some(budget) = budget {
            let vertices = mesh.vertices().len();
            let stride = (vertices / SAMPLED_VERTICES).max(1);
            let sample: Vec<&MeshVertex> = mesh.vertices().iter().step_by(stride).collect();
            let neighbours: usize = sample.par_iter().map(|v| n.neighbours(v).0.len()).sum();
            let per_vertex =
                neighbours as f64 / sample.len().max(1) as f64 * size_of::<(u32, f32)>() as f64 + VERTEX_ENTRY_BYTES;
            // The lists themselves, and one chunk's found lists (at up to twice their length)
            // while they are copied in.
            let lists = per_vertex * (vertices + 2 * vertices.min(VERTEX_CHUNK)) as f64;
            let estimate = held.saturating_add(n.heap_bytes() as u64).saturating_add(lists as u64);
            if estimate > budget {
                return Err(LightingError::OverBudget {
                    quantity: format!(
                        "the photon tracer's neighbourhoods ({:.0} clusters within {} m of each of {vertices} vertices)",
                        neighbours as f64 / sample.len().max(1) as f64,
                        n.radius
                    ),
                    estimate,
                    budget,
                });
            }
        }
        n.extend(mesh);
        Ok(n)
    }

    /// The clusters of `mesh`'s uniform elements and their grid, no vertex's neighbours yet.
    fn clustered(mesh: &LightingMesh, radius: f32) -> Self {
        let (clusters, members, member_starts) = clusters(mesh);
        let cell = radius.max(1e-6);
        let surface_of = |id: usize| mesh.elements()[members[member_starts[id] as usize].index()].surface;
        let mut per_surface = vec![0usize; mesh.surface_count() as usize];
        for id in 0..clusters.len() {
            per_surface[surface_of(id).index()] += 1;
        }
        let (mut grid, mut small) = (CentroidGrid::default(), HashMap::<SurfaceId, Vec<(u32, Vec3)>>::default());
        for (id, c) in clusters.iter().enumerate() {
            let surface = surface_of(id);
            let entry = (id as u32, c.centroid);
            if per_surface[surface.index()] <= SMALL_SURFACE {
                small.entry(surface).or_default().push(entry);
            } else {
                grid.entry((surface, cell_of(c.centroid, cell))).or_default().push(entry);
            }
        }
        Self {
            near: Vec::new(),
            starts: vec![0],
            edge_distance: Vec::new(),
            clusters,
            members,
            member_starts,
            radius: cell,
            grid,
            small,
        }
    }

    /// Bytes a vertex's neighbours take, on average over the vertices known.
    pub fn bytes_per_vertex(&self) -> f64 {
        let vertices = self.edge_distance.len().max(1) as f64;
        (self.near.len() * size_of::<(u32, f32)>()) as f64 / vertices + VERTEX_ENTRY_BYTES
    }

    /// The radius neighbours are found within (m).
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// How many buckets the filter reads: clusters of uniform elements.
    pub fn cluster_count(&self) -> usize {
        self.clusters.len()
    }

    /// Whether every vertex of `mesh` has its neighbours.
    pub fn covers(&self, mesh: &LightingMesh) -> bool {
        self.edge_distance.len() >= mesh.vertices().len()
    }

    /// Bytes held per vertex's neighbours and per cluster, all told.
    pub fn heap_bytes(&self) -> usize {
        self.near.capacity() * size_of::<(u32, f32)>()
            + self.starts.capacity() * size_of::<usize>()
            + self.member_starts.capacity() * size_of::<u32>()
            + self.edge_distance.capacity() * size_of::<f32>()
            + self.clusters.capacity() * size_of::<Cluster>()
            + self.members.capacity() * size_of::<ElementId>()
            + self
                .grid
                .values()
                .chain(self.small.values())
                .map(|list| list.capacity() * size_of::<(u32, Vec3)>())
                .sum::<usize>()
    }

    /// Finds the neighbours of the vertices `mesh` has beyond those already known.
    pub fn extend(&mut self, mesh: &LightingMesh) {
        let known = self.edge_distance.len();
        for first in (known..mesh.vertices().len()).step_by(VERTEX_CHUNK) {
            let last = (first + VERTEX_CHUNK).min(mesh.vertices().len());
            let found: Vec<(Vec<(u32, f32)>, f32)> =
                mesh.vertices()[first..last].par_iter().map(|v| self.neighbours(v)).collect();
            // One allocation for a mesh of one chunk; amortised growth beyond.
            self.near.reserve(found.iter().map(|(near, _)| near.len()).sum());
            self.starts.reserve(found.len());
            self.edge_distance.reserve(found.len());
            for (near, edge) in found {
                self.near.extend_from_slice(&near);
                self.starts.push(self.near.len());
                self.edge_distance.push(edge);
            }
        }
    }

    /// The clusters of `v`'s surface within the radius, nearest first, and the distance to
    /// the nearest one at an edge.
    fn neighbours(&self, v: &MeshVertex) -> (Vec<(u32, f32)>, f32) {
        let radius = self.radius;
        // A little wide, so that rounding never drops a centroid `distance < radius` keeps.
        let radius_squared = radius * radius * (1.0 + 4.0 * f32::EPSILON);
        let mut found = Vec::with_capacity(64);
        let mut take = |list: &[(u32, Vec3)]| {
            for &(id, c) in list {
                // No root for the centroids that are clearly out.
                if c.distance_squared(v.position) < radius_squared {
                    let d = c.distance(v.position);
                    if d < radius {
                        found.push((id, d));
                    }
                }
            }
        };
        if let Some(list) = self.small.get(&v.surface) {
            take(list);
        } else {
            let [x, y, z] = cell_of(v.position, radius);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(list) = self.grid.get(&(v.surface, [x + dx, y + dy, z + dz])) {
                            take(list);
                        }
                    }
                }
            }
        }
        // Nearest first, ties by id: distinct ids make the order total, so an unstable sort
        // gives the same order. Distances are never negative, so their bits order as they do.
        found.sort_unstable_by_key(|&(id, d)| (u64::from(d.to_bits()) << 32) | u64::from(id));
        let edge = found.iter().find(|&&(id, _)| self.clusters[id as usize].at_edge).map_or(f32::INFINITY, |&(_, d)| d);
        (found, edge)
    }

    /// The filtered estimate at every vertex, from `buckets` per element (leaves and the
    /// elements split above them alike; their sums go to the uniform element they descend
    /// from, and on to its cluster).
    pub fn estimate(
        &self,
        mesh: &LightingMesh,
        buckets: &impl ElementBuckets,
        filter: &DensityFilter,
        fit: Fit,
    ) -> Vec<Estimate> {
        let cells: Vec<Cell> = self
            .clusters
            .par_iter()
            .enumerate()
            .map(|(c, cluster)| {
                let mut total = Bucket::default();
                for &m in &self.members[self.member_starts[c] as usize..self.member_starts[c + 1] as usize] {
                    total.add(&subtree(mesh, buckets, m));
                }
                Cell {
                    centroid: cluster.centroid,
                    exposed_area: cluster.exposed_area,
                    flux: total.flux,
                    variance: total.variance,
                    photons: total.photons,
                }
            })
            .collect();
        let wanted = filter.photons_wanted();
        (0..self.edge_distance.len())
            .into_par_iter()
            .zip(mesh.vertices())
            .map(|(v, vertex)| {
                let near = &self.near[self.starts[v]..self.starts[v + 1]];
                let edge_distance = self.edge_distance[v];
                let mut count = 0.0;
                let mut radius = filter.max_radius;
                for &(id, d) in near {
                    count += cells[id as usize].photons as f64;
                    if count >= wanted {
                        radius = (1.25 * d).clamp(filter.min_radius, filter.max_radius);
                        break;
                    }
                }
                if fit == Fit::Level || radius <= edge_distance {
                    return ratio(&cells, near, radius);
                }
                // The plane widens its support until its noise is at most √2 times the
                // kernel average's: any wider, and the curvature it cannot follow shows
                // more than the noise it saves.
                let mut plane = PlaneSums::new(&cells, vertex, near);
                let (mut estimate, [mut photons, level_photons]) = plane.fit(radius);
                while photons < PLANE_PHOTON_SHARE * level_photons && radius < filter.max_radius {
                    radius = (radius * RADIUS_STEP).min(filter.max_radius);
                    (estimate, [photons, _]) = plane.fit(radius);
                }
                estimate
            })
            .collect()
    }
}

/// The sum of the buckets of `element` and of every element split from it: its own, then
/// its children's, the last first (the order the bits of an estimate depend on).
fn subtree(mesh: &LightingMesh, buckets: &impl ElementBuckets, element: ElementId) -> Bucket {
    let mut sum = buckets.bucket(element.index());
    if let Some(children) = mesh.elements()[element.index()].children {
        for &c in children.iter().rev() {
            sum.add(&subtree(mesh, buckets, c));
        }
    }
    sum
}

/// The clusters of the uniform elements of `mesh` (see [`Neighbourhoods`]), numbered in
/// the order of their first elements, and their members.
fn clusters(mesh: &LightingMesh) -> (Vec<Cluster>, Vec<ElementId>, Vec<u32>) {
    let elements = mesh.elements();
    let cell = FINE_ELEMENT * mesh.element_size();
    let at_edge = at_edge(mesh);
    let position = |v: VertexId| mesh.vertices()[v.index()].position;
    let mut cluster_of = vec![0u32; elements.len()];
    let mut by_cell: HashMap<(SurfaceId, [i32; 3]), u32> = HashMap::default();
    let mut count = 0u32;
    let level_0 = (0..elements.len()).filter(|&id| elements[id].parent.is_none());
    for id in level_0.clone() {
        let e = &elements[id];
        cluster_of[id] = if is_fine(e.vertices.map(position), mesh.element_size()) {
            let next = count;
            let c =
                *by_cell.entry((e.surface, cell_of(mesh.centroid(ElementId::from_index(id)), cell))).or_insert(next);
            count += u32::from(c == next);
            c
        } else {
            count += 1;
            count - 1
        };
    }
    drop(by_cell);
    let mut member_starts = vec![0u32; count as usize + 1];
    for id in level_0.clone() {
        member_starts[cluster_of[id] as usize + 1] += 1;
    }
    for c in 0..count as usize {
        member_starts[c + 1] += member_starts[c];
    }
    let mut members = vec![ElementId::default(); member_starts[count as usize] as usize];
    let mut next = member_starts.clone();
    for id in level_0 {
        let slot = &mut next[cluster_of[id] as usize];
        members[*slot as usize] = ElementId::from_index(id);
        *slot += 1;
    }
    let clusters = (0..count as usize)
        .into_par_iter()
        .map(|c| {
            let ids = &members[member_starts[c] as usize..member_starts[c + 1] as usize];
            let exposed = |&id: &ElementId| elements[id.index()].area * elements[id.index()].exposed;
            let at_edge = ids.iter().any(|&id| at_edge[id.index()]);
            if let [id] = ids {
                // One element: its own centroid, bit for bit.
                return Cluster { centroid: mesh.centroid(*id), exposed_area: exposed(id), at_edge };
            }
            let (mut weighted, mut area) = (DVec3::ZERO, 0.0f64);
            for &id in ids {
                let a = f64::from(elements[id.index()].area);
                weighted += a * mesh.centroid(id).as_dvec3();
                area += a;
            }
            let centroid = (weighted / area.max(f64::MIN_POSITIVE)).as_vec3();
            Cluster { centroid, exposed_area: ids.iter().map(exposed).sum(), at_edge }
        })
        .collect();
    (clusters, members, member_starts)
}

/// What the filter reads of one cluster, its elements' split descendants' sums included:
/// one cache line.
#[derive(Debug, Clone, Copy)]
struct Cell {
    centroid: Vec3,
    exposed_area: f32,
    flux: [f64; 3],
    variance: f64,
    photons: u64,
}

/// Which uniform elements lie at the edge of their surface (an edge no other uniform element
/// of it shares) or are partly covered.
fn at_edge(mesh: &LightingMesh) -> Vec<bool> {
    let elements = mesh.elements();
    // Vertices are welded within a surface only, so an edge key is one surface's.
    let edges_of = |v: [VertexId; 3]| {
        [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])].map(|(a, b)| (u64::from(a.min(b).0) << 32) | u64::from(a.max(b).0))
    };
    let mut edges: Vec<u64> =
        elements.par_iter().filter(|e| e.parent.is_none()).flat_map_iter(|e| edges_of(e.vertices)).collect();
    edges.par_sort_unstable();
    let shared = |key: u64| edges.get(edges.partition_point(|&k| k < key) + 1) == Some(&key);
    elements
        .par_iter()
        .map(|e| e.parent.is_none() && (e.exposed < 1.0 || edges_of(e.vertices).iter().any(|&edge| !shared(edge))))
        .collect()
}

/// The cells of `near` within `radius` that light can reach, and their distances. Flux
/// in a fully covered element came through a gap no wider than a hair (a lamp hung a
/// tenth of a millimetre below a ceiling) and lights nothing anyone can see; divided by the
/// exposed area of the elements round it, it would read as a vast illuminance.
fn supporting<'c>(cells: &'c [Cell], near: &'c [(u32, f32)], radius: f32) -> impl Iterator<Item = (&'c Cell, f32)> {
    near.iter()
        .take_while(move |&&(_, d)| d < radius)
        .map(|&(id, d)| (&cells[id as usize], d))
        .filter(|(cell, _)| cell.exposed_area > 0.0)
}

/// The ratio estimate from the `cells` of `near` within `radius`: the local-linear fit's
/// value where the support is symmetric (no surface edge within it).
fn ratio(cells: &[Cell], near: &[(u32, f32)], radius: f32) -> Estimate {
    let (mut flux, mut area, mut variance, mut photons) = ([0.0f64; 3], 0.0f64, 0.0f64, 0u64);
    for (cell, d) in supporting(cells, near, radius) {
        let w = f64::from(1.0 - (d / radius).powi(2));
        for k in 0..3 {
            flux[k] += w * cell.flux[k];
        }
        area += w * f64::from(cell.exposed_area);
        variance += w * w * cell.variance;
        photons += cell.photons;
    }
    if area <= 0.0 {
        return Estimate::default();
    }
    Estimate { lux: flux.map(|f| (f / area) as f32), samples: photons, variance: (variance / (area * area)) as f32 }
}

/// The moments of a support the local-linear fit reads: of the weighted exposed area (s),
/// flux (f), variance (v) and photon counts (p, and q with the squared weights) over the
/// offsets u (in radii) in the tangent plane, and the photons in it.
struct Moments {
    s0: f64,
    s1: [f64; 2],
    s2: [f64; 3],
    f0: [f64; 3],
    f1: [[f64; 2]; 3],
    v0: f64,
    v1: [f64; 2],
    v2: [f64; 3],
    p0: f64,
    p1: [f64; 2],
    q0: f64,
    q1: [f64; 2],
    q2: [f64; 3],
    photons: u64,
}

/// Power sums over the cells of a vertex's support, kept raw (offsets in metres, no weight)
/// so that the moments at any radius are a few products: the weight `w = 1 − d²/r²` and the
/// offsets `u = o/r` are polynomials in `1/r`, and a widening support only adds cells. The
/// plane's radius search then reads each cell once, however often it widens.
struct PlaneSums<'c> {
    cells: &'c [Cell],
    near: &'c [(u32, f32)],
    position: Vec3,
    tangent: Vec3,
    bitangent: Vec3,
    /// `Σ X d^{2j} m_k` for the monomials `m = (1, o₀, o₁, o₀², o₀o₁, o₁²)` of the offset `o`:
    /// exposed area (j < 2), variance and photon counts (j < 3).
    area: [[f64; 6]; 2],
    variance: [[f64; 6]; 3],
    counts: [[f64; 6]; 3],
    /// `Σ F_c d^{2j} m_k` per colour channel, for j < 2 and the first three monomials.
    flux: [[[f64; 3]; 2]; 3],
    photons: u64,
    taken: usize,
}

impl<'c> PlaneSums<'c> {
    fn new(cells: &'c [Cell], vertex: &MeshVertex, near: &'c [(u32, f32)]) -> Self {
        let tangent = vertex.normal.any_orthonormal_vector();
        Self {
            cells,
            near,
            position: vertex.position,
            tangent,
            bitangent: vertex.normal.cross(tangent),
            area: [[0.0; 6]; 2],
            variance: [[0.0; 6]; 3],
            counts: [[0.0; 6]; 3],
            flux: [[[0.0; 3]; 2]; 3],
            photons: 0,
            taken: 0,
        }
    }

    /// Adds the cells light can reach nearer than `radius` not yet in the sums.
    fn widen_to(&mut self, radius: f32) {
        while let Some(&(id, d)) = self.near.get(self.taken).filter(|&&(_, d)| d < radius) {
            self.taken += 1;
            let cell = &self.cells[id as usize];
            if cell.exposed_area <= 0.0 {
                continue;
            }
            let offset = cell.centroid - self.position;
            let o = [f64::from(offset.dot(self.tangent)), f64::from(offset.dot(self.bitangent))];
            let m = [1.0, o[0], o[1], o[0] * o[0], o[0] * o[1], o[1] * o[1]];
            let d2 = f64::from(d) * f64::from(d);
            let powers = [1.0, d2, d2 * d2];
            let (a, v, n) = (f64::from(cell.exposed_area), cell.variance, cell.photons as f64);
            for k in 0..6 {
                for j in 0..3 {
                    if j < 2 {
                        self.area[j][k] += a * powers[j] * m[k];
                    }
                    self.variance[j][k] += v * powers[j] * m[k];
                    self.counts[j][k] += n * powers[j] * m[k];
                }
            }
            for c in 0..3 {
                for j in 0..2 {
                    for k in 0..3 {
                        self.flux[c][j][k] += cell.flux[c] * powers[j] * m[k];
                    }
                }
            }
            self.photons += cell.photons;
        }
    }

    /// The moments of the support within `radius` (all of it taken in).
    fn moments(&self, radius: f32) -> Moments {
        let rho = 1.0 / f64::from(radius);
        let rho2 = rho * rho;
        // Monomial k of u = o/r from that of o.
        let scale = [1.0, rho, rho, rho2, rho2, rho2];
        let once = |x: &[[f64; 6]], k: usize| (x[0][k] - rho2 * x[1][k]) * scale[k];
        let twice = |x: &[[f64; 6]; 3], k: usize| (x[0][k] - 2.0 * rho2 * x[1][k] + rho2 * rho2 * x[2][k]) * scale[k];
        let flux = |c: usize, k: usize| (self.flux[c][0][k] - rho2 * self.flux[c][1][k]) * scale[k];
        Moments {
            s0: once(&self.area, 0),
            s1: [once(&self.area, 1), once(&self.area, 2)],
            s2: [once(&self.area, 3), once(&self.area, 4), once(&self.area, 5)],
            f0: std::array::from_fn(|c| flux(c, 0)),
            f1: std::array::from_fn(|c| [flux(c, 1), flux(c, 2)]),
            v0: twice(&self.variance, 0),
            v1: [twice(&self.variance, 1), twice(&self.variance, 2)],
            v2: [twice(&self.variance, 3), twice(&self.variance, 4), twice(&self.variance, 5)],
            p0: once(&self.counts, 0),
            p1: [once(&self.counts, 1), once(&self.counts, 2)],
            q0: twice(&self.counts, 0),
            q1: [twice(&self.counts, 1), twice(&self.counts, 2)],
            q2: [twice(&self.counts, 3), twice(&self.counts, 4), twice(&self.counts, 5)],
            photons: self.photons,
        }
    }

    /// The local-linear fit within `radius`, and the effective numbers of photons behind it
    /// and behind the kernel average over the same support, `(Σ ℓ N)² / Σ ℓ² N` for the
    /// fit's weights ℓ and the cells' photon counts N: a plane fitted to a one-sided support
    /// weighs the far side negatively and needs more photons for the same noise.
    fn fit(&mut self, radius: f32) -> (Estimate, [f64; 2]) {
        self.widen_to(radius);
        let Moments { s0, s1, s2, f0, f1, v0, v1, v2, p0, p1, q0, q1, q2, photons } = self.moments(radius);
        if s0 <= 0.0 {
            return (Estimate::default(), [0.0; 2]);
        }
        // `g = (S₂ + λ I)⁻¹ S₁`. The ridge λ, a small share of the support's largest spread
        // about its mean, shrinks a gradient across a direction the support hardly spans (a
        // strip one element wide) towards zero instead of fitting it to noise, and leaves a
        // well-spanned support (a corner's quarter disc) nearly unbiased.
        let (c00, c01, c11) = (
            s2[0] / s0 - (s1[0] / s0).powi(2),
            s2[1] / s0 - s1[0] * s1[1] / (s0 * s0),
            s2[2] / s0 - (s1[1] / s0).powi(2),
        );
        let spread = (c00 + c11) / 2.0 + (((c00 - c11) / 2.0).powi(2) + c01 * c01).sqrt();
        let ridge = RIDGE * spread * s0;
        let (m00, m01, m11) = (s2[0] + ridge, s2[1], s2[2] + ridge);
        let det = m00 * m11 - m01 * m01;
        if det <= 0.0 {
            return (Estimate::default(), [0.0; 2]);
        }
        let g = [(m11 * s1[0] - m01 * s1[1]) / det, (m00 * s1[1] - m01 * s1[0]) / det];
        let denominator = s0 - (g[0] * s1[0] + g[1] * s1[1]);
        if denominator <= 0.0 {
            return (Estimate::default(), [0.0; 2]);
        }
        let lux: Rgb =
            std::array::from_fn(|k| ((f0[k] - (g[0] * f1[k][0] + g[1] * f1[k][1])) / denominator).max(0.0) as f32);
        // Σ ℓ² X with the fit's weights ℓ = w (1 − g·u) / D, from the moments of w² X.
        let squared = |m0: f64, m1: [f64; 2], m2: [f64; 3]| {
            let quadratic = g[0] * g[0] * m2[0] + 2.0 * g[0] * g[1] * m2[1] + g[1] * g[1] * m2[2];
            (m0 - 2.0 * (g[0] * m1[0] + g[1] * m1[1]) + quadratic).max(0.0)
        };
        let variance = squared(v0, v1, v2) / (denominator * denominator);
        let plane_photons = (p0 - (g[0] * p1[0] + g[1] * p1[1])).powi(2) / squared(q0, q1, q2).max(f64::MIN_POSITIVE);
        let level_photons = p0 * p0 / q0.max(f64::MIN_POSITIVE);
        (Estimate { lux, samples: photons, variance: variance as f32 }, [plane_photons, level_photons])
    }
}

/// The grid cell of side `cell` holding `p`.
fn cell_of(p: Vec3, cell: f32) -> [i32; 3] {
    (p / cell).floor().as_ivec3().to_array()
}

#[cfg(test)]
mod tests {
    use glam::Vec3;
    use jnd_scene::{Scene, SurfaceMaterial, Triangle, axis_aligned_box};

    use super::*;

    /// A block on a square floor lit with 100 lux, and flux leaking into every floor element
    /// under the block (ten times the light on an exposed one of their size): the estimate is
    /// 100 lux wherever the floor can be seen, to within 1 %, with either fit.
    #[test]
    fn flux_that_leaks_under_a_block_does_not_light_the_floor_round_it() {
        let c = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]].map(|[x, z]| Vec3::new(x, 0.0, z));
        let mut triangles = vec![Triangle::flat([c[0], c[2], c[1]], 0), Triangle::flat([c[0], c[3], c[2]], 0)];
        triangles.extend(axis_aligned_box(Vec3::new(0.3, 0.0, 0.3), Vec3::new(0.7, 0.3, 0.7), false, 0));
        let grey = SurfaceMaterial::lambertian("grey", [0.5; 3], [0.0; 3]);
        let mesh = LightingMesh::build(&Scene::new(triangles, vec![grey], Vec::new(), Vec::new()), 0.05);
        let on_floor = |p: Vec3| p.y.abs() < 1e-6;
        let flux: Vec<[f64; 3]> = (0..mesh.elements().len())
            .map(|e| {
                let element = &mesh.elements()[e];
                let lit = 100.0 * f64::from(element.area * element.exposed);
                let leak = if on_floor(mesh.centroid(ElementId::from_index(e))) && element.exposed == 0.0 {
                    1000.0 * f64::from(element.area)
                } else {
                    0.0
                };
                [lit + leak; 3]
            })
            .collect();
        assert!(flux.iter().zip(mesh.elements()).any(|(f, e)| e.exposed == 0.0 && f[0] > 0.0), "nothing leaks");
        let photons = vec![1_000_000; flux.len()];
        let variance = vec![0.0; flux.len()];
        let filter = DensityFilter::for_element_size(0.05);
        let neighbourhoods = Neighbourhoods::new(&mesh, filter.max_radius);
        for fit in [Fit::Level, Fit::Plane] {
            let buckets = Buckets { flux: &flux, photons: &photons, variance: &variance };
            let estimate = neighbourhoods.estimate(&mesh, &buckets, &filter, fit);
            let seen = mesh.vertices().iter().zip(&estimate).filter(|(v, _)| {
                let reach = (v.position.x - 0.5).abs().max((v.position.z - 0.5).abs());
                on_floor(v.position) && v.normal.y > 0.5 && reach > 0.2 - 1e-6
            });
            for (v, e) in seen {
                assert!((e.lux[0] - 100.0).abs() < 1.0, "{fit:?} at {}: {} lux", v.position, e.lux[0]);
            }
        }
    }

    /// The plane fit of exact buckets of `100 + 400 x + 150 z` lux reproduces it at every
    /// vertex of `mesh` within 1 %.
    fn assert_reproduces_a_linear_field(mesh: &LightingMesh, neighbourhoods: &Neighbourhoods, filter: &DensityFilter) {
        let lux = |p: Vec3| 100.0 + 400.0 * f64::from(p.x) + 150.0 * f64::from(p.z);
        let flux: Vec<[f64; 3]> = (0..mesh.elements().len())
            .map(|e| [lux(mesh.centroid(ElementId::from_index(e))) * f64::from(mesh.elements()[e].area); 3])
            .collect();
        let photons = vec![1_000_000; flux.len()];
        let variance = vec![0.0; flux.len()];
        let buckets = Buckets { flux: &flux, photons: &photons, variance: &variance };
        let estimate = neighbourhoods.estimate(mesh, &buckets, filter, Fit::Plane);
        for (v, e) in mesh.vertices().iter().zip(&estimate) {
            let exact = lux(v.position);
            let relative = (f64::from(e.lux[0]) - exact).abs() / exact;
            assert!(relative < 0.01, "at {}: {} lux for {exact}", v.position, e.lux[0]);
        }
    }

    /// A square of 3 200 triangles 2.5 cm on a side, filtered at a 10 cm element size: its
    /// triangles are read as 400 clusters of 5 cm (eight triangles each), and a linear field
    /// is still reproduced at every vertex within 1 %.
    #[test]
    fn a_finely_tessellated_surface_is_read_in_clusters_and_keeps_a_linear_field() {
        let n = 40;
        let corner = |i: usize, j: usize| Vec3::new(i as f32 / n as f32, 0.0, j as f32 / n as f32);
        let triangles: Vec<Triangle> = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .flat_map(|(i, j)| {
                let [a, b, c, d] = [corner(i, j), corner(i + 1, j), corner(i + 1, j + 1), corner(i, j + 1)];
                [Triangle::flat([a, c, b], 0), Triangle::flat([a, d, c], 0)]
            })
            .collect();
        let grey = SurfaceMaterial::lambertian("grey", [0.5; 3], [0.0; 3]);
        let mesh = LightingMesh::build(&Scene::new(triangles, vec![grey], Vec::new(), Vec::new()), 0.1);
        assert_eq!(mesh.elements().len(), 3200);
        let filter = DensityFilter::for_element_size(0.1);
        let neighbourhoods = Neighbourhoods::new(&mesh, filter.max_radius);
        assert_eq!(neighbourhoods.cluster_count(), 400);
        assert_reproduces_a_linear_field(&mesh, &neighbourhoods, &filter);
    }

    /// A linear illuminance field is reproduced at every vertex of a square, its edges and
    /// corners included, where a kernel average would be off by the gradient times the
    /// distance from the vertex to the centroid of its one-sided support (about 12 % at a
    /// corner here).
    #[test]
    fn a_linear_field_is_estimated_exactly_up_to_the_edges_and_corners() {
        let c = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]].map(|[x, z]| Vec3::new(x, 0.0, z));
        let triangles = vec![Triangle::flat([c[0], c[2], c[1]], 0), Triangle::flat([c[0], c[3], c[2]], 0)];
        let grey = SurfaceMaterial::lambertian("grey", [0.5; 3], [0.0; 3]);
        let mesh = LightingMesh::build(&Scene::new(triangles, vec![grey], Vec::new(), Vec::new()), 0.05);
        let filter = DensityFilter::for_element_size(0.05);
        assert_reproduces_a_linear_field(&mesh, &Neighbourhoods::new(&mesh, filter.max_radius), &filter);
    }
}
