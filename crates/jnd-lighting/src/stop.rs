//! When to stop computing light: stopping rules as stateful objects.
//!
//! After every step the solver asks its rule whether to go on. A rule may keep state (the
//! perceptual rule keeps the images it compares); rules combine with [`AnyOf`]. The energy
//! rule is Myszkowski's (2002, §1.4.3) RMS error of the indirect solution against a
//! threshold, which the paper finds "too conservative" next to a perceptual one.

use std::time::Duration;

use crate::solver::{Progress, Solver};

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The photon budget was spent.
    Photons,
    /// The time limit was reached.
    Time,
    /// The indirect solution reached its target error.
    Energy,
    /// Further work made no visible difference.
    Perceptual,
    /// Every method of the schedule is complete.
    Complete,
    /// The observer stopped the run.
    Observer,
}

impl StopReason {
    /// The name used in reports: `photons`, `time`, `energy`, `perceptual`, `complete`,
    /// `observer`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Photons => "photons",
            Self::Time => "time",
            Self::Energy => "energy",
            Self::Perceptual => "perceptual",
            Self::Complete => "complete",
            Self::Observer => "observer",
        }
    }
}

/// A stopping rule.
pub trait StopRule {
    /// Why to stop after the step that led to `progress`, if it is time to.
    fn check(&mut self, solver: &Solver<'_>, progress: &Progress) -> Option<StopReason>;
}

/// Stop once the steps have taken this long.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeLimit(pub Duration);

impl StopRule for TimeLimit {
    fn check(&mut self, _: &Solver<'_>, progress: &Progress) -> Option<StopReason> {
        (progress.elapsed >= self.0).then_some(StopReason::Time)
    }
}

/// Stop once this many photons are traced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhotonBudget(pub u64);

impl StopRule for PhotonBudget {
    fn check(&mut self, _: &Solver<'_>, progress: &Progress) -> Option<StopReason> {
        (progress.photons >= self.0).then_some(StopReason::Photons)
    }
}

/// Stop when the relative RMS error of the indirect solution falls to this value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyTarget(pub f32);

impl StopRule for EnergyTarget {
    fn check(&mut self, _: &Solver<'_>, progress: &Progress) -> Option<StopReason> {
        (progress.indirect_relative_error <= self.0).then_some(StopReason::Energy)
    }
}

/// Stop when any of the rules says so (the first to, in order).
#[derive(Default)]
pub struct AnyOf(pub Vec<Box<dyn StopRule>>);

impl std::fmt::Debug for AnyOf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "AnyOf({} rules)", self.0.len())
    }
}

impl StopRule for AnyOf {
    fn check(&mut self, solver: &Solver<'_>, progress: &Progress) -> Option<StopReason> {
        self.0.iter_mut().find_map(|r| r.check(solver, progress))
    }
}
