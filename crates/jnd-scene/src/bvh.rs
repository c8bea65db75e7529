//! Ray queries over a compressed-wide BVH (obvhs' CWBVH, Ylitie et al. 2017).
//!
//! Built once per scene; `&self` queries, so any number of threads can trace at once.
//! Leaf triangles are stored in BVH order (obvhs reports indices into its
//! `primitive_indices`, which this module maps back to scene triangles).

use std::time::Duration;

use glam::{Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::{Ray as ObRay, RayHit};
use rayon::prelude::*;

use crate::Triangle;

/// A ray: origin, unit direction, and the open interval of distances (m) searched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Origin.
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
    /// Nearest distance considered.
    pub t_min: f32,
    /// Farthest distance considered.
    pub t_max: f32,
}

impl Ray {
    /// A ray over (0, ∞).
    pub fn new(origin: Vec3, direction: Vec3) -> Self {
        Self { origin, direction, t_min: 0.0, t_max: f32::INFINITY }
    }
}

/// The closest intersection of a ray with the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Index of the scene triangle.
    pub triangle: u32,
    /// Distance along the ray (m).
    pub distance: f32,
    /// Barycentrics (u, v) of the hit on the triangle.
    pub barycentrics: (f32, f32),
    /// World-space hit point.
    pub point: Vec3,
    /// Unit geometric normal of the triangle.
    pub geometric_normal: Vec3,
    /// Interpolated unit shading normal.
    pub shading_normal: Vec3,
}

/// The direction handed to obvhs, with −0.0 components made +0.0: its traversal orders
/// children by the sign bits, and a negative zero sends axis-aligned rays down the wrong
/// octant (a ray along −x from the centre of a box would miss its walls).
fn traversal_direction(d: Vec3) -> Vec3A {
    Vec3A::from(d + Vec3::ZERO)
}

/// The acceleration structure of a scene.
pub struct Bvh {
    cwbvh: CwBvh,
    /// Triangles in BVH leaf order: obvhs' SIMD form for the traversal's leaf test, and
    /// ours for the barycentrics of the final hit.
    leaf: Vec<obvhs::triangle::Triangle>,
    ordered: Vec<Triangle>,
    /// Scene triangle index of each ordered triangle.
    order: Vec<u32>,
    /// Offset that keeps rays from re-hitting the surface they leave (m).
    epsilon: f32,
}

impl std::fmt::Debug for Bvh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Bvh({} triangles)", self.ordered.len())
    }
}

impl Bvh {
    /// Builds the BVH over `triangles` (obvhs' slow, high-quality PLOC build with
    /// reinsertion: on the 21 000-triangle theatre it takes about 30 ms and traces
    /// camera and shadow rays 30–50 % faster than the medium build).
    pub fn build(triangles: &[Triangle]) -> Self {
        let tris: Vec<obvhs::triangle::Triangle> = triangles
            .iter()
            .map(|t| obvhs::triangle::Triangle {
                v0: Vec3A::from(t.vertices[0]),
                v1: Vec3A::from(t.vertices[1]),
                v2: Vec3A::from(t.vertices[2]),
            })
            .collect();
        let cwbvh = if tris.is_empty() {
            CwBvh::default()
        } else {
            build_cwbvh_from_tris(&tris, BvhBuildParams::slow_build(), &mut Duration::default())
        };
        let order = cwbvh.primitive_indices.clone();
        let ordered = order.iter().map(|&i| triangles[i as usize]).collect();
        let leaf = order.iter().map(|&i| tris[i as usize]).collect();
        let extent = triangles
            .iter()
            .flat_map(|t| t.vertices)
            .fold(1.0f32, |m, v| m.max(v.x.abs()).max(v.y.abs()).max(v.z.abs()));
        Self { cwbvh, leaf, ordered, order, epsilon: 1e-5 * extent }
    }

    /// The distance rays keep from the surface they start on (m).
    pub fn epsilon(&self) -> f32 {
        self.epsilon
    }

    /// The closest hit along `ray`, if any.
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        if self.ordered.is_empty() {
            return None;
        }
        let ob = ObRay::new(Vec3A::from(ray.origin), traversal_direction(ray.direction), ray.t_min, ray.t_max);
        let mut hit = RayHit::none();
        let found = self.cwbvh.ray_traverse(ob, &mut hit, |r, id| self.leaf[id].intersect(r));
        if !found {
            return None;
        }
        let id = hit.primitive_id as usize;
        let tri = &self.ordered[id];
        // The winning triangle's barycentrics, clamped: obvhs' leaf test and ours round
        // differently, and a hit on a shared edge must not be lost to that.
        let (u, v) = tri.barycentrics_along(ray.origin, ray.direction);
        Some(Hit {
            triangle: self.order[id],
            distance: hit.t,
            barycentrics: (u, v),
            point: ray.origin + hit.t * ray.direction,
            geometric_normal: tri.geometric_normal(),
            shading_normal: tri.shading_normal(u, v),
        })
    }

    /// `true` when something blocks the open segment from `from` to `to`. `from` is
    /// pushed off its surface by [`Bvh::epsilon`] along `normal` (towards `to`), and the
    /// segment stops `epsilon` short of `to`, so neither end's own surface blocks it.
    pub fn occluded(&self, from: Vec3, normal: Vec3, to: Vec3) -> bool {
        if self.ordered.is_empty() {
            return false;
        }
        let d = to - from;
        let side = if normal.dot(d) >= 0.0 { 1.0 } else { -1.0 };
        let origin = from + side * self.epsilon * normal;
        let span = to - origin;
        let length = span.length();
        if length <= 2.0 * self.epsilon {
            return false;
        }
        let dir = span / length;
        let ob = ObRay::new(Vec3A::from(origin), traversal_direction(dir), self.epsilon, length - self.epsilon);
        !self.cwbvh.ray_traverse_miss(ob, |r, id| self.leaf[id].intersect(r))
    }

    /// `true` when a ray leaving `from` (off its surface) in `direction` hits nothing
    /// within `distance`: the shadow query for lights at infinity.
    pub fn occluded_towards(&self, from: Vec3, normal: Vec3, direction: Vec3, distance: f32) -> bool {
        self.occluded(from, normal, from + distance * direction)
    }

    /// [`Bvh::closest_hit`] for many rays, in parallel.
    pub fn closest_hits(&self, rays: &[Ray]) -> Vec<Option<Hit>> {
        rays.par_iter().map(|r| self.closest_hit(r)).collect()
    }

    /// [`Bvh::occluded`] for many segments `(from, normal, to)`, in parallel.
    pub fn occluded_batch(&self, segments: &[(Vec3, Vec3, Vec3)]) -> Vec<bool> {
        segments.par_iter().map(|&(a, n, b)| self.occluded(a, n, b)).collect()
    }
}
