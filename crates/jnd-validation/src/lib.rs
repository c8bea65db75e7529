#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

pub mod analytic;
pub mod cases;
pub mod converged;
pub mod convergence;
mod error;
pub mod meshing;
pub mod modelfest;
pub mod noise;
pub mod report;
pub mod summary;

pub use crate::cases::{Case, CaseResult, Effort, Outcome, PointResult, StudyRow, all_cases, discretisation_study};
pub use crate::error::ValidationError;
pub use crate::summary::{Summary, Tolerance};
