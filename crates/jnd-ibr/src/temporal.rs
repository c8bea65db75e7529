//! Motion-compensated spatiotemporal antialiasing (K. Myszkowski, P. Rokita and T. Tawara,
//! "Perception-based fast rendering and antialiasing of walkthrough sequences", IEEE TVCG
//! 6(4), 2000; the pixel-tracing filter of M. Shinya, "Spatial anti-aliasing for animation
//! sequences with spatio-temporal filtering", SIGGRAPH 1993; Myszkowski 2002, §2.3.1).
//!
//! A pixel of frame t shows the scene point `P = o + d r` (its centre ray and depth). The
//! neighbouring frames t ± k saw the same point at `π_{t±k}(P)`, where the pixel flow
//! carries it, each from its own samples, with its own noise and its own sub-pixel
//! position. Averaging them along that trajectory,
//!
//! `C'(x) = Σ_k w_k C_{t+k}(π_{t+k}(P)) / Σ_k w_k`,  `w_k = 1 − |k| / (R + 1)`,
//!
//! is a temporal filter that leaves the moving image in place (no motion blur) and
//! averages the samples of 2R + 1 frames: the eye integrates over about that long anyway.
//! A neighbour takes part only where it sees the same point: the same item, at the
//! distance P has from its camera within [`SAME_SURFACE`] (otherwise P is hidden there or
//! off its image). View-dependent items (mirrors and glass not unfolded, glossy objects)
//! and silhouettes are left as they are, since the same point looks different from
//! another view or mixes surfaces that move apart.

use jnd_image::RgbImage;
use rayon::prelude::*;

use crate::Frame;
use crate::warp::{SAME_SURFACE, resample, silhouette};

/// Filters frame `centre` of `window` (consecutive frames, each with its camera, depth and
/// item buffer) along the flow over the whole window, with tent weights over the distance
/// in frames; `view_dependent(item)` says which items are left alone.
pub fn antialias(window: &[&Frame], centre: usize, view_dependent: impl Fn(u32) -> bool + Sync) -> RgbImage {
    let frame = window[centre];
    let (w, h) = (frame.width(), frame.height());
    let radius = centre.max(window.len() - 1 - centre);
    let view = frame.camera.view(w, h);
    let others: Vec<(&Frame, jnd_scene::View, f32)> = window
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != centre)
        .map(|(k, f)| (*f, f.camera.view(w, h), 1.0 - k.abs_diff(centre) as f32 / (radius + 1) as f32))
        .collect();
    let pixels: Vec<[f32; 3]> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let (own, d, item) = (frame.colour[(x, y)], frame.depth[(x, y)], frame.item[(x, y)]);
            if !d.is_finite() || view_dependent(item as u32) || silhouette(&frame.depth, &frame.item, x, y) {
                return own;
            }
            let ray = view.ray(x as f32 + 0.5, y as f32 + 0.5);
            let p = ray.origin + d * ray.direction;
            let (mut sum, mut weight) = (own, 1.0f32);
            for (other, other_view, wk) in &others {
                let Some((at, _)) = other_view.project(p) else { continue };
                let distance = (p - other.camera.position).length();
                if at.x < 0.0 || at.y < 0.0 || at.x >= w as f32 || at.y >= h as f32 {
                    continue;
                }
                let nearest = at.y as usize * w + at.x as usize;
                let seen = other.depth.pixels()[nearest];
                if other.item.pixels()[nearest] != item || (seen - distance).abs() > SAME_SURFACE * distance {
                    continue;
                }
                let (c, _) = resample(other, nearest, at);
                for k in 0..3 {
                    sum[k] += wk * c[k];
                }
                weight += wk;
            }
            sum.map(|v| v / weight)
        })
        .collect();
    RgbImage::from_pixels(w, h, pixels).expect("one colour per pixel")
}
