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

use glam::Vec3;
use jnd_image::Rgb;
use rayon::prelude::*;

use crate::mesh::{Estimate, LightingMesh, MeshVertex};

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

/// The buckets of one kind of photon (direct or indirect), per element.
#[derive(Debug, Clone, Copy)]
pub struct Buckets<'a> {
    /// Flux per element (lm, RGB): the mean over batches.
    pub flux: &'a [[f64; 3]],
    /// Photons per element, all batches.
    pub photons: &'a [u64],
    /// Variance of each element's mean luminous flux (lm²).
    pub variance: &'a [f64],
}

/// For every vertex, the elements of the uniform mesh (level 0) of its surface within the
/// largest radius, nearest first. Photons are bucketed in the leaves, but the filter reaches
/// at least 1.5 elements of the uniform mesh, so finer elements would only add cost: the
/// estimate sums each uniform element's leaves ([`Buckets`] are per element, summed up the
/// split tree by [`Neighbourhoods::estimate`]). Vertices that splits add are taken in by
/// [`Neighbourhoods::extend`].
#[derive(Debug, Clone)]
pub struct Neighbourhoods {
    near: Vec<Vec<(u32, f32)>>,
    /// Per vertex, the distance to the nearest centroid of an element at its surface's
    /// edge (or partly covered); +∞ when none is within the radius.
    edge_distance: Vec<f32>,
    /// Per element: at its surface's edge or partly covered.
    at_edge: Vec<bool>,
    /// Per element of the uniform mesh, its centroid and exposed area (m²): what a vertex's
    /// fit reads of it besides its buckets.
    support: Vec<(Vec3, f32)>,
    radius: f32,
    grid: CentroidGrid,
}

/// Uniform elements' ids and centroids by surface and grid cell: a vertex only ever looks
/// at its own surface's.
type CentroidGrid = HashMap<(u32, [i32; 3]), Vec<(u32, Vec3)>>;

impl Neighbourhoods {
    /// Finds the neighbours within `radius` of every vertex of `mesh`.
    pub fn new(mesh: &LightingMesh, radius: f32) -> Self {
        let cell = radius.max(1e-6);
        let mut grid = CentroidGrid::default();
        let mut support = vec![(Vec3::ZERO, 0.0); mesh.elements().len()];
        for (id, e) in mesh.elements().iter().enumerate() {
            if e.parent.is_none() {
                let c = mesh.centroid(id as u32);
                grid.entry((e.surface, cell_of(c, cell))).or_default().push((id as u32, c));
                support[id] = (c, e.area * e.exposed);
            }
        }
        let mut n =
            Self { near: Vec::new(), edge_distance: Vec::new(), at_edge: at_edge(mesh), support, radius: cell, grid };
        n.extend(mesh);
        n
    }

    /// The radius neighbours are found within (m).
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// Whether every vertex of `mesh` has its neighbours.
    pub fn covers(&self, mesh: &LightingMesh) -> bool {
        self.near.len() >= mesh.vertices().len()
    }

    /// Finds the neighbours of the vertices `mesh` has beyond those already known.
    pub fn extend(&mut self, mesh: &LightingMesh) {
        let (radius, grid, at_edge) = (self.radius, &self.grid, &self.at_edge);
        // A little wide, so that rounding never drops a centroid `distance < radius` keeps.
        let radius_squared = radius * radius * (1.0 + 4.0 * f32::EPSILON);
        let added: Vec<(Vec<(u32, f32)>, f32)> = mesh.vertices()[self.near.len()..]
            .par_iter()
            .map(|v| {
                let [x, y, z] = cell_of(v.position, radius);
                let mut found = Vec::with_capacity(64);
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            let Some(list) = grid.get(&(v.surface, [x + dx, y + dy, z + dz])) else { continue };
                            for &(id, c) in list {
                                // No root for the centroids that are clearly out.
                                if c.distance_squared(v.position) < radius_squared {
                                    let d = c.distance(v.position);
                                    if d < radius {
                                        found.push((id, d));
                                    }
                                }
                            }
                        }
                    }
                }
                // Nearest first, ties by id: distinct ids make the order total, so an
                // unstable sort gives the same order. Distances are never negative, so
                // their bits order as they do.
                found.sort_unstable_by_key(|&(id, d)| (u64::from(d.to_bits()) << 32) | u64::from(id));
                found.shrink_to_fit();
                let edge = found.iter().find(|&&(id, _)| at_edge[id as usize]).map_or(f32::INFINITY, |&(_, d)| d);
                (found, edge)
            })
            .collect();
        for (near, edge) in added {
            self.near.push(near);
            self.edge_distance.push(edge);
        }
    }

    /// The filtered estimate at every vertex, from `buckets` per element (leaves and the
    /// elements split above them alike; their sums go to the uniform element they descend
    /// from).
    pub fn estimate(
        &self,
        mesh: &LightingMesh,
        buckets: Buckets<'_>,
        filter: &DensityFilter,
        fit: Fit,
    ) -> Vec<Estimate> {
        let elements = mesh.elements();
        // Elements split off after the neighbourhoods were found are never in a support; only
        // their sums matter.
        let mut cells: Vec<Cell> = (0..elements.len())
            .into_par_iter()
            .map(|e| {
                let (centroid, exposed_area) = self.support.get(e).copied().unwrap_or((Vec3::ZERO, 0.0));
                Cell {
                    centroid,
                    exposed_area,
                    flux: buckets.flux[e],
                    variance: buckets.variance[e],
                    photons: buckets.photons[e],
                }
            })
            .collect();
        // Children come after their parents: adding from the last element back carries every
        // leaf's sums up to its uniform element.
        for e in (0..elements.len()).rev() {
            if let Some(p) = elements[e].parent {
                let (p, child) = (p as usize, cells[e]);
                for k in 0..3 {
                    cells[p].flux[k] += child.flux[k];
                }
                cells[p].photons += child.photons;
                cells[p].variance += child.variance;
            }
        }
        let wanted = filter.photons_wanted();
        self.near
            .par_iter()
            .zip(&self.edge_distance)
            .zip(mesh.vertices())
            .map(|((near, &edge_distance), vertex)| {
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
                let (mut estimate, [mut photons, level_photons]) = local_linear(&cells, vertex, near, radius);
                while photons < PLANE_PHOTON_SHARE * level_photons && radius < filter.max_radius {
                    radius = (radius * RADIUS_STEP).min(filter.max_radius);
                    (estimate, [photons, _]) = local_linear(&cells, vertex, near, radius);
                }
                estimate
            })
            .collect()
    }
}

/// What the filter reads of one uniform element, its split descendants' sums included: one
/// cache line.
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
    let mut edges: HashMap<(u32, u32), u32> = HashMap::default();
    let edges_of = |v: [u32; 3]| [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])].map(|(a, b)| (a.min(b), a.max(b)));
    for e in elements.iter().filter(|e| e.parent.is_none()) {
        for edge in edges_of(e.vertices) {
            *edges.entry(edge).or_default() += 1;
        }
    }
    elements
        .iter()
        .map(|e| e.parent.is_none() && (e.exposed < 1.0 || edges_of(e.vertices).iter().any(|edge| edges[edge] == 1)))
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

/// The local-linear fit at `vertex` of the `cells` of `near` within `radius`, and the
/// effective numbers of photons behind it and behind the kernel average over the same
/// support, `(Σ ℓ N)² / Σ ℓ² N` for the fit's weights ℓ and the elements' photon counts N:
/// a plane fitted to a one-sided support weighs the far side negatively and needs more
/// photons for the same noise.
fn local_linear(cells: &[Cell], vertex: &MeshVertex, near: &[(u32, f32)], radius: f32) -> (Estimate, [f64; 2]) {
    let tangent = vertex.normal.any_orthonormal_vector();
    let bitangent = vertex.normal.cross(tangent);
    // Moments of the weighted exposed area (s), flux (f), variance (v) and photon counts
    // (p, and q with the squared weights) over the offsets u (in radii) in the tangent
    // plane.
    let (mut s0, mut s1, mut s2) = (0.0f64, [0.0f64; 2], [0.0f64; 3]);
    let (mut f0, mut f1) = ([0.0f64; 3], [[0.0f64; 2]; 3]);
    let (mut v0, mut v1, mut v2) = (0.0f64, [0.0f64; 2], [0.0f64; 3]);
    let (mut p0, mut p1) = (0.0f64, [0.0f64; 2]);
    let (mut q0, mut q1, mut q2) = (0.0f64, [0.0f64; 2], [0.0f64; 3]);
    let mut photons = 0u64;
    for (cell, d) in supporting(cells, near, radius) {
        let offset = (cell.centroid - vertex.position) / radius;
        let u = [f64::from(offset.dot(tangent)), f64::from(offset.dot(bitangent))];
        let uu = [u[0] * u[0], u[0] * u[1], u[1] * u[1]];
        let w = f64::from(1.0 - (d / radius).powi(2));
        let a = w * f64::from(cell.exposed_area);
        s0 += a;
        let v = w * w * cell.variance;
        v0 += v;
        let n = cell.photons as f64;
        let (p, q) = (w * n, w * w * n);
        p0 += p;
        q0 += q;
        for i in 0..2 {
            s1[i] += a * u[i];
            v1[i] += v * u[i];
            p1[i] += p * u[i];
            q1[i] += q * u[i];
        }
        for i in 0..3 {
            s2[i] += a * uu[i];
            v2[i] += v * uu[i];
            q2[i] += q * uu[i];
        }
        for k in 0..3 {
            let f = w * cell.flux[k];
            f0[k] += f;
            f1[k][0] += f * u[0];
            f1[k][1] += f * u[1];
        }
        photons += cell.photons;
    }
    if s0 <= 0.0 {
        return (Estimate::default(), [0.0; 2]);
    }
    // `g = (S₂ + λ I)⁻¹ S₁`. The ridge λ, a small share of the support's largest spread
    // about its mean, shrinks a gradient across a direction the support hardly spans (a
    // strip one element wide) towards zero instead of fitting it to noise, and leaves a
    // well-spanned support (a corner's quarter disc) nearly unbiased.
    let (c00, c01, c11) =
        (s2[0] / s0 - (s1[0] / s0).powi(2), s2[1] / s0 - s1[0] * s1[1] / (s0 * s0), s2[2] / s0 - (s1[1] / s0).powi(2));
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
                let leak = if on_floor(mesh.centroid(e as u32)) && element.exposed == 0.0 {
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
            let estimate = neighbourhoods.estimate(&mesh, buckets, &filter, fit);
            let seen = mesh.vertices().iter().zip(&estimate).filter(|(v, _)| {
                let reach = (v.position.x - 0.5).abs().max((v.position.z - 0.5).abs());
                on_floor(v.position) && v.normal.y > 0.5 && reach > 0.2 - 1e-6
            });
            for (v, e) in seen {
                assert!((e.lux[0] - 100.0).abs() < 1.0, "{fit:?} at {}: {} lux", v.position, e.lux[0]);
            }
        }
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
        let lux = |p: Vec3| 100.0 + 400.0 * f64::from(p.x) + 150.0 * f64::from(p.z);
        let flux: Vec<[f64; 3]> = (0..mesh.elements().len())
            .map(|e| [lux(mesh.centroid(e as u32)) * f64::from(mesh.elements()[e].area); 3])
            .collect();
        let photons = vec![1_000_000; flux.len()];
        let variance = vec![0.0; flux.len()];
        let filter = DensityFilter::for_element_size(0.05);
        let estimate = Neighbourhoods::new(&mesh, filter.max_radius).estimate(
            &mesh,
            Buckets { flux: &flux, photons: &photons, variance: &variance },
            &filter,
            Fit::Plane,
        );
        for (v, e) in mesh.vertices().iter().zip(&estimate) {
            let exact = lux(v.position);
            let relative = (f64::from(e.lux[0]) - exact).abs() / exact;
            assert!(relative < 0.01, "at {}: {} lux for {exact}", v.position, e.lux[0]);
        }
    }
}
