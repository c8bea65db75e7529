//! 3D warping (L. McMillan and G. Bishop, "Plenoptic modeling: an image-based rendering
//! system", SIGGRAPH 1995; K. Myszkowski, "Perception-based global illumination, rendering,
//! and animation techniques", 2002, §2.1): every pixel of a ray-traced frame, put back in
//! the world with its depth, is projected into another camera.
//!
//! Pixel (x, y) of the source with distance d along its centre ray r is the world point
//! `P = o + d r(x + ½, y + ½)`; in the target it lands at the projection `π'(P)`. For a
//! plane this is the plane's homography between the two views. Each landing point is
//! splatted over the target pixels whose centres lie within its footprint: half the
//! projected distance to its right and lower neighbours (or left and upper), wherever those
//! lie on the same surface — depths within [`CONTINUITY`] of each other, or of the depth
//! extrapolated from the pixel on the other side, as on a plane seen at a grazing angle —
//! and at least half a pixel, so a surface that
//! the motion expands stays closed and one that shrinks does not leave gaps. A
//! z-buffer on the distance from the target camera resolves occlusions; within one surface
//! (depths within [`SAME_SURFACE`]) the splat whose centre is nearest the pixel centre
//! wins. Target pixels that no splat covers are **holes**: what the source never saw.

use glam::Vec3;
use jnd_image::{GrayImage, RgbImage};
use jnd_scene::Camera;

use crate::Frame;

/// Relative depth step between neighbours (or relative departure from the depth
/// extrapolated across the pixel) above which they are taken to lie on different surfaces,
/// and the footprint is not stretched across the gap.
pub const CONTINUITY: f32 = 0.05;

/// Relative depth difference within which two splats are the same surface.
pub const SAME_SURFACE: f32 = 0.01;

/// The largest footprint half-width, pixels: beyond this expansion the warp leaves a hole
/// for the tracer rather than smear one sample over many pixels.
pub const MAX_HALF_FOOTPRINT: f32 = 2.5;

/// Far distance (m) standing in for +∞ depth: where a ray leaves the scene, its background
/// moves as a point at this distance.
pub const FAR: f32 = 1.0e4;

/// A frame warped into another camera.
#[derive(Debug, Clone)]
pub struct Warped {
    /// The target camera.
    pub camera: Camera,
    /// Luminance (cd/m², RGB); zero in holes.
    pub colour: RgbImage,
    /// Distance from the target camera (m): +∞ in holes and where the source saw nothing.
    pub depth: GrayImage,
    /// Item ids carried from the source.
    pub item: GrayImage,
    /// Whether a splat covers each pixel.
    pub filled: Vec<bool>,
}

impl Warped {
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.colour.width()
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.colour.height()
    }

    /// The number of holes.
    pub fn holes(&self) -> usize {
        self.filled.iter().filter(|&&f| !f).count()
    }
}

/// The world point of source pixel (x, y) of `frame` (a point at [`FAR`] where it saw
/// nothing).
pub fn world_point(frame: &Frame, x: usize, y: usize) -> Vec3 {
    let ray = frame.camera.ray(x as f32 + 0.5, y as f32 + 0.5, frame.width(), frame.height());
    let d = frame.depth[(x, y)];
    ray.origin + if d.is_finite() { d } else { FAR } * ray.direction
}

/// Warps `frame` into `camera` (same image size).
pub fn warp(frame: &Frame, camera: &Camera) -> Warped {
    let (w, h) = (frame.width(), frame.height());
    // Landing point (continuous pixels), distance from the target camera, per source pixel.
    let landing: Vec<Option<(glam::Vec2, f32)>> = (0..w * h)
        .map(|i| {
            let p = world_point(frame, i % w, i / w);
            camera.project(p, w, h).map(|(px, _)| (px, (p - camera.position).length()))
        })
        .collect();
    let mut colour = RgbImage::new(w, h, [0.0; 3]);
    let mut depth = GrayImage::new(w, h, f32::INFINITY);
    let mut item = GrayImage::new(w, h, 0.0);
    let mut filled = vec![false; w * h];
    let mut centre_distance = vec![f32::INFINITY; w * h];
    let continuous = |a: f32, b: f32| (a - b).abs() <= CONTINUITY * a.min(b);
    let depth_at = |x: isize, y: isize| -> Option<f32> {
        (x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h).then(|| frame.depth[(x as usize, y as usize)])
    };
    for y in 0..h {
        for x in 0..w {
            let Some((p, dist)) = landing[y * w + x] else { continue };
            let here = frame.depth[(x, y)];
            // Footprint: half the projected step to each neighbour on the same surface (the
            // right or left one, the lower or upper one).
            let step = |nx: Option<usize>, ny: Option<usize>| -> Option<glam::Vec2> {
                let (nx, ny) = (nx?, ny?);
                let (q, _) = landing[ny * w + nx]?;
                let there = frame.depth[(nx, ny)];
                let back = depth_at(2 * x as isize - nx as isize, 2 * y as isize - ny as isize);
                let extrapolated = back.filter(|b| b.is_finite()).map(|b| 2.0 * here - b);
                let same = (!here.is_finite() && !there.is_finite())
                    || continuous(here, there)
                    || extrapolated.is_some_and(|e| (there - e).abs() <= CONTINUITY * here);
                same.then_some(q - p)
            };
            let horizontal = step((x + 1 < w).then_some(x + 1), Some(y)).or_else(|| step(x.checked_sub(1), Some(y)));
            let vertical = step(Some(x), (y + 1 < h).then_some(y + 1)).or_else(|| step(Some(x), y.checked_sub(1)));
            let (hx, hy) = match (horizontal, vertical) {
                (Some(a), Some(b)) => (0.5 * (a.x.abs() + b.x.abs()), 0.5 * (a.y.abs() + b.y.abs())),
                (Some(a), None) => (0.5 * a.x.abs().max(a.y.abs()), 0.5 * a.x.abs().max(a.y.abs())),
                (None, Some(b)) => (0.5 * b.x.abs().max(b.y.abs()), 0.5 * b.x.abs().max(b.y.abs())),
                (None, None) => (0.5, 0.5),
            };
            let (hx, hy) = (hx.clamp(0.5, MAX_HALF_FOOTPRINT), hy.clamp(0.5, MAX_HALF_FOOTPRINT));
            // Target pixels whose centres (i + ½) lie in [p − h, p + h).
            let x0 = (p.x - hx - 0.5).ceil().max(0.0);
            let x1 = (p.x + hx - 0.5).ceil().min(w as f32);
            let y0 = (p.y - hy - 0.5).ceil().max(0.0);
            let y1 = (p.y + hy - 0.5).ceil().min(h as f32);
            if x0 >= x1 || y0 >= y1 {
                continue;
            }
            for ty in y0 as usize..y1 as usize {
                for tx in x0 as usize..x1 as usize {
                    let t = ty * w + tx;
                    let off = glam::Vec2::new(tx as f32 + 0.5, ty as f32 + 0.5) - p;
                    let c = off.length_squared();
                    let current = depth.pixels()[t];
                    let wins = if !filled[t] || dist < current * (1.0 - SAME_SURFACE) {
                        true
                    } else {
                        dist <= current * (1.0 + SAME_SURFACE) && c < centre_distance[t]
                    };
                    if wins {
                        filled[t] = true;
                        centre_distance[t] = c;
                        colour.pixels_mut()[t] = frame.colour[(x, y)];
                        depth.pixels_mut()[t] = dist;
                        item.pixels_mut()[t] = frame.item[(x, y)];
                    }
                }
            }
        }
    }
    // Background seen by the source stays +∞ for the depth readers.
    for (t, d) in depth.pixels_mut().iter_mut().enumerate() {
        if filled[t] && *d >= 0.5 * FAR {
            *d = f32::INFINITY;
        }
    }
    Warped { camera: camera.clone(), colour, depth, item, filled }
}
