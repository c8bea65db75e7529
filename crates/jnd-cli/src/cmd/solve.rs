//! The lighting solution both `render` and `lux` start from: method, budget, mesh, and the
//! photon tracer run with a progress bar.

use std::path::Path;
use std::time::Duration;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use jnd_lighting::{Budget, Dept, DeptConfig, LightingError, LightingMesh, Progress, StopReason};
use jnd_scene::Scene;

use crate::failure::{Failure, usage};

/// The global illumination methods of the `jnd render --method` flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// DEPT for direct, DDL then IDEPT, switched by the hybrid schedule.
    Hybrid,
    /// Density-estimation photon tracing, direct and indirect.
    Dept,
    /// Deterministic direct lighting with adaptive meshing, photon-traced indirect.
    #[value(name = "ddl+idept")]
    DdlIdept,
    /// Deterministic direct lighting with adaptive meshing, hierarchical radiosity.
    #[value(name = "ddl+shr")]
    DdlShr,
}

impl Method {
    /// The name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Hybrid => "hybrid",
            Self::Dept => "dept",
            Self::DdlIdept => "ddl+idept",
            Self::DdlShr => "ddl+shr",
        }
    }
}

/// When to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Stop {
    /// At the time limit (or the photon budget).
    Time,
    /// When the RMS error of the indirect solution falls below --target-error (or at the
    /// time limit).
    Energy,
    /// When further work makes no visible difference (VDP).
    Perceptual,
}

/// Flags of the lighting simulation.
#[derive(Debug, clap::Args)]
pub struct SolveArgs {
    /// Global illumination method.
    #[arg(long, value_enum, default_value_t = Method::Dept)]
    pub method: Method,
    /// Stopping condition.
    #[arg(long, value_enum, default_value_t = Stop::Time)]
    pub stop: Stop,
    /// Photon tracing time (s); the default budget is 15 s.
    #[arg(long, value_name = "SECONDS", conflicts_with = "photons")]
    pub time_limit: Option<f64>,
    /// Photons to trace (rounded up to whole batches of 65 536, or one smaller batch).
    #[arg(long, value_name = "N")]
    pub photons: Option<u64>,
    /// Relative RMS error of the indirect solution at which --stop energy ends.
    #[arg(long, default_value_t = 0.02)]
    pub target_error: f32,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Target edge length of the lighting mesh's elements (m); 1/50 of the scene's diagonal
    /// by default.
    #[arg(long, value_name = "METRES")]
    pub element_size: Option<f32>,
}

/// Time budget when none is given (s).
const DEFAULT_TIME_LIMIT: f64 = 15.0;

impl SolveArgs {
    /// Refuses methods and stopping conditions that are not available and impossible budgets.
    pub fn validate(&self) -> Result<Budget, Failure> {
        if self.method != Method::Dept {
            return Err(usage(format!("--method {} is not available yet (available: dept)", self.method.name())));
        }
        if self.stop == Stop::Perceptual {
            return Err(usage("--stop perceptual is not available yet (available: time, energy)"));
        }
        if let Some(t) = self.time_limit.filter(|t| !(t.is_finite() && *t > 0.0)) {
            return Err(usage(format!("--time-limit must be a positive number of seconds (got {t})")));
        }
        if self.photons == Some(0) {
            return Err(usage("--photons must be at least 1"));
        }
        if let Some(h) = self.element_size.filter(|h| !(h.is_finite() && *h > 0.0)) {
            return Err(usage(format!("--element-size must be a positive length in metres (got {h})")));
        }
        if !(self.target_error > 0.0 && self.target_error < 1.0) {
            return Err(usage(format!("--target-error must lie in (0, 1) (got {})", self.target_error)));
        }
        let time = Duration::from_secs_f64(self.time_limit.unwrap_or(DEFAULT_TIME_LIMIT));
        Ok(match (self.stop, self.photons) {
            (Stop::Energy, _) => Budget::Energy { relative_error: self.target_error, time },
            (_, Some(n)) => Budget::Photons(n),
            _ => Budget::Time(time),
        })
    }

    /// The lighting mesh and the photon tracer for `scene` (read from `path`).
    pub fn tracer<'s>(&self, scene: &'s Scene, path: &Path) -> Result<Dept<'s>, Failure> {
        let h = self.element_size.unwrap_or_else(|| LightingMesh::default_element_size(scene));
        let mesh = LightingMesh::build(scene, h);
        let mut config = DeptConfig::for_mesh(&mesh, self.seed);
        if let Some(n) = self.photons {
            config.photons_per_batch = config.photons_per_batch.min(n.min(u64::from(u32::MAX)) as u32);
        }
        Dept::new(scene, mesh, config).map_err(|e| match e {
            LightingError::NoLights => Failure::input(anyhow!("{}: {e}", path.display())),
            other => Failure::input(other),
        })
    }
}

/// Runs the tracer to its budget with a progress bar on a terminal, calling `after_batch`
/// after every batch.
pub fn run(
    dept: &mut Dept<'_>,
    budget: Budget,
    mut after_batch: impl FnMut(&Dept<'_>, &Progress) -> Result<(), Failure>,
) -> Result<StopReason, Failure> {
    let (length, unit) = match budget {
        Budget::Photons(n) => (n, "photons"),
        Budget::Time(t) | Budget::Energy { time: t, .. } => (t.as_millis() as u64, "ms"),
    };
    let bar = ProgressBar::new(length).with_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} photon tracing [{{bar:30}}] {{pos}}/{{len}} {unit} {{msg}}"
        ))
        .map_err(|e| anyhow!(e))?,
    );
    let reason = loop {
        let p = dept.run_batch();
        bar.set_position(match budget {
            Budget::Photons(_) => p.photons,
            _ => p.elapsed.as_millis() as u64,
        });
        bar.set_message(format!("indirect ±{:.1} %", 100.0 * p.indirect_relative_error));
        if let Err(e) = after_batch(dept, &p) {
            bar.finish_and_clear();
            return Err(e);
        }
        if let Some(reason) = budget.spent(&p) {
            break reason;
        }
    };
    bar.finish_and_clear();
    Ok(reason)
}
