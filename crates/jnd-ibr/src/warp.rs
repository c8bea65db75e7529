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
//! wins. Source pixels on a [`silhouette`] take part in the depth test (a thin occluder
//! must still hide what lies behind it) but leave the pixels they win empty: their colour
//! mixes two surfaces; so do [`sharp`] pixels, where the light itself changes too fast
//! between pixels (the edge of a shadow or of a beam) for resampling to carry it. Target
//! pixels without a colour are **holes**: what the source never saw, and the edges of what
//! it saw.
//!
//! The winner also says where in the source the target pixel centre lies: the winning
//! pixel's centre plus the inverse of the local map's Jacobian (from the same neighbour
//! steps) applied to the offset. The colour is sampled there bilinearly among the source
//! pixels of the same surface ([`RESAMPLE_CONTINUITY`]), so a warp moves an image by
//! fractions of a pixel instead of snapping it to the source grid — two warps of one
//! surface from two keyframes then agree, which is what the AQM compares.

use glam::Vec3;
use jnd_image::{GrayImage, RgbImage};
use jnd_scene::Camera;
use rayon::prelude::*;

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

/// Whether pixel (x, y) of a view with distances `depth` and item buffer `item` lies on a
/// silhouette: a 4-neighbour on another surface — another item, or depths apart by more
/// than [`CONTINUITY`] and not on the line through the pixel on the other side. Its colour mixes the two surfaces, and carried to another view it would drag the
/// mixture across the parallax between them, so it is not warped: the tracer fills it.
pub fn silhouette(depth: &GrayImage, item: &GrayImage, x: usize, y: usize) -> bool {
    let (w, h) = (depth.width() as isize, depth.height() as isize);
    let at = |x: isize, y: isize| (x >= 0 && y >= 0 && x < w && y < h).then(|| depth[(x as usize, y as usize)]);
    let here = depth[(x, y)];
    let (x, y) = (x as isize, y as isize);
    [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().any(|&(dx, dy)| {
        let Some(there) = at(x + dx, y + dy) else { return false };
        if item[((x + dx) as usize, (y + dy) as usize)] != item[(x as usize, y as usize)] {
            return true;
        }
        if here.is_infinite() || there.is_infinite() {
            return here.is_infinite() != there.is_infinite();
        }
        let near = (here - there).abs() <= CONTINUITY * here.min(there);
        let back = at(x - dx, y - dy).filter(|b| b.is_finite());
        let kink = back.map(|b| (there - (2.0 * here - b)).abs() / here);
        let on_line = kink.is_some_and(|k| k <= CONTINUITY);
        // A crease: the slope changes across the pixel by much more than a plane's would.
        let crease = back.is_some_and(|b| {
            let (forward, backward) = (there - here, here - b);
            let change = (forward - backward).abs();
            change > CREASE_KINK * here && change > CREASE_SLOPE_CHANGE * forward.abs().max(backward.abs())
        });
        !(near || on_line) || crease
    })
}

/// Whether the luminance at (x, y) curves so sharply that resampling between pixels may be
/// off there by more than [`RESAMPLE_TOLERANCE`] of it: linear interpolation halfway
/// between pixels misses a parabola through three of them by `|L₋ − 2L + L₊| / 8`. Such
/// pixels (the edge of a shadow or of a beam, a lit streak a pixel or two wide) are
/// treated as silhouettes: they occlude, but their colour is left to the tracer.
pub fn sharp(luminance: &GrayImage, x: usize, y: usize) -> bool {
    let (w, h) = (luminance.width(), luminance.height());
    let here = luminance[(x, y)];
    let curvature = |a: f32, b: f32| (a - 2.0 * here + b).abs() / 8.0;
    let across = if x > 0 && x + 1 < w { curvature(luminance[(x - 1, y)], luminance[(x + 1, y)]) } else { 0.0 };
    let down = if y > 0 && y + 1 < h { curvature(luminance[(x, y - 1)], luminance[(x, y + 1)]) } else { 0.0 };
    across.max(down) > RESAMPLE_TOLERANCE * here
}

/// The relative resampling error above which a pixel is [`sharp`]: 2 %, about the Weber
/// fraction of photopic vision.
pub const RESAMPLE_TOLERANCE: f32 = 0.02;

/// A crease changes the depth's slope across a pixel by more than this share of the
/// depth…
pub const CREASE_KINK: f32 = 1e-3;
/// …and by more than this share of the slope itself. A plane's slope changes by `2 |d'/d|`
/// of itself per pixel: a few percent, short of grazing angles, where a plane whose depth
/// grows by a tenth per pixel counts as a crease and is traced.
pub const CREASE_SLOPE_CHANGE: f32 = 0.2;

/// The source colour and depth at continuous position `at`, bilinear among the four pixels
/// around it that lie on the surface of source pixel `own` (the same item, depths within
/// [`RESAMPLE_CONTINUITY`]), so edges are not blurred into their background.
pub(crate) fn resample(frame: &Frame, own: usize, at: glam::Vec2) -> (jnd_image::Rgb, f32) {
    let w = frame.width();
    let (ox, oy) = (own % w, own / w);
    let (d0, item0) = (frame.depth[(ox, oy)], frame.item[(ox, oy)]);
    let (fx, fy) = (at.x - 0.5, at.y - 0.5);
    let (x0, y0) = (fx.floor(), fy.floor());
    let (tx, ty) = (fx - x0, fy - y0);
    let mut sum = [0.0f32; 3];
    let (mut depth_sum, mut weight) = (0.0, 0.0);
    for (dx, dy, wgt) in
        [(0, 0, (1.0 - tx) * (1.0 - ty)), (1, 0, tx * (1.0 - ty)), (0, 1, (1.0 - tx) * ty), (1, 1, tx * ty)]
    {
        let (sx, sy) = (x0 as isize + dx, y0 as isize + dy);
        if sx < 0 || sy < 0 || sx as usize >= w || sy as usize >= frame.height() || wgt <= 0.0 {
            continue;
        }
        let (sx, sy) = (sx as usize, sy as usize);
        let d = frame.depth[(sx, sy)];
        let same = frame.item[(sx, sy)] == item0
            && ((d.is_infinite() && d0.is_infinite()) || (d - d0).abs() <= RESAMPLE_CONTINUITY * d0.min(d));
        if same {
            let c = frame.colour[(sx, sy)];
            for k in 0..3 {
                sum[k] += wgt * c[k];
            }
            depth_sum += wgt * d;
            weight += wgt;
        }
    }
    if weight > 0.0 { (sum.map(|v| v / weight), depth_sum / weight) } else { (frame.colour[(ox, oy)], d0) }
}

/// Relative depth difference within which resampling blends neighbouring source pixels.
pub const RESAMPLE_CONTINUITY: f32 = 0.2;

/// The world point of source pixel (x, y) of `frame`, seen through `view` (a point at
/// [`FAR`] where it saw nothing).
fn world_point(frame: &Frame, view: &jnd_scene::View, x: usize, y: usize) -> Vec3 {
    let ray = view.ray(x as f32 + 0.5, y as f32 + 0.5);
    let d = frame.depth[(x, y)];
    ray.origin + if d.is_finite() { d } else { FAR } * ray.direction
}

/// Warps `frame` into `camera` (same image size).
pub fn warp(frame: &Frame, camera: &Camera) -> Warped {
    let (w, h) = (frame.width(), frame.height());
    // Landing point (continuous pixels), distance from the target camera, per source pixel.
    let (source_view, target_view) = (frame.camera.view(w, h), camera.view(w, h));
    let landing: Vec<Option<(glam::Vec2, f32)>> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let p = world_point(frame, &source_view, i % w, i / w);
            target_view.project(p).map(|(px, _)| (px, target_view.distance(p)))
        })
        .collect();
    let luminance = frame.colour.luminance();
    let edges: Vec<bool> = (0..w * h)
        .into_par_iter()
        .map(|i| silhouette(&frame.depth, &frame.item, i % w, i / w) || sharp(&luminance, i % w, i / w))
        .collect();
    let mut colour = RgbImage::new(w, h, [0.0; 3]);
    let mut depth = GrayImage::new(w, h, f32::INFINITY);
    let mut item = GrayImage::new(w, h, 0.0);
    let mut filled = vec![false; w * h];
    let mut centre_distance = vec![f32::INFINITY; w * h];
    // The winning source pixel and the exact source position of each target pixel centre.
    let mut winner = vec![0u32; w * h];
    let mut source = vec![glam::Vec2::ZERO; w * h];
    let mut from_edge = vec![false; w * h];
    let continuous = |a: f32, b: f32| (a - b).abs() <= CONTINUITY * a.min(b);
    let depth_at = |x: isize, y: isize| -> Option<f32> {
        (x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h).then(|| frame.depth[(x as usize, y as usize)])
    };
    for y in 0..h {
        for x in 0..w {
            let Some((p, dist)) = landing[y * w + x] else { continue };
            let here = frame.depth[(x, y)];
            let edge = edges[y * w + x];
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
            // Signed derivatives of the landing point along source x and y.
            let horizontal =
                step((x + 1 < w).then_some(x + 1), Some(y)).or_else(|| step(x.checked_sub(1), Some(y)).map(|v| -v));
            let vertical =
                step(Some(x), (y + 1 < h).then_some(y + 1)).or_else(|| step(Some(x), y.checked_sub(1)).map(|v| -v));
            // From a landing offset back to a source offset, where the map is invertible.
            let inverse = match (horizontal, vertical) {
                (Some(a), Some(b)) => {
                    let m = glam::Mat2::from_cols(a, b);
                    (m.determinant().abs() > 1e-6).then(|| m.inverse())
                }
                _ => None,
            };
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
                        let back = inverse.map_or(glam::Vec2::ZERO, |m| {
                            (m * off).clamp(glam::Vec2::splat(-1.0), glam::Vec2::splat(1.0))
                        });
                        source[t] = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5) + back;
                        winner[t] = (y * w + x) as u32;
                        from_edge[t] = edge;
                        depth.pixels_mut()[t] = dist;
                        item.pixels_mut()[t] = frame.item[(x, y)];
                    }
                }
            }
        }
    }
    // A silhouette pixel still occludes what lies behind it, but its colour is not carried:
    // the target pixel is left to the tracer.
    filled.iter_mut().zip(&from_edge).for_each(|(f, &e)| *f &= !e);
    colour.pixels_mut().par_iter_mut().zip(depth.pixels_mut().par_iter_mut()).enumerate().for_each(|(t, (c, d))| {
        if !filled[t] {
            *c = [0.0; 3];
            return;
        }
        let (resampled, distance) = resample(frame, winner[t] as usize, source[t]);
        *c = resampled;
        if distance.is_finite() {
            // The distance to the point seen at the exact source position, so the target's
            // depth is as smooth as the surface (silhouettes read it).
            let r = source_view.ray(source[t].x, source[t].y);
            *d = target_view.distance(r.origin + distance * r.direction);
        }
    });
    // Background seen by the source stays +∞ for the depth readers.
    for (t, d) in depth.pixels_mut().iter_mut().enumerate() {
        if filled[t] && *d >= 0.5 * FAR {
            *d = f32::INFINITY;
        }
    }
    Warped { camera: camera.clone(), colour, depth, item, filled }
}
