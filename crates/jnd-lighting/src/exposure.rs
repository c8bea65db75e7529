//! Which share of each element light can reach.
//!
//! Where one object rests on another — a block on a floor, a lamp mounted flush with a
//! ceiling, a mirror hung a few millimetres off a wall — the surface underneath goes on
//! behind it, and its elements there receive no light at all. A density estimate that
//! divides the flux it gathers by their area as well darkens the visible surface next to
//! the contact by up to half, within the filter's reach: the dark rim around a ceiling
//! lamp, the dark band where a box stands on the floor. The estimate therefore divides by
//! the *exposed* area (the boundary correction of density estimation at the edge of the
//! support: the kernel is normalised over the part of it where photons can land).
//!
//! A point is covered when nothing can send it light: with a one-sided mesh, light comes
//! only from the front of surfaces or from beyond the scene, so every ray leaving the point
//! into its hemisphere must meet the back of a surface. Each element is probed at the
//! centroids of its four midpoint sub-triangles (its exposed share is then a multiple of
//! ¼): a ray along the normal first, which for almost every point meets a surface's front
//! or nothing and settles it; only when it meets a back face do sixteen more rays, at
//! grazing and at steep elevations all round, confirm that the point is enclosed.

use std::sync::LazyLock;

use glam::Vec3;
use jnd_scene::{Ray, Scene};

/// Elevations (radians above the surface) of the confirming probes, eight azimuths each.
const PROBE_ELEVATIONS: [f32; 2] = [0.17, 0.79];

/// The confirming probes in a frame whose third axis is the normal: `[t, b, n]` components.
static CONFIRMING: LazyLock<[[f32; 3]; 16]> = LazyLock::new(|| {
    std::array::from_fn(|i| {
        let (elevation, k) = (PROBE_ELEVATIONS[i / 8], i % 8);
        let azimuth = 0.37 + k as f32 * std::f32::consts::FRAC_PI_4;
        [elevation.cos() * azimuth.cos(), elevation.cos() * azimuth.sin(), elevation.sin()]
    })
});

/// The share of the triangle `corners` (facing `normal`) that light can reach: 0, ¼, ½, ¾
/// or 1; a *fine* element (a model triangle below the mesh's resolution) is probed once, at
/// its centroid, and is 0 or 1.
pub(crate) fn exposed_share(scene: &Scene, corners: [Vec3; 3], normal: Vec3, fine: bool) -> f32 {
    let [a, b, c] = corners;
    if fine {
        return if covered(scene, (a + b + c) / 3.0, normal) { 0.0 } else { 1.0 };
    }
    let (ab, bc, ca) = ((a + b) / 2.0, (b + c) / 2.0, (c + a) / 2.0);
    let points = [(a + ab + ca) / 3.0, (b + ab + bc) / 3.0, (c + bc + ca) / 3.0, (ab + bc + ca) / 3.0];
    points.iter().filter(|&&p| !covered(scene, p, normal)).count() as f32 / 4.0
}

/// `true` when every probe from `point` (on a surface facing `normal`) meets the back of a
/// surface: the one near the normal, which settles almost every point, then the confirming
/// ones round it. All are off the axes and diagonals, so that no probe runs exactly along an
/// edge of an axis-aligned scene, where a ray can slip between two triangles.
fn covered(scene: &Scene, point: Vec3, normal: Vec3) -> bool {
    let t = normal.any_orthonormal_vector();
    let b = normal.cross(t);
    let origin = point + scene.bvh().epsilon() * normal;
    let meets_back = |direction: Vec3| {
        scene.bvh().closest_hit(&Ray::new(origin, direction)).is_some_and(|h| h.geometric_normal.dot(direction) > 0.0)
    };
    meets_back((normal + 0.011 * t + 0.007 * b).normalize())
        && CONFIRMING.iter().all(|&[x, y, z]| meets_back(x * t + y * b + z * normal))
}

#[cfg(test)]
mod tests {
    use glam::Vec3;
    use jnd_scene::{Scene, SurfaceMaterial, Triangle, axis_aligned_box};

    use crate::{ElementId, LightingMesh};

    /// A room 4 m square and 2.5 m high, its floor at y = 0, with `furniture`.
    fn room(furniture: Vec<Triangle>) -> Scene {
        let mut triangles = axis_aligned_box(Vec3::new(-2.0, 0.0, -2.0), Vec3::new(2.0, 2.5, 2.0), true, 0);
        triangles.extend(furniture);
        Scene::new(triangles, vec![SurfaceMaterial::lambertian("grey", [0.5; 3], [0.0; 3])], Vec::new(), Vec::new())
    }

    /// The horizontal square of half-side `half` at height `y` facing up or down.
    fn square(half: f32, y: f32, up: bool) -> Vec<Triangle> {
        let c = [[-half, -half], [half, -half], [half, half], [-half, half]].map(|[x, z]| Vec3::new(x, y, z));
        let orient = |t: [Vec3; 3]| {
            let facing_up = (t[1] - t[0]).cross(t[2] - t[0]).y > 0.0;
            Triangle::flat(if facing_up == up { t } else { [t[0], t[2], t[1]] }, 0)
        };
        vec![orient([c[0], c[1], c[2]]), orient([c[0], c[2], c[3]])]
    }

    /// The exposed shares of the elements of the room's floor (`y = 0`, facing up) or
    /// ceiling (facing down) whose centroids lie within `half − margin` of the vertical axis, and of
    /// those beyond `half + margin`.
    fn shares(mesh: &LightingMesh, floor: bool, half: f32, margin: f32) -> (Vec<f32>, Vec<f32>) {
        let (mut inside, mut outside) = (Vec::new(), Vec::new());
        for (id, e) in mesh.elements().iter().enumerate() {
            let (c, up) = (mesh.centroid(ElementId::from_index(id)), mesh.vertices()[e.vertices[0].index()].normal.y);
            if (floor && (c.y.abs() > 1e-6 || up < 0.5)) || (!floor && ((c.y - 2.5).abs() > 1e-6 || up > -0.5)) {
                continue;
            }
            let reach = c.x.abs().max(c.z.abs());
            if reach < half - margin {
                inside.push(e.exposed);
            } else if reach > half + margin {
                outside.push(e.exposed);
            }
        }
        (inside, outside)
    }

    #[test]
    fn a_block_standing_on_a_floor_covers_the_floor_beneath_it_and_nothing_else() {
        let block = axis_aligned_box(Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.5, 1.0, 0.5), false, 0);
        let mesh = LightingMesh::build(&room(block), 0.1);
        let (inside, outside) = shares(&mesh, true, 0.5, 0.1);
        assert!(!inside.is_empty() && inside.iter().all(|&s| s == 0.0), "under the block: {inside:?}");
        assert!(!outside.is_empty() && outside.iter().all(|&s| s == 1.0), "around it: {outside:?}");
        // The covered area is the block's footprint, to within the elements its outline
        // crosses, whose exposed share is a multiple of ¼.
        let covered: f32 = mesh
            .elements()
            .iter()
            .enumerate()
            .filter(|&(id, e)| {
                mesh.centroid(ElementId::from_index(id)).y.abs() < 1e-6
                    && mesh.vertices()[e.vertices[0].index()].normal.y > 0.5
            })
            .map(|(_, e)| e.area * (1.0 - e.exposed))
            .sum();
        assert!((covered - 1.0).abs() < 0.05, "covered {covered} m²");
    }

    #[test]
    fn a_lamp_a_tenth_of_a_millimetre_below_a_ceiling_covers_it() {
        let mesh = LightingMesh::build(&room(square(0.5, 2.5 - 1e-4, false)), 0.1);
        let (inside, outside) = shares(&mesh, false, 0.5, 0.1);
        assert!(!inside.is_empty() && inside.iter().all(|&s| s == 0.0), "behind the lamp: {inside:?}");
        assert!(!outside.is_empty() && outside.iter().all(|&s| s == 1.0), "around it: {outside:?}");
    }

    #[test]
    fn light_reaches_the_floor_under_a_table_top_from_the_side() {
        let mesh = LightingMesh::build(&room(square(0.5, 0.7, true)), 0.1);
        let (inside, outside) = shares(&mesh, true, 0.5, 0.0);
        assert!(!inside.is_empty() && inside.iter().chain(&outside).all(|&s| s == 1.0));
    }
}
