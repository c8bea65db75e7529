//! The lighting solution both `render` and `lux` start from: method, stopping rules, mesh,
//! and the solver run with a progress bar.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::anyhow;
use indicatif::ProgressStyle;
use jnd_hvs::{CsfModel, VdpConfig, ViewingConditions};
use jnd_image::TumblinRushmeier;
use jnd_lighting::{
    AnyOf, EnergyTarget, Halt, LightingError, LightingMesh, Method, Perceptual, PhotonBudget, Progress, Provenance,
    Solver, SolverConfig, StopReason, StopRule, TimeLimit,
};
use jnd_scene::{Camera, Scene};

use crate::failure::{Failure, usage};

/// The `--method` flag's parser: the library's methods, by name, with their summaries.
fn method_value() -> impl clap::builder::TypedValueParser<Value = Method> {
    let names = Method::ALL.map(|m| clap::builder::PossibleValue::new(m.name()).help(m.summary()));
    clap::builder::TypedValueParser::try_map(clap::builder::PossibleValuesParser::new(names), |name| {
        name.parse::<Method>()
    })
}

/// When to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Stop {
    /// At the time limit (or the photon budget).
    Time,
    /// When the RMS error of the indirect solution falls below --target-error (or at the
    /// time limit).
    Energy,
    /// When the view's image no longer changes visibly between t/2 and t (VDP below
    /// --stop-threshold), or at the time limit (`render` and `walkthrough`: `lux` has no
    /// view).
    Perceptual,
}

/// Flags of the lighting simulation.
#[derive(Debug, clap::Args)]
pub struct SolveArgs {
    /// Global illumination method.
    #[arg(long, value_parser = method_value(), default_value_t = Method::Hybrid)]
    pub method: Method,
    /// Stopping condition.
    #[arg(long, value_enum, default_value_t = Stop::Time)]
    pub stop: Stop,
    /// Percent of pixels above one JND below which --stop perceptual ends the run.
    #[arg(long, value_name = "PERCENT", default_value_t = 1.0)]
    pub stop_threshold: f64,
    /// The lighting simulation's time (s: the steps' own, `photon_seconds` in --json; the
    /// final pass and perceptual checks come after or between), 15 s by default (600 s, as
    /// a cap, with --stop perceptual). The run ends nearest the limit, within half a step
    /// either side; a warning says when it ends far from converged.
    #[arg(long, value_name = "SECONDS", conflicts_with = "photons")]
    pub time_limit: Option<f64>,
    /// Photons to trace (rounded up to whole batches of 65 536, or one smaller batch).
    #[arg(long, value_name = "N")]
    pub photons: Option<u64>,
    /// With --stop energy, the relative RMS error of the indirect solution at which the run
    /// ends (0.02 by default). In `jnd lux`, the relative error (95 % confidence) every
    /// sensor's reading must reach: the run goes on until it does (or the time limit, 600 s
    /// by default, or --photons ends it) and the output gains a `lux_error` column.
    #[arg(long, value_name = "FRACTION")]
    pub target_error: Option<f32>,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Target edge length of the lighting mesh's elements (m); 1/50 of the scene's diagonal
    /// by default.
    #[arg(long, value_name = "METRES")]
    pub element_size: Option<f32>,
    /// Save the lighting solution (versioned, checksummed) for later runs' `--lighting`.
    #[arg(long, value_name = "FILE.lighting")]
    pub save_lighting: Option<PathBuf>,
    /// Use the lighting solution saved in FILE for this scene instead of simulating.
    #[arg(long, value_name = "FILE.lighting", conflicts_with_all = ["save_lighting", "time_limit", "photons", "element_size"])]
    pub lighting: Option<PathBuf>,
}

/// The lighting a command works on: simulated now, or loaded from `--lighting`.
pub struct Solution {
    /// The mesh and its illuminance.
    pub mesh: LightingMesh,
    /// The run's figures (for a loaded solution, its photons only).
    pub progress: Progress,
    /// How the run ended.
    pub end: RunEnd,
    /// The method that made it.
    pub method: String,
}

/// How a command's lighting run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    /// A stopping rule (or the schedule's completion) ended it.
    Stopped(StopReason),
    /// Nothing ran: the solution was loaded from `--lighting`.
    Loaded,
    /// The user interrupted it (Ctrl-C); the solution so far was kept.
    Interrupted,
    /// A run to a stated accuracy (`jnd lux --target-error`), and whether every sensor
    /// reached it before the budget ended.
    Accuracy {
        /// Every sensor within the target.
        reached: bool,
    },
}

impl RunEnd {
    /// The code in `--json`'s `stop_reason`.
    pub fn code(self) -> &'static str {
        match self {
            Self::Stopped(reason) => reason.code(),
            Self::Loaded => "loaded",
            Self::Interrupted => "interrupted",
            Self::Accuracy { reached: true } => "accuracy",
            Self::Accuracy { reached: false } => "budget",
        }
    }

    /// The same, in words for the summary line.
    pub fn words(self) -> &'static str {
        match self {
            Self::Stopped(reason) => reason.words(),
            Self::Loaded => "lighting loaded from the file",
            Self::Interrupted => "interrupted",
            Self::Accuracy { reached: true } => "every sensor within the target",
            Self::Accuracy { reached: false } => "budget ended before the target",
        }
    }
}

/// The longest time limit accepted (s): a year.
const MAX_TIME_LIMIT: f64 = 3.2e7;

/// Time budget when none is given (s).
const DEFAULT_TIME_LIMIT: f64 = 15.0;

/// The relative RMS error of the indirect solution at which --stop energy ends by default.
const DEFAULT_ENERGY_TARGET: f32 = 0.02;

/// The time cap of a perceptual stop, and of `jnd lux --target-error`, when none is given (s).
pub const PERCEPTUAL_TIME_CAP: f64 = 600.0;

/// When the perceptual rule looks at the view first (s of steps).
const PERCEPTUAL_FIRST_IMAGE: f64 = 0.5;

/// When a run ends and how its progress bar counts.
pub struct Budget {
    /// The stopping rules.
    pub stop: AnyOf,
    /// The perceptual rule, checked first, kept apart for its record.
    pub perceptual: Option<Perceptual>,
    /// The threshold of a perceptual rule still waiting for its view.
    awaiting_view: Option<f64>,
    /// The bar's length and unit.
    pub bar: (u64, BarUnit),
}

/// What the progress bar of a lighting run counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BarUnit {
    /// Photons traced, against a photon budget.
    Photons,
    /// Milliseconds of tracing, against a time limit.
    Milliseconds,
}

impl BarUnit {
    /// The unit's name on the bar.
    fn label(self) -> &'static str {
        match self {
            Self::Photons => "photons",
            Self::Milliseconds => "ms",
        }
    }

    /// The bar's position after `progress`.
    fn position(self, progress: &Progress) -> u64 {
        match self {
            Self::Photons => progress.photons,
            Self::Milliseconds => progress.elapsed.as_millis() as u64,
        }
    }
}

impl Budget {
    /// Gives a perceptual stop the view it judges; refuses one where there is no view.
    pub fn with_view(mut self, view: Option<View>) -> Result<Self, Failure> {
        let Some(threshold) = self.awaiting_view.take() else { return Ok(self) };
        let view = view.ok_or_else(|| usage("--stop perceptual judges an image: use it with `jnd render`"))?;
        let (w, h) = view.size;
        let operator = TumblinRushmeier { display: view.viewing.display(), scene_adaptation: None };
        let rule = Perceptual::new(view.camera, w, h, threshold, Duration::from_secs_f64(PERCEPTUAL_FIRST_IMAGE))
            .judged_by(VdpConfig { viewing: view.viewing, csf: view.csf, ..VdpConfig::default() }, Box::new(operator));
        self.perceptual = Some(if view.keep_images { rule.keeping_images() } else { rule });
        Ok(self)
    }
}

impl StopRule for Budget {
    fn check(&mut self, scene: &Scene, mesh: &LightingMesh, progress: &Progress) -> Option<StopReason> {
        if let Some(reason) = self.perceptual.as_mut().and_then(|p| p.check(scene, mesh, progress)) {
            return Some(reason);
        }
        self.stop.check(scene, mesh, progress)
    }
}

/// The view the perceptual rule judges.
pub struct View {
    /// The camera.
    pub camera: Camera,
    /// Width and height in pixels.
    pub size: (usize, usize),
    /// Keep the images it compares.
    pub keep_images: bool,
    /// How the observer sees it.
    pub viewing: ViewingConditions,
    /// The observer's contrast sensitivity.
    pub csf: CsfModel,
}

impl SolveArgs {
    /// Refuses impossible stopping conditions and budgets; returns the stopping rules the flags ask for (a perceptual one waits for
    /// [`Budget::with_view`]).
    pub fn validate(&self) -> Result<Budget, Failure> {
        if !(self.stop_threshold.is_finite() && self.stop_threshold > 0.0 && self.stop_threshold < 100.0) {
            return Err(usage(format!(
                "--stop-threshold must be a percentage in (0, 100) (got {})",
                self.stop_threshold
            )));
        }
        if let Some(t) = self.time_limit.filter(|t| !(t.is_finite() && *t > 0.0 && *t <= MAX_TIME_LIMIT)) {
            return Err(usage(format!(
                "--time-limit must be a positive number of seconds up to {MAX_TIME_LIMIT:e} (got {t:e})"
            )));
        }
        if self.photons == Some(0) {
            return Err(usage("--photons must be at least 1"));
        }
        if let Some(h) = self.element_size.filter(|h| !(h.is_finite() && *h > 0.0)) {
            return Err(usage(format!("--element-size must be a positive length in metres (got {h})")));
        }
        if let Some(e) = self.target_error.filter(|e| !(*e > 0.0 && *e < 1.0)) {
            return Err(usage(format!("--target-error must lie in (0, 1) (got {e})")));
        }
        let default_time = if self.stop == Stop::Perceptual { PERCEPTUAL_TIME_CAP } else { DEFAULT_TIME_LIMIT };
        let time = Duration::from_secs_f64(self.time_limit.unwrap_or(default_time));
        let time_bar = (time.as_millis() as u64, BarUnit::Milliseconds);
        Ok(match (self.stop, self.photons) {
            (Stop::Energy, _) => Budget {
                stop: AnyOf(vec![
                    Box::new(EnergyTarget(self.target_error.unwrap_or(DEFAULT_ENERGY_TARGET))),
                    Box::new(TimeLimit(time)),
                ]),
                perceptual: None,
                awaiting_view: None,
                bar: time_bar,
            },
            (stop, Some(n)) => Budget {
                stop: AnyOf(vec![Box::new(PhotonBudget(n))]),
                perceptual: None,
                awaiting_view: (stop == Stop::Perceptual).then_some(self.stop_threshold),
                bar: (n, BarUnit::Photons),
            },
            (stop, None) => Budget {
                stop: AnyOf(vec![Box::new(TimeLimit(time))]),
                perceptual: None,
                awaiting_view: (stop == Stop::Perceptual).then_some(self.stop_threshold),
                bar: time_bar,
            },
        })
    }

    /// The lighting for `scene` (read from `path`): loaded from `--lighting`, or simulated
    /// within `budget` (calling `after_step` after every step) and saved to
    /// `--save-lighting` if asked.
    pub fn solution(
        &self,
        scene: &Scene,
        path: &Path,
        budget: &mut Budget,
        after_step: impl FnMut(&Solver<'_>, &Progress) -> Result<(), Failure>,
    ) -> Result<Solution, Failure> {
        if let Some(file) = &self.lighting {
            let (mesh, provenance) = LightingMesh::load(scene, file).map_err(Failure::input)?;
            let progress =
                Progress { photons: provenance.photons, complete: true, ..Progress::start(mesh.leaves().count()) };
            return Ok(Solution { mesh, progress, end: RunEnd::Loaded, method: provenance.method });
        }
        let mut solver = self.solver(scene, path)?;
        let stop_reason = run(&mut solver, budget, after_step)?;
        let progress = solver.progress();
        let error = progress.indirect_relative_error;
        if stop_reason == StopReason::Time && (error > FAR_FROM_CONVERGED || error.is_nan()) {
            let error = if error.is_finite() {
                format!("still {:.0} %", 100.0 * error)
            } else {
                "not yet estimated".to_string()
            };
            eprintln!(
                "warning: {}: the time limit ended the run far from converged: the indirect light's relative RMS \
                 error is {error} (more than {:.0} %); give a longer --time-limit, or --stop energy",
                path.display(),
                100.0 * FAR_FROM_CONVERGED
            );
        }
        if progress.element_budget_reached {
            eprintln!(
                "warning: {}: refinement stopped at the memory budget with {} elements: the mesh is no finer where \
                 shadows and gradients asked for more; {}",
                path.display(),
                solver.mesh().elements().len(),
                crate::memory::hint("accept the coarser mesh")
            );
        }
        let mesh = solver.into_mesh();
        if let Some(file) = &self.save_lighting {
            let provenance =
                Provenance { method: self.method.name().into(), photons: progress.photons, seed: self.seed };
            mesh.save(scene, &provenance, file).map_err(Failure::input)?;
        }
        let end = if crate::failure::interrupted() { RunEnd::Interrupted } else { RunEnd::Stopped(stop_reason) };
        Ok(Solution { mesh, progress, end, method: self.method.name().into() })
    }

    /// The lighting mesh and the solver for `scene` (read from `path`).
    pub fn solver<'s>(&self, scene: &'s Scene, path: &Path) -> Result<Solver<'s>, Failure> {
        let (mesh, config) = self.mesh_and_config(scene, path)?;
        self.method.solver(scene, mesh, config).map_err(|e| lighting_failure(e, path))
    }

    /// The lighting mesh the flags ask for and the solver's parameters for `scene` (read
    /// from `path`), warning first when the method leaves part of its light out.
    pub fn mesh_and_config(&self, scene: &Scene, path: &Path) -> Result<(LightingMesh, SolverConfig), Failure> {
        if let Some(limitation) = self.method.limitation(scene)
            && !super::quiet()
        {
            eprintln!("warning: {}: {limitation}", path.display());
        }
        let h = self.element_size.unwrap_or_else(|| LightingMesh::default_element_size(scene));
        let mesh = jnd_lighting::memory::build_within(scene, h, crate::memory::budget_bytes())
            .map_err(|e| lighting_failure(e, path))?;
        let mut config = SolverConfig::for_mesh(&mesh, self.seed);
        config.memory_budget = crate::memory::budget_bytes();
        if let Some(n) = self.photons {
            config.dept.photons_per_batch = config.dept.photons_per_batch.min(n.min(u64::from(u32::MAX)) as u32);
        }
        Ok((mesh, config))
    }
}

/// The indirect light's relative RMS error above which a run that the time limit ended is
/// called far from converged (a warning says so).
const FAR_FROM_CONVERGED: f32 = 0.1;

/// A lighting error as a bad input naming the scene: no lights, or a run over the memory budget.
pub fn lighting_failure(e: LightingError, path: &Path) -> Failure {
    match e {
        LightingError::NoLights => Failure::input(anyhow!("{}: {e}", path.display())),
        LightingError::OverBudget { .. } => {
            Failure::input(anyhow!("{}: {e}: {}", path.display(), crate::memory::hint("give a larger --element-size")))
        }
        other => Failure::input(other),
    }
}

/// Runs the solver until its budget is spent, with a progress bar on a terminal, calling
/// `after_step` after every step.
pub fn run(
    solver: &mut Solver<'_>,
    budget: &mut Budget,
    mut after_step: impl FnMut(&Solver<'_>, &Progress) -> Result<(), Failure>,
) -> Result<StopReason, Failure> {
    let (length, unit) = budget.bar;
    let bar = super::progress_bar(length).with_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} photon tracing [{{bar:30}}] {{pos}}/{{len}} {} {{msg}}",
            unit.label()
        ))
        .map_err(|e| anyhow!(e))?,
    );
    let result = solver.run(budget, |s, p| {
        // The last batch ends past the limit: the bar stops at its end.
        bar.set_position(unit.position(p).min(length));
        if p.indirect_relative_error.is_finite() {
            bar.set_message(format!("indirect ±{:.1} %", 100.0 * p.indirect_relative_error));
        }
        if crate::failure::interrupted() {
            return ControlFlow::Break(Halt::Stop);
        }
        match after_step(s, p) {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => ControlFlow::Break(Halt::Fail(e)),
        }
    });
    bar.finish_and_clear();
    result
}
