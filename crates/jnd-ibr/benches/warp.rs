//! The warp's cost per megapixel: a 1280 × 800 (1.02 Mpx) view of a post in front of a
//! wall and a floor, warped into a camera a step and a turn away.
//!
//! `cargo bench -p jnd-ibr --bench warp`

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{Mat4, Quat, Vec3};
use jnd_ibr::{Frame, image_velocity, warp};
use jnd_image::{GrayImage, RgbImage};
use jnd_scene::Camera;

fn camera(position: Vec3, yaw: f32) -> Camera {
    let projection = jnd_scene::Projection::Perspective { vertical_fov: 1.0 };
    Camera::from_world(
        "c".into(),
        Mat4::from_rotation_translation(Quat::from_rotation_y(yaw), position),
        projection,
        None,
    )
}

fn frame(w: usize, h: usize) -> Frame {
    let camera = camera(Vec3::ZERO, 0.0);
    let plane = |o: Vec3, d: Vec3, n: Vec3, c: f32| {
        let t = (c - n.dot(o)) / n.dot(d);
        if t > 0.0 { t } else { f32::INFINITY }
    };
    let depth = GrayImage::from_fn(w, h, |x, y| {
        let r = camera.ray(x as f32 + 0.5, y as f32 + 0.5, w, h);
        let post = plane(r.origin, r.direction, Vec3::Z, -2.0);
        let hit = r.origin + post * r.direction;
        let post = if hit.x.abs() < 0.2 { post } else { f32::INFINITY };
        post.min(plane(r.origin, r.direction, Vec3::Z, -6.0)).min(plane(r.origin, r.direction, Vec3::Y, -1.5))
    });
    Frame { camera, colour: RgbImage::new(w, h, [20.0; 3]), depth, item: GrayImage::new(w, h, 1.0) }
}

fn bench(c: &mut Criterion) {
    let (w, h) = (1280, 800);
    let f = frame(w, h);
    let target = camera(Vec3::new(0.2, 0.0, -0.1), 0.05);
    let mut group = c.benchmark_group("ibr");
    group.sample_size(10);
    group.bench_function("warp 1280x800", |b| b.iter(|| warp(&f, &target)));
    group.bench_function("velocity 1280x800", |b| {
        b.iter(|| image_velocity(&f.camera, &f.depth, &camera(Vec3::new(-0.02, 0.0, 0.0), 0.0), &target, 25.0, 40.0))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
