//! A converged image without the mesh's bias: the bundled Cornell box rendered by jnd
//! against an independent path-traced reference, and both renderers' time to quality.
//!
//! The reference is Mitsuba 3's (`scalar_rgb`, path tracer without a depth limit,
//! multijitter sampler, box filter, 4096 spp, 256 × 256, the glTF's own camera matched pixel
//! for pixel; `data/cornell-mitsuba-4096.exr`, written by
//! `data/cornell-mitsuba/make_cornell_reference.py`). jnd renders with DEPT, photons and
//! samples doubling together, twice: with the indirect light read from its mesh, and with a
//! final gather of [`GATHER_RAYS`] rays per sample, its converged image; every image is
//! shown through the Tumblin–Rushmeier operator with the reference's adaptation and judged
//! against the reference by FLIP, ColorVideoVDP and jnd's VDP, at the image's default
//! viewing. Mitsuba's
//! own curve, at 1 … 2048 spp timed on the same machine, was judged the same way once
//! (`data/mitsuba-cornell.csv`, by `cargo xtask mitsuba-scores`).
//!
//! The targets: at jnd's longest budget with the gather FLIP ≤ [`TARGET_FLIP`] and JOD ≥
//! [`TARGET_JOD`], and JOD ≥ [`QUALITY_JOD`] reached, by either curve, at least
//! [`MIN_SPEEDUP`] times sooner than Mitsuba.

use std::path::{Path, PathBuf};
use std::time::Instant;

use jnd_hvs::{Vdp, VdpConfig, ViewingConditions};
use jnd_image::{GrayImage, ReadLimits, TumblinRushmeier, displayed_luminance, read_exr_layer};
use jnd_lighting::{LightingMesh, RenderSettings, render};
use jnd_scene::Scene;

use crate::cases::{Effort, load, solve};
use crate::error::ValidationError;
use crate::noise::PeerMetric;

/// FLIP's mean at convergence must not exceed this.
pub const TARGET_FLIP: f64 = 0.025;
/// ColorVideoVDP's JOD at convergence must reach this.
pub const TARGET_JOD: f64 = 9.9;
/// The quality whose time is compared with Mitsuba's.
pub const QUALITY_JOD: f64 = 9.8;
/// jnd must reach [`QUALITY_JOD`] at least this many times sooner than Mitsuba.
pub const MIN_SPEEDUP: f64 = 3.0;
/// The side of the images (pixels).
pub const IMAGE_SIZE: usize = 256;
/// Final-gather rays per camera sample.
pub const GATHER_RAYS: u32 = 8;

/// One image judged against the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// What made it (photons, spp, gather).
    pub label: String,
    /// Wall-clock time to make it (s): lighting and final pass, or Mitsuba's render.
    pub seconds: f64,
    /// FLIP's mean.
    pub flip: f64,
    /// ColorVideoVDP's JOD.
    pub jod: f64,
    /// Percent of pixels jnd's VDP finds above one JND.
    pub vdp_percent: f64,
}

/// The study.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// jnd's curve, budgets doubling, indirect light from the mesh.
    pub jnd: Vec<Point>,
    /// The same budgets with a final gather of [`GATHER_RAYS`] rays per sample.
    pub gathered: Vec<Point>,
    /// Mitsuba's curve.
    pub mitsuba: Vec<Point>,
}

impl Study {
    /// The first time each curve reaches `jod`.
    pub fn time_to(points: &[Point], jod: f64) -> Option<f64> {
        points.iter().filter(|p| p.jod >= jod).map(|p| p.seconds).reduce(f64::min)
    }

    /// jnd's converged point: its longest budget with the gather.
    pub fn converged(&self) -> Option<&Point> {
        self.gathered.last()
    }

    /// jnd's first time to `jod`, with or without the gather.
    pub fn jnd_time_to(&self, jod: f64) -> Option<f64> {
        [Self::time_to(&self.jnd, jod), Self::time_to(&self.gathered, jod)].into_iter().flatten().reduce(f64::min)
    }

    /// Mitsuba's time to [`QUALITY_JOD`] over jnd's; `None` when jnd never gets there.
    pub fn speedup(&self) -> Option<Speedup> {
        let jnd = self.jnd_time_to(QUALITY_JOD)?;
        Some(match Self::time_to(&self.mitsuba, QUALITY_JOD) {
            Some(mitsuba) => Speedup::Measured(mitsuba / jnd),
            None => Speedup::AtLeast(self.mitsuba.iter().map(|p| p.seconds).fold(0.0, f64::max) / jnd),
        })
    }

    /// Whether every target holds.
    pub fn passes(&self) -> bool {
        self.converged().is_some_and(|p| p.flip <= TARGET_FLIP && p.jod >= TARGET_JOD)
            && self.speedup().is_some_and(|s| s.lower_bound() >= MIN_SPEEDUP)
    }
}

/// How much sooner jnd reaches [`QUALITY_JOD`] than Mitsuba.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speedup {
    /// Both reach it: the ratio of their times.
    Measured(f64),
    /// Mitsuba does not within its curve: its longest time over jnd's, a lower bound.
    AtLeast(f64),
}

impl Speedup {
    /// The ratio, or its lower bound.
    pub fn lower_bound(self) -> f64 {
        match self {
            Self::Measured(r) | Self::AtLeast(r) => r,
        }
    }
}

impl std::fmt::Display for Speedup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Measured(r) => write!(f, "{r:.1}×"),
            Self::AtLeast(r) => write!(f, "at least {r:.1}× (Mitsuba does not reach it within its curve)"),
        }
    }
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data").join(name)
}

/// The reference's luminance (cd/m²).
pub fn reference() -> Result<GrayImage, ValidationError> {
    let path = data("cornell-mitsuba-4096.exr");
    Ok(read_exr_layer(&path, None, &ReadLimits::default())?.pixels.to_gray())
}

/// Judges `image` (scene luminance) against `reference` as displayed.
pub struct Judge<'a> {
    reference: GrayImage,
    peers: [&'a dyn PeerMetric; 2],
    vdp: Vdp,
    ppd: f64,
}

impl std::fmt::Debug for Judge<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Judge")
            .field("peers", &self.peers.map(|p| p.name()))
            .field("pixels_per_degree", &self.ppd)
            .finish_non_exhaustive()
    }
}

impl<'a> Judge<'a> {
    /// A judge with FLIP's and ColorVideoVDP's [`PeerMetric`]s (in that order; the second
    /// scoring 10 − JOD).
    pub fn new(reference: GrayImage, flip: &'a dyn PeerMetric, cvvdp: &'a dyn PeerMetric) -> Self {
        let (w, h) = (reference.width(), reference.height());
        let ppd = ViewingConditions::default().pixels_per_degree(w, h);
        Self { reference, peers: [flip, cvvdp], vdp: Vdp::new(VdpConfig::default()), ppd }
    }

    /// The point for `image`, made in `seconds`.
    pub fn point(&self, label: String, seconds: f64, image: &GrayImage) -> Result<Point, ValidationError> {
        let (r, t) = displayed_luminance(&TumblinRushmeier::default(), &self.reference, image);
        let score = |k: usize| {
            self.peers[k]
                .score(&r, &t, self.ppd)
                .map_err(|reason| ValidationError::Peer { peer: self.peers[k].name().into(), reason })
        };
        let vdp = self.vdp.compare(&r, &t)?;
        Ok(Point {
            label,
            seconds,
            flip: score(0)?,
            jod: 10.0 - score(1)?,
            vdp_percent: vdp.summary.percent_above_threshold,
        })
    }
}

/// Mitsuba's curve as judged once: `data/mitsuba-cornell.csv`, columns
/// `spp,seconds,flip,jod,vdp_percent`.
pub fn mitsuba_curve() -> Result<Vec<Point>, ValidationError> {
    let path = data("mitsuba-cornell.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| ValidationError::Data {
        path: path.clone(),
        line: 0,
        reason: format!("cannot read it: {e}"),
    })?;
    let bad = |line: usize, reason: &str| ValidationError::Data { path: path.clone(), line, reason: reason.into() };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
    match lines.next() {
        Some((_, "spp,seconds,flip,jod,vdp_percent")) => {}
        other => {
            return Err(bad(other.map_or(0, |(i, _)| i + 1), "the header must be `spp,seconds,flip,jod,vdp_percent`"));
        }
    }
    lines
        .map(|(i, l)| {
            let f: Vec<f64> = l
                .split(',')
                .map(|x| x.trim().parse())
                .collect::<Result<_, _>>()
                .map_err(|_| bad(i + 1, "not numbers"))?;
            let [spp, seconds, flip, jod, vdp_percent] = f[..] else { return Err(bad(i + 1, "not five numbers")) };
            Ok(Point { label: format!("{spp} spp"), seconds, flip, jod, vdp_percent })
        })
        .collect()
}

/// jnd's image of `scene` with `photons` and `spp`, `gather` rays per sample, and the
/// seconds it took (lighting and final pass).
fn jnd_image(
    scene: &Scene,
    seed: u64,
    photons: u64,
    spp: u32,
    gather: u32,
) -> Result<(GrayImage, f64), ValidationError> {
    let camera = scene.camera(None).expect("a scene always has a camera");
    let started = Instant::now();
    let mesh = solve(scene, LightingMesh::default_element_size(scene), photons, seed, None)?;
    let settings = RenderSettings {
        width: IMAGE_SIZE,
        height: IMAGE_SIZE,
        samples_per_pixel: spp,
        seed,
        final_gather_rays: gather,
        illuminance_layers: false,
        ..RenderSettings::default()
    };
    let image = render(scene, &mesh, &camera, &settings).beauty.luminance();
    Ok((image, started.elapsed().as_secs_f64()))
}

/// Runs the study: jnd at budgets doubling `steps` times from 2¹⁷ photons and 4 spp, without
/// and with the final gather.
pub fn study(effort: &Effort, judge: &Judge<'_>, steps: u32) -> Result<Study, ValidationError> {
    let scene = load(effort, "cornell-box.gltf")?;
    let curve = |gather: u32| -> Result<Vec<Point>, ValidationError> {
        (0..steps)
            .map(|k| {
                let (photons, spp) = ((1u64 << 17) << k, 4u32 << k);
                let (image, seconds) = jnd_image(&scene, effort.seed, photons, spp, gather)?;
                let label = match gather {
                    0 => format!("{photons} photons, {spp} spp"),
                    g => format!("{photons} photons, {spp} spp, gather {g}"),
                };
                judge.point(label, seconds, &image)
            })
            .collect()
    };
    Ok(Study { jnd: curve(0)?, gathered: curve(GATHER_RAYS)?, mitsuba: mitsuba_curve()? })
}
