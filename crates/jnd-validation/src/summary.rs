//! The error summary of a case, as lighting engineers report it (Myszkowski 2002, §3.1.2): mean and
//! maximum relative error, and the share of points within 5, 10 and 20 % (the CIE guideline
//! tolerances are 10 % for averages and 20 % per point).

/// How far a case may be off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Largest allowed mean relative error.
    pub mean: f64,
    /// Largest allowed relative error at any point.
    pub max: f64,
}

/// The errors of a set of computed values against their references.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Number of points.
    pub points: usize,
    /// Mean of |computed − reference| / |reference|.
    pub mean_relative_error: f64,
    /// Largest relative error.
    pub max_relative_error: f64,
    /// Share of points within 5 % (0…1).
    pub within_5: f64,
    /// Share within 10 %.
    pub within_10: f64,
    /// Share within 20 %.
    pub within_20: f64,
    /// Both the mean and the maximum are within the tolerance.
    pub passed: bool,
}

/// The relative error of one value; a zero reference counts any nonzero value as 100 % off.
pub fn relative_error(computed: f64, reference: f64) -> f64 {
    if reference == 0.0 { if computed == 0.0 { 0.0 } else { 1.0 } } else { ((computed - reference) / reference).abs() }
}

impl Summary {
    /// Summarises `computed` against `reference` (same length).
    ///
    /// # Panics
    /// When the lengths differ.
    pub fn of(computed: &[f64], reference: &[f64], tolerance: Tolerance) -> Self {
        assert_eq!(computed.len(), reference.len(), "one reference per computed value");
        let errors: Vec<f64> = computed.iter().zip(reference).map(|(&c, &r)| relative_error(c, r)).collect();
        let n = errors.len().max(1) as f64;
        let share = |limit: f64| errors.iter().filter(|&&e| e <= limit).count() as f64 / n;
        let mean = errors.iter().sum::<f64>() / n;
        let max = errors.iter().fold(0.0f64, |m, &e| m.max(e));
        Self {
            points: errors.len(),
            mean_relative_error: mean,
            max_relative_error: max,
            within_5: share(0.05),
            within_10: share(0.10),
            within_20: share(0.20),
            passed: mean <= tolerance.mean && max <= tolerance.max && errors.iter().all(|e| e.is_finite()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_errors_give_the_known_summary() {
        // Errors of 0 %, 4 %, 8 %, 15 % and 30 %.
        let reference = [100.0, 50.0, 25.0, 200.0, 10.0];
        let computed = [100.0, 52.0, 23.0, 230.0, 13.0];
        let s = Summary::of(&computed, &reference, Tolerance { mean: 0.12, max: 0.35 });
        assert_eq!(s.points, 5);
        assert!((s.mean_relative_error - 0.114).abs() < 1e-12);
        assert!((s.max_relative_error - 0.30).abs() < 1e-12);
        assert_eq!((s.within_5, s.within_10, s.within_20), (0.4, 0.6, 0.8));
        assert!(s.passed);
        assert!(!Summary::of(&computed, &reference, Tolerance { mean: 0.1, max: 0.35 }).passed);
        assert!(!Summary::of(&computed, &reference, Tolerance { mean: 0.12, max: 0.2 }).passed);
        assert!(!Summary::of(&[f64::NAN], &[1.0], Tolerance { mean: 1.0, max: 1.0 }).passed);
    }
}
