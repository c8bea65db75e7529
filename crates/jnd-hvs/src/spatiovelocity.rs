//! Contrast sensitivity to moving patterns: Kelly's spatiovelocity CSF as extended by Daly,
//! and the eye movements that turn an image velocity into a retinal one.
//!
//! D. H. Kelly ("Motion and vision. II. Stabilized spatio-temporal threshold surface",
//! JOSA 69(10), 1979) measured sensitivity to travelling waves on a stabilised retina, so
//! the velocity is the pattern's velocity on the retina. S. Daly ("Engineering observations
//! from spatiovelocity and spatiotemporal visual models", Proc. SPIE 3299, 1998) fit it as
//!
//! `S(ρ, v) = c0 (6.1 + 7.3 |log₁₀(c2 v / 3)|³) c2 v (2π c1 ρ)² exp(−4π c1 ρ (c2 v + 2) / 45.9)`
//!
//! with ρ in cycles/degree, v in degrees/second, `c0 = 1.14`, `c1 = 0.67`, `c2 = 1.7`
//! ([`KellyDaly`]). At a fixed frequency the sensitivity rises with velocity, peaks and
//! falls: fast patterns blur, and the peak moves to lower frequencies as v grows.
//!
//! An observer's eye is never still and follows what moves. Daly's eye-movement model
//! ([`EyeMovements`]): smooth pursuit tracks a moving pattern at `min(g v_I + v_drift, v_max)`
//! (gain g = 0.82, drift 0.15 °/s, pursuit at most 80 °/s), so the retinal velocity is
//! `v_R = |v_I − min(g v_I + v_drift, v_max)|`, and never below the drift: a tracked
//! pattern is seen almost as a static one, a fast one still blurs. K. Myszkowski's animation
//! quality metric ("Perception-based global illumination, rendering, and animation
//! techniques", 2002, §2.2) evaluates `S` per pixel and channel at the channel's centre
//! frequency and the retinal velocity projected onto the channel's orientation, because a
//! pattern is blurred only along its motion ([`EyeMovements::band_velocity`]).

/// Kelly's spatiovelocity CSF with Daly's constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KellyDaly {
    /// Overall gain `c0`.
    pub c0: f64,
    /// Frequency scale `c1` (a larger value moves the peak to lower frequencies).
    pub c1: f64,
    /// Velocity scale `c2`.
    pub c2: f64,
}

impl Default for KellyDaly {
    fn default() -> Self {
        Self { c0: 1.14, c1: 0.67, c2: 1.7 }
    }
}

impl KellyDaly {
    /// Sensitivity (1 / threshold contrast) at `rho_cpd` cycles/degree for a pattern moving
    /// on the retina at `retinal_deg_per_s` °/s (positive; below 0.01 °/s it is taken as 0.01).
    pub fn sensitivity(&self, rho_cpd: f64, retinal_deg_per_s: f64) -> f64 {
        if rho_cpd <= 0.0 {
            return 0.0;
        }
        let v = self.c2 * retinal_deg_per_s.max(0.01);
        let k = 6.1 + 7.3 * (v / 3.0).log10().abs().powi(3);
        let w = 2.0 * std::f64::consts::PI * self.c1 * rho_cpd;
        self.c0 * k * v * w * w * (-2.0 * w * (v + 2.0) / 45.9).exp()
    }

    /// The frequency of peak sensitivity at a retinal velocity, cycles/degree: where
    /// `d/dρ [ρ² exp(−2 w (v + 2)/45.9)] = 0`, `ρ = 45.9 / (2π c1 (c2 v + 2))`.
    pub fn peak_frequency(&self, retinal_deg_per_s: f64) -> f64 {
        45.9 / (2.0 * std::f64::consts::PI * self.c1 * (self.c2 * retinal_deg_per_s.max(0.01) + 2.0))
    }
}

/// Daly's (1998) model of smooth pursuit and drift.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EyeMovements {
    /// The fraction of a pattern's velocity that pursuit tracks (0.82; 0 for a fixating eye).
    pub pursuit_gain: f64,
    /// The drift velocity the eye keeps when it means to be still, °/s (0.15).
    pub drift_deg_per_s: f64,
    /// The fastest smooth pursuit, °/s (80).
    pub max_pursuit_deg_per_s: f64,
}

impl Default for EyeMovements {
    fn default() -> Self {
        Self { pursuit_gain: 0.82, drift_deg_per_s: 0.15, max_pursuit_deg_per_s: 80.0 }
    }
}

impl EyeMovements {
    /// An eye fixating a still point: no pursuit, only drift.
    pub fn fixating() -> Self {
        Self { pursuit_gain: 0.0, ..Self::default() }
    }

    /// The retinal speed of a pattern moving in the image at `image_deg_per_s` °/s:
    /// `max(|v_I − min(g v_I + v_drift, v_max)|, v_drift)`.
    pub fn retinal_speed(&self, image_deg_per_s: f64) -> f64 {
        let v = image_deg_per_s.abs();
        let eye = (self.pursuit_gain * v + self.drift_deg_per_s).min(self.max_pursuit_deg_per_s);
        (v - eye).abs().max(self.drift_deg_per_s)
    }

    /// The retinal speed that matters to a channel of orientation `theta` (radians, the
    /// direction of its frequency vector in image coordinates, y down) for image velocity
    /// `(vx, vy)` °/s: the retinal velocity, along the image velocity, projected onto the
    /// frequency direction, and never below the drift. `None` for an unoriented channel
    /// (the baseband), which takes the whole retinal speed.
    pub fn band_velocity(&self, (vx, vy): (f64, f64), theta: Option<f64>) -> f64 {
        let speed = vx.hypot(vy);
        let retinal = self.retinal_speed(speed);
        let Some(theta) = theta else { return retinal };
        if speed <= 0.0 {
            return self.drift_deg_per_s;
        }
        let cos = ((vx * theta.cos() + vy * theta.sin()) / speed).abs();
        (retinal * cos).max(self.drift_deg_per_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensitivity_peaks_where_the_formula_says_and_moves_down_with_velocity() {
        let csf = KellyDaly::default();
        for v in [0.15, 1.0, 4.0, 16.0] {
            let peak = csf.peak_frequency(v);
            let s = csf.sensitivity(peak, v);
            assert!(s > csf.sensitivity(peak * 1.05, v) && s > csf.sensitivity(peak / 1.05, v), "v = {v}");
        }
        assert!(csf.peak_frequency(16.0) < csf.peak_frequency(1.0) / 4.0);
        // Daly (1998), Fig. 3: about 250 at the drift velocity's peak (≈ 4.8 cpd).
        let s = csf.sensitivity(csf.peak_frequency(0.15), 0.15);
        assert!((s / 245.5 - 1.0).abs() < 0.01, "{s}");
    }

    #[test]
    fn at_a_fixed_frequency_sensitivity_rises_with_velocity_then_falls() {
        let csf = KellyDaly::default();
        let s: Vec<f64> = [0.15, 0.5, 2.0, 8.0, 32.0, 128.0].iter().map(|&v| csf.sensitivity(2.0, v)).collect();
        let top = s.iter().cloned().fold(0.0, f64::max);
        let at = s.iter().position(|&x| x == top).unwrap();
        assert!(at > 0 && at < s.len() - 1, "{s:?}");
        assert!(s.windows(2).take(at).all(|w| w[1] > w[0]) && s.windows(2).skip(at).all(|w| w[1] < w[0]));
    }

    #[test]
    fn pursuit_leaves_a_small_retinal_velocity_and_saturates_at_80() {
        let eye = EyeMovements::default();
        assert!((eye.retinal_speed(0.0) - 0.15).abs() < 1e-12);
        assert!((eye.retinal_speed(10.0) - (10.0 - 8.35)).abs() < 1e-12);
        assert!((eye.retinal_speed(200.0) - 120.0).abs() < 1e-12);
        assert!((EyeMovements::fixating().retinal_speed(10.0) - 9.85).abs() < 1e-12);
        // Motion along a grating's bars does not blur it.
        let fix = EyeMovements::fixating();
        assert!((fix.band_velocity((0.0, 5.0), Some(0.0)) - 0.15).abs() < 1e-12);
        assert!((fix.band_velocity((5.0, 0.0), Some(0.0)) - 4.85).abs() < 1e-12);
        assert!((fix.band_velocity((5.0, 0.0), None) - 4.85).abs() < 1e-12);
    }
}
