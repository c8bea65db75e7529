//! Pixel flow (K. Myszkowski, "Perception-based global illumination, rendering, and
//! animation techniques", 2002, §2.1): how far each pixel of a frame moves in the image
//! between two frames, from its depth and the two cameras, and its image velocity in
//! degrees of visual angle per second, which the animation quality metric needs.
//!
//! Pixel (x, y) with world point P (its depth along the centre ray) moves by
//! `π'(P) − (x + ½, y + ½)` pixels to the camera of another frame. Its velocity is the
//! average of the motion from the previous frame and to the next,
//! `v = (π_next(P) − π_prev(P)) / 2 · fps / ppd` in °/s, with ppd the pixels per degree
//! at which the observer sees the display: the retina sees the display, not the scene.

use glam::Vec2;
use jnd_hvs::ImageVelocity;
use jnd_image::GrayImage;
use jnd_scene::Camera;
use rayon::prelude::*;

use crate::warp::FAR;

/// Per-pixel displacement in pixels (x right, y down).
#[derive(Debug, Clone, PartialEq)]
pub struct PixelFlow {
    /// Horizontal displacement, pixels.
    pub dx: GrayImage,
    /// Vertical displacement, pixels.
    pub dy: GrayImage,
}

/// Where each pixel of the view (`camera`, distances `depth` along its centre rays) lands
/// in camera `to`: its continuous pixel coordinates, `None` behind `to`.
fn landing(camera: &Camera, depth: &GrayImage, to: &Camera) -> Vec<Option<Vec2>> {
    let (w, h) = (depth.width(), depth.height());
    let (from, to) = (camera.view(w, h), to.view(w, h));
    (0..w * h)
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let ray = from.ray(x as f32 + 0.5, y as f32 + 0.5);
            let d = depth[(x, y)];
            let p = ray.origin + if d.is_finite() { d } else { FAR } * ray.direction;
            to.project(p).map(|(q, _)| q)
        })
        .collect()
}

/// The displacement of every pixel of the view into camera `to` (0 where it would fall
/// behind `to`).
pub fn pixel_flow(camera: &Camera, depth: &GrayImage, to: &Camera) -> PixelFlow {
    let (w, h) = (depth.width(), depth.height());
    let land = landing(camera, depth, to);
    let d = |i: usize| land[i].map_or(Vec2::ZERO, |q| q - Vec2::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5));
    PixelFlow {
        dx: GrayImage::from_fn(w, h, |x, y| d(y * w + x).x),
        dy: GrayImage::from_fn(w, h, |x, y| d(y * w + x).y),
    }
}

/// The image velocity (°/s) of every pixel of the view between the previous frame's camera
/// and the next one's, at `fps` frames per second, on a display seen at
/// `pixels_per_degree`.
pub fn image_velocity(
    camera: &Camera,
    depth: &GrayImage,
    previous: &Camera,
    next: &Camera,
    fps: f64,
    pixels_per_degree: f64,
) -> ImageVelocity {
    let (w, h) = (depth.width(), depth.height());
    let (before, after) = (landing(camera, depth, previous), landing(camera, depth, next));
    let scale = (0.5 * fps / pixels_per_degree) as f32;
    let v = |i: usize| match (before[i], after[i]) {
        (Some(a), Some(b)) => (b - a) * scale,
        _ => Vec2::ZERO,
    };
    ImageVelocity {
        x: GrayImage::from_fn(w, h, |x, y| v(y * w + x).x),
        y: GrayImage::from_fn(w, h, |x, y| v(y * w + x).y),
    }
}
