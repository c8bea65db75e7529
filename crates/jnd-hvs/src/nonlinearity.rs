//! The amplitude nonlinearity: the retina's Weber-like compression of luminance.
//!
//! Daly (1993), step 1 of the VDP (docs/algorithms/vdp.md): `R = 100 · L / (L + 12.6 · L_a^0.63)`, with
//! `L_a` the luminance the eye is adapted to. Daly's original adapts to the global mean; the
//! simplest form (Myszkowski's description, 2002 §1.3) lets each pixel adapt to itself, `L_a = L`; the
//! local variant Myszkowski preferred in dark regions (2002, §1.3.1) adapts to a low-pass of the
//! image around each pixel.

/// What the eye is adapted to when it looks at a pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Adaptation {
    /// A low-pass of the two images around the pixel (Myszkowski's local variant).
    #[default]
    Local,
    /// The mean luminance of the two images (Daly's original).
    Global,
    /// The pixel's own luminance.
    Pixel,
}

/// Constant of the semi-saturation term, cd/m².
pub const SEMI_SATURATION: f32 = 12.6;
/// Exponent of the adaptation luminance in the semi-saturation term.
pub const ADAPTATION_EXPONENT: f32 = 0.63;

/// Retinal response to luminance `l` (cd/m²) under adaptation `l_a` (cd/m²).
pub fn amplitude_nonlinearity(l: f32, l_a: f32) -> f32 {
    response(l, semi_saturation(l_a))
}

/// The semi-saturation term `12.6 · L_a^0.63` for adaptation `l_a` (cd/m²).
pub fn semi_saturation(l_a: f32) -> f32 {
    SEMI_SATURATION * l_a.max(0.0).powf(ADAPTATION_EXPONENT)
}

/// `R = 100 L / (L + s)` for a semi-saturation `s`: the nonlinearity with the adaptation
/// term already evaluated, as the VDP applies it per pixel.
#[inline]
pub fn response(l: f32, s: f32) -> f32 {
    let l = l.max(0.0);
    if l + s > 0.0 { 100.0 * l / (l + s) } else { 0.0 }
}

/// Contrast gain `d ln R / d ln L` at `L = L_a` (cd/m²): how much of a small luminance
/// contrast survives the nonlinearity. The VDP divides it out so that a grating at the
/// adaptation luminance is judged by the CSF alone, while the compression still acts on
/// regions darker or brighter than the adaptation level.
pub fn contrast_gain(adaptation: Adaptation, l_a: f64) -> f64 {
    let l = l_a.max(1e-6);
    let s = f64::from(SEMI_SATURATION) * l.powf(f64::from(ADAPTATION_EXPONENT));
    match adaptation {
        Adaptation::Local | Adaptation::Global => s / (l + s),
        Adaptation::Pixel => 1.0 - (l + f64::from(ADAPTATION_EXPONENT) * s) / (l + s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn response_is_monotonic_and_saturates() {
        let mut prev = -1.0;
        for i in 0..=80 {
            let l = 10f32.powf(-3.0 + i as f32 / 10.0);
            let r = amplitude_nonlinearity(l, l);
            assert!(r > prev && r < 100.0, "{l}: {r}");
            prev = r;
        }
        assert_eq!(amplitude_nonlinearity(0.0, 0.0), 0.0);
    }

    #[test]
    fn contrast_gain_matches_a_finite_difference() {
        for (mode, la) in [(Adaptation::Pixel, 30.0f64), (Adaptation::Local, 30.0), (Adaptation::Global, 500.0)] {
            let h = 1e-3;
            let r = |l: f64| match mode {
                Adaptation::Pixel => f64::from(amplitude_nonlinearity(l as f32, l as f32)),
                _ => f64::from(amplitude_nonlinearity(l as f32, la as f32)),
            };
            let fd = (r(la * (1.0 + h)).ln() - r(la * (1.0 - h)).ln()) / ((1.0 + h).ln() - (1.0 - h).ln());
            let g = contrast_gain(mode, la);
            assert!((fd - g).abs() < 2e-3, "{mode:?}: {fd} vs {g}");
        }
    }
}
