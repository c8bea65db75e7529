//! Channel decompositions: the cortex transform and the oriented Laplacian pyramid.
//!
//! Both split the frequency plane into radial bands × orientations plus a baseband, with
//! filters that are real, even in frequency and sum to one everywhere, so the channels add
//! back to the image.
//!
//! **Cortex transform** (Watson, "The cortex transform", 1987, as Daly 1993 uses it; Myszkowski 2002, Fig. 1.2).
//! Radial frequency ρ in cycles/pixel. Mesa filters with peaks `ρ_k = 2^−k` and transition
//! widths `tw_k = (2/3) ρ_k` are 1 below `ρ_k − tw_k/2`, 0 above `ρ_k + tw_k/2`, and
//! `½ (1 + cos(π (ρ − ρ_k + tw_k/2) / tw_k))` between. Dom bands `dom_j = mesa_(j−1) − mesa_j`
//! (j = 1…4), `dom_5 = mesa_4 − base`, baseband `base = exp(−ρ² / 2σ²)` with
//! `σ = (ρ_5 + tw_5/2)/3 = 1/72`, zero from 1/24 up. Fan filters centred at
//! `θ_c = (l − 1)·30° − 90°`, `fan_l = ½ (1 + cos(π |θ − θ_c| / 30°))` within 30° (θ taken
//! modulo 180°, which mirrors the filter for negative frequencies). 5 × 6 + 1 = 31 channels.
//! One choice of ours: `mesa_0` (ρ_0 = 1 c/p, flat up to 2/3 c/p) is taken as 1 over the
//! whole plane, so that the top band also holds the corners of the spectrum beyond 2/3 c/p
//! and the bank is an exact partition of unity.
//!
//! **Oriented Laplacian pyramid** (Burt and Adelson 1983, extended by 4 orientations as in
//! Myszkowski 2002, §1.3.1): Gaussian low-passes `G_k(ρ) = 2^(−(ρ/ρ_k)²)` (half amplitude at
//! `ρ_k = 2^−(k+1)`, truncated below 10⁻³), bands `G_(k−1) − G_k` for k = 1…5 with `G_0 = 1`,
//! baseband `G_5`, and raised-cosine fans 45° apart: 5 × 4 + 1 = 21 channels.

use std::f64::consts::PI;

/// Which decomposition the VDP uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Decomposition {
    /// Watson's cortex transform: 5 bands × 6 orientations + baseband.
    #[default]
    Cortex,
    /// Burt's Laplacian pyramid with 4 orientations: 5 bands × 4 orientations + baseband.
    LaplacianPyramid,
}

/// A radial band: oriented band `1..=5` (1 the highest frequencies), or the baseband.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Band {
    /// Oriented band `j`, 1…5.
    Oriented(usize),
    /// The isotropic baseband.
    Base,
}

/// One channel: a band and, for oriented bands, an orientation index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel {
    /// The radial band.
    pub band: Band,
    /// Orientation index (0-based), `None` for the baseband.
    pub orientation: Option<usize>,
}

/// Number of oriented radial bands of both decompositions.
pub const ORIENTED_BANDS: usize = 5;

/// Cortex mesa filter `k` at ρ cycles/pixel (`mesa_0 ≡ 1`, see the module doc).
pub fn mesa(k: usize, rho: f64) -> f64 {
    if k == 0 {
        return 1.0;
    }
    let peak = 0.5f64.powi(k as i32);
    let tw = 2.0 / 3.0 * peak;
    let lo = peak - tw / 2.0;
    if rho <= lo {
        1.0
    } else if rho >= peak + tw / 2.0 {
        0.0
    } else {
        0.5 * (1.0 + (PI * (rho - lo) / tw).cos())
    }
}

/// Cortex baseband: a Gaussian with σ = 1/72 c/p, zero from 1/24 c/p up.
pub fn cortex_base(rho: f64) -> f64 {
    const SIGMA: f64 = 1.0 / 72.0;
    if rho >= 1.0 / 24.0 { 0.0 } else { (-rho * rho / (2.0 * SIGMA * SIGMA)).exp() }
}

/// Laplacian pyramid Gaussian `G_k` (G_0 = 1).
fn pyramid_lowpass(k: usize, rho: f64) -> f64 {
    if k == 0 {
        return 1.0;
    }
    if rho >= pyramid_cutoff(k) {
        return 0.0;
    }
    2f64.powf(-(rho / 0.5f64.powi(k as i32 + 1)).powi(2))
}

/// Where `pyramid_lowpass(k)` is truncated.
fn pyramid_cutoff(k: usize) -> f64 {
    0.5f64.powi(k as i32 + 1) * (1000f64.ln() / 2f64.ln()).sqrt()
}

impl Decomposition {
    /// Orientations per oriented band.
    pub fn orientations(self) -> usize {
        match self {
            Self::Cortex => 6,
            Self::LaplacianPyramid => 4,
        }
    }

    /// All channels: oriented bands from the highest frequencies down, then the baseband.
    pub fn channels(self) -> Vec<Channel> {
        let mut v: Vec<Channel> = (1..=ORIENTED_BANDS)
            .flat_map(|j| {
                (0..self.orientations()).map(move |l| Channel { band: Band::Oriented(j), orientation: Some(l) })
            })
            .collect();
        v.push(Channel { band: Band::Base, orientation: None });
        v
    }

    /// The radial part of `band` at ρ cycles/pixel.
    pub fn radial(self, band: Band, rho: f64) -> f64 {
        match (self, band) {
            (Self::Cortex, Band::Oriented(5)) => (mesa(4, rho) - cortex_base(rho)).max(0.0),
            (Self::Cortex, Band::Oriented(j)) => mesa(j - 1, rho) - mesa(j, rho),
            (Self::Cortex, Band::Base) => cortex_base(rho),
            (Self::LaplacianPyramid, Band::Oriented(j)) => pyramid_lowpass(j - 1, rho) - pyramid_lowpass(j, rho),
            (Self::LaplacianPyramid, Band::Base) => pyramid_lowpass(ORIENTED_BANDS, rho),
        }
    }

    /// The highest frequency (c/p) where `band` is non-zero; `None` for no limit.
    pub fn band_limit(self, band: Band) -> Option<f64> {
        match (self, band) {
            (_, Band::Oriented(1)) => None,
            (Self::Cortex, Band::Oriented(j)) => Some(4.0 / 3.0 * 0.5f64.powi(j as i32 - 1)),
            (Self::Cortex, Band::Base) => Some(1.0 / 24.0),
            (Self::LaplacianPyramid, Band::Oriented(j)) => Some(pyramid_cutoff(j - 1)),
            (Self::LaplacianPyramid, Band::Base) => Some(pyramid_cutoff(ORIENTED_BANDS)),
        }
    }

    /// The two orientation filters that are non-zero at θ (radians): `(l, w)` means fan `l`
    /// has weight `w` and fan `l + 1` (cyclically) has weight `1 − w`.
    pub fn orientation_pair(self, theta: f64) -> (usize, f64) {
        let n = self.orientations();
        let spacing = PI / n as f64;
        let t = (theta + PI / 2.0).rem_euclid(PI) / spacing;
        let lo = (t.floor() as usize).min(n - 1);
        let frac = t - lo as f64;
        (lo, 0.5 * (1.0 + (PI * frac).cos()))
    }

    /// Weight of orientation `l` at θ (radians).
    pub fn orientation_weight(self, l: usize, theta: f64) -> f64 {
        let (lo, w) = self.orientation_pair(theta);
        if l == lo {
            w
        } else if l == (lo + 1) % self.orientations() {
            1.0 - w
        } else {
            0.0
        }
    }

    /// The centre orientation of fan `l`, radians (−π/2 for the first).
    pub fn orientation_centre(self, l: usize) -> f64 {
        l as f64 * PI / self.orientations() as f64 - PI / 2.0
    }

    /// The channel filter at frequency (fx, fy) cycles/pixel.
    pub fn filter(self, channel: Channel, fx: f64, fy: f64) -> f64 {
        let rho = fx.hypot(fy);
        let radial = self.radial(channel.band, rho);
        match channel.orientation {
            None => radial,
            Some(_) if rho == 0.0 => 0.0,
            Some(l) => radial * self.orientation_weight(l, fy.atan2(fx)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cortex_transform_has_31_channels_and_the_pyramid_21() {
        assert_eq!(Decomposition::Cortex.channels().len(), 31);
        assert_eq!(Decomposition::LaplacianPyramid.channels().len(), 21);
    }

    #[test]
    fn the_filters_sum_to_one_over_the_frequency_plane() {
        for d in [Decomposition::Cortex, Decomposition::LaplacianPyramid] {
            let channels = d.channels();
            let n = 256;
            for iy in 0..n {
                for ix in 0..n {
                    let fx = (ix as f64 - n as f64 / 2.0) / n as f64;
                    let fy = (iy as f64 - n as f64 / 2.0) / n as f64;
                    let sum: f64 = channels.iter().map(|&c| d.filter(c, fx, fy)).sum();
                    assert!((sum - 1.0).abs() < 1e-6, "{d:?} at ({fx}, {fy}): {sum}");
                }
            }
        }
    }

    #[test]
    fn filters_are_even_in_frequency() {
        let d = Decomposition::Cortex;
        for c in d.channels() {
            for (fx, fy) in [(0.1, 0.03), (0.2, -0.17), (-0.02, 0.31)] {
                assert!((d.filter(c, fx, fy) - d.filter(c, -fx, -fy)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn a_fan_peaks_at_its_centre_and_vanishes_beyond_its_neighbours() {
        let d = Decomposition::Cortex;
        for l in 0..6 {
            let c = d.orientation_centre(l);
            assert!((d.orientation_weight(l, c) - 1.0).abs() < 1e-12);
            assert!((d.orientation_weight(l, c + 15f64.to_radians()) - 0.5).abs() < 1e-12);
            assert_eq!(d.orientation_weight(l, c + 31f64.to_radians()), 0.0);
        }
    }

    #[test]
    fn band_limits_bound_the_filters() {
        for d in [Decomposition::Cortex, Decomposition::LaplacianPyramid] {
            for c in d.channels() {
                if let Some(limit) = d.band_limit(c.band) {
                    for i in 0..100 {
                        let rho = limit + i as f64 * 0.005;
                        assert_eq!(d.radial(c.band, rho), 0.0, "{d:?} {:?} at {rho}", c.band);
                    }
                }
            }
        }
    }
}
