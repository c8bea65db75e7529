//! Four triangles tested against one ray at once: Möller and Trumbore's test ("Fast,
//! minimum storage ray/triangle intersection", 1997) with the edges stored, in
//! structure-of-arrays form so each step is one 4-wide operation.

use glam::{BVec4A, Vec3, Vec4};

use super::WideRay;

/// How far outside its edges a hit still counts, in barycentric units: a ray through an
/// edge shared by two triangles must hit at least one of them, and both tests round.
const EDGE_TOLERANCE: f32 = 1.0 / (1 << 20) as f32;

/// Up to four triangles, lane by lane: a corner and the two edges leaving it. Unused
/// lanes hold NaN, which no comparison accepts.
#[derive(Debug, Clone, Copy)]
pub(super) struct Packet {
    corner: [Vec4; 3],
    edge1: [Vec4; 3],
    edge2: [Vec4; 3],
}

/// The lanes a ray hits, with each lane's distance and barycentrics (u, v) towards the
/// second and third corners.
pub(super) struct PacketHits {
    pub(super) lanes: u32,
    pub(super) distance: Vec4,
    pub(super) u: Vec4,
    pub(super) v: Vec4,
}

impl Packet {
    /// The packet of up to four triangles' corners.
    pub(super) fn new(triangles: &[[Vec3; 3]]) -> Self {
        debug_assert!(triangles.len() <= 4);
        let mut lanes = [[f32::NAN; 4]; 9];
        for (lane, t) in triangles.iter().enumerate() {
            let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
            for axis in 0..3 {
                lanes[axis][lane] = t[0][axis];
                lanes[3 + axis][lane] = e1[axis];
                lanes[6 + axis][lane] = e2[axis];
            }
        }
        let v = |i: usize| Vec4::from_array(lanes[i]);
        Self { corner: [v(0), v(1), v(2)], edge1: [v(3), v(4), v(5)], edge2: [v(6), v(7), v(8)] }
    }

    /// The lanes hit at a distance in the open interval (`t_min`, `t_max`).
    #[inline(always)]
    pub(super) fn intersect(&self, ray: &WideRay, t_min: f32, t_max: f32) -> PacketHits {
        let [dx, dy, dz] = ray.direction;
        let [e1x, e1y, e1z] = self.edge1;
        let [e2x, e2y, e2z] = self.edge2;
        let px = dy * e2z - dz * e2y;
        let py = dz * e2x - dx * e2z;
        let pz = dx * e2y - dy * e2x;
        let det = e1x * px + e1y * py + e1z * pz;
        let inv = det.recip();
        let sx = ray.origin[0] - self.corner[0];
        let sy = ray.origin[1] - self.corner[1];
        let sz = ray.origin[2] - self.corner[2];
        let u = (sx * px + sy * py + sz * pz) * inv;
        let qx = sy * e1z - sz * e1y;
        let qy = sz * e1x - sx * e1z;
        let qz = sx * e1y - sy * e1x;
        let v = (dx * qx + dy * qy + dz * qz) * inv;
        let t = (e2x * qx + e2y * qy + e2z * qz) * inv;
        let low = Vec4::splat(-EDGE_TOLERANCE);
        let inside: BVec4A = u.cmpge(low) & v.cmpge(low) & (u + v).cmple(Vec4::splat(1.0 + EDGE_TOLERANCE));
        let within = t.cmpgt(Vec4::splat(t_min)) & t.cmplt(Vec4::splat(t_max));
        PacketHits { lanes: (inside & within).bitmask(), distance: t, u, v }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3;

    #[test]
    fn each_lane_agrees_with_the_scalar_test_and_empty_lanes_never_hit() {
        let tris = [
            [vec3(-1.0, -1.0, 2.0), vec3(1.0, -1.0, 2.0), vec3(0.0, 1.0, 2.0)],
            [vec3(-1.0, -1.0, 3.0), vec3(1.0, -1.0, 3.0), vec3(0.0, 1.0, 3.0)],
            [vec3(2.0, 2.0, 1.0), vec3(3.0, 2.0, 1.0), vec3(2.0, 3.0, 1.0)],
        ];
        let packet = Packet::new(&tris);
        let ray = WideRay::new(vec3(0.1, 0.2, 0.0), Vec3::Z);
        let hits = packet.intersect(&ray, 0.0, f32::INFINITY);
        assert_eq!(hits.lanes, 0b011);
        for (lane, &corners) in tris.iter().enumerate().take(2) {
            let t = crate::Triangle::flat(corners, 0);
            let (d, u, v) = t.intersect(vec3(0.1, 0.2, 0.0), Vec3::Z, 0.0, f32::INFINITY).unwrap();
            assert!((hits.distance[lane] - d).abs() < 1e-6);
            assert!((hits.u[lane] - u).abs() < 1e-6 && (hits.v[lane] - v).abs() < 1e-6);
        }
        // The interval is open at both ends.
        assert_eq!(packet.intersect(&ray, 2.0, 3.0).lanes, 0);
        assert_eq!(packet.intersect(&ray, 1.0, 2.5).lanes, 0b001);
    }
}
