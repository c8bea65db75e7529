//! From normalised differences to probabilities of detection, and JND units.
//!
//! Daly (1993), steps 6–7 of the VDP (docs/algorithms/vdp.md): per channel `P_k = 1 − exp(−(|Δ_k| / T_e)^β)`
//! with β = 3.5, probability summation across channels `P = 1 − Π_k (1 − P_k)`, which is
//! `1 − exp(−Σ_k (|Δ_k|/T_e)^β)`: the VDP accumulates the exponent and takes one `exp`.
//! Detections combine like independent events, so `JND = ln(1 − P) / ln(1/4)`:
//! 1 JND ↔ P = 0.75, 2 JND ↔ P = 0.9375.

/// The psychometric function's slope β.
pub const BETA: f64 = 3.5;

/// Probability of detecting a normalised difference `x = |Δ| / T_e` in one channel.
pub fn detection_probability(x: f64) -> f64 {
    1.0 - (-x.abs().powf(BETA)).exp()
}

/// Probability summation over independent channels.
pub fn probability_summation(p: impl IntoIterator<Item = f64>) -> f64 {
    1.0 - p.into_iter().map(|p| 1.0 - p).product::<f64>()
}

/// JND units of a probability of detection.
pub fn jnd_from_probability(p: f64) -> f64 {
    (1.0 - p).ln() / 0.25f64.ln()
}

/// Probability of detection of `jnd` just-noticeable differences.
pub fn probability_from_jnd(jnd: f64) -> f64 {
    1.0 - 0.25f64.powf(jnd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_and_two_jnd() {
        assert!((probability_from_jnd(1.0) - 0.75).abs() < 1e-12);
        assert!((probability_from_jnd(2.0) - 0.9375).abs() < 1e-12);
        assert!((jnd_from_probability(0.9375) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn summation_is_the_exponent_sum() {
        let xs = [0.3, 0.9, 1.2];
        let direct = probability_summation(xs.iter().map(|&x| detection_probability(x)));
        let sum: f64 = xs.iter().map(|x: &f64| x.powf(BETA)).sum();
        assert!((direct - (1.0 - (-sum).exp())).abs() < 1e-12);
    }
}
