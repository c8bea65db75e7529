//! AQM-guided keyframe refinement and the frames of a walkthrough (K. Myszkowski,
//! "Perception-based global illumination, rendering, and animation techniques", 2002,
//! §2.3.1; K. Myszkowski, T. Tawara, H. Akamine and H.-P. Seidel, "Perception-guided global
//! illumination solution for animation rendering", SIGGRAPH 2001).
//!
//! Keyframes are placed every N frames ([`WalkthroughConfig::keyframe_every`]). Each
//! segment (K_a, K_b) is then processed recursively:
//!
//! 1. ray trace K_a and K_b (shared keyframes once);
//! 2. warp both to the middle frame m;
//! 3. the AQM between the two warps, with the pixel flow of m;
//! 4. mask out pixels that will be ray traced anyway: (a) pixel flow below
//!    [`WalkthroughConfig::slow_motion_deg_per_s`] (slow motion, where the eye sees IBR's
//!    blur best), (b) specular objects: mirrors and glass whose view the tracer cannot
//!    give as a virtual scene always (a warp would paint what they show onto them, however
//!    alike the two warps look), glossy objects of the item buffer with any difference
//!    above 2 JND or more than [`WalkthroughConfig::specular_share`] of their pixels above
//!    1 JND, (c) holes in either warp;
//! 5. if more than [`WalkthroughConfig::split_share`] of the remaining pixels differ by
//!    more than 1 JND, split the segment at m and process both halves; else derive every
//!    inbetween frame by compositing the two keyframes warped to it and ray tracing its
//!    masked pixels: its slow-motion pixels, the selected specular objects, the pixels
//!    neither keyframe saw and its silhouettes (pixels whose colour mixes two surfaces,
//!    which no warp carries correctly; Myszkowski's keyframes were not antialiased, ours
//!    are), each with its 8-neighbours.
//!
//! **Planar mirrors are warped, not traced.** What a planar mirror shows is a rigid
//! virtual scene behind it, the scene reflected in its plane. The tracer gives a mirror
//! pixel the distance along its centre ray *unfolded* through the mirror to the surface it
//! shows, and that surface's item ([`PixelTracer`]); warped with that distance, the
//! reflection moves across the image as it does in the traced frames, the mirror's outline
//! (a depth step between the wall and the virtual scene) is a silhouette like any other,
//! and what the mirror shows is judged by the AQM like the rest of the frame (a glossy
//! object seen in it is a glossy item). Curved mirrors and glass stay traced.
//!
//! Inbetween frames are always warped from the fully traced keyframes, never from derived
//! frames, so resampling errors do not accumulate. Each pixel is counted once, in the order
//! of the masks, into the statistics of Myszkowski's (2002) Table 2.1 ([`Statistics`]).

use std::collections::BTreeMap;
use std::ops::Range;
use std::time::{Duration, Instant};

use jnd_hvs::{Aqm, AqmConfig, CsfModel, ImageVelocity, Vdp, VdpConfig, ViewingConditions};
use jnd_image::{GrayImage, RgbImage, THRESHOLD_1JND, THRESHOLD_2JND, ToneMap};
use jnd_scene::Camera;
use rayon::prelude::*;

use crate::composite::composite;
use crate::flow::image_velocity;
use crate::warp::{Warped, silhouette, warp};
use crate::{Frame, PixelTracer, ViewDependence};

/// The thresholds of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkthroughConfig {
    /// Frames per second of the animation.
    pub fps: f64,
    /// Frames between the initial keyframes (N).
    pub keyframe_every: usize,
    /// Pixels moving slower than this (°/s) are ray traced (0.5).
    pub slow_motion_deg_per_s: f32,
    /// A specular object with a pixel above this probability is traced (2 JND, 0.9375).
    pub specular_probability: f32,
    /// A specular object with more than this share of its pixels above 1 JND is traced (0.25).
    pub specular_share: f64,
    /// A segment is split when more than this share of its unmasked pixels differ (0.10).
    pub split_share: f64,
    /// The metric and its viewing conditions. The split rule reads its local map: it
    /// measures the *area* that differs visibly, which a map pooled over an aperture would
    /// spread over every pixel of the 2° disc around one local artifact.
    pub aqm: AqmConfig,
}

impl Default for WalkthroughConfig {
    fn default() -> Self {
        Self {
            fps: 25.0,
            keyframe_every: 25,
            slow_motion_deg_per_s: 0.5,
            specular_probability: THRESHOLD_2JND,
            specular_share: 0.25,
            split_share: 0.10,
            aqm: AqmConfig::default(),
        }
    }
}

impl WalkthroughConfig {
    /// The default thresholds for a display seen under `viewing` by an observer with the
    /// contrast sensitivity `csf`.
    pub fn for_viewing(viewing: ViewingConditions, csf: CsfModel) -> Self {
        let default = Self::default();
        Self { aqm: AqmConfig { viewing, static_csf: csf, ..default.aqm }, ..default }
    }
}

/// Why a frame's pixel was ray traced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Statistics {
    /// Pixels in the frame.
    pub pixels: usize,
    /// Traced because they move slowly.
    pub slow_motion: usize,
    /// Traced because they show a selected specular object.
    pub specular: usize,
    /// Traced because neither keyframe saw them, or because they lie on a silhouette of
    /// the derived frame (where warping cannot give the mixed colour of an edge): IBR's
    /// occlusion errors.
    pub holes: usize,
    /// Traced because the frame is a keyframe.
    pub keyframe: usize,
}

impl Statistics {
    /// All traced pixels.
    pub fn traced(&self) -> usize {
        self.slow_motion + self.specular + self.holes + self.keyframe
    }

    /// The sum of two frames' (or runs') statistics.
    pub fn add(&mut self, other: &Statistics) {
        self.pixels += other.pixels;
        self.slow_motion += other.slow_motion;
        self.specular += other.specular;
        self.holes += other.holes;
        self.keyframe += other.keyframe;
    }

    /// A count as a percentage of the pixels.
    pub fn percent(&self, count: usize) -> f64 {
        if self.pixels == 0 { 0.0 } else { 100.0 * count as f64 / self.pixels as f64 }
    }
}

/// The decision on one segment.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentDecision {
    /// First and last frame (keyframes).
    pub frames: (usize, usize),
    /// Percent of the unmasked pixels of the middle frame whose two warps differ by more
    /// than 1 JND.
    pub differing_percent: f64,
    /// Whether the segment was split.
    pub split: bool,
    /// The specular items selected for tracing.
    pub specular_items: Vec<u32>,
}

/// A frame of the walkthrough as it is written.
#[derive(Debug, Clone)]
pub struct OutputFrame {
    /// Its index in the animation.
    pub index: usize,
    /// Whether it was fully ray traced.
    pub keyframe: bool,
    /// Luminance (cd/m², RGB).
    pub colour: RgbImage,
    /// Distance along the pixel ray to the point seen (m), unfolded through planar mirrors
    /// ([`Frame::depth`]), +∞ where nothing is seen.
    pub depth: GrayImage,
    /// The item buffer ([`Frame::item`]).
    pub item: GrayImage,
    /// Image velocity (°/s) from the previous to the next frame's camera.
    pub velocity: ImageVelocity,
    /// Why its pixels were traced.
    pub statistics: Statistics,
}

/// A derived frame checked against the fully traced one.
#[derive(Debug, Clone)]
pub struct CheckedFrame {
    /// Its index.
    pub index: usize,
    /// Percent of pixels where the AQM (with the frame's pixel flow) sees a difference
    /// above 1 JND.
    pub aqm_percent: f64,
    /// Percent of pixels above 1 JND for the static VDP (as if the frame were a still),
    /// pooled as the AQM is.
    pub vdp_percent: f64,
    /// The AQM's probability map.
    pub probability: GrayImage,
}

/// Where the time went.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timing {
    /// Tracing whole keyframes.
    pub keyframes: Duration,
    /// Tracing masked pixels.
    pub pixels: Duration,
    /// Warping, compositing, flow and the AQM's decisions.
    pub image_based: Duration,
    /// Full frames traced for checking (not part of the walkthrough's cost).
    pub checks: Duration,
    /// Whole frames traced (keyframes and checks), for the cost of tracing every frame.
    pub full_frames: usize,
}

impl Timing {
    /// The walkthrough's cost.
    pub fn cost(&self) -> Duration {
        self.keyframes + self.pixels + self.image_based
    }

    /// The mean time to trace one whole frame.
    pub fn per_full_frame(&self) -> Duration {
        if self.full_frames == 0 { Duration::ZERO } else { (self.keyframes + self.checks) / self.full_frames as u32 }
    }
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// Every segment decision, in order.
    pub segments: Vec<SegmentDecision>,
    /// The keyframes, in order.
    pub keyframes: Vec<usize>,
    /// Statistics summed over the frames written.
    pub statistics: Statistics,
    /// Frames written.
    pub frames: usize,
    /// The checked frames.
    pub checked: Vec<CheckedFrame>,
    /// Time spent.
    pub timing: Timing,
}

/// A walkthrough: the camera of every frame, a tracer, the metric and the display.
#[allow(missing_debug_implementations)]
pub struct Walkthrough<'a, T: PixelTracer> {
    tracer: &'a T,
    cameras: Vec<Camera>,
    config: WalkthroughConfig,
    operator: &'a (dyn ToneMap + Sync),
    aqm: Aqm,
    vdp: Vdp,
}

impl<'a, T: PixelTracer> Walkthrough<'a, T> {
    /// A walkthrough of `cameras` (one per frame) traced by `tracer`, judged as `operator`
    /// shows the frames on the display. Give the operator a fixed scene adaptation
    /// ([`ToneMap::fixed_scene_adaptation`]) so that the tone mapping does not flicker from
    /// frame to frame; without one, each comparison adapts to its reference's log-mean.
    pub fn new(
        tracer: &'a T,
        cameras: Vec<Camera>,
        config: WalkthroughConfig,
        operator: &'a (dyn ToneMap + Sync),
    ) -> Self {
        let vdp = Vdp::new(VdpConfig {
            viewing: config.aqm.viewing,
            csf: config.aqm.static_csf,
            pooling: config.aqm.pooling,
            ..VdpConfig::default()
        });
        Self { tracer, cameras, aqm: Aqm::new(config.aqm), vdp, config, operator }
    }

    /// The number of frames.
    pub fn len(&self) -> usize {
        self.cameras.len()
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.cameras.is_empty()
    }

    /// The initial segments (keyframe to keyframe) that hold the frames `frames` (the last
    /// frame belongs to the last segment); a one-frame walkthrough is the segment (0, 0).
    pub fn initial_segments(&self, frames: &Range<usize>) -> Vec<(usize, usize)> {
        let last = self.cameras.len().saturating_sub(1);
        let n = self.config.keyframe_every.max(1);
        if last == 0 {
            return if frames.contains(&0) { vec![(0, 0)] } else { Vec::new() };
        }
        (0..last.div_ceil(n))
            .map(|k| (k * n, ((k + 1) * n).min(last)))
            .filter(|&(a, b)| (b > frames.start || (b == last && frames.contains(&last))) && a < frames.end)
            .collect()
    }

    /// Renders the frames `frames`, handing each to `emit` in order, and checks the derived
    /// frames for which `check` says so against fully traced ones.
    pub fn run<E>(
        &self,
        frames: Range<usize>,
        check: impl Fn(usize) -> bool,
        mut emit: impl FnMut(&OutputFrame) -> Result<(), E>,
    ) -> Result<Report, E> {
        let mut report = Report::default();
        let frames = frames.start..frames.end.min(self.cameras.len());
        let mut current: Option<(usize, Frame)> = None;
        for (a, b) in self.initial_segments(&frames) {
            if !(a + 1..b).any(|f| frames.contains(&f)) {
                // Only the segment's keyframes are wanted.
                for k in [a, b] {
                    if frames.contains(&k) && !report.keyframes.contains(&k) {
                        let frame = match current.take() {
                            Some((i, f)) if i == k => f,
                            _ => self.trace_keyframe(k, &mut report.timing),
                        };
                        self.emit_keyframe(k, &frame, &mut report, &mut emit)?;
                        current = Some((k, frame));
                    }
                }
                continue;
            }
            let (mut a, mut ka) = match current.take() {
                Some((i, f)) if i == a => (i, f),
                _ => (a, self.trace_keyframe(a, &mut report.timing)),
            };
            // Right ends still to reach, nearest last: a split pushes its middle.
            let mut ends = vec![(b, self.trace_keyframe(b, &mut report.timing))];
            while let Some((b, kb)) = ends.pop() {
                let decision = self.decide(a, &ka, b, &kb, &mut report.timing);
                report.segments.push(decision.clone());
                if decision.split {
                    let m = (a + b) / 2;
                    let km = self.trace_keyframe(m, &mut report.timing);
                    ends.push((b, kb));
                    ends.push((m, km));
                    continue;
                }
                if frames.contains(&a) && !report.keyframes.contains(&a) {
                    self.emit_keyframe(a, &ka, &mut report, &mut emit)?;
                }
                for f in (a + 1..b).filter(|f| frames.contains(f)) {
                    let out = self.derive(f, (a, &ka), (b, &kb), &decision.specular_items, &mut report.timing);
                    if check(f) {
                        report.checked.push(self.check(&out, &mut report.timing));
                    }
                    report.statistics.add(&out.statistics);
                    report.frames += 1;
                    emit(&out)?;
                }
                (a, ka) = (b, kb);
            }
            current = Some((a, ka));
        }
        if let Some((last, frame)) = current
            && frames.contains(&last)
            && !report.keyframes.contains(&last)
        {
            self.emit_keyframe(last, &frame, &mut report, &mut emit)?;
        }
        Ok(report)
    }

    fn trace_keyframe(&self, index: usize, timing: &mut Timing) -> Frame {
        let start = Instant::now();
        let frame = self.tracer.trace_frame(&self.cameras[index]);
        timing.keyframes += start.elapsed();
        timing.full_frames += 1;
        frame
    }

    fn emit_keyframe<E>(
        &self,
        index: usize,
        frame: &Frame,
        report: &mut Report,
        emit: &mut impl FnMut(&OutputFrame) -> Result<(), E>,
    ) -> Result<(), E> {
        let pixels = frame.width() * frame.height();
        let statistics = Statistics { pixels, keyframe: pixels, ..Statistics::default() };
        let out = OutputFrame {
            index,
            keyframe: true,
            colour: frame.colour.clone(),
            depth: frame.depth.clone(),
            item: frame.item.clone(),
            velocity: self.velocity(index, &frame.depth),
            statistics,
        };
        report.keyframes.push(index);
        report.statistics.add(&statistics);
        report.frames += 1;
        emit(&out)
    }

    /// The image velocity of frame `index` seen with distances `depth`.
    fn velocity(&self, index: usize, depth: &GrayImage) -> ImageVelocity {
        let last = self.cameras.len() - 1;
        let (prev, next) = (index.saturating_sub(1), (index + 1).min(last));
        let ppd = self.config.aqm.viewing.pixels_per_degree(depth.width(), depth.height());
        // At the ends of the path, the one-sided motion counts twice.
        let fps = if next - prev == 2 { self.config.fps } else { 2.0 * self.config.fps };
        image_velocity(&self.cameras[index], depth, &self.cameras[prev], &self.cameras[next], fps, ppd)
    }

    /// Steps 2–5 for the segment (a, b): the decision (a split is at the middle frame).
    fn decide(&self, a: usize, ka: &Frame, b: usize, kb: &Frame, timing: &mut Timing) -> SegmentDecision {
        let start = Instant::now();
        let m = (a + b) / 2;
        let mut decision =
            SegmentDecision { frames: (a, b), differing_percent: 0.0, split: false, specular_items: Vec::new() };
        if b - a < 2 {
            timing.image_based += start.elapsed();
            return decision;
        }
        let camera = &self.cameras[m];
        let (wa, wb) = (warp(ka, camera), warp(kb, camera));
        let both = composite(&wa, &wb, 0.5);
        let velocity = self.velocity(m, &both.depth);
        let (la, lb) = comparable(&wa, &wb);
        let (la, lb) = jnd_image::displayed_luminance(self.operator, &la, &lb);
        let p = self.aqm.compare(&la, &lb, &velocity).expect("warped frames have the keyframes' size").probability;
        let speed = velocity.speed();
        // How each view-dependent item differs between the two warps.
        let mut items: BTreeMap<u32, ItemDifference> = BTreeMap::new();
        for (i, &q) in p.pixels().iter().enumerate() {
            let item = both.item.pixels()[i] as u32;
            let kind = self.tracer.view_dependence(item);
            if !both.filled[i] || item == 0 || kind == ViewDependence::Diffuse {
                continue;
            }
            let e = items.entry(item).or_default();
            e.pixels += 1;
            e.above_1jnd += usize::from(q > THRESHOLD_1JND);
            e.must_trace |= q > self.config.specular_probability || kind == ViewDependence::Specular;
        }
        decision.specular_items = items
            .into_iter()
            .filter(|(_, e)| e.must_trace || e.above_1jnd as f64 > self.config.specular_share * e.pixels as f64)
            .map(|(item, _)| item)
            .collect();
        let (mut remaining, mut differing) = (0usize, 0usize);
        for i in 0..p.pixels().len() {
            let slow = speed.pixels()[i] < self.config.slow_motion_deg_per_s;
            let specular = both.filled[i] && decision.specular_items.contains(&(both.item.pixels()[i] as u32));
            let hole = !wa.filled[i]
                || !wb.filled[i]
                || silhouette(&both.depth, &both.item, i % both.width(), i / both.width());
            if slow || specular || hole {
                continue;
            }
            remaining += 1;
            if p.pixels()[i] > THRESHOLD_1JND {
                differing += 1;
            }
        }
        decision.differing_percent = if remaining == 0 { 0.0 } else { 100.0 * differing as f64 / remaining as f64 };
        decision.split = decision.differing_percent > 100.0 * self.config.split_share;
        timing.image_based += start.elapsed();
        decision
    }

    /// Derives inbetween frame `f` of the accepted segment (a, b).
    fn derive(
        &self,
        f: usize,
        (a, ka): (usize, &Frame),
        (b, kb): (usize, &Frame),
        specular: &[u32],
        timing: &mut Timing,
    ) -> OutputFrame {
        let start = Instant::now();
        let camera = &self.cameras[f];
        let s = (f - a) as f32 / (b - a) as f32;
        let mut frame = composite(&warp(ka, camera), &warp(kb, camera), s);
        let velocity = self.velocity(f, &frame.depth);
        let speed = velocity.speed();
        let n = frame.filled.len();
        let (w, h) = (frame.width(), frame.height());
        let edge: Vec<bool> = (0..n)
            .into_par_iter()
            .map(|i| !frame.filled[i] || silhouette(&frame.depth, &frame.item, i % w, i / w))
            .collect();
        // The warped edges lie within a pixel of the true ones, and a pixel beside an edge
        // may hold some of the other surface in its samples: holes and silhouettes are
        // traced with their 8-neighbours.
        let near_edge = |i: usize| {
            let (x, y) = (i % w, i / w);
            (y.saturating_sub(1)..(y + 2).min(h))
                .any(|ny| (x.saturating_sub(1)..(x + 2).min(w)).any(|nx| edge[ny * w + nx]))
        };
        let mut statistics = Statistics { pixels: n, ..Statistics::default() };
        // Why each pixel is traced, in the masks' order (0 for not at all).
        let reasons: Vec<u8> = (0..n)
            .into_par_iter()
            .map(|i| {
                let item = frame.item.pixels()[i] as u32;
                // Mirrors and glass the middle frame did not show are traced too.
                let spec = frame.filled[i]
                    && (specular.contains(&item) || self.tracer.view_dependence(item) == ViewDependence::Specular);
                if speed.pixels()[i] < self.config.slow_motion_deg_per_s {
                    1
                } else if spec {
                    2
                } else if near_edge(i) {
                    3
                } else {
                    0
                }
            })
            .collect();
        let mut traced = Vec::new();
        for (i, &reason) in reasons.iter().enumerate() {
            match reason {
                1 => statistics.slow_motion += 1,
                2 => statistics.specular += 1,
                3 => statistics.holes += 1,
                _ => continue,
            }
            traced.push(i);
        }
        timing.image_based += start.elapsed();
        let start = Instant::now();
        let pixels = self.tracer.trace_pixels(camera, &traced);
        timing.pixels += start.elapsed();
        for (&i, p) in traced.iter().zip(&pixels) {
            frame.colour.pixels_mut()[i] = p.colour;
            frame.depth.pixels_mut()[i] = p.depth;
            frame.item.pixels_mut()[i] = p.item;
            frame.filled[i] = true;
        }
        // Holes that tracing filled change the depth the flow was computed from.
        let velocity = if statistics.holes > 0 { self.velocity(f, &frame.depth) } else { velocity };
        OutputFrame {
            index: f,
            keyframe: false,
            colour: frame.colour,
            depth: frame.depth,
            item: frame.item,
            velocity,
            statistics,
        }
    }

    /// A derived frame against the fully traced one.
    fn check(&self, derived: &OutputFrame, timing: &mut Timing) -> CheckedFrame {
        let start = Instant::now();
        let traced = self.tracer.trace_frame(&self.cameras[derived.index]);
        timing.checks += start.elapsed();
        timing.full_frames += 1;
        let (reference, test) =
            jnd_image::displayed_luminance(self.operator, &traced.colour.luminance(), &derived.colour.luminance());
        let velocity = self.velocity(derived.index, &traced.depth);
        let aqm = self.aqm.compare(&reference, &test, &velocity).expect("frames of one size");
        let vdp = self.vdp.compare(&reference, &test).expect("frames of one size");
        CheckedFrame {
            index: derived.index,
            aqm_percent: aqm.summary.percent_above_threshold,
            vdp_percent: vdp.summary.percent_above_threshold,
            probability: aqm.probability,
        }
    }
}

/// How one view-dependent item differs between a segment's two warps.
#[derive(Debug, Clone, Copy, Default)]
struct ItemDifference {
    /// Its pixels in the middle frame.
    pixels: usize,
    /// Those above 1 JND.
    above_1jnd: usize,
    /// A pixel above 2 JND, or a mirror: traced whatever the share.
    must_trace: bool,
}

/// The luminance of two warps, each hole filled from the other warp, so that the metric
/// compares only what both keyframes saw (pixels that neither saw are black in both).
fn comparable(a: &Warped, b: &Warped) -> (GrayImage, GrayImage) {
    let (la, lb) = (a.colour.luminance(), b.colour.luminance());
    let fill = |own: &GrayImage, own_filled: &[bool], other: &GrayImage| {
        GrayImage::from_fn(own.width(), own.height(), |x, y| {
            let i = y * own.width() + x;
            if own_filled[i] { own[(x, y)] } else { other[(x, y)] }
        })
    };
    (fill(&la, &a.filled, &lb), fill(&lb, &b.filled, &la))
}
