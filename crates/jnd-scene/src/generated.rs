//! Generated scenes for tests and benchmarks that need many lights in a building: a floor
//! of square rooms with door gaps and ceiling luminaires, and receivers on its work plane
//! and walls. (`cargo xtask building` writes larger floors of this kind as glTF.)

use glam::Vec3;

use crate::{Light, Scene, SurfaceMaterial, Triangle, axis_aligned_box, quad};

/// The side of a room (m).
pub const ROOM: f32 = 8.0;

/// A floor of `side × side` rooms [`ROOM`] square and 3 m high, walls 0.2 m thick with a
/// 1 m door gap, grey (ρ = 0.5), and `per_room` lights at 2.8 m in each: point lights and
/// downward spots (60° cut-off) in turn, of 200 to 360 cd.
pub fn floor_of_rooms(side: usize, per_room: usize) -> Scene {
    let room = ROOM;
    let extent = side as f32 * room;
    let mut triangles: Vec<Triangle> = quad(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, extent),
        Vec3::new(extent, 0.0, extent),
        Vec3::new(extent, 0.0, 0.0),
        0,
    )
    .to_vec();
    for i in 0..=side {
        for j in 0..side {
            let (a, b) = (i as f32 * room, j as f32 * room);
            // A wall along z at x = a and one along x at z = a, each with a door gap.
            for (lo, hi) in [(b, b + 3.0), (b + 4.0, b + room)] {
                triangles.extend(axis_aligned_box(Vec3::new(a - 0.1, 0.0, lo), Vec3::new(a + 0.1, 3.0, hi), false, 0));
                triangles.extend(axis_aligned_box(Vec3::new(lo, 0.0, a - 0.1), Vec3::new(hi, 3.0, a + 0.1), false, 0));
            }
        }
    }
    let mut lights = Vec::new();
    for r in 0..side * side {
        let (x0, z0) = ((r % side) as f32 * room, (r / side) as f32 * room);
        for k in 0..per_room {
            let t = (k as f32 + 0.5) / per_room as f32;
            let position =
                Vec3::new(x0 + 1.0 + 6.0 * t, 2.8, z0 + 2.0 + 4.0 * ((k * 7 % per_room) as f32 / per_room as f32));
            let intensity = [200.0 + 40.0 * ((r + k) % 5) as f32; 3];
            lights.push(if k % 2 == 0 {
                Light::Point { position, intensity }
            } else {
                Light::Spot { position, direction: Vec3::NEG_Y, intensity, cos_inner: 0.8, cos_outer: 0.5 }
            });
        }
    }
    Scene::new(triangles, vec![SurfaceMaterial::lambertian("grey", [0.5; 3], [0.0; 3])], lights, Vec::new())
}

/// `count` receivers (point, unit normal) spread over the floor by golden-ratio sequences:
/// three in four on the work plane (0.8 m) facing up, one in four 1.5 m up against a wall's
/// +x face, facing +x.
pub fn receivers(scene: &Scene, count: usize) -> Vec<(Vec3, Vec3)> {
    let size = scene.bounds().size();
    (0..count)
        .map(|i| {
            let (u, v) = ((i as f32 * 0.618_034).fract(), (i as f32 * 0.381_966 + 0.1).fract());
            if i % 4 == 3 {
                let x = (u * size.x / ROOM).floor() * ROOM + 0.11;
                (Vec3::new(x, 1.5, v * size.z), Vec3::X)
            } else {
                (Vec3::new(u * size.x, 0.8, v * size.z), Vec3::Y)
            }
        })
        .collect()
}
