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

use std::collections::VecDeque;
use std::time::{Duration, Instant};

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
                let distance = other_view.distance(p);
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

/// The frames around the next one to write, for antialiasing a stream of frames: each is
/// written once the `radius` frames after it have arrived (or the stream has ended),
/// filtered by [`antialias`] over the frames within `radius` of it; the `radius` before the
/// next stay for its window. `T` is what the writer needs of each frame beside its colour.
#[derive(Debug)]
pub struct TemporalWindow<T> {
    radius: usize,
    frames: VecDeque<(T, Frame)>,
    /// How many of `frames` are written.
    written: usize,
    /// Time spent filtering.
    filtering: Duration,
}

impl<T> TemporalWindow<T> {
    /// An empty window reaching `radius` frames either side.
    pub fn new(radius: usize) -> Self {
        Self { radius, frames: VecDeque::new(), written: 0, filtering: Duration::ZERO }
    }

    /// Time spent filtering so far.
    pub fn filtering_time(&self) -> Duration {
        self.filtering
    }

    /// Adds the next frame of the stream.
    pub fn push(&mut self, payload: T, frame: Frame) {
        self.frames.push_back((payload, frame));
    }

    /// Writes, in order, the frames whose window is complete (all of them at the `end`),
    /// through `write(payload, filtered colour)`; `view_dependent(item)` as for
    /// [`antialias`].
    ///
    /// # Errors
    /// The first error of `write`; the frames before it are written.
    pub fn write_ready<E>(
        &mut self,
        end: bool,
        view_dependent: &(impl Fn(u32) -> bool + Sync),
        write: &mut impl FnMut(&T, &RgbImage) -> Result<(), E>,
    ) -> Result<(), E> {
        while self.written < self.frames.len() && (end || self.frames.len() - 1 - self.written >= self.radius) {
            let i = self.written;
            let started = Instant::now();
            let (first, last) = (i.saturating_sub(self.radius), (i + self.radius).min(self.frames.len() - 1));
            let window: Vec<&Frame> = (first..=last).map(|k| &self.frames[k].1).collect();
            let colour = antialias(&window, i - first, view_dependent);
            self.filtering += started.elapsed();
            write(&self.frames[i].0, &colour)?;
            self.written += 1;
            while self.written > self.radius {
                self.frames.pop_front();
                self.written -= 1;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A window of radius 1 writes each frame once, in order, as soon as the frame after it
    /// has arrived; frames of a static view come out as they went in.
    #[test]
    fn a_window_writes_each_frame_once_in_order_when_its_neighbours_are_there() {
        let (w, h) = (12, 8);
        let camera = jnd_scene::Camera::from_world(
            "c".into(),
            glam::Mat4::IDENTITY,
            jnd_scene::Projection::Perspective { vertical_fov: 1.0 },
            None,
        );
        let frame = |level: f32| Frame {
            camera: camera.clone(),
            colour: RgbImage::from_fn(w, h, |x, y| [level + (x + y) as f32; 3]),
            depth: jnd_image::GrayImage::from_fn(w, h, |_, _| 2.0),
            item: jnd_image::GrayImage::from_fn(w, h, |_, _| 1.0),
        };
        let mut window = TemporalWindow::new(1);
        let mut written: Vec<(usize, f32)> = Vec::new();
        fn into(written: &mut Vec<(usize, f32)>) -> impl FnMut(&usize, &RgbImage) -> Result<(), ()> + '_ {
            move |i, c| {
                written.push((*i, c[(3, 2)][0]));
                Ok(())
            }
        }
        let mut arrivals = Vec::new();
        for i in 0..4 {
            window.push(i, frame(10.0));
            window.write_ready(false, &|_| false, &mut into(&mut written)).unwrap();
            arrivals.push(written.len());
        }
        assert_eq!(arrivals, [0, 1, 2, 3]);
        window.write_ready(true, &|_| false, &mut into(&mut written)).unwrap();
        assert_eq!(written.iter().map(|w| w.0).collect::<Vec<_>>(), [0, 1, 2, 3]);
        assert!(written.iter().all(|&(_, v)| (v - 15.0).abs() < 1e-4), "{written:?}");
    }
}
