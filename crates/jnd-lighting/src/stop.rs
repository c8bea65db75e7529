//! When to stop computing light: stopping rules as stateful objects.
//!
//! After every step the solver asks its rule whether to go on. A rule may keep state (the
//! perceptual rule keeps the image it compares against); rules combine with [`AnyOf`]. The
//! energy rule is Myszkowski's (2002, §1.4.3) RMS error of the indirect solution against a
//! threshold, which the paper finds "too conservative" next to the perceptual one:
//!
//! **Perceptual stopping** ([`Perceptual`], Myszkowski 2002, §1.4.3): at times
//! `t_k = t_0 · 2^k` the view is rendered from the mesh (the illumination-map preview) and
//! compared by the VDP, as displayed through the Tumblin–Rushmeier operator, with the image
//! of `t_(k−1) = t_k / 2`, which the later one contains (half of its photons are shared).
//! The run stops when fewer than a threshold percentage of pixels of the local map differ
//! visibly (P > 0.75) between the image and the converged one, as extrapolated from the
//! last two differences. Every comparison is recorded.
//!
//! **The converged image, extrapolated.** With `D_k = I(t_k) − I(t_(k−1))`, the photon noise
//! of `D_k` and `D_(k−1)` is uncorrelated (each half of a run's photons is an independent
//! sample), and the noise of `I(t_k)` against the converged image is as large as that of
//! `D_k`; a systematic change (refinement, a bias that shrinks as photons come) shrinks
//! by some ratio `r` per doubling and is correlated from one difference to the next. The
//! regression `r̂ = ⟨D_k, D_(k−1)⟩ / ⟨D_(k−1), D_(k−1)⟩` (on log luminance, clamped to
//! 0 … 0.9) measures that ratio, and the systematic change still to come is the geometric
//! series `Σ_(j>k) D_j ≈ D_k r̂ / (1 − r̂)`. The rule compares `I(t_k)` with
//! `I(t_k) + D_k / (1 − r̂)`: the noise term (as large as `D_k`) and the systematic
//! remainder added in full, so the estimate errs on the far side — for pure noise
//! (`r̂ = 0`) it is the difference to `I(t_(k−1))` again, for a change that halves at every
//! doubling the distance of `I(t_(k−1))` to the converged image, for one that barely decays
//! up to ten times `D_k`. The first comparison has no earlier difference and takes `r̂ = 0`.

use std::time::Duration;

use jnd_hvs::{Vdp, VdpConfig};
use jnd_image::{GrayImage, RgbImage, ToneMap, TumblinRushmeier};
use jnd_scene::{Camera, Scene};

use crate::final_pass::render_preview;
use crate::mesh::LightingMesh;
use crate::method::Progress;

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum StopReason {
    /// The photon budget was spent.
    Photons,
    /// The time limit was reached.
    Time,
    /// The indirect solution reached its target error.
    Energy,
    /// Further work made no visible difference.
    Perceptual,
    /// Every method of the schedule is complete.
    Complete,
    /// The observer stopped the run.
    Observer,
}

impl StopReason {
    /// Its code in reports (the JSON's `stop_reason`): `photons`, `time`, `energy`,
    /// `perceptual`, `complete`, `observer`.
    pub fn code(self) -> &'static str {
        match self {
            Self::Photons => "photons",
            Self::Time => "time",
            Self::Energy => "energy",
            Self::Perceptual => "perceptual",
            Self::Complete => "complete",
            Self::Observer => "observer",
        }
    }

    /// What it means, for a summary line.
    pub fn words(self) -> &'static str {
        match self {
            Self::Photons => "stopped when the photon budget was spent",
            Self::Time => "stopped at the time limit",
            Self::Energy => "stopped when the indirect light reached its target error",
            Self::Perceptual => "stopped when further work would make no visible difference",
            Self::Complete => "stopped when every method had finished",
            Self::Observer => "stopped by its observer",
        }
    }
}

/// A stopping rule.
pub trait StopRule {
    /// Why to stop after the step that led to `progress`, with `mesh` holding the solution
    /// of `scene` so far, if it is time to.
    fn check(&mut self, scene: &Scene, mesh: &LightingMesh, progress: &Progress) -> Option<StopReason>;
}

/// Stop when the steps' time is nearest this limit: once another step like the last would
/// end farther past it than the run now is short of it (`elapsed + last_step / 2 ≥
/// limit`), so a run ends within half a step of its limit, either side, whatever a step
/// costs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeLimit(pub Duration);

impl StopRule for TimeLimit {
    fn check(&mut self, _: &Scene, _: &LightingMesh, progress: &Progress) -> Option<StopReason> {
        (progress.elapsed.saturating_add(progress.last_step / 2) >= self.0).then_some(StopReason::Time)
    }
}

/// Stop once this many photons are traced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhotonBudget(pub u64);

impl StopRule for PhotonBudget {
    fn check(&mut self, _: &Scene, _: &LightingMesh, progress: &Progress) -> Option<StopReason> {
        (progress.photons >= self.0).then_some(StopReason::Photons)
    }
}

/// Stop when the relative RMS error of the indirect solution falls to this value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyTarget(pub f32);

impl StopRule for EnergyTarget {
    fn check(&mut self, _: &Scene, _: &LightingMesh, progress: &Progress) -> Option<StopReason> {
        (progress.indirect_relative_error <= self.0).then_some(StopReason::Energy)
    }
}

/// One comparison the perceptual rule made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerceptualCheck {
    /// Time of the later image (s of steps).
    pub seconds: f64,
    /// Photons traced by then.
    pub photons: u64,
    /// Percent of pixels with P > 0.75 between the image at `seconds` and the converged
    /// image extrapolated from it.
    pub percent_above_threshold: f64,
    /// The factor `1 / (1 − r̂)` by which the last difference was extrapolated.
    pub extrapolation: f64,
    /// Relative RMS error of the indirect solution then.
    pub indirect_relative_error: f32,
}

/// Stop when the view's image no longer changes visibly between `t/2` and `t`.
pub struct Perceptual {
    camera: Camera,
    size: (usize, usize),
    threshold_percent: f64,
    next: Duration,
    vdp: Vdp,
    operator: Box<dyn ToneMap>,
    /// The luminance of the last image.
    previous: Option<GrayImage>,
    /// The converged image, as extrapolated from the last images.
    extrapolation: Extrapolation,
    checks: Vec<PerceptualCheck>,
    keep_images: bool,
    images: Vec<(Duration, RgbImage)>,
}

impl Perceptual {
    /// The rule for the view of `camera` at `width × height`, stopping below
    /// `threshold_percent`, with the first image at `first` (later ones at 2, 4, 8 … times
    /// it), judged by the default VDP as displayed through the default Tumblin–Rushmeier
    /// operator ([`Perceptual::judged_by`] chooses others).
    pub fn new(camera: Camera, width: usize, height: usize, threshold_percent: f64, first: Duration) -> Self {
        Self {
            camera,
            size: (width, height),
            threshold_percent,
            next: first.max(Duration::from_millis(1)),
            vdp: Vdp::new(VdpConfig::default()),
            operator: Box::new(TumblinRushmeier::default()),
            previous: None,
            extrapolation: Extrapolation::default(),
            checks: Vec::new(),
            keep_images: false,
            images: Vec::new(),
        }
    }

    /// Judges the images with `vdp` (its viewing conditions: display, distance, pixels per
    /// degree) as displayed through `operator`.
    pub fn judged_by(mut self, vdp: VdpConfig, operator: Box<dyn ToneMap>) -> Self {
        self.vdp = Vdp::new(vdp);
        self.operator = operator;
        self
    }

    /// Keeps every image the rule compares ([`Perceptual::images`]).
    pub fn keeping_images(mut self) -> Self {
        self.keep_images = true;
        self
    }

    /// The comparisons made so far.
    pub fn checks(&self) -> &[PerceptualCheck] {
        &self.checks
    }

    /// The images compared, with their times, when kept.
    pub fn images(&self) -> &[(Duration, RgbImage)] {
        &self.images
    }

    /// Whether an image is due at `elapsed`.
    pub fn due(&self, elapsed: Duration) -> bool {
        elapsed >= self.next
    }

    /// Takes the view's image (cd/m²) at `progress` and compares it with the previous one;
    /// the next is due at twice this time.
    pub fn observe(&mut self, progress: &Progress, image: RgbImage) -> Option<StopReason> {
        self.next = 2 * progress.elapsed.max(Duration::from_millis(1));
        let luminance = image.luminance();
        if self.keep_images {
            self.images.push((progress.elapsed, image));
        }
        let previous = self.previous.replace(luminance)?;
        let later = self.previous.as_ref()?;
        let (converged, extrapolation) = self.extrapolation.converged(later, &previous);
        let compared = self.vdp.compare_displayed(self.operator.as_ref(), later, &converged);
        let percent = compared.ok()?.summary.percent_above_threshold;
        self.checks.push(PerceptualCheck {
            seconds: progress.elapsed.as_secs_f64(),
            photons: progress.photons,
            percent_above_threshold: percent,
            extrapolation,
            indirect_relative_error: progress.indirect_relative_error,
        });
        (percent < self.threshold_percent).then_some(StopReason::Perceptual)
    }
}

/// The converged image extrapolated from images at doubling times (see the module's
/// documentation), remembering the last difference.
#[derive(Debug, Clone, Default)]
pub struct Extrapolation {
    previous_difference: Option<Vec<f32>>,
}

impl Extrapolation {
    /// The converged image estimated from `later` (cd/m², at time t) and `earlier` (at t/2),
    /// and the factor `1 / (1 − r̂)` applied to their difference.
    pub fn converged(&mut self, later: &GrayImage, earlier: &GrayImage) -> (GrayImage, f64) {
        let difference = log_difference(later, earlier);
        let decay = self.previous_difference.as_ref().map_or(0.0, |d| decay_ratio(&difference, d));
        self.previous_difference = Some(difference);
        let factor = 1.0 / (1.0 - decay);
        let converged = GrayImage::from_fn(later.width(), later.height(), |x, y| {
            let (t, half) = (later[(x, y)], earlier[(x, y)]);
            (t + factor as f32 * (t - half)).max(0.0)
        });
        (converged, factor)
    }
}

/// `ln(a + ε) − ln(b + ε)` per pixel, ε a thousandth of the pair's mean.
fn log_difference(a: &GrayImage, b: &GrayImage) -> Vec<f32> {
    let n = a.pixels().len().max(1) as f64;
    let mean = a.pixels().iter().chain(b.pixels()).map(|&v| f64::from(v.max(0.0))).sum::<f64>() / (2.0 * n);
    let eps = (1e-3 * mean).max(1e-9) as f32;
    a.pixels().iter().zip(b.pixels()).map(|(&x, &y)| (x.max(0.0) + eps).ln() - (y.max(0.0) + eps).ln()).collect()
}

/// The regression of `later` on `earlier`, `⟨later, earlier⟩ / ⟨earlier, earlier⟩`, clamped
/// to 0 … 0.9: the share of a difference that the next doubling repeats.
fn decay_ratio(later: &[f32], earlier: &[f32]) -> f64 {
    let (dot, norm) = later
        .iter()
        .zip(earlier)
        .fold((0.0, 0.0), |(d, n), (&l, &e)| (d + f64::from(l) * f64::from(e), n + f64::from(e) * f64::from(e)));
    if norm > 0.0 { (dot / norm).clamp(0.0, 0.9) } else { 0.0 }
}

impl std::fmt::Debug for Perceptual {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Perceptual")
            .field("size", &self.size)
            .field("threshold_percent", &self.threshold_percent)
            .field("next", &self.next)
            .field("checks", &self.checks)
            .finish_non_exhaustive()
    }
}

impl StopRule for Perceptual {
    fn check(&mut self, scene: &Scene, mesh: &LightingMesh, progress: &Progress) -> Option<StopReason> {
        if !self.due(progress.elapsed) {
            return None;
        }
        let (w, h) = self.size;
        let image = render_preview(scene, mesh, &self.camera, w, h).beauty;
        self.observe(progress, image)
    }
}

/// Stop when any of the rules says so (the first to, in order).
#[derive(Default)]
pub struct AnyOf(pub Vec<Box<dyn StopRule>>);

impl std::fmt::Debug for AnyOf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "AnyOf({} rules)", self.0.len())
    }
}

impl StopRule for AnyOf {
    fn check(&mut self, scene: &Scene, mesh: &LightingMesh, progress: &Progress) -> Option<StopReason> {
        self.0.iter_mut().find_map(|r| r.check(scene, mesh, progress))
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;

    fn progress(seconds: f64) -> Progress {
        Progress {
            steps: 0,
            batches: 0,
            photons: (seconds * 1e6) as u64,
            shadow_rays: 0,
            elapsed: Duration::from_secs_f64(seconds),
            indirect_rms_error: 0.0,
            indirect_relative_error: 0.0,
            ..Progress::start(0)
        }
    }

    /// A converging sequence: a gradient plus new noise at every doubling of time, its
    /// amplitude halving (±16 % at 1 s … ±1 % at 16 s), then no change at all from 16 s on.
    /// On a 256² image seen at 15.8 pixels/degree every difference up to 16 s is visible
    /// (±1 % against ±2 % is four times the VDP's threshold for such noise), the one between
    /// 16 s and 32 s is none: the rule must stop at 32 s, not before.
    #[test]
    fn the_rule_stops_at_the_first_doubling_without_a_visible_difference() {
        let camera = Camera::framing(&jnd_scene::Bounds { min: Vec3::ZERO, max: Vec3::ONE });
        let mut rule = Perceptual::new(camera, 256, 256, 1.0, Duration::from_secs(1));
        let noise = |x: usize, y: usize, k: u64| {
            let mut z = (x as u64 * 0x9e37_79b9 + y as u64 * 0x85eb_ca6b + k * 0x27d4_eb2f) ^ 0x2545_f491;
            z = (z ^ (z >> 15)).wrapping_mul(0x2c1b_3c6d);
            ((z >> 8) & 0xffff) as f32 / 65536.0 - 0.5
        };
        let image = |k: u32| {
            // Converged from step 4 on: the same image.
            let k = k.min(4);
            let amplitude = 0.32 / (1u32 << k) as f32;
            RgbImage::from_fn(256, 256, |x, y| {
                let base = 20.0 + 30.0 * x as f32 / 256.0;
                [base * (1.0 + amplitude * noise(x, y, u64::from(k))); 3]
            })
        };
        let mut stopped_at = None;
        for k in 0..10 {
            let t = f64::from(1u32 << k);
            let p = progress(t);
            assert!(rule.due(p.elapsed));
            let verdict = rule.observe(&p, image(k));
            assert!(!rule.due(Duration::from_secs_f64(t * 1.5)), "the next image is due at {} s", 2.0 * t);
            if let Some(reason) = verdict {
                assert_eq!(reason, StopReason::Perceptual);
                stopped_at = Some(t);
                break;
            }
        }
        let checks = rule.checks();
        assert!(checks[0].percent_above_threshold > 50.0, "{checks:?}");
        assert!(checks.windows(2).all(|w| w[1].percent_above_threshold <= w[0].percent_above_threshold), "{checks:?}");
        assert_eq!(stopped_at, Some(32.0), "{checks:?}");
        assert!(checks[..checks.len() - 1].iter().all(|c| c.percent_above_threshold > 1.0), "{checks:?}");
    }

    fn hash_noise(i: usize, k: u64) -> f32 {
        let mut z = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ k.wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
        z = (z ^ (z >> 31)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z >> 40) as f32 / (1u64 << 24) as f32) - 0.5
    }

    /// A change that halves at every doubling, `I_k = C (1 + 0.2 · 0.5^k · pattern)`: the
    /// measured decay is 0.5, and the extrapolated image is no nearer to `I_k` than the
    /// converged `C` is (the estimate never promises more than is there) and no farther
    /// than `I_(k−1)` is.
    #[test]
    fn a_systematic_change_is_extrapolated_to_at_least_its_converged_value() {
        let converged = GrayImage::from_fn(64, 64, |x, y| 10.0 + (x + y) as f32 * 0.1);
        let at = |k: i32| {
            GrayImage::from_fn(64, 64, |x, y| {
                converged[(x, y)] * (1.0 + 0.2 * 0.5f32.powi(k) * 2.0 * hash_noise(y * 64 + x, 7))
            })
        };
        let mut extrapolation = Extrapolation::default();
        let (_, first) = extrapolation.converged(&at(1), &at(0));
        assert_eq!(first, 1.0, "no decay is known at the first comparison");
        let (estimate, factor) = extrapolation.converged(&at(2), &at(1));
        assert!((factor - 2.0).abs() < 0.05, "decay 0.5 gives 1 / (1 − 0.5): {factor}");
        let distance = |a: &GrayImage, b: &GrayImage| {
            a.pixels().iter().zip(b.pixels()).map(|(x, y)| f64::from((x - y).abs())).sum::<f64>()
        };
        let (now, estimated) = (distance(&at(2), &converged), distance(&at(2), &estimate));
        assert!(estimated >= 0.99 * now && estimated <= 1.01 * distance(&at(1), &converged), "{estimated} vs {now}");
    }

    /// Photon noise: each image the mean of twice as many independent samples as the last,
    /// the later containing the earlier. Successive differences are uncorrelated, so the
    /// decay is about 0 and the estimate is the last difference again.
    #[test]
    fn photon_noise_is_not_extrapolated() {
        let n = 128 * 128;
        let image = |k: u32| {
            let samples = 1u64 << k;
            let values = (0..n)
                .map(|i| 20.0 * (1.0 + (0..samples).map(|s| hash_noise(i, s)).sum::<f32>() / samples as f32))
                .collect();
            GrayImage::from_pixels(128, 128, values).unwrap()
        };
        let mut extrapolation = Extrapolation::default();
        extrapolation.converged(&image(3), &image(2));
        let (_, factor) = extrapolation.converged(&image(4), &image(3));
        assert!((1.0..1.1).contains(&factor), "uncorrelated noise barely extrapolates: {factor}");
    }
}
