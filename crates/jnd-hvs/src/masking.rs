//! Visual masking: a contrast in a channel raises the threshold for detecting another
//! contrast in the same channel and place.
//!
//! Daly (1993), step 5 of the VDP (docs/algorithms/vdp.md): `T_e(m) = (1 + (k1 (k2 |m|)^s)^b)^(1/b)` with
//! `k1 = W^(1 − 1/(1−Q))`, `k2 = W^(1/(1−Q))`, W = 6, Q = 0.7, b = 4 (k1 = 0.01529,
//! k2 = 392.5); m is the mask's normalised (CSF-weighted) contrast in the channel and s the
//! learning slope (0.65…1). Mask-only masking takes the reference's elevation; mutual masking
//! takes `max(1, min(T_e,test, T_e,reference))`, the conservative choice.

use crate::decomposition::Band;

/// Daly's W.
pub const W: f64 = 6.0;
/// Daly's Q.
pub const Q: f64 = 0.7;
/// Daly's b.
pub const B: f64 = 4.0;

/// `k1 = W^(1 − 1/(1−Q))`.
pub fn k1() -> f64 {
    W.powf(1.0 - 1.0 / (1.0 - Q))
}

/// `k2 = W^(1/(1−Q))`.
pub fn k2() -> f64 {
    W.powf(1.0 / (1.0 - Q))
}

/// Threshold elevation for mask contrast `m` and learning slope `s`.
pub fn threshold_elevation(m: f64, s: f64) -> f64 {
    (1.0 + (k1() * (k2() * m.abs()).powf(s)).powf(B)).powf(1.0 / B)
}

/// Which image's contrast masks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Masking {
    /// The smaller elevation of the two images (conservative).
    #[default]
    Mutual,
    /// The reference (mask) image alone.
    MaskOnly,
}

/// The learning slope `s` of the masking function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LearningSlope {
    /// One slope for every band (Daly's default is 1; the range is 0.65…1).
    Uniform(f64),
    /// 0.7 for the baseband, 0.8 for bands 4–5, 1.0 for bands 1–3.
    PerBand,
}

impl Default for LearningSlope {
    /// A slope of 1 everywhere.
    fn default() -> Self {
        Self::Uniform(1.0)
    }
}

impl LearningSlope {
    /// The slope for `band`.
    pub fn for_band(self, band: Band) -> f64 {
        match self {
            Self::Uniform(s) => s,
            Self::PerBand => match band {
                Band::Base => 0.7,
                Band::Oriented(j) if j >= 4 => 0.8,
                Band::Oriented(_) => 1.0,
            },
        }
    }
}

/// Threshold elevation in f32 for the VDP's inner loop: `k1^b (k2 |m|)^(s b)`, then the
/// fourth root (b = 4 is fixed), with s = 1 needing no `powf`.
#[inline(always)]
pub(crate) fn elevation_fast(m: f32, s: f32, k1_pow_b: f32, k2: f32) -> f32 {
    elevation_squared(m, s, k1_pow_b, k2).sqrt()
}

/// The square of [`elevation_fast`]: `√(1 + k1^b (k2 |m|)^(s b))`.
#[inline(always)]
pub(crate) fn elevation_squared(m: f32, s: f32, k1_pow_b: f32, k2: f32) -> f32 {
    let x = k2 * m.abs();
    let p = if s == 1.0 {
        let x2 = x * x;
        x2 * x2
    } else {
        x.powf(4.0 * s)
    };
    (1.0 + k1_pow_b * p).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_are_dalys() {
        assert!((k1() - 0.01529).abs() < 1e-5, "{}", k1());
        assert!((k2() - 392.5).abs() < 0.1, "{}", k2());
    }

    #[test]
    fn no_mask_no_elevation_and_strong_masks_elevate_linearly_in_log() {
        assert!((threshold_elevation(0.0, 1.0) - 1.0).abs() < 1e-12);
        // For large m, T_e ≈ k1 (k2 m)^s: slope s on log–log axes.
        let slope = (threshold_elevation(100.0, 0.7).ln() - threshold_elevation(10.0, 0.7).ln()) / 10f64.ln();
        assert!((slope - 0.7).abs() < 1e-3, "{slope}");
        let mut prev = 0.0;
        for i in 0..100 {
            let t = threshold_elevation(i as f64 * 0.05, 1.0);
            assert!(t >= prev);
            prev = t;
        }
    }

    #[test]
    fn the_fast_form_agrees() {
        let k1b = k1().powf(B) as f32;
        for s in [1.0f32, 0.8, 0.7] {
            for i in 0..200 {
                let m = i as f32 * 0.037;
                let exact = threshold_elevation(f64::from(m), f64::from(s));
                let fast = f64::from(elevation_fast(m, s, k1b, k2() as f32));
                assert!((exact - fast).abs() < 1e-4 * exact, "s = {s}, m = {m}: {exact} vs {fast}");
            }
        }
    }
}
