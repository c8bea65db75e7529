//! The solver: one lighting mesh, the methods that write it, stopping rules and an
//! observer. It knows no concrete method: [`crate::Method::solver`] builds the schedules a
//! user chooses, and [`Solver::with_methods`] takes any list of [`LightingMethod`]s, checking
//! that no two write the same [`crate::Components`].
//!
//! The solver owns the mesh. One [`Solver::step`] runs the next method (round robin) for one
//! unit of its work (a photon batch, a pass of shadow rays), applies the refinement it asked
//! for and tells every method about the splits (so per-element tables follow them), then
//! constrains hanging vertices so the field stays continuous. After every step the mesh is
//! a valid solution, though a method may write some of its work later (a photon tracer
//! estimates its vertices at its own pace). [`Solver::run`] repeats steps until a
//! [`StopRule`] or the observer stops it, and ends with [`Solver::finish`], which puts every
//! step's work on the mesh.

use std::ops::ControlFlow;
use std::time::Instant;

use jnd_scene::Scene;

use crate::LightingError;
use crate::mesh::LightingMesh;
use crate::method::{LightingMethod, MethodMesh, Progress};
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
    /// The most elements refinement may grow the mesh to.
    max_elements: usize,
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
        Ok(Self { scene, mesh, methods, next: 0, progress, max_elements: usize::MAX })
    }

    /// The scene.
    pub fn scene(&self) -> &'s Scene {
        self.scene
    }

    /// The mesh with the current solution.
    pub fn mesh(&self) -> &LightingMesh {
        &self.mesh
    }

    /// The mesh with every step's work on it, giving up the solver.
    pub fn into_mesh(mut self) -> LightingMesh {
        self.finish();
        self.mesh
    }

    /// Puts on the mesh what the methods' steps have not yet written (a photon tracer
    /// estimates its vertices at its own pace; see [`crate::dept::PHOTONS_PER_VERTEX_ESTIMATE`]).
    /// [`Solver::run`] ends with it; a caller stepping by hand calls it before reading the
    /// mesh.
    pub fn finish(&mut self) {
        for method in &mut self.methods {
            method.finish(&mut MethodMesh::new(&mut self.mesh, method.writes()));
        }
        self.mesh.constrain_hanging_vertices();
    }

    /// Lets refinement grow the mesh to at most `elements` elements (all levels): a memory
    /// budget's ([`crate::memory`]). Splits beyond it are not made, methods see no room
    /// left ([`MethodMesh::element_room`]), and [`Progress::element_budget_reached`] says so.
    pub fn limit_elements(&mut self, elements: usize) {
        self.max_elements = elements;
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
            let method = &mut self.methods[i];
            let room = self.max_elements.saturating_sub(self.mesh.elements().len());
            let mut report = method.step(&mut MethodMesh::new(&mut self.mesh, method.writes()).with_element_room(room));
            // Each split adds four elements; those beyond the budget are not made.
            if report.refine.len() > room / 4 {
                report.refine.truncate(room / 4);
                self.progress.element_budget_reached = true;
            }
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
        self.progress.last_step = start.elapsed();
        self.progress.longest_step = self.progress.longest_step.max(self.progress.last_step);
        self.progress.elapsed += self.progress.last_step;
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
            let reason = match observe(self, &progress) {
                ControlFlow::Break(Halt::Stop) => Some(StopReason::Observer),
                ControlFlow::Break(Halt::Fail(e)) => return Err(e),
                ControlFlow::Continue(()) => {
                    stop.check(self.scene, &self.mesh, &progress).or(progress.complete.then_some(StopReason::Complete))
                }
            };
            if let Some(reason) = reason {
                self.finish();
                return Ok(reason);
            }
        }
    }
}
