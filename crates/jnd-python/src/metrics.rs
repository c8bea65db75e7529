//! `jnd.vdp` and `jnd.aqm`: the perceptual metrics on numpy arrays, with the `jnd vdp` and
//! `jnd aqm` commands' defaults and the same answers, bit for bit.

use jnd_hvs::{
    Adaptation, Aqm, AqmConfig, Contrast, CsfModel, Decomposition, EyeMovements, ImageSize, LearningSlope, Masking,
    Pooling, Vdp, VdpConfig, VdpOutput, ViewingConditions,
};
use jnd_image::{DisplayModel, Exposure, GrayImage, TumblinRushmeier};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{self, Samples};
use crate::error;

/// Where and how the observer sees the images, as `jnd vdp`'s viewing flags say it.
struct Viewing {
    conditions: ViewingConditions,
    csf: CsfModel,
}

impl Viewing {
    fn new(
        ppd: Option<f64>,
        viewing_distance: f64,
        display_diagonal: Option<f64>,
        peak_luminance: f32,
        black_level: f32,
        csf: &str,
    ) -> PyResult<Self> {
        let size = match (ppd, display_diagonal) {
            (Some(_), Some(_)) => {
                return Err(error::value("give ppd or display_diagonal, not both: each sets the image's angular size"));
            }
            (Some(p), None) => ImageSize::PixelsPerDegree(p),
            (None, d) => ImageSize::DisplayDiagonal(d.unwrap_or(0.2)),
        };
        let conditions = ViewingConditions { peak_luminance, black_level, viewing_distance_m: viewing_distance, size };
        conditions.validate().map_err(error::value)?;
        let csf = match csf {
            "daly" => CsfModel::Daly,
            "barten" => CsfModel::Barten,
            "mannos-sakrison" => CsfModel::MannosSakrison,
            other => {
                return Err(error::value(format!(
                    "csf must be \"daly\", \"barten\" or \"mannos-sakrison\" (got {other:?})"
                )));
            }
        };
        Ok(Self { conditions, csf })
    }
}

/// How the arrays reach the display.
#[derive(Debug, Clone, Copy)]
enum Shown {
    /// Luminance the observer sees (cd/m²), compared as it is.
    Luminance,
    /// Scene luminance (cd/m²) through Tumblin and Rushmeier's operator.
    TumblinRushmeier,
    /// Scene luminance (cd/m²) exposed at 18 % of the display's peak.
    Exposure,
    /// Display code values shown on the display model.
    Srgb,
}

impl Shown {
    fn new(encoding: &str, tonemap: Option<&str>) -> PyResult<Self> {
        match (encoding, tonemap) {
            ("luminance", None) => Ok(Self::Luminance),
            ("luminance", Some("tumblin-rushmeier")) => Ok(Self::TumblinRushmeier),
            ("luminance", Some("exposure")) => Ok(Self::Exposure),
            ("luminance", Some(other)) => Err(error::value(format!(
                "tonemap must be None, \"tumblin-rushmeier\" or \"exposure\" (got {other:?})"
            ))),
            ("srgb", None) => Ok(Self::Srgb),
            ("srgb", Some(_)) => {
                Err(error::value("tonemap maps scene luminance to the display; sRGB images are on the display already"))
            }
            (other, _) => Err(error::value(format!("encoding must be \"luminance\" or \"srgb\" (got {other:?})"))),
        }
    }

    /// Both images as the display shows them (cd/m²); a tone mapping uses the reference's
    /// adaptation for both, as `jnd vdp` does.
    fn displayed(
        self,
        reference: &Samples,
        test: &Samples,
        display: DisplayModel,
    ) -> Result<(GrayImage, GrayImage), String> {
        if let Self::Srgb = self {
            return Ok((reference.displayed(&display)?, test.displayed(&display)?));
        }
        let (r, t) = (reference.luminance()?, test.luminance()?);
        Ok(match self {
            Self::TumblinRushmeier => {
                jnd_image::displayed_luminance(&TumblinRushmeier { display, scene_adaptation: None }, &r, &t)
            }
            Self::Exposure => jnd_image::displayed_luminance(
                &Exposure { display, scene_adaptation: None, compensation_ev: 0.0 },
                &r,
                &t,
            ),
            _ => (r, t),
        })
    }
}

/// The metric's answer as a dict: the maps as float32 arrays and the summary's numbers under
/// the keys of `jnd vdp --json`.
fn answer<'py>(py: Python<'py>, out: VdpOutput, reference: GrayImage, test: GrayImage) -> PyResult<Bound<'py, PyDict>> {
    let s = out.summary;
    let d = PyDict::new(py);
    d.set_item("probability", arrays::gray(py, out.probability))?;
    d.set_item("fixation", out.fixation.map(|f| arrays::gray(py, f)))?;
    d.set_item("reference", arrays::gray(py, reference))?;
    d.set_item("test", arrays::gray(py, test))?;
    d.set_item("width", s.width)?;
    d.set_item("height", s.height)?;
    d.set_item("pixels_per_degree", s.pixels_per_degree)?;
    d.set_item("adaptation_luminance", s.adaptation_luminance)?;
    d.set_item("threshold", jnd_image::THRESHOLD_1JND)?;
    d.set_item("percent_above_threshold", s.percent_above_threshold)?;
    d.set_item("percent_above_2jnd", s.percent_above_2jnd)?;
    d.set_item("percent_above_95", s.percent_above_95)?;
    d.set_item("max_probability", s.max_probability)?;
    d.set_item("fixation_probability", s.fixation_probability)?;
    d.set_item("detection_probability", s.detection_probability)?;
    d.set_item("pooled_jnd", s.pooled_jnd)?;
    Ok(d)
}

/// The probability that a person sees the difference between two images: Daly's Visible
/// Differences Predictor.
///
/// reference, test: arrays of the same size. With encoding="luminance" (the default),
/// luminance in cd/m² — (H, W), or linear RGB (H, W, 3) reduced by Rec. 709 — compared as
/// the observer sees it, or, with tonemap="tumblin-rushmeier" or "exposure", scene
/// luminance shown on the display first (both through the reference's adaptation). With
/// encoding="srgb", display images: uint8 or uint16 codes, or floats in 0…1, grey, RGB or
/// RGBA, shown on a display of peak_luminance and black_level (cd/m²).
///
/// The viewing: ppd (pixels per degree of visual angle), or viewing_distance (m) and
/// display_diagonal (m, 0.2 by default) of the display the image fills; csf is "daly",
/// "barten" or "mannos-sakrison".
///
/// Returns a dict: "probability", the local map (H, W) of detection probability, 0…1 (where
/// a difference would be seen); "fixation" (H, W) when fixation_map=True (an observer
/// fixating each pixel, pooled over the aperture around it), else None; "reference" and
/// "test", the luminance compared (cd/m²); and the summary numbers of `jnd vdp --json`:
/// "detection_probability" and "pooled_jnd" (would anyone notice, pooled over space),
/// "percent_above_threshold" (P > 0.75, one JND), "percent_above_2jnd", "max_probability",
/// "pixels_per_degree", "adaptation_luminance" (cd/m²), and the rest.
#[pyfunction]
#[pyo3(signature = (
    reference, test, *, ppd=None, viewing_distance=0.5, display_diagonal=None, peak_luminance=100.0,
    black_level=0.5, csf="daly", encoding="luminance", tonemap=None, decomposition="cortex",
    adaptation="local", contrast="local", masking="mutual", learning_slope=1.0, per_band_slope=false,
    phase_uncertainty=false, fixation_map=false
))]
#[expect(clippy::too_many_arguments, reason = "a Python function's keyword arguments, each with its default")]
pub fn vdp<'py>(
    py: Python<'py>,
    reference: &Bound<'py, PyAny>,
    test: &Bound<'py, PyAny>,
    ppd: Option<f64>,
    viewing_distance: f64,
    display_diagonal: Option<f64>,
    peak_luminance: f32,
    black_level: f32,
    csf: &str,
    encoding: &str,
    tonemap: Option<&str>,
    decomposition: &str,
    adaptation: &str,
    contrast: &str,
    masking: &str,
    learning_slope: f64,
    per_band_slope: bool,
    phase_uncertainty: bool,
    fixation_map: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let viewing = Viewing::new(ppd, viewing_distance, display_diagonal, peak_luminance, black_level, csf)?;
    let shown = Shown::new(encoding, tonemap)?;
    if !(0.65..=1.0).contains(&learning_slope) {
        return Err(error::value(format!("learning_slope must be within 0.65…1 (got {learning_slope})")));
    }
    let config = VdpConfig {
        viewing: viewing.conditions,
        csf: viewing.csf,
        decomposition: match decomposition {
            "cortex" => Decomposition::Cortex,
            "laplacian" => Decomposition::LaplacianPyramid,
            other => {
                return Err(error::value(format!("decomposition must be \"cortex\" or \"laplacian\" (got {other:?})")));
            }
        },
        adaptation: match adaptation {
            "local" => Adaptation::Local,
            "global" => Adaptation::Global,
            "pixel" => Adaptation::Pixel,
            other => {
                return Err(error::value(format!(
                    "adaptation must be \"local\", \"global\" or \"pixel\" (got {other:?})"
                )));
            }
        },
        contrast: match contrast {
            "local" => Contrast::Local,
            "global" => Contrast::Global,
            other => return Err(error::value(format!("contrast must be \"local\" or \"global\" (got {other:?})"))),
        },
        masking: match masking {
            "mutual" => Masking::Mutual,
            "mask-only" => Masking::MaskOnly,
            other => return Err(error::value(format!("masking must be \"mutual\" or \"mask-only\" (got {other:?})"))),
        },
        learning_slope: if per_band_slope { LearningSlope::PerBand } else { LearningSlope::Uniform(learning_slope) },
        phase_uncertainty,
        pooling: Pooling { fixation_map, ..VdpConfig::default().pooling },
        ..VdpConfig::default()
    };
    let (reference, test) = (Samples::of(reference, "reference")?, Samples::of(test, "test")?);
    let (out, r, t) = py
        .detach(|| {
            let (r, t) = shown.displayed(&reference, &test, viewing.conditions.display())?;
            let out = Vdp::new(config).compare(&r, &t).map_err(|e| e.to_string())?;
            Ok::<_, String>((out, r, t))
        })
        .map_err(error::value)?;
    answer(py, out, r, t)
}

/// The animation quality metric: the VDP for frames whose patterns move at the image
/// velocity, with Kelly and Daly's spatiovelocity CSF and Daly's model of eye movements
/// (smooth pursuit of pursuit_gain of the velocity, up to max_pursuit °/s, and drift °/s).
///
/// reference, test: frames as in vdp (the same encoding, tonemap and viewing arguments).
/// velocity: the image velocity in degrees of visual angle per second, an array (H, W, 2)
/// of horizontal and vertical (down) components, or one (vx, vy) pair for every pixel.
///
/// Returns the dict vdp returns.
#[pyfunction]
#[pyo3(signature = (
    reference, test, velocity, *, ppd=None, viewing_distance=0.5, display_diagonal=None,
    peak_luminance=100.0, black_level=0.5, csf="daly", encoding="luminance", tonemap=None,
    pursuit_gain=0.82, drift=0.15, max_pursuit=80.0, fixation_map=false
))]
#[expect(clippy::too_many_arguments, reason = "a Python function's keyword arguments, each with its default")]
pub fn aqm<'py>(
    py: Python<'py>,
    reference: &Bound<'py, PyAny>,
    test: &Bound<'py, PyAny>,
    velocity: &Bound<'py, PyAny>,
    ppd: Option<f64>,
    viewing_distance: f64,
    display_diagonal: Option<f64>,
    peak_luminance: f32,
    black_level: f32,
    csf: &str,
    encoding: &str,
    tonemap: Option<&str>,
    pursuit_gain: f64,
    drift: f64,
    max_pursuit: f64,
    fixation_map: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let viewing = Viewing::new(ppd, viewing_distance, display_diagonal, peak_luminance, black_level, csf)?;
    let shown = Shown::new(encoding, tonemap)?;
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if !((0.0..=1.0).contains(&pursuit_gain) && positive(drift) && positive(max_pursuit)) {
        return Err(error::value("pursuit_gain must be within 0…1, drift and max_pursuit positive (°/s)"));
    }
    let eye = EyeMovements { pursuit_gain, drift_deg_per_s: drift, max_pursuit_deg_per_s: max_pursuit };
    let uniform = velocity.extract::<(f32, f32)>().ok();
    let velocity = if uniform.is_some() { None } else { Some(Samples::of(velocity, "velocity")?) };
    let (reference, test) = (Samples::of(reference, "reference")?, Samples::of(test, "test")?);
    let config = AqmConfig {
        viewing: viewing.conditions,
        static_csf: viewing.csf,
        eye,
        pooling: Pooling { fixation_map, ..VdpConfig::default().pooling },
        ..AqmConfig::default()
    };
    let (out, r, t) = py
        .detach(|| {
            let (r, t) = shown.displayed(&reference, &test, viewing.conditions.display())?;
            let velocity = match (&velocity, uniform) {
                (Some(v), _) => v.velocity()?,
                (None, Some((vx, vy))) if vx.is_finite() && vy.is_finite() => {
                    jnd_hvs::ImageVelocity::uniform(r.width(), r.height(), (vx, vy))
                }
                _ => return Err("velocity: (vx, vy) must be finite (°/s)".to_string()),
            };
            let out = Aqm::new(config).compare(&r, &t, &velocity).map_err(|e| e.to_string())?;
            Ok::<_, String>((out, r, t))
        })
        .map_err(error::value)?;
    answer(py, out, r, t)
}
