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
//! The run stops when fewer than a threshold percentage of pixels differ visibly (P > 0.75):
//! further work, at the rate so far, would no longer be seen. Every comparison is recorded.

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

/// Stop once the steps have taken this long.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeLimit(pub Duration);

impl StopRule for TimeLimit {
    fn check(&mut self, _: &Scene, _: &LightingMesh, progress: &Progress) -> Option<StopReason> {
        (progress.elapsed >= self.0).then_some(StopReason::Time)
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
    /// Percent of pixels with P > 0.75 between the image at `seconds` and at half of it.
    pub percent_above_threshold: f64,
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
        let compared = self.vdp.compare_displayed(self.operator.as_ref(), later, &previous);
        let percent = compared.ok()?.summary.percent_above_threshold;
        self.checks.push(PerceptualCheck {
            seconds: progress.elapsed.as_secs_f64(),
            photons: progress.photons,
            percent_above_threshold: percent,
            indirect_relative_error: progress.indirect_relative_error,
        });
        (percent < self.threshold_percent).then_some(StopReason::Perceptual)
    }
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
            elements: 0,
            complete: false,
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
}
