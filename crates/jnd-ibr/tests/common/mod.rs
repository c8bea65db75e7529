//! Analytic frames: views of planes, with the exact depth of every pixel.

#![allow(dead_code)]

use glam::{Mat4, Quat, Vec3};
use jnd_ibr::Frame;
use jnd_image::{GrayImage, RgbImage};
use jnd_scene::Camera;

/// A camera at `position` turned `yaw` radians about +Y, 60° vertical field of view.
pub fn camera(position: Vec3, yaw: f32) -> Camera {
    Camera::from_world(
        "c".into(),
        Mat4::from_rotation_translation(Quat::from_rotation_y(yaw), position),
        jnd_scene::Projection::Perspective { vertical_fov: 60f32.to_radians() },
        None,
    )
}

/// The distance along a ray to the plane `n · p = c`, +∞ if it misses.
pub fn to_plane(origin: Vec3, direction: Vec3, n: Vec3, c: f32) -> f32 {
    let t = (c - n.dot(origin)) / n.dot(direction);
    if t > 0.0 { t } else { f32::INFINITY }
}

/// The view of `camera` of the scene `distance(origin, direction) -> (t, item)`, each pixel's
/// colour holding the source pixel's own coordinates (R = x + ½, G = y + ½) so a warp shows
/// where each target pixel came from.
pub fn frame(camera: Camera, w: usize, h: usize, scene: impl Fn(Vec3, Vec3) -> (f32, f32)) -> Frame {
    let mut depth = GrayImage::new(w, h, f32::INFINITY);
    let mut item = GrayImage::new(w, h, 0.0);
    for y in 0..h {
        for x in 0..w {
            let r = camera.ray(x as f32 + 0.5, y as f32 + 0.5, w, h);
            let (t, id) = scene(r.origin, r.direction);
            depth.pixels_mut()[y * w + x] = t;
            item.pixels_mut()[y * w + x] = if t.is_finite() { id } else { 0.0 };
        }
    }
    let colour = RgbImage::from_fn(w, h, |x, y| [x as f32 + 0.5, y as f32 + 0.5, 1.0]);
    Frame { camera, colour, depth, item }
}

/// A wall at z = −`distance`.
pub fn wall(distance: f32) -> impl Fn(Vec3, Vec3) -> (f32, f32) {
    move |o, d| (to_plane(o, d, Vec3::Z, -distance), 1.0)
}
