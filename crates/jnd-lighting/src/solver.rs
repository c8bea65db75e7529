//! The solver: one lighting mesh, a schedule of methods that write it, stopping rules and an
//! observer.
//!
//! Myszkowski (2002, §1.4) computes lighting with several methods at once, each writing the
//! part of the mesh's illuminance it is best at: photon tracing (DEPT) writes both the
//! direct and the indirect component at first; deterministic direct lighting (DDL) takes
//! over the direct component, while the photon tracer keeps refining the indirect one
//! (IDEPT), or hierarchical radiosity (SHR) computes it. Each [`LightingMethod`] declares the
//! [`Components`] it writes; the solver never lets two write the same one.
//!
//! The solver owns the mesh. One [`Solver::step`] runs the next method (round robin) for one
//! unit of its work (a photon batch, a pass of shadow rays), applies the refinement it asked
//! for and tells every method about the splits (so per-element tables follow them), then
//! constrains hanging vertices so the field stays continuous. After every step the mesh is
//! a valid solution. [`Solver::run`] repeats steps until a [`StopRule`] or the observer
//! stops it.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::{Duration, Instant};

use jnd_scene::Scene;

use crate::LightingError;
use crate::ddl::{Ddl, DdlConfig};
use crate::density::Neighbourhoods;
use crate::dept::{Dept, DeptConfig};
use crate::hybrid::{Hybrid, HybridConfig};
use crate::mesh::{LightingMesh, Split};
use crate::shr::{Shr, ShrConfig};
use crate::stop::{StopReason, StopRule};

/// Which components of the illuminance a method writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Components {
    /// Light straight from the sources.
    pub direct: bool,
    /// Light after at least one reflection.
    pub indirect: bool,
}

impl Components {
    /// Both components.
    pub const BOTH: Self = Self { direct: true, indirect: true };
    /// The direct component only.
    pub const DIRECT: Self = Self { direct: true, indirect: false };
    /// The indirect component only.
    pub const INDIRECT: Self = Self { direct: false, indirect: true };

    /// Whether `self` and `other` share a component.
    pub fn overlaps(self, other: Self) -> bool {
        (self.direct && other.direct) || (self.indirect && other.indirect)
    }
}

/// What one step of a method did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepReport {
    /// Photons traced.
    pub photons: u64,
    /// Shadow rays cast.
    pub shadow_rays: u64,
    /// Leaf elements the method wants split (each once); the solver splits them and
    /// reports the splits to every method.
    pub refine: Vec<u32>,
}

/// A lighting method the solver can run.
pub trait LightingMethod {
    /// Its name in reports (`dept`, `idept`, `ddl`, …).
    fn name(&self) -> &'static str;

    /// The components it writes now.
    fn writes(&self) -> Components;

    /// One unit of work, writing its components into `mesh`.
    fn step(&mut self, mesh: &mut LightingMesh) -> StepReport;

    /// Whether more steps would change nothing (a deterministic method that has converged).
    fn is_complete(&self) -> bool {
        false
    }

    /// Follows `splits` just made in `mesh` (per-element tables grow to the new elements).
    fn follow_splits(&mut self, mesh: &LightingMesh, splits: &[Split]);

    /// The RMS error of the indirect solution it maintains, absolute (lux) and relative,
    /// when it estimates one.
    fn indirect_error(&self) -> Option<(f32, f32)> {
        None
    }
}

/// The global illumination methods, as a user chooses them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Density-estimation photon tracing for direct and indirect light.
    Dept,
    /// Deterministic direct lighting with perceptual adaptive meshing; photon tracing for
    /// the indirect light, the two taking turns.
    DdlIdept,
    /// DEPT first; DDL gradually replacing its direct component from the switch-over the
    /// heuristic sets; IDEPT to the end.
    Hybrid,
    /// Deterministic direct lighting with perceptual adaptive meshing; shooting hierarchical
    /// radiosity for the indirect light (diffuse scenes with few polygons).
    DdlShr,
}

impl Method {
    /// Its name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dept => "dept",
            Self::DdlIdept => "ddl+idept",
            Self::Hybrid => "hybrid",
            Self::DdlShr => "ddl+shr",
        }
    }
}

/// The solver's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverConfig {
    /// The method schedule.
    pub method: Method,
    /// The photon tracer's parameters.
    pub dept: DeptConfig,
    /// Deterministic direct lighting's parameters.
    pub ddl: DdlConfig,
    /// The hybrid schedule's parameters.
    pub hybrid: HybridConfig,
    /// Hierarchical radiosity's parameters.
    pub shr: ShrConfig,
}

impl SolverConfig {
    /// The defaults of every method for `mesh`, with `seed` for the random streams.
    pub fn for_mesh(method: Method, mesh: &LightingMesh, seed: u64) -> Self {
        Self {
            method,
            dept: DeptConfig::for_mesh(mesh, seed),
            ddl: DdlConfig::for_element_size(mesh.element_size()),
            hybrid: HybridConfig::default(),
            shr: ShrConfig::for_element_size(mesh.element_size()),
        }
    }
}

/// The state after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Steps run.
    pub steps: u64,
    /// Photon batches traced.
    pub batches: u64,
    /// Photons traced.
    pub photons: u64,
    /// Shadow rays cast.
    pub shadow_rays: u64,
    /// Time spent in steps (not counting the observer's and the stop rules' work).
    pub elapsed: Duration,
    /// RMS error of the indirect illuminance over the mesh (lux); infinite until estimated.
    pub indirect_rms_error: f32,
    /// That error relative to the mean indirect illuminance.
    pub indirect_relative_error: f32,
    /// Leaf elements of the mesh.
    pub elements: usize,
    /// Whether every method is complete.
    pub complete: bool,
}

/// What the observer wants after a step.
pub type Observation<E> = ControlFlow<Halt<E>>;

/// Why an observer ends a run.
#[derive(Debug, Clone, PartialEq)]
pub enum Halt<E> {
    /// Stop cleanly: the mesh holds the solution so far.
    Stop,
    /// Fail with this error.
    Fail(E),
}

/// The lighting mesh and the methods that write it.
pub struct Solver<'s> {
    scene: &'s Scene,
    mesh: LightingMesh,
    methods: Vec<Box<dyn LightingMethod + 's>>,
    next: usize,
    progress: Progress,
}

impl std::fmt::Debug for Solver<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solver")
            .field("methods", &self.methods.iter().map(|m| m.name()).collect::<Vec<_>>())
            .field("progress", &self.progress)
            .finish_non_exhaustive()
    }
}

impl<'s> Solver<'s> {
    /// A solver for `scene` on `mesh` with the schedule `config.method`.
    ///
    /// # Errors
    /// [`LightingError::NoLights`] when no light in the scene emits.
    pub fn new(scene: &'s Scene, mesh: LightingMesh, config: SolverConfig) -> Result<Self, LightingError> {
        if config.method == Method::DdlShr {
            // No photons: no neighbourhoods to find.
            let methods = ddl_shr(scene, &mesh, &config)?;
            return Self::with_methods(scene, mesh, methods);
        }
        let neighbourhoods = Arc::new(Neighbourhoods::new(&mesh, config.dept.filter.max_radius));
        Self::sharing(scene, mesh, config, &neighbourhoods)
    }

    /// [`Solver::new`] with the photon tracer's neighbourhoods already found for `mesh`
    /// within `config.dept.filter.max_radius`: replicate solutions of one mesh share them.
    ///
    /// # Errors
    /// [`LightingError::NoLights`] when no light in the scene emits.
    pub fn sharing(
        scene: &'s Scene,
        mesh: LightingMesh,
        config: SolverConfig,
        neighbourhoods: &Arc<Neighbourhoods>,
    ) -> Result<Self, LightingError> {
        let dept = || Dept::sharing(scene, &mesh, config.dept, Arc::clone(neighbourhoods));
        let methods: Vec<Box<dyn LightingMethod + 's>> = match config.method {
            Method::Dept => vec![Box::new(dept()?)],
            Method::DdlIdept => {
                vec![Box::new(Ddl::new(scene, &mesh, config.ddl)), Box::new(dept()?.writing(Components::INDIRECT))]
            }
            Method::Hybrid => vec![Box::new(Hybrid::with_dept(scene, &mesh, dept()?, config.ddl, config.hybrid))],
            Method::DdlShr => ddl_shr(scene, &mesh, &config)?,
        };
        Self::with_methods(scene, mesh, methods)
    }

    /// A solver running `methods` in turn: the plug-in point for methods of one's own.
    ///
    /// # Errors
    /// [`LightingError::Schedule`] when two methods write the same component.
    pub fn with_methods(
        scene: &'s Scene,
        mesh: LightingMesh,
        methods: Vec<Box<dyn LightingMethod + 's>>,
    ) -> Result<Self, LightingError> {
        for (i, a) in methods.iter().enumerate() {
            if let Some(b) = methods[i + 1..].iter().find(|b| a.writes().overlaps(b.writes())) {
                return Err(LightingError::Schedule(format!("{} and {} write the same component", a.name(), b.name())));
            }
        }
        let elements = mesh.leaves().count();
        let progress = Progress {
            steps: 0,
            batches: 0,
            photons: 0,
            shadow_rays: 0,
            elapsed: Duration::ZERO,
            indirect_rms_error: f32::INFINITY,
            indirect_relative_error: f32::INFINITY,
            elements,
            complete: methods.iter().all(|m| m.is_complete()),
        };
        Ok(Self { scene, mesh, methods, next: 0, progress })
    }

    /// The scene.
    pub fn scene(&self) -> &'s Scene {
        self.scene
    }

    /// The mesh with the current solution.
    pub fn mesh(&self) -> &LightingMesh {
        &self.mesh
    }

    /// The mesh, giving up the solver.
    pub fn into_mesh(self) -> LightingMesh {
        self.mesh
    }

    /// The state after the last step.
    pub fn progress(&self) -> Progress {
        self.progress
    }

    /// The methods' names, in schedule order.
    pub fn method_names(&self) -> Vec<&'static str> {
        self.methods.iter().map(|m| m.name()).collect()
    }

    /// Runs the next method that is not complete for one step.
    pub fn step(&mut self) -> Progress {
        let start = Instant::now();
        let n = self.methods.len();
        if let Some(i) = (0..n).map(|k| (self.next + k) % n).find(|&i| !self.methods[i].is_complete()) {
            self.next = (i + 1) % n;
            let report = self.methods[i].step(&mut self.mesh);
            if report.photons > 0 {
                self.progress.batches += 1;
            }
            self.progress.photons += report.photons;
            self.progress.shadow_rays += report.shadow_rays;
            if !report.refine.is_empty() {
                let splits = self.mesh.split_many(&report.refine);
                for m in &mut self.methods {
                    m.follow_splits(&self.mesh, &splits);
                }
                // Each split turns one leaf into four.
                self.progress.elements += 3 * splits.len();
            }
            self.mesh.constrain_hanging_vertices();
            if let Some((rms, relative)) = self.methods.iter().find_map(|m| m.indirect_error()) {
                self.progress.indirect_rms_error = rms;
                self.progress.indirect_relative_error = relative;
            }
        }
        self.progress.steps += 1;
        self.progress.complete = self.methods.iter().all(|m| m.is_complete());
        self.progress.elapsed += start.elapsed();
        self.progress
    }

    /// Steps until `stop` says so, the schedule is complete, or `observe` halts the run.
    ///
    /// # Errors
    /// The observer's error when it fails the run.
    pub fn run<E>(
        &mut self,
        stop: &mut dyn StopRule,
        mut observe: impl FnMut(&Self, &Progress) -> Observation<E>,
    ) -> Result<StopReason, E> {
        loop {
            let progress = self.step();
            match observe(self, &progress) {
                ControlFlow::Break(Halt::Stop) => return Ok(StopReason::Observer),
                ControlFlow::Break(Halt::Fail(e)) => return Err(e),
                ControlFlow::Continue(()) => {}
            }
            if let Some(reason) = stop.check(self, &progress) {
                return Ok(reason);
            }
            if progress.complete {
                return Ok(StopReason::Complete);
            }
        }
    }
}

/// DDL for the direct light and SHR for the indirect.
fn ddl_shr<'s>(
    scene: &'s Scene,
    mesh: &LightingMesh,
    config: &SolverConfig,
) -> Result<Vec<Box<dyn LightingMethod + 's>>, LightingError> {
    if !crate::dept::emits(scene) {
        return Err(LightingError::NoLights);
    }
    Ok(vec![Box::new(Ddl::new(scene, mesh, config.ddl)), Box::new(Shr::new(scene, mesh, config.shr))])
}

#[cfg(test)]
mod tests {
    use glam::Vec3;
    use jnd_scene::{Light, SurfaceMaterial, axis_aligned_box};

    use super::*;
    use crate::stop::PhotonBudget;

    fn grey_cube() -> Scene {
        let walls = SurfaceMaterial::lambertian("walls", [0.5; 3], [0.0; 3]);
        let light = Light::Point { position: Vec3::new(0.1, 0.2, -0.3), intensity: [100.0; 3] };
        Scene::new(axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0), vec![walls], vec![light], vec![])
    }

    /// Writes nothing; asks once for every leaf of scene triangle 0 to be split.
    struct Refiner {
        done: bool,
    }

    impl LightingMethod for Refiner {
        fn name(&self) -> &'static str {
            "refiner"
        }
        fn writes(&self) -> Components {
            Components { direct: false, indirect: false }
        }
        fn step(&mut self, mesh: &mut LightingMesh) -> StepReport {
            self.done = true;
            StepReport {
                refine: mesh.leaves().filter(|(_, e)| e.triangle == 0).map(|(id, _)| id).collect(),
                ..StepReport::default()
            }
        }
        fn is_complete(&self) -> bool {
            self.done
        }
        fn follow_splits(&mut self, _: &LightingMesh, _: &[Split]) {}
    }

    #[test]
    fn two_methods_may_not_write_the_same_component() {
        let scene = grey_cube();
        let mesh = LightingMesh::build(&scene, 0.5);
        let config = DeptConfig::for_mesh(&mesh, 1);
        let a = Dept::new(&scene, &mesh, config).unwrap();
        let b = Dept::new(&scene, &mesh, config).unwrap().writing(Components::DIRECT);
        let err = Solver::with_methods(&scene, mesh, vec![Box::new(a), Box::new(b)]).unwrap_err();
        assert!(matches!(err, LightingError::Schedule(_)), "{err}");
    }

    /// The photon buckets follow a split: the flux received is kept, and a run refined
    /// half-way ends with the mean direct illuminance of one that never was.
    #[test]
    fn photon_buckets_follow_the_refinement() {
        let scene = grey_cube();
        let run = |refine: bool| {
            let mut mesh = LightingMesh::build(&scene, 0.5);
            let mut config = DeptConfig::for_mesh(&mesh, 3);
            config.photons_per_batch = 1 << 14;
            let mut dept = Dept::new(&scene, &mesh, config).unwrap();
            for _ in 0..4 {
                dept.run_batch(&mut mesh);
            }
            if refine {
                let before = dept.received_flux();
                let leaves: Vec<u32> = mesh.leaves().filter(|(_, e)| e.triangle < 4).map(|(id, _)| id).collect();
                let splits = mesh.split_many(&leaves);
                dept.follow_splits(&mesh, &splits);
                let after = dept.received_flux();
                assert!((after.0 / before.0 - 1.0).abs() < 1e-6 && (after.1 / before.1 - 1.0).abs() < 1e-6);
            }
            let methods: Vec<Box<dyn LightingMethod>> = vec![Box::new(dept), Box::new(Refiner { done: !refine })];
            let mut solver = Solver::with_methods(&scene, mesh, methods).unwrap();
            let reason = solver.run::<()>(&mut PhotonBudget(8 << 14), |_, _| ControlFlow::Continue(())).unwrap();
            assert_eq!(reason, StopReason::Photons);
            (jnd_image::luminance(solver.mesh().mean_illuminance().direct), solver.progress().elements)
        };
        let ((uniform, n_uniform), (refined, n_refined)) = (run(false), run(true));
        assert!(n_refined > n_uniform);
        assert!((refined / uniform - 1.0).abs() < 0.01, "mean direct {refined} lx refined, {uniform} lx not");
        // Both near Φ / A of the closed cube (the coarse mesh's linear field is a few % off).
        let expected = 400.0 * std::f32::consts::PI / 24.0;
        assert!((uniform / expected - 1.0).abs() < 0.04, "mean direct {uniform} lx, expected {expected}");
    }

    #[test]
    fn the_observer_can_stop_and_fail_a_run() {
        let scene = grey_cube();
        let mesh = LightingMesh::build(&scene, 0.5);
        let mut config = SolverConfig::for_mesh(Method::Dept, &mesh, 1);
        config.dept.photons_per_batch = 4096;
        let mut solver = Solver::new(&scene, mesh.clone(), config).unwrap();
        let stopped = solver.run::<()>(&mut PhotonBudget(u64::MAX), |_, p| {
            if p.batches == 3 { ControlFlow::Break(Halt::Stop) } else { ControlFlow::Continue(()) }
        });
        assert_eq!(stopped, Ok(StopReason::Observer));
        assert_eq!(solver.progress().photons, 3 * 4096);
        let mut solver = Solver::new(&scene, mesh, config).unwrap();
        let failed = solver.run(&mut PhotonBudget(u64::MAX), |_, _| ControlFlow::Break(Halt::Fail("disk full")));
        assert_eq!(failed, Err("disk full"));
    }
}
