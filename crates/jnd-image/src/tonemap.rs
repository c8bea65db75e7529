//! Tone mapping: scene luminance (cd/m²) to a display image.
//!
//! Three operators, all ending in the [`DisplayModel`]'s inverse so that what is shown is
//! a luminance the display can actually produce:
//!
//! - [`TumblinRushmeier`] — the brightness-preserving operator of Tumblin and Rushmeier,
//!   "Tone Reproduction for Realistic Images", IEEE CG&A 13(6), 1993, which Myszkowski (2002) uses
//!   (§3.1.1). Stevens' power law gives brightness `B = 10^β(L_a) · L^α(L_a)` with
//!   `α(L_a) = 0.4 log₁₀ L_a + 2.92` and `β(L_a) = −0.4 (log₁₀ L_a)² − 2.584 log₁₀ L_a + 2.0208`,
//!   **luminance in lamberts** as in the paper (`L_lambert = π · 10⁻⁴ · L_cd/m²`). Equating the
//!   brightness seen in the scene (adapted to `L_wa`, the log-mean) with that on the display
//!   (adapted to `L_da = L_peak / √C_max`) gives
//!   `L_d = L_w^(α_w/α_d) · 10^((β_w − β_d)/α_d)`. We evaluate it in lamberts and convert
//!   back: the cd/m² form of the constants (`α = 0.4 log₁₀ L + 1.519`,
//!   `β = −0.4 (log₁₀ L)² + 0.218 log₁₀ L + 6.164`) are the same curves with the log argument
//!   shifted, but plugging cd/m² luminances into the `L^α` factor as well would scale the
//!   result by `(π·10⁻⁴)^(1 − α_w/α_d)`, so the paper's units are kept. `C_max` is the
//!   display model's `L_peak / L_black`, which also plays the paper's `1/C_max` offset.
//!   Chroma is carried by scaling RGB with `L_d / L_w`.
//! - [`Ward`] — Ward's contrast-based scale factor (Graphics Gems IV, 1994):
//!   `L_d = sf · L_w`, `sf = [(1.219 + (L_peak/2)^0.4) / (1.219 + L_wa^0.4)]^2.5` (cd/m²).
//! - [`Exposure`] — a camera-like linear scale: the log-mean is placed at 18 % of the peak,
//!   shifted by an exposure compensation in stops.

use crate::{DisplayImage, DisplayModel, GrayImage, RgbImage, luminance};

/// A tone-mapping operator.
pub trait ToneMap {
    /// The display it maps to.
    fn display(&self) -> &DisplayModel;

    /// The scene adaptation luminance it was given (cd/m²); `None` for the image's log-mean.
    fn fixed_scene_adaptation(&self) -> Option<f32>;

    /// The display luminance (cd/m², before the display clips it) for the scene luminance
    /// `scene` (cd/m²) of a scene adapted to `scene_adaptation` (cd/m²).
    fn display_luminance(&self, scene: f64, scene_adaptation: f64) -> f64;

    /// Maps a scene-referred image (cd/m²) to an 8-bit display image.
    fn tone_map(&self, scene: &RgbImage) -> DisplayImage {
        let lwa = adaptation(scene, self.fixed_scene_adaptation());
        map_luminance(self.display(), scene, |lw| self.display_luminance(lw, lwa))
    }
}

/// Two scene-referred luminance images as the display shows them through `operator`: the
/// display luminance (cd/m²), clipped to the display's black level and peak, without 8-bit
/// quantisation. Both are mapped with the reference's adaptation (its log-mean unless the
/// operator fixes one), as an observer comparing them on one display would see them, so a
/// change of overall level in the test is not normalised away.
pub fn displayed_luminance(operator: &dyn ToneMap, reference: &GrayImage, test: &GrayImage) -> (GrayImage, GrayImage) {
    let lwa = operator
        .fixed_scene_adaptation()
        .map(f64::from)
        .unwrap_or_else(|| reference.luminance_stats().map_or(1.0, |s| s.log_mean))
        .max(1e-6);
    let display = operator.display();
    let (black, peak) = (display.black_level, display.peak_luminance);
    let show = |img: &GrayImage| {
        img.map(|l| {
            let shown = if l > 0.0 { operator.display_luminance(f64::from(l), lwa) as f32 } else { 0.0 };
            if shown.is_nan() { black } else { shown.clamp(black, peak) }
        })
    };
    (show(reference), show(test))
}

/// cd/m² per lambert is 10⁴/π; this is its inverse.
const LAMBERTS_PER_CD_M2: f64 = std::f64::consts::PI * 1e-4;

/// Stevens' exponent α(L_a), L_a in lamberts.
fn stevens_alpha(adaptation_lamberts: f64) -> f64 {
    0.4 * adaptation_lamberts.log10() + 2.92
}

/// Stevens' offset β(L_a), L_a in lamberts.
fn stevens_beta(adaptation_lamberts: f64) -> f64 {
    let l = adaptation_lamberts.log10();
    -0.4 * l * l - 2.584 * l + 2.0208
}

/// Perceived brightness (brils) of luminance `luminance` (cd/m²) for an eye adapted to
/// `adaptation` (cd/m²): Stevens' power law as Tumblin and Rushmeier use it,
/// `B = 10^β(L_a) · L^α(L_a)`, luminances in lamberts.
pub fn stevens_brightness(luminance: f64, adaptation: f64) -> f64 {
    if luminance <= 0.0 {
        return 0.0;
    }
    let la = adaptation.max(1e-9) * LAMBERTS_PER_CD_M2;
    10f64.powf(stevens_beta(la)) * (luminance * LAMBERTS_PER_CD_M2).powf(stevens_alpha(la))
}

/// Display luminance (cd/m²) that Tumblin–Rushmeier assigns to the scene luminance
/// `scene` (cd/m²) for a scene adapted to `scene_adaptation` and a display adapted to
/// `display_adaptation` (both cd/m²).
pub fn tumblin_rushmeier_display_luminance(scene: f64, scene_adaptation: f64, display_adaptation: f64) -> f64 {
    if scene <= 0.0 {
        return 0.0;
    }
    let (lw, lwa, lda) =
        (scene * LAMBERTS_PER_CD_M2, scene_adaptation * LAMBERTS_PER_CD_M2, display_adaptation * LAMBERTS_PER_CD_M2);
    let (aw, bw) = (stevens_alpha(lwa), stevens_beta(lwa));
    let (ad, bd) = (stevens_alpha(lda), stevens_beta(lda));
    lw.powf(aw / ad) * 10f64.powf((bw - bd) / ad) / LAMBERTS_PER_CD_M2
}

/// Scene adaptation luminance: the given one, or the image's log-mean.
fn adaptation(scene: &RgbImage, fixed: Option<f32>) -> f64 {
    fixed.map(f64::from).unwrap_or_else(|| scene.luminance().luminance_stats().map_or(1.0, |s| s.log_mean)).max(1e-6)
}

/// Shows `scene` with each pixel's luminance mapped by `map` and its chroma kept.
fn map_luminance(display: &DisplayModel, scene: &RgbImage, map: impl Fn(f64) -> f64) -> DisplayImage {
    scene.map(|rgb| {
        let lw = luminance(rgb);
        if lw <= 0.0 || !lw.is_finite() {
            return display.encode_rgb8([0.0; 3]);
        }
        let ratio = (map(f64::from(lw)) / f64::from(lw)) as f32;
        display.encode_rgb8(rgb.map(|c| c.max(0.0) * ratio))
    })
}

/// The brightness-preserving operator of Tumblin and Rushmeier (1993).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TumblinRushmeier {
    /// The display the image is shown on.
    pub display: DisplayModel,
    /// Scene adaptation luminance (cd/m²); `None` uses the image's log-mean.
    pub scene_adaptation: Option<f32>,
}

impl ToneMap for TumblinRushmeier {
    fn display(&self) -> &DisplayModel {
        &self.display
    }

    fn fixed_scene_adaptation(&self) -> Option<f32> {
        self.scene_adaptation
    }

    fn display_luminance(&self, scene: f64, scene_adaptation: f64) -> f64 {
        tumblin_rushmeier_display_luminance(scene, scene_adaptation, f64::from(self.display.adaptation_luminance()))
    }
}

/// Ward's contrast-based scale factor (1994).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Ward {
    /// The display the image is shown on.
    pub display: DisplayModel,
    /// Scene adaptation luminance (cd/m²); `None` uses the image's log-mean.
    pub scene_adaptation: Option<f32>,
}

impl Ward {
    /// The scale factor `sf` for a scene adapted to `scene_adaptation` (cd/m²).
    pub fn scale_factor(&self, scene_adaptation: f64) -> f64 {
        let ld_max = f64::from(self.display.peak_luminance);
        ((1.219 + (ld_max / 2.0).powf(0.4)) / (1.219 + scene_adaptation.powf(0.4))).powf(2.5)
    }
}

impl ToneMap for Ward {
    fn display(&self) -> &DisplayModel {
        &self.display
    }

    fn fixed_scene_adaptation(&self) -> Option<f32> {
        self.scene_adaptation
    }

    fn display_luminance(&self, scene: f64, scene_adaptation: f64) -> f64 {
        self.scale_factor(scene_adaptation) * scene
    }
}

/// Linear exposure: the adaptation luminance lands at 18 % of the peak, times
/// `2^compensation_ev`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Exposure {
    /// The display the image is shown on.
    pub display: DisplayModel,
    /// Scene adaptation luminance (cd/m²); `None` uses the image's log-mean.
    pub scene_adaptation: Option<f32>,
    /// Exposure compensation in stops (EV) relative to the automatic exposure.
    pub compensation_ev: f32,
}

impl ToneMap for Exposure {
    fn display(&self) -> &DisplayModel {
        &self.display
    }

    fn fixed_scene_adaptation(&self) -> Option<f32> {
        self.scene_adaptation
    }

    fn display_luminance(&self, scene: f64, scene_adaptation: f64) -> f64 {
        let key = 0.18 * f64::from(self.display.peak_luminance);
        key / scene_adaptation * 2f64.powf(f64::from(self.compensation_ev)) * scene
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Image, Rgb};

    fn ramp(lo: f32, hi: f32, n: usize) -> RgbImage {
        Image::from_fn(n, 1, |x, _| {
            let l = lo * (hi / lo).powf(x as f32 / (n - 1) as f32);
            [l; 3] as Rgb
        })
    }

    fn gray(img: &DisplayImage) -> Vec<u8> {
        img.pixels().iter().map(|p| p[1]).collect()
    }

    #[test]
    fn displayed_luminance_stays_on_the_display_and_keeps_order() {
        // A 4600 cd/m² emitter beside 1…100 cd/m² walls, through Tumblin–Rushmeier.
        let scene = GrayImage::from_fn(64, 1, |x, _| if x == 0 { 4600.0 } else { 1.0 + x as f32 * 1.5 });
        let brighter = scene.map(|l| l * 1.1);
        let op = TumblinRushmeier::default();
        let (a, b) = displayed_luminance(&op, &scene, &brighter);
        let d = DisplayModel::default();
        assert!(a.pixels().iter().chain(b.pixels()).all(|&l| (d.black_level..=d.peak_luminance).contains(&l)));
        assert!(a.pixels()[1..].windows(2).all(|w| w[0] < w[1]), "{:?}", a.pixels());
        // The test is mapped with the reference's adaptation: 10 % brighter stays brighter.
        let clipped = |l: f32| l == d.peak_luminance || l == d.black_level;
        assert!(a.pixels()[1..].iter().zip(&b.pixels()[1..]).all(|(x, y)| y > x || clipped(*y)));
        assert!(a.pixels().iter().filter(|&&l| !clipped(l)).count() > 32);
    }

    #[test]
    fn every_operator_is_monotonic_from_1e_3_to_1e6() {
        let scene = ramp(1e-3, 1e6, 2000);
        let ops: [&dyn ToneMap; 3] =
            [&TumblinRushmeier::default(), &Ward::default(), &Exposure { compensation_ev: -8.0, ..Default::default() }];
        for op in ops {
            let g = gray(&op.tone_map(&scene));
            assert!(g.windows(2).all(|w| w[0] <= w[1]), "not monotonic: {g:?}");
            assert!(g.first() < g.last());
        }
        let lda = f64::from(DisplayModel::default().adaptation_luminance());
        let mut prev = 0.0;
        for i in 0..=900 {
            let l = 10f64.powf(-3.0 + i as f64 / 100.0);
            let ld = tumblin_rushmeier_display_luminance(l, 50.0, lda);
            assert!(ld > prev && ld.is_finite(), "L_d({l}) = {ld} after {prev}");
            prev = ld;
        }
    }

    #[test]
    fn black_pixels_give_no_nan() {
        let scene = RgbImage::new(4, 4, [0.0; 3]);
        for op in [&TumblinRushmeier::default() as &dyn ToneMap, &Ward::default(), &Exposure::default()] {
            assert!(op.tone_map(&scene).pixels().iter().all(|p| *p == [0, 0, 0]));
        }
        assert_eq!(tumblin_rushmeier_display_luminance(0.0, 50.0, 7.0), 0.0);
    }

    #[test]
    fn adaptation_luminance_maps_to_mid_range() {
        let d = DisplayModel::default();
        for la in [10.0f32, 100.0, 1000.0, 10000.0] {
            let scene = RgbImage::new(2, 2, [la; 3]);
            let v = f32::from(TumblinRushmeier { display: d, scene_adaptation: None }.tone_map(&scene).pixels()[0][1])
                / 255.0;
            assert!((0.2..=0.8).contains(&v), "L_a = {la}: code value {v}");
        }
        let v = f32::from(Exposure::default().tone_map(&RgbImage::new(2, 2, [3.0; 3])).pixels()[0][1]) / 255.0;
        assert!((0.3..=0.6).contains(&v), "exposure key: {v}");
    }

    #[test]
    fn equal_adaptation_is_the_identity() {
        // Scene and display adapted alike: brightness is preserved by showing the same luminance.
        for l in [0.5, 3.0, 40.0] {
            let ld = tumblin_rushmeier_display_luminance(l, 10.0, 10.0);
            assert!((ld - l).abs() < 1e-9 * l.max(1.0), "{l} -> {ld}");
        }
    }

    #[test]
    fn chroma_is_kept() {
        let scene = RgbImage::new(1, 1, [60.0, 30.0, 10.0]);
        let p = TumblinRushmeier { scene_adaptation: Some(200.0), ..Default::default() }.tone_map(&scene).pixels()[0];
        assert!(p[0] > p[1] && p[1] > p[2], "{p:?}");
    }
}
