//! The animation quality metric against the spatiovelocity CSF and the static model.

mod common;

use jnd_hvs::{
    Adaptation, Aqm, AqmConfig, Contrast, EyeMovements, ImageSize, ImageVelocity, KellyDaly, Vdp, VdpConfig,
    ViewingConditions,
};
use jnd_image::GrayImage;

const PPD: f64 = 32.0;
const N: usize = 256;
const L0: f32 = 30.0;

fn viewing() -> ViewingConditions {
    ViewingConditions { size: ImageSize::PixelsPerDegree(PPD), ..ViewingConditions::default() }
}

fn aqm(eye: EyeMovements) -> Aqm {
    Aqm::new(AqmConfig { viewing: viewing(), eye, ..AqmConfig::default() })
}

fn gabor(cpd: f64, contrast: f64) -> GrayImage {
    common::add_gabor(&GrayImage::new(N, N, L0), PPD, cpd, 0.0, 1.0, contrast)
}

/// The contrast at which `largest_probability(contrast)` reaches 0.75, by bisection on log
/// contrast.
fn threshold(largest_probability: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (1e-4f64.ln(), 2f64.ln());
    for _ in 0..18 {
        let mid = 0.5 * (lo + hi);
        if largest_probability(mid.exp()) >= 0.75 { hi = mid } else { lo = mid }
    }
    (0.5 * (lo + hi)).exp()
}

/// The AQM's threshold of a `cpd` Gabor moving at `velocity` °/s.
fn aqm_threshold(aqm: &Aqm, cpd: f64, velocity: (f32, f32)) -> f64 {
    let reference = GrayImage::new(N, N, L0);
    let v = ImageVelocity::uniform(N, N, velocity);
    threshold(|c| aqm.compare(&reference, &gabor(cpd, c), &v).unwrap().summary.fixation_probability)
}

fn db(x: f64) -> f64 {
    20.0 * x.log10()
}

#[test]
fn at_zero_velocity_the_aqm_judges_as_the_static_model_does() {
    let vdp = Vdp::new(VdpConfig {
        viewing: viewing(),
        adaptation: Adaptation::Global,
        contrast: Contrast::Global,
        ..VdpConfig::default()
    });
    let aqm = aqm(EyeMovements::default());
    let reference = GrayImage::new(N, N, L0);
    for cpd in [1.0, 2.0, 4.0, 8.0, 12.0] {
        let a = aqm_threshold(&aqm, cpd, (0.0, 0.0));
        let s = threshold(|c| vdp.compare(&reference, &gabor(cpd, c)).unwrap().summary.fixation_probability);
        println!("{cpd} cpd: AQM {:.2} dB, static {:.2} dB", db(a), db(s));
        assert!((db(a) - db(s)).abs() < 0.5, "{cpd} cpd: AQM {a}, static {s}");
    }
}

#[test]
fn sensitivity_to_a_moving_grating_rises_and_falls_with_velocity_as_the_csf_says() {
    let fixating = aqm(EyeMovements::fixating());
    let csf = KellyDaly::default();
    let cpd = 3.0;
    let still = aqm_threshold(&fixating, cpd, (0.0, 0.0));
    let mut thresholds = Vec::new();
    for v in [0.15f64, 0.5, 1.0, 2.0, 3.0, 5.0] {
        let t = aqm_threshold(&fixating, cpd, ((v + 0.15) as f32, 0.0));
        let predicted = db(csf.sensitivity(cpd, 0.15) / csf.sensitivity(cpd, v));
        println!("{v} °/s: {:.2} dB above still, CSF says {:.2} dB", db(t / still), predicted);
        assert!((db(t / still) - predicted).abs() < 1.5, "{v} °/s: {} vs {predicted}", db(t / still));
        thresholds.push(t);
    }
    // The threshold falls (sensitivity rises) to a minimum, then rises.
    let best = thresholds.iter().cloned().fold(f64::INFINITY, f64::min);
    let at = thresholds.iter().position(|&t| t == best).unwrap();
    assert!(at > 0 && at < thresholds.len() - 1, "{thresholds:?}");
}

#[test]
fn a_pattern_the_eye_pursues_is_seen_as_a_still_one_and_a_fixating_eye_sees_it_blurred() {
    let cpd = 8.0;
    let pursuing = aqm(EyeMovements::default());
    let still = aqm_threshold(&pursuing, cpd, (0.0, 0.0));
    let tracked = aqm_threshold(&pursuing, cpd, (1.0, 0.0));
    let fixated = aqm_threshold(&aqm(EyeMovements::fixating()), cpd, (6.0, 0.0));
    println!("still {still}, tracked {tracked}, fixated {fixated}");
    assert!((db(tracked / still)).abs() < 0.5);
    assert!(db(fixated / still) > 6.0);
}

#[test]
fn motion_along_a_gratings_bars_does_not_blur_it() {
    let fixating = aqm(EyeMovements::fixating());
    let cpd = 8.0;
    let still = aqm_threshold(&fixating, cpd, (0.0, 0.0));
    // Vertical bars (frequency along x) moving down.
    let along = aqm_threshold(&fixating, cpd, (0.0, 6.0));
    let across = aqm_threshold(&fixating, cpd, (6.0, 0.0));
    assert!(db(along / still).abs() < 1.0, "{along} vs {still}");
    assert!(db(across / still) > 6.0, "{across} vs {still}");
}

#[test]
fn identical_frames_give_zero_and_a_velocity_of_the_wrong_size_is_refused() {
    let aqm = aqm(EyeMovements::default());
    let a = common::interior(128, 96);
    let out = aqm.compare(&a, &a, &ImageVelocity::uniform(128, 96, (3.0, -2.0))).unwrap();
    assert_eq!(out.summary.max_probability, 0.0);
    let err = aqm.compare(&a, &a, &ImageVelocity::uniform(64, 96, (0.0, 0.0))).unwrap_err();
    assert!(err.to_string().contains("velocity"), "{err}");
}
