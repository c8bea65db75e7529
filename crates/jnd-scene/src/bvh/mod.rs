//! Ray queries over a four-wide bounding volume hierarchy.
//!
//! Each node holds its four children's boxes in structure-of-arrays form, so one ray meets
//! all four in a handful of 4-wide operations (the slab test of Kay and Kajiya, "Ray
//! tracing complex scenes", 1986, its far distance widened by 2γ₃ as in Ize, "Robust BVH
//! ray traversal", 2013, so rounding never loses a box); each leaf holds up to four
//! triangles tested together ([`packet`]).
//! The tree is built once per scene ([`build`]); queries take `&self`, so any number of
//! threads can trace at once.

mod build;
mod packet;

use glam::{Vec3, Vec4};
use rayon::prelude::*;

use crate::Triangle;
use build::{EMPTY, LEAF, Node, Tree};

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

/// Widens each box's far distance so that rounding in the slab test never culls a box
/// the ray touches: 1 + 2γ₃, γ₃ = 3u / (1 − 3u) for the unit roundoff u = 2⁻²⁴.
const FAR_WIDENING: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON / 2.0) / (1.0 - 3.0 * f32::EPSILON / 2.0);

/// A ray broadcast to four lanes, with what the slab test needs: the inverse direction and
/// which slab face each axis meets first.
struct WideRay {
    origin: [Vec4; 3],
    direction: [Vec4; 3],
    inverse: [Vec4; 3],
    /// Per axis, 1 where the ray runs towards −∞ (it meets a slab's max face first).
    negative: [usize; 3],
}

impl WideRay {
    fn new(origin: Vec3, direction: Vec3) -> Self {
        let splat = |v: Vec3| [Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z)];
        // A zero component is replaced by a tiny one of the same sign, so the inverse is
        // finite and the slab test never meets 0 · ∞; the sign (−0.0 too) says which face
        // of a slab the ray meets first.
        let nonzero = |c: f32| if c.abs() < 1e-20 { 1e-20f32.copysign(c) } else { c };
        let inverse = Vec3::new(nonzero(direction.x), nonzero(direction.y), nonzero(direction.z)).recip();
        Self {
            origin: splat(origin),
            direction: splat(direction),
            inverse: splat(inverse),
            negative: [(inverse.x < 0.0) as usize, (inverse.y < 0.0) as usize, (inverse.z < 0.0) as usize],
        }
    }
}

impl Node {
    /// The children the ray enters within (`t_min`, `t_max`), as a bit mask, and the
    /// distance at which it enters each.
    #[inline(always)]
    fn enter(&self, ray: &WideRay, t_min: f32, t_max: f32) -> (u32, Vec4) {
        let slab = |axis: usize| {
            let side = ray.negative[axis] & 1;
            let (near, far) = (self.slabs[axis][side], self.slabs[axis][side ^ 1]);
            ((near - ray.origin[axis]) * ray.inverse[axis], (far - ray.origin[axis]) * ray.inverse[axis])
        };
        let ((nx, fx), (ny, fy), (nz, fz)) = (slab(0), slab(1), slab(2));
        let near = nx.max(ny.max(nz.max(Vec4::splat(t_min))));
        let far = fx.min(fy.min(fz.min(Vec4::splat(t_max)))) * FAR_WIDENING;
        (near.cmple(far).bitmask(), near)
    }
}

/// Pending subtrees and the distance at which the ray enters each: a fixed array, and
/// past its end (only in very deep trees) the heap. The heap part is non-empty only while
/// the array is full, so it is always the top.
struct Stack {
    fixed: [(u32, f32); STACK],
    len: usize,
    spill: Vec<(u32, f32)>,
}

const STACK: usize = 64;

impl Stack {
    fn new() -> Self {
        Self { fixed: [(0, 0.0); STACK], len: 0, spill: Vec::new() }
    }

    #[inline(always)]
    fn push(&mut self, entry: (u32, f32)) {
        if self.len < STACK {
            self.fixed[self.len] = entry;
            self.len += 1;
        } else {
            self.spill.push(entry);
        }
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<(u32, f32)> {
        if self.len == STACK
            && let Some(entry) = self.spill.pop()
        {
            return Some(entry);
        }
        self.len = self.len.checked_sub(1)?;
        Some(self.fixed[self.len])
    }

    /// The latest pushed subtree entered no farther than `limit`, discarding the others.
    #[inline(always)]
    fn pop_within(&mut self, limit: f32) -> Option<u32> {
        while let Some((code, near)) = self.pop() {
            if near <= limit {
                return Some(code);
            }
        }
        None
    }
}

/// The acceleration structure of a scene.
pub struct Bvh {
    tree: Tree,
    /// The scene's triangles, for the normals of a hit.
    triangles: Vec<Triangle>,
    /// Offset that keeps rays from re-hitting the surface they leave (m).
    epsilon: f32,
}

impl std::fmt::Debug for Bvh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Bvh({} triangles, {} nodes)", self.triangles.len(), self.tree.nodes.len())
    }
}

impl Bvh {
    /// Builds the BVH over `triangles`.
    pub fn build(triangles: &[Triangle]) -> Self {
        let corners: Vec<[Vec3; 3]> = triangles.iter().map(|t| t.vertices).collect();
        let extent = corners.iter().flatten().fold(1.0f32, |m, v| m.max(v.abs().max_element()));
        Self { tree: Tree::build(&corners), triangles: triangles.to_vec(), epsilon: 1e-5 * extent }
    }

    /// The distance rays keep from the surface they start on (m).
    pub fn epsilon(&self) -> f32 {
        self.epsilon
    }

    /// The closest hit along `ray`, if any.
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        if self.tree.nodes.is_empty() {
            return None;
        }
        let wide = WideRay::new(ray.origin, ray.direction);
        let mut best = ray.t_max;
        let mut found = None;
        let mut stack = Stack::new();
        let mut current = 0u32;
        loop {
            // Down through inner nodes, into the nearest child entered; the other children
            // entered wait on the stack, farthest lowest.
            while current & LEAF == 0 {
                let node = &self.tree.nodes[current as usize];
                let (mask, nears) = node.enter(&wide, ray.t_min, best);
                if mask == 0 {
                    break;
                }
                let first = mask.trailing_zeros() as usize;
                let rest = mask & (mask - 1);
                if rest == 0 {
                    current = node.child[first];
                    continue;
                }
                let nears = nears.to_array();
                let second = rest.trailing_zeros() as usize;
                if rest & (rest - 1) == 0 {
                    let (near, far) = if nears[first] <= nears[second] { (first, second) } else { (second, first) };
                    stack.push((node.child[far], nears[far]));
                    current = node.child[near];
                    continue;
                }
                let mut entered = [(EMPTY, 0.0f32); 4];
                let mut count = 0;
                let mut bits = mask;
                while bits != 0 {
                    let slot = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let entry = (node.child[slot], nears[slot]);
                    let mut i = count;
                    while i > 0 && entered[i - 1].1 < entry.1 {
                        entered[i] = entered[i - 1];
                        i -= 1;
                    }
                    entered[i] = entry;
                    count += 1;
                }
                for &entry in &entered[..count - 1] {
                    stack.push(entry);
                }
                current = entered[count - 1].0;
            }
            if current & LEAF != 0 {
                let packet = (current & !LEAF) as usize;
                let hits = self.tree.packets[packet].intersect(&wide, ray.t_min, best);
                // Lanes read from an array: indexing the vector itself compiles to a jump.
                let distance = hits.distance.to_array();
                let mut lanes = hits.lanes;
                while lanes != 0 {
                    let lane = lanes.trailing_zeros() as usize;
                    lanes &= lanes - 1;
                    if distance[lane] < best {
                        best = distance[lane];
                        found = Some((packet, lane, hits.u, hits.v));
                    }
                }
            }
            // Next: the nearest pending subtree the ray enters before the best hit so far.
            match stack.pop_within(best) {
                Some(code) => current = code,
                None => break,
            }
        }
        let (packet, lane, u, v) = found?;
        let triangle = self.tree.lane_triangle[packet][lane];
        let (u, v) = (u.to_array()[lane], v.to_array()[lane]);
        let tri = &self.triangles[triangle as usize];
        // Clamped: a hit within the edge tolerance may lie just outside the triangle.
        let u = u.clamp(0.0, 1.0);
        let v = v.clamp(0.0, 1.0 - u);
        Some(Hit {
            triangle,
            distance: best,
            barycentrics: (u, v),
            point: ray.origin + best * ray.direction,
            geometric_normal: tri.geometric_normal(),
            shading_normal: tri.shading_normal(u, v),
        })
    }

    /// `true` when anything is hit along `direction` from `origin` within (`t_min`, `t_max`).
    fn any_hit(&self, origin: Vec3, direction: Vec3, t_min: f32, t_max: f32) -> bool {
        if self.tree.nodes.is_empty() {
            return false;
        }
        let wide = WideRay::new(origin, direction);
        let mut stack = Stack::new();
        stack.push((0, t_min));
        while let Some((code, _)) = stack.pop() {
            if code & LEAF != 0 {
                if self.tree.packets[(code & !LEAF) as usize].intersect(&wide, t_min, t_max).lanes != 0 {
                    return true;
                }
                continue;
            }
            let node = &self.tree.nodes[code as usize];
            let (mut bits, _) = node.enter(&wide, t_min, t_max);
            while bits != 0 {
                let slot = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                stack.push((node.child[slot], 0.0));
            }
        }
        false
    }

    /// `true` when something blocks the open segment from `from` to `to`. `from` is
    /// pushed off its surface by [`Bvh::epsilon`] along `normal` (towards `to`), and the
    /// segment stops `epsilon` short of `to`, so neither end's own surface blocks it.
    pub fn occluded(&self, from: Vec3, normal: Vec3, to: Vec3) -> bool {
        let d = to - from;
        let side = if normal.dot(d) >= 0.0 { 1.0 } else { -1.0 };
        let origin = from + side * self.epsilon * normal;
        let span = to - origin;
        let length = span.length();
        if length <= 2.0 * self.epsilon {
            return false;
        }
        self.any_hit(origin, span / length, self.epsilon, length - self.epsilon)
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
