//! Brightness and its just noticeable difference: for decisions taken on luminances a person
//! will see on a display, such as where a lighting mesh must be refined.
//!
//! Myszkowski, Khodulev and Kopylov's perceptual subdivision criterion (as Myszkowski 2002,
//! §1.2, describes it) splits a mesh edge when the difference in predicted brightness between
//! its ends exceeds the just noticeable difference at the local level: smaller in dark
//! regions, where the eye is more sensitive, larger near the display's saturation. Here:
//!
//! - brightness is Stevens' power law at the display's adaptation level `L_da`,
//!   `B(L) = 10^β(L_da) · L^α(L_da)` ([`jnd_image::stevens_brightness`], the law the
//!   Tumblin–Rushmeier operator is built on), of the luminance `L` the display shows;
//! - the luminance threshold at `L` is `ΔL(L) = L · c_t(L)`, with `c_t(L) = 1 / max_ρ S(ρ; L)`
//!   the contrast threshold at the peak of Daly's CSF for an eye adapted to `L` (large field,
//!   0.5 m): the most visible frequency sets the threshold for a discontinuity, which holds
//!   them all;
//! - the JND in brightness is `ΔB(L) = B(L + ΔL(L)) − B(L)`, and two luminances differ by
//!   `|B(a) − B(b)| / ΔB((a + b)/2)` JNDs.
//!
//! To first order the brightness law cancels (`ΔB ≈ B′ ΔL`): a small difference is its
//! luminance difference in thresholds. Brightness matters for large differences, which it
//! compresses or expands as the power law says.

use jnd_image::stevens_brightness;
use rayon::prelude::*;

use crate::csf::{CsfConditions, CsfModel};

const LOG_MIN: f64 = -4.0;
const LOG_MAX: f64 = 5.0;
const STEPS: usize = 360;

/// The brightness JND for one display adaptation, with the CSF's peak tabulated over
/// luminance.
#[derive(Debug, Clone, PartialEq)]
pub struct BrightnessJnd {
    display_adaptation: f64,
    /// `c_t` at `10^(LOG_MIN + i (LOG_MAX − LOG_MIN) / STEPS)` cd/m².
    thresholds: Vec<f64>,
}

impl BrightnessJnd {
    /// The JND for a display whose observer is adapted to `display_adaptation` (cd/m²).
    pub fn new(display_adaptation: f64) -> Self {
        // 72 000 CSF evaluations, once per solver: on all cores.
        let thresholds = (0..=STEPS)
            .into_par_iter()
            .map(|i| {
                let l = 10f64.powf(LOG_MIN + (LOG_MAX - LOG_MIN) * i as f64 / STEPS as f64);
                let c = CsfConditions {
                    adaptation_luminance: l,
                    image_area_deg2: f64::INFINITY,
                    viewing_distance_m: 0.5,
                    eccentricity_deg: 0.0,
                };
                let peak = (0..200)
                    .map(|k| CsfModel::Daly.sensitivity(0.2 * 200f64.powf(k as f64 / 199.0), 0.0, &c))
                    .fold(0.0, f64::max);
                1.0 / peak.max(1e-9)
            })
            .collect();
        Self { display_adaptation: display_adaptation.max(1e-9), thresholds }
    }

    /// The contrast threshold `c_t` for an eye adapted to `luminance` (cd/m²).
    pub fn contrast_threshold(&self, luminance: f64) -> f64 {
        let x =
            ((luminance.max(1e-12).log10() - LOG_MIN) / (LOG_MAX - LOG_MIN) * STEPS as f64).clamp(0.0, STEPS as f64);
        let i = (x as usize).min(STEPS - 1);
        let t = x - i as f64;
        self.thresholds[i] * (1.0 - t) + self.thresholds[i + 1] * t
    }

    /// Brightness (brils) of the displayed luminance `luminance` (cd/m²).
    pub fn brightness(&self, luminance: f64) -> f64 {
        stevens_brightness(luminance, self.display_adaptation)
    }

    /// The brightness step of one luminance threshold at `luminance` (brils).
    pub fn jnd(&self, luminance: f64) -> f64 {
        let l = luminance.max(1e-9);
        self.brightness(l * (1.0 + self.contrast_threshold(l))) - self.brightness(l)
    }

    /// How many JNDs of brightness the displayed luminances `a` and `b` (cd/m²) differ by.
    pub fn difference(&self, a: f64, b: f64) -> f64 {
        let step = self.jnd(0.5 * (a + b));
        if step > 0.0 { (self.brightness(a) - self.brightness(b)).abs() / step } else { 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_photopic_threshold_is_a_fraction_of_a_percent_and_rises_in_the_dark() {
        let jnd = BrightnessJnd::new(7.0);
        let photopic = jnd.contrast_threshold(100.0);
        assert!((0.002..0.015).contains(&photopic), "c_t(100 cd/m²) = {photopic}");
        // Weber's law holds roughly at photopic levels and fails towards the dark.
        assert!((jnd.contrast_threshold(1000.0) / photopic - 1.0).abs() < 0.3);
        assert!(jnd.contrast_threshold(0.1) > 3.0 * photopic, "c_t(0.1) = {}", jnd.contrast_threshold(0.1));
    }

    #[test]
    fn a_threshold_step_is_one_jnd_and_differences_add_up() {
        let jnd = BrightnessJnd::new(7.0);
        for l in [1.0, 10.0, 50.0] {
            let step = l * jnd.contrast_threshold(l);
            let d = jnd.difference(l, l + step);
            assert!((d - 1.0).abs() < 0.02, "{l} cd/m²: {d} JND");
            let ten = jnd.difference(l, l + 10.0 * step);
            assert!((8.0..12.0).contains(&ten), "{l} cd/m²: ten steps are {ten} JND");
        }
        assert_eq!(jnd.difference(20.0, 20.0), 0.0);
        assert!((jnd.difference(20.0, 30.0) - jnd.difference(30.0, 20.0)).abs() < 1e-12);
    }
}
