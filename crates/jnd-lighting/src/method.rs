//! The interface every lighting method implements, apart from any method and from the
//! solver that schedules them.
//!
//! Myszkowski (2002, §1.4) computes lighting with several methods at once, each writing the
//! part of the mesh's illuminance it is best at: photon tracing (DEPT) writes both the
//! direct and the indirect component at first; deterministic direct lighting (DDL) takes
//! over the direct component while the photon tracer keeps refining the indirect one
//! (IDEPT), or hierarchical radiosity (SHR) computes it. A [`LightingMethod`] declares the
//! [`Components`] it writes and does one unit of work per [`LightingMethod::step`],
//! reporting it in a [`StepReport`]; the solver adds the reports up into [`Progress`], which
//! is what stopping rules judge.
//!
//! A method's step sees the mesh as a [`MethodMesh`]: all of it to read, and only the
//! components it declared to write, so the solver's check that no two methods write the
//! same component holds for every write.
//!
//! Two capabilities let a schedule compose methods without knowing them:
//! [`PhotonTracing`] (a tracer that can hand its direct component over) and
//! [`VertexDirect`] (a deterministic direct-light method that computes vertex by vertex).

use std::ops::Deref;
use std::time::Duration;

use crate::ids::{ElementId, VertexId};
use crate::mesh::{Estimate, LightingMesh, Split};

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
    pub refine: Vec<ElementId>,
}

/// A lighting method the solver can run.
pub trait LightingMethod {
    /// Its name in reports (`dept`, `idept`, `ddl`, …).
    fn name(&self) -> &'static str;

    /// The components it writes now.
    fn writes(&self) -> Components;

    /// One unit of work, writing its components into `mesh`.
    fn step(&mut self, mesh: &mut MethodMesh<'_>) -> StepReport;

    /// Whether more steps would change nothing (a deterministic method that has converged).
    fn is_complete(&self) -> bool {
        false
    }

    /// Follows `splits` just made in `mesh` (per-element tables grow to the new elements).
    fn follow_splits(&mut self, mesh: &LightingMesh, splits: &[Split]);

    /// Writes whatever work its steps have not yet put on the mesh (a photon tracer that
    /// estimates its vertices at its own pace); the solver calls it when a run ends.
    fn finish(&mut self, _mesh: &mut MethodMesh<'_>) {}

    /// The RMS error of the indirect solution it maintains, absolute (lux) and relative,
    /// when it estimates one.
    fn indirect_error(&self) -> Option<(f32, f32)> {
        None
    }
}

/// The lighting mesh as one method's step sees it: the whole mesh to read (it derefs to
/// [`LightingMesh`]) and, to write, the vertices' values of the [`Components`] the method
/// declared. Writing another component panics: the method broke the contract that
/// [`crate::Solver::with_methods`] checks the schedule against.
pub struct MethodMesh<'m> {
    mesh: &'m mut LightingMesh,
    writes: Components,
    element_room: usize,
}

impl std::fmt::Debug for MethodMesh<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MethodMesh").field("writes", &self.writes).finish_non_exhaustive()
    }
}

impl<'m> MethodMesh<'m> {
    /// `mesh` for a method that writes `writes`.
    pub(crate) fn new(mesh: &'m mut LightingMesh, writes: Components) -> Self {
        Self { mesh, writes, element_room: usize::MAX }
    }

    /// This view with room for `elements` more elements (the memory budget's).
    pub(crate) fn with_element_room(self, elements: usize) -> Self {
        Self { element_room: elements, ..self }
    }

    /// How many more elements refinement may add before the run's memory budget is spent
    /// (`usize::MAX` without a budget): a split adds four, so below four a method refines
    /// no further.
    pub fn element_room(&self) -> usize {
        self.element_room
    }

    /// The components this view writes.
    pub fn writes(&self) -> Components {
        self.writes
    }

    /// The same mesh for a part of this method (a schedule's inner method) that writes
    /// `components`, which must be among this view's.
    ///
    /// # Panics
    /// When `components` asks for a component this view does not write.
    pub fn narrowed(&mut self, components: Components) -> MethodMesh<'_> {
        assert!(
            (!components.direct || self.writes.direct) && (!components.indirect || self.writes.indirect),
            "{components:?} is not within {:?}",
            self.writes
        );
        MethodMesh { mesh: self.mesh, writes: components, element_room: self.element_room }
    }

    /// Sets the direct component of `vertex`.
    ///
    /// # Panics
    /// When this view does not write the direct component.
    pub fn set_direct(&mut self, vertex: VertexId, value: Estimate) {
        assert!(self.writes.direct, "a method that does not write the direct component set it");
        self.mesh.illuminance_mut()[vertex.index()].direct = value;
    }

    /// Sets the indirect component of `vertex`.
    ///
    /// # Panics
    /// When this view does not write the indirect component.
    pub fn set_indirect(&mut self, vertex: VertexId, value: Estimate) {
        assert!(self.writes.indirect, "a method that does not write the indirect component set it");
        self.mesh.illuminance_mut()[vertex.index()].indirect = value;
    }
}

impl Deref for MethodMesh<'_> {
    type Target = LightingMesh;

    fn deref(&self) -> &LightingMesh {
        self.mesh
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;
    use jnd_scene::{Scene, SurfaceMaterial, axis_aligned_box};

    use super::*;

    fn mesh() -> LightingMesh {
        let walls = SurfaceMaterial::lambertian("walls", [0.5; 3], [0.0; 3]);
        let scene = Scene::new(axis_aligned_box(Vec3::splat(-1.0), Vec3::ONE, true, 0), vec![walls], vec![], vec![]);
        LightingMesh::build(&scene, 1.0)
    }

    #[test]
    fn a_method_writes_the_components_it_declared_and_no_other() {
        let mut mesh = mesh();
        let lit = Estimate { lux: [5.0; 3], samples: 1, variance: 0.0 };
        let mut view = MethodMesh::new(&mut mesh, Components::INDIRECT);
        view.set_indirect(VertexId(3), lit);
        assert_eq!(view.illuminance()[3].indirect, lit);
        let denied = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| view.set_direct(VertexId(3), lit)));
        assert!(denied.is_err(), "an indirect-only method set the direct component");
        assert_eq!(mesh.illuminance()[3].direct, Estimate::default());
    }

    #[test]
    fn a_schedule_narrows_its_view_for_an_inner_method_but_never_widens_it() {
        let mut mesh = mesh();
        let mut both = MethodMesh::new(&mut mesh, Components::BOTH);
        assert_eq!(both.narrowed(Components::DIRECT).writes(), Components::DIRECT);
        let mut direct = MethodMesh::new(&mut mesh, Components::DIRECT);
        let widened = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            direct.narrowed(Components::BOTH);
        }));
        assert!(widened.is_err(), "a direct-only view was widened to both components");
    }
}

/// A photon tracer a schedule can compose: its work so far, its error estimate, and a
/// hand-over of its direct component to another method.
pub trait PhotonTracing: LightingMethod {
    /// Photon batches traced.
    fn batches(&self) -> u64;

    /// Rays cast so far (photon path segments).
    fn rays(&self) -> u64;

    /// The RMS error of its indirect estimate, absolute (lux) and relative; infinite before
    /// it has one.
    fn indirect_rms_error(&self) -> (f32, f32);

    /// From now on writes the indirect component only (IDEPT): another method owns the
    /// direct one.
    fn hand_over_direct(&mut self);
}

/// A deterministic direct-light method that computes the mesh's vertices one by one.
pub trait VertexDirect: LightingMethod {
    /// Computes up to `count` vertices still without their exact value; returns the shadow
    /// rays cast.
    fn compute_pending(&mut self, mesh: &LightingMesh, count: usize) -> u64;

    /// Whether every vertex of the mesh has its exact value.
    fn vertices_done(&self) -> bool;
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
    /// Time the last step took.
    pub last_step: Duration,
    /// Time the longest step took.
    pub longest_step: Duration,
    /// RMS error of the indirect illuminance over the mesh (lux); infinite until estimated.
    pub indirect_rms_error: f32,
    /// That error relative to the mean indirect illuminance.
    pub indirect_relative_error: f32,
    /// Leaf elements of the mesh.
    pub elements: usize,
    /// Whether every method is complete.
    pub complete: bool,
    /// Whether refinement was stopped short by the memory budget
    /// ([`crate::Solver::limit_elements`]).
    pub element_budget_reached: bool,
}

impl Progress {
    /// Before the first step, on a mesh of `elements` leaf elements: nothing traced, the
    /// error unknown (infinite).
    pub fn start(elements: usize) -> Self {
        Self {
            steps: 0,
            batches: 0,
            photons: 0,
            shadow_rays: 0,
            elapsed: Duration::ZERO,
            last_step: Duration::ZERO,
            longest_step: Duration::ZERO,
            indirect_rms_error: f32::INFINITY,
            indirect_relative_error: f32::INFINITY,
            elements,
            complete: false,
            element_budget_reached: false,
        }
    }
}
