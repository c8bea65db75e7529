//! Contrast sensitivity functions: the reciprocal of the threshold contrast of a grating
//! as a function of its spatial frequency, orientation and the adaptation luminance.
//!
//! - [`CsfModel::Daly`] — Daly (1993), the VDP's own CSF, with the constants of
//!   published implementations of Daly's model (docs/algorithms/vdp.md):
//!   `S(ρ,θ,l,i²,d,e) = P · min(S1(ρ/(r_a r_e r_θ), l, i²), S1(ρ, l, i²))`,
//!   `S1 = [(3.23 (ρ² i²)^−0.3)^5 + 1]^(−1/5) · A_l ε ρ · exp(−B_l ε ρ) · √(1 + 0.06 exp(B_l ε ρ))`,
//!   `A_l = 0.801 (1 + 0.7/l)^−0.2`, `B_l = 0.3 (1 + 100/l)^0.15`, `r_a = 0.856 d^0.14`,
//!   `r_e = 1/(1 + 0.24 e)`, `r_θ = 0.11 cos 4θ + 0.89`, `P = 250`, `ε = 0.9`.
//! - [`CsfModel::Barten`] — the Meeteren/Barten-style CSF with luminance adaptation that
//!   Ferwerda-type models use, in Barten's (1992) closed form:
//!   `S(u) = a u exp(−b u) √(1 + 0.06 exp(b u))`, `a = 540 (1 + 0.7/L)^−0.2 / (1 + 12/(w (1 + u/3)²))`,
//!   `b = 0.3 (1 + 100/L)^0.15`, `w` the field size in degrees.
//! - [`CsfModel::MannosSakrison`] — a CSF without luminance adaptation, as used by Gaddipati
//!   et al.: Mannos and Sakrison (1974), `A(f) = 2.6 (0.0192 + 0.114 f) exp(−(0.114 f)^1.1)`,
//!   scaled so that its peak equals Daly's peak sensitivity at 100 cd/m² (171.8), since the
//!   original is normalised to 1.

use rayon::prelude::*;

/// Which CSF the VDP uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CsfModel {
    /// Daly (1993).
    #[default]
    Daly,
    /// Barten (1992), with luminance adaptation.
    Barten,
    /// Mannos and Sakrison (1974), no luminance adaptation.
    MannosSakrison,
}

/// The conditions a CSF is evaluated for, besides frequency and orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CsfConditions {
    /// Adaptation luminance, cd/m².
    pub adaptation_luminance: f64,
    /// Image area in square degrees (`i²`).
    pub image_area_deg2: f64,
    /// Viewing distance, metres.
    pub viewing_distance_m: f64,
    /// Eccentricity, degrees.
    pub eccentricity_deg: f64,
}

const DALY_PEAK: f64 = 250.0;
const DALY_EPSILON: f64 = 0.9;
/// Daly's CSF peak at 100 cd/m², d = 0.5 m, i² = 1 (the reference table in the tests below).
const MANNOS_SAKRISON_PEAK: f64 = 171.8;
/// Peak of `2.6 (0.0192 + 0.114 f) exp(−(0.114 f)^1.1)` (at f ≈ 7.89 cpd).
const MANNOS_SAKRISON_MAX: f64 = 0.980_878;

/// Daly's `S1(ρ, l, i²)`, ρ in cycles/degree.
pub fn daly_s1(rho: f64, l: f64, image_area_deg2: f64) -> f64 {
    if rho <= 0.0 {
        return 0.0;
    }
    let l = l.max(1e-4);
    let a_l = 0.801 * (1.0 + 0.7 / l).powf(-0.2);
    let b_l = 0.3 * (1.0 + 100.0 / l).powf(0.15);
    let low = ((3.23 * (rho * rho * image_area_deg2).powf(-0.3)).powi(5) + 1.0).powf(-0.2);
    let er = DALY_EPSILON * rho;
    low * a_l * er * (-b_l * er).exp() * (1.0 + 0.06 * (b_l * er).exp()).sqrt()
}

/// Daly's `r_a · r_e · r_θ`, the divisor of frequency in the first term.
fn daly_frequency_scale(c: &CsfConditions, cos_4theta: f64) -> f64 {
    let r_a = 0.856 * c.viewing_distance_m.powf(0.14);
    let r_e = 1.0 / (1.0 + 0.24 * c.eccentricity_deg);
    let r_theta = 0.11 * cos_4theta + 0.89;
    r_a * r_e * r_theta
}

/// Daly's CSF `S(ρ, θ, l, i², d, e)`, ρ in cycles/degree, θ in radians.
pub fn daly_csf(rho: f64, theta: f64, c: &CsfConditions) -> f64 {
    let s = daly_frequency_scale(c, (4.0 * theta).cos());
    let (l, i2) = (c.adaptation_luminance, c.image_area_deg2);
    DALY_PEAK * daly_s1(rho / s, l, i2).min(daly_s1(rho, l, i2))
}

/// Barten's (1992) CSF, u in cycles/degree, field size `field_deg` in degrees.
pub fn barten_csf(u: f64, l: f64, field_deg: f64) -> f64 {
    if u <= 0.0 {
        return 0.0;
    }
    let l = l.max(1e-4);
    let a = 540.0 * (1.0 + 0.7 / l).powf(-0.2) / (1.0 + 12.0 / (field_deg * (1.0 + u / 3.0).powi(2)));
    let b = 0.3 * (1.0 + 100.0 / l).powf(0.15);
    a * u * (-b * u).exp() * (1.0 + 0.06 * (b * u).exp()).sqrt()
}

/// Mannos and Sakrison's (1974) CSF, scaled to an absolute peak of 171.8.
pub fn mannos_sakrison_csf(f: f64) -> f64 {
    let f = f.max(0.0);
    MANNOS_SAKRISON_PEAK / MANNOS_SAKRISON_MAX * 2.6 * (0.0192 + 0.114 * f) * (-(0.114 * f).powf(1.1)).exp()
}

impl CsfModel {
    /// Sensitivity at `rho` cycles/degree and orientation `theta` (radians).
    pub fn sensitivity(self, rho: f64, theta: f64, c: &CsfConditions) -> f64 {
        match self {
            Self::Daly => daly_csf(rho, theta, c),
            Self::Barten => barten_csf(rho, c.adaptation_luminance, c.image_area_deg2.sqrt()),
            Self::MannosSakrison => mannos_sakrison_csf(rho),
        }
    }
}

/// A CSF tabulated over frequency for fast evaluation across a whole spectrum.
///
/// Orientation enters only Daly's first term, through `cos 4θ`, which the caller computes
/// algebraically from the frequency vector: `cos 4θ = 1 − 8 fx² fy² / ρ⁴`.
#[derive(Debug, Clone)]
pub struct CsfTable {
    model: CsfModel,
    /// `r_a · r_e`, the orientation-independent part of Daly's frequency divisor.
    distance_eccentricity_scale: f64,
    step: f64,
    values: Vec<f32>,
}

const TABLE_SIZE: usize = 8192;

impl CsfTable {
    /// Tabulates `model` up to `max_rho` cycles/degree (orientation included).
    pub fn new(model: CsfModel, conditions: CsfConditions, max_rho: f64) -> Self {
        // Daly's first term evaluates S1 at up to ρ / min(r_a r_e r_θ).
        let reach = match model {
            CsfModel::Daly => max_rho / daly_frequency_scale(&conditions, -1.0).min(1.0),
            _ => max_rho,
        };
        let step = reach / (TABLE_SIZE - 2) as f64;
        // Each entry on its own: the same bits at any thread count.
        let values = (0..TABLE_SIZE)
            .into_par_iter()
            .map(|i| {
                let rho = i as f64 * step;
                let s = match model {
                    CsfModel::Daly => daly_s1(rho, conditions.adaptation_luminance, conditions.image_area_deg2),
                    other => other.sensitivity(rho, 0.0, &conditions),
                };
                s as f32
            })
            .collect();
        Self { model, distance_eccentricity_scale: daly_frequency_scale(&conditions, 1.0), step, values }
    }

    /// [`CsfTable::sensitivity`] in f32, for the VDP's pass over a whole spectrum.
    #[inline]
    pub(crate) fn sensitivity_f32(&self, rho: f32, cos_4theta: f32) -> f32 {
        let lookup = |rho: f32| {
            let x = (rho / self.step as f32).max(0.0);
            let i = (x as usize).min(TABLE_SIZE - 2);
            let t = (x - i as f32).min(1.0);
            self.values[i] + t * (self.values[i + 1] - self.values[i])
        };
        match self.model {
            CsfModel::Daly => {
                let s = self.distance_eccentricity_scale as f32 * (0.11 * cos_4theta + 0.89);
                DALY_PEAK as f32 * lookup(rho / s).min(lookup(rho))
            }
            _ => lookup(rho),
        }
    }

    fn lookup(&self, rho: f64) -> f64 {
        let x = (rho / self.step).max(0.0);
        let i = (x as usize).min(TABLE_SIZE - 2);
        let t = (x - i as f64).min(1.0);
        f64::from(self.values[i]) * (1.0 - t) + f64::from(self.values[i + 1]) * t
    }

    /// Sensitivity at `rho` cycles/degree for an orientation with the given `cos 4θ`.
    pub fn sensitivity(&self, rho: f64, cos_4theta: f64) -> f64 {
        match self.model {
            CsfModel::Daly => {
                let s = self.distance_eccentricity_scale * (0.11 * cos_4theta + 0.89);
                DALY_PEAK * self.lookup(rho / s).min(self.lookup(rho))
            }
            _ => self.lookup(rho),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(l: f64) -> CsfConditions {
        CsfConditions { adaptation_luminance: l, image_area_deg2: 1.0, viewing_distance_m: 0.5, eccentricity_deg: 0.0 }
    }

    #[test]
    fn daly_csf_matches_the_reference_table_within_half_a_percent() {
        let rho = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0];
        let table: [(f64, [f64; 7]); 3] = [
            (100.0, [16.36, 42.91, 97.27, 163.58, 121.86, 41.90, 3.79]),
            (30.0, [16.02, 41.28, 90.41, 142.55, 93.37, 28.32, 1.77]),
            (1.0, [13.13, 30.71, 55.83, 56.36, 24.80, 3.13, 0.02]),
        ];
        for (l, values) in table {
            for (r, want) in rho.iter().zip(values) {
                let got = daly_csf(*r, 0.0, &reference(l));
                // The table rounds to 0.01: for 0.02 that alone is 25 %.
                let tol = (0.005 * want).max(0.005);
                assert!((got - want).abs() <= tol, "l = {l}, ρ = {r}: {got} vs {want}");
            }
        }
    }

    fn peak(l: f64) -> (f64, f64) {
        (0..4000)
            .map(|i| 0.5 + i as f64 * 0.002)
            .map(|r| (r, daly_csf(r, 0.0, &reference(l))))
            .fold((0.0, 0.0), |best, (r, s)| if s > best.1 { (r, s) } else { best })
    }

    #[test]
    fn the_peak_rises_with_adaptation_luminance() {
        let (f1, s1) = peak(1.0);
        let (f30, s30) = peak(30.0);
        let (f100, s100) = peak(100.0);
        assert!(f1 < f30 && f30 < f100, "{f1} {f30} {f100}");
        for ((f, s), (wf, ws)) in [((f1, s1), (2.90, 64.5)), ((f30, s30), (4.30, 145.0)), ((f100, s100), (4.70, 171.8))]
        {
            assert!((f - wf).abs() < 0.06 && (s - ws).abs() / ws < 0.005, "peak {s} at {f}, expected {ws} at {wf}");
        }
    }

    #[test]
    fn the_oblique_effect_lowers_diagonal_sensitivity_at_high_frequency() {
        let c = reference(100.0);
        assert!(daly_csf(16.0, std::f64::consts::FRAC_PI_4, &c) < daly_csf(16.0, 0.0, &c));
    }

    #[test]
    fn the_table_reproduces_every_model_within_a_tenth_of_a_percent() {
        let c = CsfConditions { image_area_deg2: 64.0, ..reference(30.0) };
        for model in [CsfModel::Daly, CsfModel::Barten, CsfModel::MannosSakrison] {
            let table = CsfTable::new(model, c, 40.0);
            for i in 1..200 {
                let rho = i as f64 * 0.2;
                for theta in [0.0, 0.3, std::f64::consts::FRAC_PI_4] {
                    let exact = model.sensitivity(rho, theta, &c);
                    let fast = table.sensitivity(rho, (4.0f64 * theta).cos());
                    assert!((exact - fast).abs() <= 1e-3 * exact + 1e-3, "{model:?} ρ = {rho}: {exact} vs {fast}");
                    let fast32 = f64::from(table.sensitivity_f32(rho as f32, (4.0f64 * theta).cos() as f32));
                    assert!((exact - fast32).abs() <= 2e-3 * exact + 1e-3, "{model:?} ρ = {rho}: {exact} vs {fast32}");
                }
            }
        }
    }

    #[test]
    fn barten_adapts_and_mannos_sakrison_does_not() {
        assert!(barten_csf(4.0, 100.0, 10.0) > 1.5 * barten_csf(4.0, 1.0, 10.0));
        let peak = (1..400).map(|i| mannos_sakrison_csf(i as f64 * 0.05)).fold(0.0, f64::max);
        assert!((peak - MANNOS_SAKRISON_PEAK).abs() < 0.01, "{peak}");
    }
}
