//! Time to accuracy at sensors: independent replicate solutions and Student's t.
//!
//! A lighting engineer asks for lux within a relative error, not for a number of photons.
//! The error of a sensor reading comes from the photons behind the mesh and from the
//! gather's rays; its size is estimated the way a Monte Carlo practitioner would, by
//! replication: [`REPLICATES`] solutions with independent random streams, each gathered with
//! its own rays, give readings `x_r`; the estimate is their mean `x̄` and its 95 % error
//! `t_{0.975, R−1} s / √R` (s the readings' standard deviation, t Student's quantile). The
//! replicates run side by side, so they cost what one solution with all their photons
//! costs (they share the density filter's neighbourhood table); each one's density-estimation filter is asked for `√R` times the single run's
//! relative error, so that its support, and with it the filter's blur, stays what one run
//! with all the photons would have. The stated error covers noise only: the mesh's
//! discretisation and the filter's blur are biases that no replication sees (the
//! validation report measures how often the stated error covers the true one).
//!
//! [`Replicates::run_to_accuracy`] steps the replicates in turn and reads the sensors each
//! time their photons have doubled, until every sensor's error is within the target
//! relative to its reading, or the caller's budget ends. The gather's own noise does not
//! fall with photons (a sensor seeing a small bright patch, a lamp in a mirror, needs
//! rays), so each reading doubles the gather rays too, up to [`MAX_GATHER_GROWTH`] times
//! the caller's (growing them by √2 instead took three times as long on the validation
//! office: the gather's noise then decides).

use std::sync::Arc;
use std::time::{Duration, Instant};

use jnd_image::Rgb;
use jnd_scene::Scene;
use rayon::prelude::*;

use crate::LightingError;
use crate::density::Neighbourhoods;
use crate::mesh::LightingMesh;
use crate::schedule::{Method, SolverConfig};
use crate::sensors::{Reading, Sensor, SensorEstimate, SensorSettings, direct_illuminance, gathered_indirect};
use crate::solver::Solver;

/// Independent solutions behind an error estimate.
pub const REPLICATES: usize = 8;

/// How many times the caller's gather rays a run to accuracy may use.
pub const MAX_GATHER_GROWTH: u32 = 64;

/// Student's t, two-sided 95 %, for `REPLICATES − 1` degrees of freedom.
const STUDENT_T_975: f64 = 2.364_624;
const _: () = assert!(REPLICATES == 8, "STUDENT_T_975 is the quantile for 7 degrees of freedom");

/// How a run to accuracy ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Accuracy {
    /// Every sensor's estimate at the end.
    pub estimates: Vec<SensorEstimate>,
    /// Whether every sensor reached the target.
    pub reached: bool,
    /// Photons traced, all replicates together.
    pub photons: u64,
    /// Wall-clock time of the run, readings included.
    pub elapsed: Duration,
}

/// [`REPLICATES`] solvers of one scene, alike but for their random streams.
pub struct Replicates<'s> {
    scene: &'s Scene,
    solvers: Vec<Solver<'s>>,
}

impl std::fmt::Debug for Replicates<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Replicates").field("solvers", &self.solvers.len()).finish_non_exhaustive()
    }
}

impl<'s> Replicates<'s> {
    /// Replicates of the solution of `method` with `config` on `mesh`: seeds derived from
    /// `config`'s, the filter scaled so that the replicates together blur like one run.
    ///
    /// # Errors
    /// As [`Method::solver`].
    pub fn new(
        scene: &'s Scene,
        mesh: &LightingMesh,
        method: Method,
        config: SolverConfig,
    ) -> Result<Self, LightingError> {
        let scale = (REPLICATES as f32).sqrt();
        // Every replicate holds its own copy of the mesh; the neighbourhoods are shared.
        let held = crate::memory::scene_bytes(scene) + REPLICATES as u64 * crate::memory::mesh_bytes(mesh);
        let neighbourhoods =
            Arc::new(Neighbourhoods::within(mesh, config.dept.filter.max_radius, config.memory_budget, held)?);
        let held = held + neighbourhoods.heap_bytes() as u64;
        let solvers = (0..REPLICATES)
            .map(|r| {
                let mut c = config;
                c.dept.seed = replicate_seed(config.dept.seed, r);
                c.dept.filter.target_relative_error = config.dept.filter.target_relative_error * scale;
                let mut solver = method.solver_sharing(scene, mesh.clone(), c, Some(&neighbourhoods))?;
                if let Some(budget) = config.memory_budget {
                    // The budget left is shared by the replicates' refinements.
                    let share = held + budget.saturating_sub(held) / REPLICATES as u64 * (REPLICATES as u64 - 1);
                    solver.limit_elements(crate::schedule::elements_within(budget, share, Some(&neighbourhoods), mesh));
                }
                Ok(solver)
            })
            .collect::<Result<Vec<_>, LightingError>>()?;
        Ok(Self { scene, solvers })
    }

    /// Photons traced, all replicates together.
    pub fn photons(&self) -> u64 {
        self.solvers.iter().map(|s| s.progress().photons).sum()
    }

    /// One step of every replicate.
    pub fn step(&mut self) {
        for s in &mut self.solvers {
            s.step();
        }
    }

    /// Every sensor's mean reading over the replicates and its 95 % error, from every step's
    /// work so far.
    pub fn read(&mut self, sensors: &[Sensor], settings: &SensorSettings) -> Vec<SensorEstimate> {
        self.solvers.iter_mut().for_each(Solver::finish);
        self.read_with_direct(sensors, settings, &direct_light(self.scene, sensors, settings))
    }

    /// [`Replicates::read`] with each sensor's direct light, which no replicate changes,
    /// given.
    fn read_with_direct(&self, sensors: &[Sensor], settings: &SensorSettings, direct: &[Rgb]) -> Vec<SensorEstimate> {
        let state = crate::streams::sensor_state(settings.seed);
        let meshes: Vec<&LightingMesh> = self.solvers.iter().map(Solver::mesh).collect();
        sensors
            .par_iter()
            .enumerate()
            .map(|(i, s)| {
                let indirect: Vec<[f32; 3]> = meshes
                    .iter()
                    .enumerate()
                    .map(|(r, mesh)| {
                        let stream = (r * sensors.len() + i) as u128;
                        let mut rng = rand_pcg::Pcg64::new(state, stream);
                        gathered_indirect(self.scene, mesh, s, settings.gather_rays, &mut rng).illuminance
                    })
                    .collect();
                let n = indirect.len() as f64;
                let mean: [f32; 3] =
                    std::array::from_fn(|k| (indirect.iter().map(|e| f64::from(e[k])).sum::<f64>() / n) as f32);
                let y: Vec<f64> = indirect.iter().map(|e| f64::from(jnd_image::luminance(*e))).collect();
                let y_mean = y.iter().sum::<f64>() / n;
                let variance = y.iter().map(|v| (v - y_mean).powi(2)).sum::<f64>() / (n - 1.0);
                SensorEstimate {
                    reading: Reading { direct: direct[i], indirect: mean },
                    lux_error: (STUDENT_T_975 * (variance / n).sqrt()) as f32,
                }
            })
            .collect()
    }

    /// Steps until every sensor's error is at most `target` times its reading, reading the
    /// sensors whenever the photons have doubled; `go_on(photons, elapsed)` ends the run
    /// early when it returns `false` (a time limit, a photon budget).
    pub fn run_to_accuracy(
        &mut self,
        sensors: &[Sensor],
        settings: &SensorSettings,
        target: f32,
        mut go_on: impl FnMut(u64, Duration) -> bool,
    ) -> Accuracy {
        let start = Instant::now();
        let mut next_check = 0;
        let mut settings = *settings;
        let most_rays = settings.gather_rays.saturating_mul(MAX_GATHER_GROWTH);
        let direct = direct_light(self.scene, sensors, &settings);
        loop {
            self.step();
            let photons = self.photons();
            // Judged once every replicate has traced photons: before, indirect light is absent.
            let traced = self.solvers.iter().all(|s| s.progress().photons > 0);
            if (traced && photons >= next_check) || !go_on(photons, start.elapsed()) {
                self.solvers.iter_mut().for_each(Solver::finish);
                let estimates = self.read_with_direct(sensors, &settings, &direct);
                let reached = estimates.iter().all(|e| e.lux_error <= target * e.reading.lux());
                if reached || !go_on(photons, start.elapsed()) || self.complete() {
                    return Accuracy { estimates, reached, photons, elapsed: start.elapsed() };
                }
                next_check = 2 * photons;
                settings.gather_rays = settings.gather_rays.saturating_mul(2).min(most_rays);
            }
        }
    }

    /// Whether no replicate has work left (every method deterministic and converged).
    fn complete(&self) -> bool {
        self.solvers.iter().all(|s| s.progress().complete)
    }
}

/// Every sensor's exact direct light.
fn direct_light(scene: &Scene, sensors: &[Sensor], settings: &SensorSettings) -> Vec<Rgb> {
    sensors.par_iter().map(|s| direct_illuminance(scene, s, settings.area_light_rays)).collect()
}

/// Replicate `r`'s seed: the run's own for the first, well-mixed others after it.
fn replicate_seed(seed: u64, r: usize) -> u64 {
    if r == 0 { seed } else { seed ^ (r as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15).rotate_left(17) }
}
