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
//! with `Φ_e` the flux in element `e`'s bucket, `A_e` its area and `d_e` the distance from
//! `v` to its centroid. The ratio form is exact for uniform illuminance whatever the element
//! sizes, and at the border of a surface (where the kernel is cut off) it does not darken.
//!
//! The radius trades noise for blur and shrinks as photons accumulate, as in the original:
//! it is the distance within which the buckets hold `K = 1/ε²` photons for a target relative
//! error `ε` (Poisson statistics), clamped to `[r_min, r_max]` — wide early, so the first
//! images are smooth and meaningful, narrow late, so the estimate loses its blur as it
//! converges. `r_min = r_max` gives a fixed filter.

use std::collections::HashMap;

use glam::Vec3;
use jnd_image::Rgb;
use rayon::prelude::*;

use crate::mesh::{Estimate, LightingMesh};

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
        let mut grid = CentroidGrid::new();
        for (id, e) in mesh.elements().iter().enumerate() {
            if e.parent.is_none() {
                let c = mesh.centroid(id as u32);
                grid.entry((e.surface, cell_of(c, cell))).or_default().push((id as u32, c));
            }
        }
        let mut n = Self { near: Vec::new(), radius: cell, grid };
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
        let (radius, grid) = (self.radius, &self.grid);
        // A little wide, so that rounding never drops a centroid `distance < radius` keeps.
        let radius_squared = radius * radius * (1.0 + 4.0 * f32::EPSILON);
        let added: Vec<Vec<(u32, f32)>> = mesh.vertices()[self.near.len()..]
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
                found
            })
            .collect();
        self.near.extend(added);
    }

    /// The filtered estimate at every vertex, from `buckets` per element (leaves and the
    /// elements split above them alike; their sums go to the uniform element they descend
    /// from).
    pub fn estimate(&self, mesh: &LightingMesh, buckets: Buckets<'_>, filter: &DensityFilter) -> Vec<Estimate> {
        let elements = mesh.elements();
        let (mut flux, mut photons, mut variance) =
            (buckets.flux.to_vec(), buckets.photons.to_vec(), buckets.variance.to_vec());
        // Children come after their parents: adding from the last element back carries every
        // leaf's sums up to its uniform element.
        for e in (0..elements.len()).rev() {
            if let Some(p) = elements[e].parent {
                let p = p as usize;
                for k in 0..3 {
                    flux[p][k] += flux[e][k];
                }
                photons[p] += photons[e];
                variance[p] += variance[e];
            }
        }
        let buckets = Buckets { flux: &flux, photons: &photons, variance: &variance };
        let wanted = filter.photons_wanted();
        self.near
            .par_iter()
            .map(|near| {
                let mut count = 0.0;
                let mut radius = filter.max_radius;
                for &(id, d) in near {
                    count += buckets.photons[id as usize] as f64;
                    if count >= wanted {
                        radius = 1.25 * d;
                        break;
                    }
                }
                let radius = radius.clamp(filter.min_radius, filter.max_radius);
                let (mut flux, mut area, mut var, mut photons) = ([0.0f64; 3], 0.0f64, 0.0f64, 0u64);
                for &(id, d) in near.iter().take_while(|&&(_, d)| d < radius) {
                    let w = f64::from(1.0 - (d / radius).powi(2));
                    let e = id as usize;
                    for (f, b) in flux.iter_mut().zip(buckets.flux[e]) {
                        *f += w * b;
                    }
                    area += w * f64::from(mesh.elements()[e].area);
                    var += w * w * buckets.variance[e];
                    photons += buckets.photons[e];
                }
                if area <= 0.0 {
                    return Estimate::default();
                }
                let lux: Rgb = flux.map(|f| (f / area) as f32);
                Estimate { lux, samples: photons, variance: (var / (area * area)) as f32 }
            })
            .collect()
    }
}

/// The grid cell of side `cell` holding `p`.
fn cell_of(p: Vec3, cell: f32) -> [i32; 3] {
    (p / cell).floor().as_ivec3().to_array()
}
