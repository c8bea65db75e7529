//! Warping, pixel flow and holes against the geometry they come from.

mod common;

use glam::{Vec2, Vec3};
use jnd_ibr::{composite, image_velocity, pixel_flow, warp};

#[test]
fn the_warp_of_a_plane_is_its_homography() {
    let (w, h) = (160, 120);
    // A tilted plane (a floor rising away) seen from two cameras a step and a turn apart.
    let n = Vec3::new(0.0, 1.0, 0.3).normalize();
    let plane = move |o: Vec3, d: Vec3| (common::to_plane(o, d, n, -1.2), 1.0);
    let source = common::camera(Vec3::ZERO, 0.0);
    let target = common::camera(Vec3::new(0.25, 0.1, -0.3), 0.12);
    let frame = common::frame(source.clone(), w, h, plane);
    let warped = warp(&frame, &target);
    let (mut checked, mut worst) = (0, 0.0f32);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            // The homography: the target pixel's ray meets the plane at Q, seen in the source at π(Q).
            let r = target.ray(x as f32 + 0.5, y as f32 + 0.5, w, h);
            let t = common::to_plane(r.origin, r.direction, n, -1.2);
            // Short of the horizon: beyond 20 m the plane is seen so obliquely that one
            // source row spans more than the largest footprint and depth doubles per row.
            let Some((expected, _)) = (t < 20.0).then(|| source.project(r.origin + t * r.direction, w, h)).flatten()
            else {
                continue;
            };
            let inside =
                expected.x > 1.0 && expected.y > 1.0 && expected.x < w as f32 - 1.0 && expected.y < h as f32 - 1.0;
            if !inside || !warped.filled[i] {
                assert!(!inside || !warped.filled[i]);
                continue;
            }
            let c = warped.colour[(x, y)];
            let got = Vec2::new(c[0], c[1]);
            worst = worst.max((got - expected).length());
            checked += 1;
        }
    }
    // Resampled at the inverse of the local map: a small fraction of a pixel from the exact
    // homography (the colours are linear in the source coordinates).
    assert!(checked > w * h / 3, "{checked}");
    assert!(worst <= 0.05, "worst {worst} px");
    // The plane seen by the source covers the target where it should: no holes inside,
    // within 10 m. Farther, its depth grows by more than a tenth per pixel: the warp takes
    // it for a crease (a kink of the depth) and leaves it to the tracer.
    let holes_inside = (0..w * h)
        .filter(|&i| {
            let r = target.ray((i % w) as f32 + 0.5, (i / w) as f32 + 0.5, w, h);
            let t = common::to_plane(r.origin, r.direction, n, -1.2);
            let seen = t < 10.0
                && source
                    .project(r.origin + t * r.direction, w, h)
                    .is_some_and(|(p, _)| p.x > 1.0 && p.y > 1.0 && p.x < w as f32 - 1.0 && p.y < h as f32 - 1.0);
            seen && !warped.filled[i]
        })
        .count();
    assert_eq!(holes_inside, 0);
}

#[test]
fn the_flow_of_a_pure_rotation_is_its_angular_velocity_whatever_the_depth() {
    let (w, h) = (200, 150);
    let fps = 25.0;
    let omega_deg = 10.0f32; // °/s about +Y
    let step = (omega_deg / fps as f32).to_radians();
    let at = common::camera(Vec3::ZERO, 0.0);
    let prev = common::camera(Vec3::ZERO, -step);
    let next = common::camera(Vec3::ZERO, step);
    // The observer sees the display as the camera sees the scene: ppd at the centre.
    let ppd = 0.5 * h as f64 / 30f64.to_radians().tan() * 1f64.to_radians();
    for distance in [1.0, 7.0] {
        let frame = common::frame(at.clone(), w, h, common::wall(distance));
        let v = image_velocity(&at, &frame.depth, &prev, &next, fps, ppd);
        let (cx, cy) = (w / 2, h / 2);
        // Turning left (+Y) moves the image right.
        assert!((v.x[(cx, cy)] - omega_deg).abs() < 0.01 * omega_deg, "{} at {distance} m", v.x[(cx, cy)]);
        assert!(v.y[(cx, cy)].abs() < 1e-3);
        let flow = pixel_flow(&at, &frame.depth, &next);
        let expected_px = 0.5 * h as f32 * step.tan() / 30f32.to_radians().tan();
        assert!((flow.dx[(cx, cy)] - expected_px).abs() < 1e-3 * expected_px.max(1.0));
    }
}

#[test]
fn disocclusions_leave_holes_where_the_geometry_says() {
    let (w, h) = (160, 120);
    // A post 2 m away in front of a wall 6 m away; the camera steps right.
    let post = |o: Vec3, d: Vec3| {
        let t = common::to_plane(o, d, Vec3::Z, -2.0);
        let p = o + t * d;
        if t.is_finite() && p.x.abs() < 0.2 { (t, 2.0) } else { (common::to_plane(o, d, Vec3::Z, -6.0), 1.0) }
    };
    let source = common::camera(Vec3::ZERO, 0.0);
    let target = common::camera(Vec3::new(0.3, 0.0, 0.0), 0.0);
    let warped = warp(&common::frame(source.clone(), w, h, post), &target);
    // Expected holes: target pixels that see the wall at a point the source saw behind the post.
    let mut expected = 0;
    let mut matched = 0;
    for i in 0..w * h {
        let r = target.ray((i % w) as f32 + 0.5, (i / w) as f32 + 0.5, w, h);
        let (t, id) = post(r.origin, r.direction);
        let q = r.origin + t * r.direction;
        let Some((p, _)) = source.project(q, w, h) else { continue };
        let (sx, sy) = (p.x.floor() as usize, p.y.floor() as usize);
        if sx >= w || sy >= h {
            continue; // outside the source's view: a hole too, at the right edge
        }
        let s = source.ray(sx as f32 + 0.5, sy as f32 + 0.5, w, h);
        let hidden = id == 1.0 && post(s.origin, s.direction).1 == 2.0;
        if hidden {
            expected += 1;
            matched += usize::from(!warped.filled[i]);
        }
    }
    assert!(expected > 100, "{expected}");
    // Every occluded pixel is a hole, up to one column of splat at each edge of the shadow.
    assert!(matched as f64 >= 0.9 * expected as f64, "{matched} of {expected}");
    let holes = warped.holes();
    assert!(holes as f64 <= expected as f64 * 1.2 + (0.3 * w as f32) as f64 * h as f64, "{holes} holes");
    // A second keyframe from the other side fills them, all but the post's silhouettes
    // (a column or two on each side), which neither warp carries.
    let other = warp(&common::frame(common::camera(Vec3::new(0.6, 0.0, 0.0), 0.0), w, h, post), &target);
    let both = composite(&warped, &other, 0.5);
    assert!(both.holes() <= 4 * h, "{} of {holes}", both.holes());
}
