//! The Animation Quality Metric (K. Myszkowski, "Perception-based global illumination,
//! rendering, and animation techniques", 2002, §2.2.2; K. Myszkowski, P. Rokita and
//! T. Tawara, "Perception-based fast rendering and antialiasing of walkthrough sequences",
//! IEEE TVCG 6(4), 2000): the visible difference between two frames of an animation, whose
//! patterns move across the retina.
//!
//! Its framework is the static predictor of R. Eriksson, B. Andrén and K. Brunnström
//! ("Modelling the perception of digital images: a performance study", Proc. SPIE 3299,
//! 1998), whose stages it shares with the [`Vdp`]:
//!
//! 1. the amplitude nonlinearity adapted to the frame's mean luminance L̄ (the display's
//!    levels);
//! 2. the cortex transform of both frames;
//! 3. **global contrast** per channel k: the band value over the mean response of the frame;
//! 4. normalisation into JNDs by the **spatiovelocity CSF** ([`KellyDaly`]) at the channel's
//!    centre frequency ρ_k and, per pixel, the retinal velocity of the pixel's image motion
//!    projected onto the channel's orientation ([`EyeMovements::band_velocity`]);
//! 5. threshold-elevation masking and probability summation over channels, then pooling over
//!    space, exactly as the VDP does.
//!
//! Kelly's surface was measured on a stabilised retina and at one luminance; its static
//! limit (the drift velocity) falls off faster above 10 cpd than observers' thresholds do
//! (4 dB RMS on the ModelFest Gabors, 10 dB at 22 cpd, where the static CSF gives 1.2 dB).
//! So the AQM keeps the static CSF `S₀(ρ; L̄)` of the VDP for the spectrum and lets motion
//! change sensitivity by Kelly's ratio to his own static limit, per channel and pixel, as
//! the VDP's local adaptation changes it by a luminance ratio:
//!
//! `C_k(x) = G · B_k(x) · S_KD(ρ_k, v_k(x)) / S_KD(ρ_k, v_drift) / (g(L̄) · M̄)`
//!
//! with `B_k` the band of the response whose spectrum was weighted by `S₀`, g the
//! nonlinearity's contrast gain and G the VDP's calibration gain. A still or pursued
//! pattern is thus judged exactly as the static model judges it; a moving one with the
//! sensitivity Kelly measured at its retinal velocity.
//!
//! The image velocity comes from the pixel flow of the walkthrough (the average of the flow
//! to the previous and to the next frame), in degrees of visual angle per second. At zero
//! velocity the eye's drift (0.15 °/s) makes Kelly's CSF a static one, which the AQM then
//! follows; a pattern the eye pursues is seen nearly as if it were still; a fast one
//! blurs. Output: the VDP's probability map and summary (percent of pixels above 1 JND).

use std::sync::Arc;

use jnd_image::GrayImage;
use rayon::prelude::*;
use rustfft::num_complex::Complex32;

use crate::csf::CsfModel;
use crate::decomposition::Decomposition;
use crate::masking::{LearningSlope, Masking};
use crate::nonlinearity::{Adaptation, contrast_gain, response, semi_saturation};
use crate::spatiovelocity::{EyeMovements, KellyDaly};
use crate::vdp::detection::{self, Detection, LogTable};
use crate::vdp::plan::Coarse;
use crate::vdp::{self, DETECTION_GAIN, PerSize, Pooling, Vdp, VdpConfig, VdpError, VdpOutput};
use crate::viewing::ViewingConditions;

/// The image velocity of every pixel, degrees of visual angle per second (x right, y down).
#[derive(Debug, Clone, PartialEq)]
pub struct ImageVelocity {
    /// Horizontal component, °/s.
    pub x: GrayImage,
    /// Vertical component (down), °/s.
    pub y: GrayImage,
}

impl ImageVelocity {
    /// Every pixel moving at `(vx, vy)` °/s.
    pub fn uniform(width: usize, height: usize, (vx, vy): (f32, f32)) -> Self {
        Self { x: GrayImage::new(width, height, vx), y: GrayImage::new(width, height, vy) }
    }

    /// Speed of each pixel, °/s.
    pub fn speed(&self) -> GrayImage {
        GrayImage::from_fn(self.x.width(), self.x.height(), |i, j| self.x[(i, j)].hypot(self.y[(i, j)]))
    }
}

/// Every choice the AQM offers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AqmConfig {
    /// Display and observer.
    pub viewing: ViewingConditions,
    /// The static CSF, for the spectrum.
    pub static_csf: CsfModel,
    /// The spatiovelocity CSF, for the change with retinal velocity.
    pub csf: KellyDaly,
    /// The eye-movement model.
    pub eye: EyeMovements,
    /// The channel decomposition.
    pub decomposition: Decomposition,
    /// Mask-only or mutual masking.
    pub masking: Masking,
    /// The masking function's learning slope.
    pub learning_slope: LearningSlope,
    /// Pooling over channels and space.
    pub pooling: Pooling,
}

impl Default for AqmConfig {
    fn default() -> Self {
        let vdp = VdpConfig::default();
        Self {
            viewing: vdp.viewing,
            static_csf: vdp.csf,
            csf: KellyDaly::default(),
            eye: EyeMovements::default(),
            decomposition: vdp.decomposition,
            masking: vdp.masking,
            learning_slope: vdp.learning_slope,
            pooling: vdp.pooling,
        }
    }
}

impl AqmConfig {
    /// The VDP configuration whose shared stages (decomposition, masking, pooling) the AQM runs.
    fn shared(&self) -> VdpConfig {
        VdpConfig {
            viewing: self.viewing,
            csf: self.static_csf,
            decomposition: self.decomposition,
            masking: self.masking,
            learning_slope: self.learning_slope,
            pooling: self.pooling,
            phase_uncertainty: false,
            ..VdpConfig::default()
        }
    }
}

/// The AQM: a configuration and the plans of the VDP stages it shares, kept per image size.
#[derive(Debug)]
pub struct Aqm {
    config: AqmConfig,
    stages: Vdp,
    /// Per size, each channel's sensitivity ratio over retinal velocity.
    velocity_ratios: PerSize<Vec<LogTable>>,
}

impl Aqm {
    /// An AQM with `config`.
    pub fn new(config: AqmConfig) -> Self {
        Self { stages: Vdp::new(config.shared()), config, velocity_ratios: PerSize::default() }
    }

    /// The configuration.
    pub fn config(&self) -> &AqmConfig {
        &self.config
    }

    /// Compares frames `reference` and `test` (cd/m²) whose patterns move at `velocity`.
    pub fn compare(
        &self,
        reference: &GrayImage,
        test: &GrayImage,
        velocity: &ImageVelocity,
    ) -> Result<VdpOutput, VdpError> {
        vdp::validate(reference, test)?;
        for (c, name) in [(&velocity.x, "x"), (&velocity.y, "y")] {
            if !c.same_size(reference) {
                return Err(VdpError::Velocity(format!(
                    "the {name} velocity is {}×{}, the frames {}×{}",
                    c.width(),
                    c.height(),
                    reference.width(),
                    reference.height()
                )));
            }
            if let Some(report) = c.non_finite() {
                return Err(VdpError::Velocity(format!("the {name} velocity has {report}")));
            }
        }
        self.config.viewing.validate().map_err(VdpError::Viewing)?;
        let (w, h) = (reference.width(), reference.height());
        let plan = self.stages.plan(w, h);
        let ppd = self.config.viewing.pixels_per_degree(w, h);
        let mean_luminance = vdp::mean_luminance(reference, test);

        let mut ws = plan.take_workspace();
        let spectrum = &mut ws.spectrum;
        plan.pad_pair(reference, test, spectrum);
        let s = semi_saturation(mean_luminance as f32);
        spectrum.par_iter_mut().for_each(|z| *z = Complex32::new(response(z.re, s), response(z.im, s)));
        let mean_response = f64::from(plan.image_mean(spectrum)).max(1e-6);
        let base = f64::from(DETECTION_GAIN) / (contrast_gain(Adaptation::Global, mean_luminance) * mean_response);

        let (vx, vy) = (plan.coarse_of(&velocity.x), plan.coarse_of(&velocity.y));
        // The ratios depend on the size only through the pixels per degree: kept per size.
        let ratios = {
            let mut kept = self.velocity_ratios.lock().unwrap_or_else(|e| e.into_inner());
            let ratios = kept.entry((w, h)).or_insert_with(|| {
                let drift = self.config.eye.drift_deg_per_s;
                let rho_cpd = |cp: &vdp::plan::ChannelPlan| plan.bands[cp.band].centre_cycles_per_pixel * ppd;
                Arc::new(
                    plan.channels.par_iter().map(|cp| velocity_ratio(&self.config.csf, rho_cpd(cp), drift)).collect(),
                )
            });
            ratios.clone()
        };
        let normalisers: Vec<Coarse> = plan
            .channels
            .par_iter()
            .zip(ratios.par_iter())
            .map(|(cp, table)| {
                let theta = cp.channel.orientation.map(|l| self.config.decomposition.orientation_centre(l));
                let values = vx
                    .values
                    .iter()
                    .zip(&vy.values)
                    .map(|(&x, &y)| {
                        let v = self.config.eye.band_velocity((f64::from(x), f64::from(y)), theta);
                        (base * table.at(v)) as f32
                    })
                    .collect();
                Coarse { values, ..vx.clone() }
            })
            .collect();
        let shared = self.stages.config();
        let sink = Detection::new(shared, &plan, normalisers, (0..plan.channels.len()).collect());
        detection::csf_weighted_spectrum(shared, &plan, &mut ws, ppd, mean_luminance);
        let mut exponent = vec![0f32; w * h];
        vdp::channels::run_channels(&plan, &mut ws, &mut exponent, &sink);
        plan.return_workspace(ws);

        let gate = detection::least_visible_contrast(shared, mean_luminance);
        let pooled = vdp::pooling::pool(exponent, reference, test, ppd, &self.config.pooling, gate);
        Ok(vdp::output(pooled, ppd, mean_luminance))
    }
}

/// `S_KD(ρ_k, v) / S_KD(ρ_k, v_drift)` of one channel, for v from 0.01 to 1000 °/s.
fn velocity_ratio(csf: &KellyDaly, rho_cpd: f64, drift: f64) -> LogTable {
    let still = csf.sensitivity(rho_cpd, drift).max(1e-30);
    LogTable::new(-2.0, 3.0, 1000, |v| csf.sensitivity(rho_cpd, v) / still)
}
