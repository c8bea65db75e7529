//! The VDP on rendering noise: does it fall with samples per pixel, rank a render series as
//! other metrics do, and does its local map mark the image where the peers call the noise
//! clearly visible and leave it blank where they call it invisible?
//!
//! One lighting mesh of the Cornell box (DEPT, fixed photons and seed) is ray traced at
//! 1, 2, 4 … 2048 samples per pixel and at [`REFERENCE_SPP`] for the reference: the
//! differences are the final pass's Monte Carlo noise alone, as a progressive renderer
//! produces them. Both images are judged as displayed, through the Tumblin–Rushmeier
//! operator with the reference's adaptation, under three viewing conditions (the image's
//! default, twice and four times as many pixels per degree).
//!
//! The peers are given as [`PeerMetric`]s (the validation driver wires FLIP and
//! ColorVideoVDP), so that this crate does not depend on them. Their verdicts anchor the
//! span criterion, each calibrated on observers' data rather than set by hand
//! ([`Anchors::calibrate`]): a peer calls a difference *invisible* below the median of its
//! scores for the fixed-size ModelFest Gabors (stimuli 1–10) at their measured thresholds,
//! and *clearly visible* above the median at four times those thresholds.

use jnd_hvs::{ImageSize, Vdp, VdpConfig};
use jnd_image::{GrayImage, TumblinRushmeier, displayed_luminance};
use jnd_lighting::{RenderSettings, render};

use crate::cases::{Effort, load, solve};
use crate::error::ValidationError;
use crate::modelfest;

/// Samples per pixel of the series: out to where both peers call the noise invisible.
pub const SERIES_SPP: [u32; 12] = [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048];

/// Samples per pixel of the reference.
pub const REFERENCE_SPP: u32 = 8192;

/// The side of the square images (pixels).
pub const IMAGE_SIZE: usize = 256;

/// Photons of the lighting mesh all renders share.
const PHOTONS: u64 = 4_000_000;

/// A pair's Spearman correlation with each peer must reach this magnitude.
pub const MIN_SPEARMAN: f64 = 0.95;

/// Wherever every peer calls the noise invisible, at most this percentage of pixels may be
/// above one JND in the local map.
pub const MAX_PERCENT_INVISIBLE: f64 = 1.0;

/// Wherever every peer calls the noise clearly visible, at least this percentage of pixels
/// must be above one JND.
pub const MIN_PERCENT_CLEARLY_VISIBLE: f64 = 50.0;

/// Renders of one lighting solution at increasing samples per pixel, as displayed.
#[derive(Debug, Clone)]
pub struct Series {
    /// The reference as displayed (cd/m²).
    pub reference: GrayImage,
    /// Samples per pixel and the render as displayed (cd/m²), in [`SERIES_SPP`] order.
    pub renders: Vec<(u32, GrayImage)>,
}

/// Renders the series at `size` × `size` pixels, the reference at `reference_spp`.
pub fn render_series(effort: &Effort, size: usize, spp: &[u32], reference_spp: u32) -> Result<Series, ValidationError> {
    let scene = load(effort, "cornell-box.gltf")?;
    let h = jnd_lighting::LightingMesh::default_element_size(&scene);
    let photons = if effort.quick { PHOTONS / 8 } else { PHOTONS };
    let mesh = solve(&scene, h, photons, effort.seed, None)?;
    let camera = scene.camera(None).expect("a scene always has a camera");
    let shoot = |samples_per_pixel: u32, seed: u64| {
        let settings =
            RenderSettings { width: size, height: size, samples_per_pixel, seed, ..RenderSettings::default() };
        render(&scene, &mesh, &camera, &settings).beauty.luminance()
    };
    // Its own pixel streams, so that no render shares samples with it.
    let reference_scene = shoot(reference_spp, effort.seed.wrapping_add(1));
    let operator = TumblinRushmeier::default();
    let mut reference = None;
    let renders = spp
        .iter()
        .map(|&n| {
            let (r, t) = displayed_luminance(&operator, &reference_scene, &shoot(n, effort.seed));
            reference.get_or_insert(r);
            (n, t)
        })
        .collect();
    let reference = reference.unwrap_or_else(|| displayed_luminance(&operator, &reference_scene, &reference_scene).0);
    Ok(Series { reference, renders })
}

/// Another image metric, judging a pair as displayed.
pub trait PeerMetric {
    /// Its name in the report.
    fn name(&self) -> &str;
    /// The score of `test` against `reference` (display luminance, cd/m², on a 100 cd/m²
    /// display) seen at `ppd` pixels per degree, oriented so that larger means a more visible
    /// difference.
    fn score(&self, reference: &GrayImage, test: &GrayImage, ppd: f64) -> Result<f64, String>;
}

/// Where a peer's scores turn from invisible to clearly visible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anchors {
    /// Scores below this are invisible.
    pub invisible_below: f64,
    /// Scores above this are clearly visible.
    pub clearly_visible_above: f64,
}

/// The ModelFest stimuli the anchors are taken on: the Gabors of fixed size, 1.12 … 30 cpd.
const ANCHOR_STIMULI: std::ops::RangeInclusive<u32> = 1..=10;

/// "Clearly visible" is this many times the measured threshold.
const CLEARLY_VISIBLE_MULTIPLE: f64 = 4.0;

impl Anchors {
    /// The median of `peer`'s scores for ModelFest stimuli 1–10 at their measured
    /// thresholds, and at four times them, as ModelFest showed them (120 pixels/degree).
    pub fn calibrate(peer: &dyn PeerMetric) -> Result<Self, ValidationError> {
        let stimuli: Vec<_> =
            modelfest::stimuli()?.into_iter().filter(|s| ANCHOR_STIMULI.contains(&s.number)).collect();
        let median_at = |multiple: f64| -> Result<f64, ValidationError> {
            let mut scores = stimuli
                .iter()
                .map(|s| {
                    let contrast = multiple * 10f64.powf(s.measured_db / 20.0);
                    peer.score(&s.image(0.0), &s.image(contrast), modelfest::PIXELS_PER_DEGREE)
                        .map_err(|reason| ValidationError::Peer { peer: peer.name().into(), reason })
                })
                .collect::<Result<Vec<_>, _>>()?;
            scores.sort_by(f64::total_cmp);
            let n = scores.len();
            Ok(if n % 2 == 1 { scores[n / 2] } else { 0.5 * (scores[n / 2 - 1] + scores[n / 2]) })
        };
        Ok(Self { invisible_below: median_at(1.0)?, clearly_visible_above: median_at(CLEARLY_VISIBLE_MULTIPLE)? })
    }
}

/// One render judged under one viewing condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Samples per pixel.
    pub spp: u32,
    /// Percent of pixels above one JND.
    pub percent_above_threshold: f64,
    /// The image's pooled difference in JNDs.
    pub pooled_jnd: f64,
    /// The image's detection probability.
    pub detection_probability: f64,
    /// Each peer's score, in the order of [`NoiseStudy::peers`].
    pub peers: Vec<f64>,
}

/// The series judged under one viewing condition, with the verdicts.
#[derive(Debug, Clone, PartialEq)]
pub struct Viewing {
    /// Pixels per degree.
    pub pixels_per_degree: f64,
    /// The rows, in spp order.
    pub rows: Vec<Row>,
    /// `pooled_jnd` falls strictly with spp.
    pub strictly_falling: bool,
    /// Spearman correlation of `pooled_jnd` with each peer's score.
    pub spearman: Vec<f64>,
    /// The renders every peer calls clearly visible: their spp and the smallest share of
    /// pixels above one JND among them.
    pub clearly_visible: Option<(Vec<u32>, f64)>,
    /// The renders every peer calls invisible: their spp and the largest share of pixels
    /// above one JND among them.
    pub invisible: Option<(Vec<u32>, f64)>,
}

impl Viewing {
    /// Whether the VDP falls strictly, ranks like every peer and spans its range.
    pub fn passes(&self) -> bool {
        self.strictly_falling
            && self.spearman.iter().all(|r| r.abs() >= MIN_SPEARMAN)
            && self.clearly_visible.as_ref().is_none_or(|(_, p)| *p >= MIN_PERCENT_CLEARLY_VISIBLE)
            && self.invisible.as_ref().is_none_or(|(_, p)| *p <= MAX_PERCENT_INVISIBLE)
    }
}

/// The whole study.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseStudy {
    /// The peers' names.
    pub peers: Vec<String>,
    /// Their anchors, in the same order.
    pub anchors: Vec<Anchors>,
    /// One entry per viewing condition.
    pub viewings: Vec<Viewing>,
}

impl NoiseStudy {
    /// Whether every viewing condition passes.
    pub fn passes(&self) -> bool {
        self.viewings.iter().all(Viewing::passes)
    }
}

/// Judges `series` with the default VDP at each of `pixels_per_degree` and with `peers`.
pub fn study(
    series: &Series,
    peers: &[&dyn PeerMetric],
    pixels_per_degree: &[f64],
) -> Result<NoiseStudy, ValidationError> {
    let anchors = peers.iter().map(|&p| Anchors::calibrate(p)).collect::<Result<Vec<_>, _>>()?;
    let viewings =
        pixels_per_degree.iter().map(|&ppd| judge(series, peers, &anchors, ppd)).collect::<Result<Vec<_>, _>>()?;
    Ok(NoiseStudy { peers: peers.iter().map(|p| p.name().to_owned()).collect(), anchors, viewings })
}

fn judge(
    series: &Series,
    peers: &[&dyn PeerMetric],
    anchors: &[Anchors],
    ppd: f64,
) -> Result<Viewing, ValidationError> {
    let mut config = VdpConfig::default();
    config.viewing.size = ImageSize::PixelsPerDegree(ppd);
    let vdp = Vdp::new(config);
    let mut rows = Vec::new();
    for (spp, test) in &series.renders {
        let s = vdp.compare(&series.reference, test)?.summary;
        let scores = peers
            .iter()
            .map(|p| {
                p.score(&series.reference, test, ppd)
                    .map_err(|reason| ValidationError::Peer { peer: p.name().into(), reason })
            })
            .collect::<Result<Vec<_>, _>>()?;
        rows.push(Row {
            spp: *spp,
            percent_above_threshold: s.percent_above_threshold,
            pooled_jnd: s.pooled_jnd,
            detection_probability: s.detection_probability,
            peers: scores,
        });
    }
    let strictly_falling = rows.windows(2).all(|w| w[1].pooled_jnd < w[0].pooled_jnd);
    let ours: Vec<f64> = rows.iter().map(|r| r.pooled_jnd).collect();
    let spearman =
        (0..peers.len()).map(|k| spearman(&ours, &rows.iter().map(|r| r.peers[k]).collect::<Vec<_>>())).collect();
    let all = |row: &Row, f: &dyn Fn(&Anchors, f64) -> bool| anchors.iter().zip(&row.peers).all(|(a, &s)| f(a, s));
    let verdict = |called: &dyn Fn(&Row) -> bool, worst: fn(f64, f64) -> f64| {
        let chosen: Vec<&Row> = rows.iter().filter(|r| called(r)).collect();
        let percent = chosen.iter().map(|r| r.percent_above_threshold).reduce(worst)?;
        Some((chosen.iter().map(|r| r.spp).collect(), percent))
    };
    let clearly_visible = verdict(&|r| all(r, &|a, s| s > a.clearly_visible_above), f64::min);
    let invisible = verdict(&|r| all(r, &|a, s| s < a.invisible_below), f64::max);
    Ok(Viewing { pixels_per_degree: ppd, strictly_falling, spearman, clearly_visible, invisible, rows })
}

/// Spearman's rank correlation (ties take their mean rank).
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = a.len() as f64;
    let mean = (n + 1.0) / 2.0;
    let (mut cov, mut va, mut vb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        cov += (x - mean) * (y - mean);
        va += (x - mean) * (x - mean);
        vb += (y - mean) * (y - mean);
    }
    if va == 0.0 || vb == 0.0 { 0.0 } else { cov / (va * vb).sqrt() }
}

fn ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
    let mut ranks = vec![0.0; v.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && v[order[end]] == v[order[start]] {
            end += 1;
        }
        let rank = (start + end + 1) as f64 / 2.0;
        for &i in &order[start..end] {
            ranks[i] = rank;
        }
        start = end;
    }
    ranks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spearman_is_one_for_any_increasing_map_and_minus_one_reversed() {
        let a = [1.0, 2.0, 3.0, 10.0, 11.0];
        let b: Vec<f64> = a.iter().map(|x: &f64| x.exp()).collect();
        assert!((spearman(&a, &b) - 1.0).abs() < 1e-12);
        let c: Vec<f64> = a.iter().map(|x| -x).collect();
        assert!((spearman(&a, &c) + 1.0).abs() < 1e-12);
    }

    /// A small series (64², 1 … 64 spp against 1024): the pooled difference falls strictly
    /// with every doubling of samples, and the share of pixels above threshold never rises.
    #[test]
    fn the_vdp_falls_with_samples_per_pixel_on_a_rendering_series() {
        let scenes = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
        if !scenes.exists() {
            eprintln!("skipped: {} is not here (the crate is built outside its workspace)", scenes.display());
            return;
        }
        let effort = Effort { quick: true, scenes, seed: 1, merl: None };
        let series = render_series(&effort, 64, &[1, 4, 16, 64], 1024).unwrap();
        let study = study(&series, &[], &[15.8]).unwrap();
        let rows = &study.viewings[0].rows;
        assert!(study.viewings[0].strictly_falling, "{rows:?}");
        assert!(rows.windows(2).all(|w| w[1].percent_above_threshold <= w[0].percent_above_threshold), "{rows:?}");
        assert!(rows[0].pooled_jnd > 4.0 * rows[3].pooled_jnd, "{rows:?}");
    }

    #[test]
    fn ties_share_their_mean_rank() {
        assert_eq!(ranks(&[5.0, 1.0, 5.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
    }
}
