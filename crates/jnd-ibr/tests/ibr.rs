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

/// Frames of a camera stepping sideways past a post (x ∈ [−0.1, 0.1], 1.5 m away, item 2,
/// 100 cd/m²) in front of a wall (3 m, item 1) whose luminance is `10 + x` plus noise of its
/// own in every frame (uniform, ±1).
fn noisy_frames() -> Vec<jnd_ibr::Frame> {
    let (w, h) = (64, 48);
    (0..5)
        .map(|k| {
            let camera = common::camera(Vec3::new(0.04 * k as f32, 0.0, 0.0), 0.0);
            let mut frame = common::frame(camera.clone(), w, h, |o, d| {
                let post = common::to_plane(o, d, Vec3::Z, -1.5);
                if (o + post * d).x.abs() <= 0.1 { (post, 2.0) } else { (common::to_plane(o, d, Vec3::Z, -3.0), 1.0) }
            });
            for y in 0..h {
                for x in 0..w {
                    let r = camera.ray(x as f32 + 0.5, y as f32 + 0.5, w, h);
                    let p = r.origin + frame.depth[(x, y)] * r.direction;
                    let hash = ((x * 7919 + y * 104_729 + k * 15_485_863) as u32).wrapping_mul(2_654_435_761);
                    let noise = 2.0 * (hash >> 8) as f32 / (1u32 << 24) as f32 - 1.0;
                    let l = if frame.item[(x, y)] == 2.0 { 100.0 } else { 10.0 + p.x + noise };
                    frame.colour.pixels_mut()[y * w + x] = [l; 3];
                }
            }
            frame
        })
        .collect()
}

#[test]
fn filtering_along_the_flow_averages_the_noise_of_five_frames_and_keeps_occluders_out() {
    let frames = noisy_frames();
    let window: Vec<&jnd_ibr::Frame> = frames.iter().collect();
    let filtered = jnd_ibr::antialias(&window, 2, |_| false);
    let centre = &frames[2];
    let (w, h) = (centre.width(), centre.height());
    let (mut before, mut after, mut bias, mut n) = (0.0f64, 0.0f64, 0.0f64, 0);
    for y in 2..h - 2 {
        for x in 8..w - 8 {
            if centre.item[(x, y)] != 1.0 || jnd_ibr::warp::silhouette(&centre.depth, &centre.item, x, y) {
                continue;
            }
            let r = centre.camera.ray(x as f32 + 0.5, y as f32 + 0.5, w, h);
            let truth = 10.0 + (r.origin + centre.depth[(x, y)] * r.direction).x;
            let (own, got) = (centre.colour[(x, y)][0], filtered[(x, y)][0]);
            assert!(got < 12.5, "({x}, {y}): {got}: the post leaked into the wall");
            before += f64::from((own - truth).powi(2));
            after += f64::from((got - truth).powi(2));
            bias += f64::from(got - truth);
            n += 1;
        }
    }
    let (before, after, bias) = ((before / n as f64).sqrt(), (after / n as f64).sqrt(), bias / n as f64);
    // Tent weights 1/3, 2/3, 1, 2/3, 1/3 leave √(Σw²)/Σw = 0.48 of the noise, less where
    // resampling averages neighbours too; the disoccluded strips beside the post see fewer
    // frames.
    assert!(n > 1500, "{n} wall pixels judged");
    assert!(after < 0.5 * before, "noise {before:.3} → {after:.3}");
    assert!(bias.abs() < 0.02, "bias {bias}");
}
