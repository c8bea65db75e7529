//! The VDP against perceptual facts, each with a stated tolerance.

mod common;

use common::{add_gabor, grating, interior, with_blotches, with_noise};
use jnd_hvs::csf::CsfConditions;
use jnd_hvs::*;
use jnd_image::GrayImage;

const PPD: f64 = 32.0;
const N: usize = 256;
const FIELD: f64 = 30.0;

fn config(ppd: f64) -> VdpConfig {
    VdpConfig {
        viewing: ViewingConditions { size: ImageSize::PixelsPerDegree(ppd), ..Default::default() },
        ..VdpConfig::default()
    }
}

fn csf_threshold(cpd: f64, ppd: f64) -> f64 {
    let conditions = CsfConditions {
        adaptation_luminance: FIELD,
        image_area_deg2: (N as f64 / ppd).powi(2),
        viewing_distance_m: 0.5,
        eccentricity_deg: 0.0,
    };
    1.0 / CsfModel::Daly.sensitivity(cpd, 0.0, &conditions)
}

fn uniform() -> GrayImage {
    GrayImage::new(N, N, FIELD as f32)
}

fn fixation_p(vdp: &Vdp, reference: &GrayImage, test: &GrayImage) -> f64 {
    vdp.compare(reference, test).unwrap().summary.fixation_probability
}

#[test]
fn identical_images_give_zero_everywhere() {
    let vdp = Vdp::new(config(PPD));
    let img = with_noise(&interior(N, N), 0.05, 1);
    let out = vdp.compare(&img, &img).unwrap();
    assert!(out.probability.pixels().iter().all(|&p| p == 0.0));
    assert_eq!(out.summary.percent_above_threshold, 0.0);
    assert_eq!(out.summary.percent_above_2jnd, 0.0);
    assert_eq!(out.summary.max_probability, 0.0);
}

/// ModelFest's conditions (120 pixels/degree, 256 × 256 pixels on 30 cd/m², seen from about
/// 1.9 m) and its mean measured threshold for a 4 cpd Gabor of σ = 0.5° (Watson and
/// Ahumada 2005): 0.00783.
const MODELFEST_PPD: f64 = 120.0;
const MODELFEST_4CPD: f64 = 0.00783;

fn modelfest_config() -> VdpConfig {
    let mut c = config(MODELFEST_PPD);
    c.viewing.viewing_distance_m = 1.9;
    c
}

/// The contrast at which the largest pooled probability reaches 0.75, by bisection.
fn threshold(vdp: &Vdp, stimulus: impl Fn(f64) -> GrayImage) -> f64 {
    let background = stimulus(0.0);
    let (mut lo, mut hi) = (1e-4f64.ln(), 1f64.ln());
    for _ in 0..14 {
        let mid = 0.5 * (lo + hi);
        if fixation_p(vdp, &background, &stimulus(mid.exp())) < 0.75 { lo = mid } else { hi = mid }
    }
    (0.5 * (lo + hi)).exp()
}

fn db(ratio: f64) -> f64 {
    20.0 * ratio.log10()
}

#[test]
fn a_gabor_at_half_the_measured_threshold_is_missed_and_at_twice_it_is_seen() {
    let vdp = Vdp::new(modelfest_config());
    let t = MODELFEST_4CPD;
    let p = |c: f64| fixation_p(&vdp, &uniform(), &add_gabor(&uniform(), MODELFEST_PPD, 4.0, 0.0, 0.5, c));
    assert!(p(0.5 * t) < 0.5, "half threshold: P = {}", p(0.5 * t));
    assert!(p(2.0 * t) > 0.9, "twice threshold: P = {}", p(2.0 * t));
    let mut prev = 0.0;
    for i in 0..12 {
        let c = t * 0.25 * 1.3f64.powi(i);
        let pc = p(c);
        // Strictly rising until P saturates at 1 in f32.
        assert!(pc > prev || (pc == prev && pc > 0.999), "P must rise with contrast: {pc} at {c} after {prev}");
        prev = pc;
    }
}

#[test]
fn the_model_threshold_follows_the_csf_shape_within_a_factor_of_1_4() {
    // Frequencies on band centres (5.3, 10.7 cpd) and between bands (4, 8 cpd): the
    // model's threshold over the CSF's varies by less than a factor 1.4 (3 dB). Its level is
    // ModelFest's (brief presentations), not the steady CSF's.
    let vdp = Vdp::new(config(PPD));
    let ratios: Vec<f64> = [4.0, 5.3, 8.0, 10.7]
        .iter()
        .map(|&cpd| threshold(&vdp, |c| add_gabor(&uniform(), PPD, cpd, 0.0, 0.5, c)) / csf_threshold(cpd, PPD))
        .collect();
    let (lo, hi) = ratios.iter().fold((f64::MAX, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    assert!(hi / lo < 1.4, "ratios to the CSF threshold: {ratios:?}");
}

#[test]
fn a_low_frequency_pattern_on_a_uniform_field_is_judged_alike_with_local_and_global_adaptation() {
    // The 1.12 cpd Gabor and the Gaussian blob of σ = 0.5° (ModelFest 1 and 26): local
    // adaptation pools over an area fixed in degrees, so the pattern does not adapt to itself.
    let local = Vdp::new(modelfest_config());
    let global =
        Vdp::new(VdpConfig { adaptation: Adaptation::Global, contrast: Contrast::Global, ..modelfest_config() });
    let blob = |c: f64| {
        let sigma = 0.5 * MODELFEST_PPD;
        GrayImage::from_fn(N, N, |x, y| {
            let (dx, dy) = (x as f64 - 128.0, y as f64 - 128.0);
            (FIELD * (1.0 + c * (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp())) as f32
        })
    };
    let gabor = |c: f64| add_gabor(&uniform(), MODELFEST_PPD, 1.12, 0.0, 0.5, c);
    for (name, stimulus) in [("gabor", &gabor as &dyn Fn(f64) -> GrayImage), ("blob", &blob)] {
        let (l, g) = (threshold(&local, stimulus), threshold(&global, stimulus));
        assert!(db(l / g).abs() < 2.0, "{name}: local {l}, global {g}");
    }
}

#[test]
fn larger_patches_are_seen_at_lower_contrast_as_observers_sum_over_space() {
    // 4 cpd Gabors of σ = 0.07° … 0.5°. ModelFest's observers (stimuli 4 and 12): threshold
    // falls by 9.8 dB from σ = 0.14° to 0.5°, a slope of −0.44 in log threshold per log area;
    // probability summation over space with exponents 2…4 (Watson and Ahumada 2005) gives
    // −0.25…−0.5.
    let vdp = Vdp::new(modelfest_config());
    let sigmas = [0.07, 0.14, 0.28, 0.5];
    let t: Vec<f64> =
        sigmas.iter().map(|&s| threshold(&vdp, |c| add_gabor(&uniform(), MODELFEST_PPD, 4.0, 0.0, s, c))).collect();
    assert!(t.windows(2).all(|w| w[1] < w[0]), "thresholds must fall with size: {t:?}");
    let slope = (t[3] / t[1]).log10() / ((0.5f64 / 0.14).powi(2)).log10();
    assert!((-0.55..=-0.25).contains(&slope), "slope {slope} per log area, thresholds {t:?}");
}

#[test]
fn a_4_cpd_gabor_is_more_visible_than_a_24_cpd_one_at_equal_contrast() {
    let ppd = 64.0;
    let vdp = Vdp::new(config(ppd));
    let c = 0.02;
    let low = fixation_p(&vdp, &uniform(), &add_gabor(&uniform(), ppd, 4.0, 0.0, 0.5, c));
    let high = fixation_p(&vdp, &uniform(), &add_gabor(&uniform(), ppd, 24.0, 0.0, 0.5, c));
    assert!(low > 0.9 && high < 0.5, "4 cpd: {low}, 24 cpd: {high}");
}

#[test]
fn a_grating_of_the_same_frequency_masks_more_than_an_orthogonal_one() {
    let vdp = Vdp::new(config(PPD));
    let c = 2.0 * csf_threshold(4.0, PPD);
    let on = |mask: &GrayImage| fixation_p(&vdp, mask, &add_gabor(mask, PPD, 4.0, 0.0, 0.5, c));
    let plain = on(&uniform());
    let parallel = on(&grating(N, PPD, 4.0, 0.0, FIELD, 0.5));
    let orthogonal = on(&grating(N, PPD, 4.0, std::f64::consts::FRAC_PI_2, FIELD, 0.5));
    assert!(parallel < 0.5 * plain, "parallel mask {parallel} vs uniform {plain}");
    assert!(orthogonal > parallel + 0.2, "orthogonal mask {orthogonal} vs parallel {parallel}");
}

#[test]
fn scaling_both_images_by_four_at_photopic_levels_changes_little() {
    // A photopic interior (20 to 420 cd/m², then 80 to 1680) with the low-frequency
    // blotches of unconverged photon tracing. (Pixel noise would not do: Daly's CSF keeps
    // rising with luminance at high frequencies, which is not Weber's law.)
    let vdp = Vdp::new(config(PPD));
    let reference = interior(N, N).map(|l| l + 20.0);
    let test = with_blotches(&reference, 0.04, 4.0, 7);
    let base = vdp.compare(&reference, &test).unwrap().summary.percent_above_threshold;
    let scaled = vdp.compare(&reference.map(|l| 4.0 * l), &test.map(|l| 4.0 * l)).unwrap().summary;
    assert!(base > 1.0, "the pair must show something: {base} %");
    assert!(
        (scaled.percent_above_threshold - base).abs() < 5.0,
        "{base} % vs {} % after ×4",
        scaled.percent_above_threshold
    );
}

#[test]
fn more_noise_more_visible_difference() {
    // The share of pixels above threshold rises with the noise, from none at 0.4 % to the
    // whole image at 3.2 %: strictly between those, it never stalls.
    let vdp = Vdp::new(config(PPD));
    let reference = interior(N, N);
    let mut prev = -1.0;
    for (i, sigma) in [0.004, 0.006, 0.008, 0.012, 0.016, 0.024, 0.032, 0.064].into_iter().enumerate() {
        let s = vdp.compare(&reference, &with_noise(&reference, sigma, 3 + i as u64)).unwrap().summary;
        let p = s.percent_above_threshold;
        assert!(p > prev || p == 0.0 || p == 100.0, "noise {sigma}: {p} % after {prev} %");
        if i == 0 {
            assert!(p < 1.0, "0.4 % noise is below threshold: {p} %");
        }
        prev = p;
    }
    assert!(prev > 90.0, "3 % noise must be visible almost everywhere: {prev} %");
}

#[test]
fn image_borders_are_not_taken_for_edges() {
    // A ramp is not periodic: a plain FFT would see an edge where it wraps around.
    let vdp = Vdp::new(config(PPD));
    let ramp = GrayImage::from_fn(N, N, |x, y| 5.0 + 0.5 * (x + y) as f32);
    let slightly_brighter = ramp.map(|l| l * 1.002);
    let out = vdp.compare(&ramp, &slightly_brighter).unwrap();
    assert!(out.summary.max_probability < 0.25, "max P = {}", out.summary.max_probability);
}

#[test]
fn every_variant_sees_a_strong_gabor_and_misses_a_faint_one() {
    let t = csf_threshold(4.0, PPD);
    let strong = add_gabor(&uniform(), PPD, 4.0, 0.0, 0.5, 6.0 * t);
    let faint = add_gabor(&uniform(), PPD, 4.0, 0.0, 0.5, 0.2 * t);
    let base = config(PPD);
    let variants = [
        VdpConfig { csf: CsfModel::Barten, ..base },
        VdpConfig { csf: CsfModel::MannosSakrison, ..base },
        VdpConfig { decomposition: Decomposition::LaplacianPyramid, ..base },
        VdpConfig { adaptation: Adaptation::Global, contrast: Contrast::Global, ..base },
        VdpConfig { adaptation: Adaptation::Pixel, ..base },
        VdpConfig { masking: Masking::MaskOnly, ..base },
        VdpConfig { learning_slope: LearningSlope::PerBand, phase_uncertainty: true, ..base },
    ];
    for v in variants {
        let vdp = Vdp::new(v);
        let (s, f) = (fixation_p(&vdp, &uniform(), &strong), fixation_p(&vdp, &uniform(), &faint));
        assert!(s > 0.9 && f < 0.5, "{v:?}: strong {s}, faint {f}");
    }
}

#[test]
fn bad_pairs_are_refused() {
    let vdp = Vdp::new(config(PPD));
    let a = GrayImage::new(8, 8, 1.0);
    assert!(matches!(vdp.compare(&a, &GrayImage::new(8, 9, 1.0)), Err(VdpError::SizeMismatch { .. })));
    assert!(matches!(vdp.compare(&GrayImage::new(0, 0, 0.0), &GrayImage::new(0, 0, 0.0)), Err(VdpError::Empty(_))));
    let mut nan = a.clone();
    nan[(3, 5)] = f32::NAN;
    let err = vdp.compare(&a, &nan).unwrap_err();
    assert!(matches!(err, VdpError::NonFinite { image: Which::Test, .. }));
    assert!(err.to_string().contains("x=3, y=5"), "{err}");
}

#[test]
fn the_summary_agrees_with_the_map() {
    let vdp = Vdp::new(config(PPD));
    let reference = interior(N, N);
    let out = vdp.compare(&reference, &with_noise(&reference, 0.05, 11)).unwrap();
    let n = out.probability.pixels().len() as f64;
    let above = out.probability.pixels().iter().filter(|&&p| p > 0.75).count() as f64;
    assert!((out.summary.percent_above_threshold - 100.0 * above / n).abs() < 1e-9);
    assert!(out.summary.percent_above_2jnd <= out.summary.percent_above_threshold);
    assert!(out.probability.pixels().iter().all(|p| (0.0..=1.0).contains(p)));
}

#[test]
fn the_same_pair_gives_the_same_bits_at_one_and_two_threads() {
    let reference = interior(N, N);
    let test = with_noise(&reference, 0.02, 5);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| Vdp::new(config(PPD)).compare(&reference, &test).unwrap().probability)
    };
    let (one, two) = (run(1), run(2));
    assert!(one.pixels().iter().zip(two.pixels()).all(|(a, b)| a.to_bits() == b.to_bits()));
}
