//! The solver: one lighting mesh, the methods that write it, stopping rules and an
//! observer. It knows no concrete method: [`crate::Method::solver`] builds the schedules a
//! user chooses, and [`Solver::with_methods`] takes any list of [`LightingMethod`]s, checking
//! that no two write the same [`crate::Components`].
//!
//! The solver owns the mesh. One [`Solver::step`] runs the next method (round robin) for one
//! unit of its work (a photon batch, a pass of shadow rays), applies the refinement it asked
//! for and tells every method about the splits (so per-element tables follow them), then
//! constrains hanging vertices so the field stays continuous. After every step the mesh is
//! a valid solution. [`Solver::run`] repeats steps until a [`StopRule`] or the observer
//! stops it.

use std::ops::ControlFlow;
use std::time::Instant;

use jnd_scene::Scene;

use crate::LightingError;
use crate::mesh::LightingMesh;
use crate::method::{LightingMethod, Progress};
use crate::stop::{StopReason, StopRule};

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
        let progress =
            Progress { complete: methods.iter().all(|m| m.is_complete()), ..Progress::start(mesh.leaves().count()) };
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
            if let Some(reason) = stop.check(self.scene, &self.mesh, &progress) {
                return Ok(reason);
            }
            if progress.complete {
                return Ok(StopReason::Complete);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;
    use jnd_scene::{Light, SurfaceMaterial, axis_aligned_box};

    use super::*;
    use crate::dept::{Dept, DeptConfig};
    use crate::mesh::Split;
    use crate::method::{Components, StepReport};
    use crate::schedule::{Method, SolverConfig};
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
        let mut config = SolverConfig::for_mesh(&mesh, 1);
        config.dept.photons_per_batch = 4096;
        let mut solver = Method::Dept.solver(&scene, mesh.clone(), config).unwrap();
        let stopped = solver.run::<()>(&mut PhotonBudget(u64::MAX), |_, p| {
            if p.batches == 3 { ControlFlow::Break(Halt::Stop) } else { ControlFlow::Continue(()) }
        });
        assert_eq!(stopped, Ok(StopReason::Observer));
        assert_eq!(solver.progress().photons, 3 * 4096);
        let mut solver = Method::Dept.solver(&scene, mesh, config).unwrap();
        let failed = solver.run(&mut PhotonBudget(u64::MAX), |_, _| ControlFlow::Break(Halt::Fail("disk full")));
        assert_eq!(failed, Err("disk full"));
    }
}
