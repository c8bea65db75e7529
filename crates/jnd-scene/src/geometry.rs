//! World-space triangles: what every ray query and lighting algorithm works on.
//!
//! Meshes are flattened at import: node transforms applied to positions, normals
//! transformed by the inverse transpose and renormalised, so a [`Triangle`] needs nothing
//! else to be intersected, shaded or sampled.

use glam::{Vec2, Vec3};

/// One triangle in world space (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    /// Corner positions.
    pub vertices: [Vec3; 3],
    /// Shading normals at the corners (unit length; the geometric normal where the file
    /// has none).
    pub normals: [Vec3; 3],
    /// Texture coordinates at the corners, where the file has them.
    pub uvs: Option<[Vec2; 3]>,
    /// Index into the scene's materials.
    pub material: u32,
    /// The object it belongs to: one per mesh instance (a glTF node's mesh), numbered in
    /// the order the scene is read; 0 for triangles built without one.
    pub object: u32,
}

impl Triangle {
    /// A triangle with flat shading normals and no texture coordinates.
    pub fn flat(vertices: [Vec3; 3], material: u32) -> Self {
        let n = (vertices[1] - vertices[0]).cross(vertices[2] - vertices[0]).normalize_or_zero();
        Self { vertices, normals: [n; 3], uvs: None, material, object: 0 }
    }

    /// Unit geometric normal, by the right-hand rule over the corners' order.
    pub fn geometric_normal(&self) -> Vec3 {
        (self.vertices[1] - self.vertices[0]).cross(self.vertices[2] - self.vertices[0]).normalize_or_zero()
    }

    /// Area in m².
    pub fn area(&self) -> f32 {
        0.5 * (self.vertices[1] - self.vertices[0]).cross(self.vertices[2] - self.vertices[0]).length()
    }

    /// The point at barycentrics (u, v): `(1 − u − v) v0 + u v1 + v v2`.
    pub fn point(&self, u: f32, v: f32) -> Vec3 {
        (1.0 - u - v) * self.vertices[0] + u * self.vertices[1] + v * self.vertices[2]
    }

    /// The interpolated, renormalised shading normal at barycentrics (u, v).
    pub fn shading_normal(&self, u: f32, v: f32) -> Vec3 {
        let n = (1.0 - u - v) * self.normals[0] + u * self.normals[1] + v * self.normals[2];
        n.try_normalize().unwrap_or_else(|| self.geometric_normal())
    }

    /// Texture coordinates at barycentrics (u, v), where the triangle has them.
    pub fn uv(&self, u: f32, v: f32) -> Option<Vec2> {
        self.uvs.map(|t| (1.0 - u - v) * t[0] + u * t[1] + v * t[2])
    }

    /// A point uniformly distributed over the triangle from two uniform numbers in [0, 1).
    pub fn sample_uniform(&self, r1: f32, r2: f32) -> Vec3 {
        let s = r1.sqrt();
        self.point(s * (1.0 - r2), s * r2)
    }

    /// The barycentrics (u, v) where the line `origin + t · direction` crosses the
    /// triangle's plane, clamped onto the triangle (for a hit already found).
    pub fn barycentrics_along(&self, origin: Vec3, direction: Vec3) -> (f32, f32) {
        let e1 = self.vertices[1] - self.vertices[0];
        let e2 = self.vertices[2] - self.vertices[0];
        let p = direction.cross(e2);
        let det = e1.dot(p);
        if det == 0.0 || !det.is_finite() {
            return (1.0 / 3.0, 1.0 / 3.0);
        }
        let s = origin - self.vertices[0];
        let u = (s.dot(p) / det).clamp(0.0, 1.0);
        let v = (direction.dot(s.cross(e1)) / det).clamp(0.0, 1.0 - u);
        (u, v)
    }

    /// Ray–triangle intersection (Möller and Trumbore 1997): the distance along `direction`
    /// and the barycentrics (u, v) of the hit, for `t` in (`t_min`, `t_max`). Edges belong
    /// to the triangle (u, v, 1 − u − v ≥ 0), so a ray through an edge shared by two
    /// triangles hits at least one of them; a ray in the triangle's plane misses.
    pub fn intersect(&self, origin: Vec3, direction: Vec3, t_min: f32, t_max: f32) -> Option<(f32, f32, f32)> {
        let e1 = self.vertices[1] - self.vertices[0];
        let e2 = self.vertices[2] - self.vertices[0];
        let p = direction.cross(e2);
        let det = e1.dot(p);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv = 1.0 / det;
        let s = origin - self.vertices[0];
        let u = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = s.cross(e1);
        let v = direction.dot(q) * inv;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        let t = e2.dot(q) * inv;
        (t > t_min && t < t_max).then_some((t, u, v))
    }
}

/// The two triangles of the planar quad a–b–c–d (corners in order; the normal follows the
/// right-hand rule over a → b → c).
pub fn quad(a: Vec3, b: Vec3, c: Vec3, d: Vec3, material: u32) -> [Triangle; 2] {
    [Triangle::flat([a, b, c], material), Triangle::flat([a, c, d], material)]
}

/// The twelve triangles of the box from `min` to `max`, normals facing in (an enclosure,
/// `inward`) or out (a solid block).
pub fn axis_aligned_box(min: Vec3, max: Vec3, inward: bool, material: u32) -> Vec<Triangle> {
    let corner = |i: usize| {
        Vec3::new(
            if i & 1 == 0 { min.x } else { max.x },
            if i & 2 == 0 { min.y } else { max.y },
            if i & 4 == 0 { min.z } else { max.z },
        )
    };
    // Faces with outward normals: −x, +x, −y, +y, −z, +z.
    let faces = [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]];
    faces
        .iter()
        .flat_map(|f| {
            let [a, b, c, d] = f.map(corner);
            if inward { quad(a, d, c, b, material) } else { quad(a, b, c, d, material) }
        })
        .collect()
}

/// An axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Bounds {
    /// The box around `points`; `None` when there are none.
    pub fn around(points: impl IntoIterator<Item = Vec3>) -> Option<Self> {
        let mut it = points.into_iter();
        let first = it.next()?;
        Some(it.fold(Self { min: first, max: first }, |b, p| Self { min: b.min.min(p), max: b.max.max(p) }))
    }

    /// Diagonal extent.
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }

    /// Centre.
    pub fn centre(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3;

    fn unit() -> Triangle {
        Triangle::flat([vec3(0.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0)], 0)
    }

    #[test]
    fn a_perpendicular_ray_hits_at_the_hand_computed_point() {
        let (t, u, v) = unit().intersect(vec3(0.25, 0.5, 2.0), vec3(0.0, 0.0, -1.0), 0.0, f32::INFINITY).unwrap();
        assert!((t - 2.0).abs() < 1e-6 && (u - 0.25).abs() < 1e-6 && (v - 0.5).abs() < 1e-6);
        assert_eq!(unit().geometric_normal(), vec3(0.0, 0.0, 1.0));
        assert!((unit().area() - 0.5).abs() < 1e-7);
    }

    #[test]
    fn edges_and_vertices_belong_to_the_triangle() {
        let t = unit();
        let down = vec3(0.0, 0.0, -1.0);
        // On the hypotenuse u + v = 1, on the u = 0 edge, and on a vertex.
        for p in [vec3(0.5, 0.5, 1.0), vec3(0.0, 0.3, 1.0), vec3(1.0, 0.0, 1.0)] {
            assert!(t.intersect(p, down, 0.0, f32::INFINITY).is_some(), "{p}");
        }
        assert!(t.intersect(vec3(0.5001, 0.5001, 1.0), down, 0.0, f32::INFINITY).is_none());
    }

    #[test]
    fn grazing_and_backward_rays_miss() {
        let t = unit();
        assert!(t.intersect(vec3(-1.0, 0.2, 0.0), vec3(1.0, 0.0, 0.0), 0.0, f32::INFINITY).is_none());
        assert!(t.intersect(vec3(0.2, 0.2, 1.0), vec3(0.0, 0.0, 1.0), 0.0, f32::INFINITY).is_none());
        assert!(t.intersect(vec3(0.2, 0.2, 1.0), vec3(0.0, 0.0, -1.0), 0.0, 0.5).is_none());
        // Slightly off the plane and nearly parallel: it still meets the plane, on the u = 0 edge.
        let (d, u, _) = t.intersect(vec3(-1.0, 0.2, 0.001), vec3(1.0, 0.0, -0.001).normalize(), 0.0, 10.0).unwrap();
        assert!((d - 1.0).abs() < 1e-5 && u.abs() < 1e-5, "{d} {u}");
    }

    #[test]
    fn uniform_samples_stay_inside_and_cover_evenly() {
        let t = unit();
        let mut inside_small = 0;
        let n = 100;
        for i in 0..n {
            for j in 0..n {
                let p = t.sample_uniform((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                assert!(p.x >= -1e-6 && p.y >= -1e-6 && p.x + p.y <= 1.0 + 1e-6);
                if p.x + p.y < 0.5f32.sqrt() {
                    inside_small += 1;
                }
            }
        }
        // The triangle x + y < 1/√2 has half the area.
        let share = inside_small as f64 / (n * n) as f64;
        assert!((share - 0.5).abs() < 0.01, "{share}");
    }
}
