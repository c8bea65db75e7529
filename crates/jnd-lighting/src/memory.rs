//! Memory estimates, made before the allocations they are about, so that a run over its
//! budget is refused with a message instead of aborting (or starving the machine) half-way.
//!
//! What a lighting run holds grows with three quantities, each known before it is
//! allocated:
//!
//! - **The mesh** ([`MeshPlan`]): every scene triangle is cut into `n²` elements with
//!   `n = ⌈longest edge / h⌉` (at most 1024), so the counts follow from the triangles and
//!   the element size `h` alone: `Σ n²` elements and at most `Σ (n + 1)(n + 2)/2` vertices
//!   before shared edges are welded. Each element costs [`ELEMENT_BYTES`] (the element, its
//!   two photon buckets and a batch's two bucket sums), each vertex [`VERTEX_BYTES`] (the
//!   vertex, its illuminance, its welding and labelling entries).
//! - **A photon tracer's neighbourhoods**: every vertex keeps the clusters within the
//!   density filter's largest radius `8 h`, 8 bytes each: up to about `π (8h)² / (h²/4) ≈
//!   800` of them on a large plane, as few as a surface has on a small one. The count is
//!   measured on a sample of the vertices once the clusters are known
//!   ([`crate::density::Neighbourhoods::within`]), before the lists are built.
//! - **Refinement**: each split adds four elements and about one and a half vertices (with
//!   their neighbourhoods); the solver stops splitting when the budget left is spent
//!   ([`crate::Solver::limit_elements`]), and says so in [`crate::Progress`].

use jnd_scene::Scene;

use crate::LightingError;
use crate::density::{Bucket, Neighbourhoods};
use crate::dept::BucketSum;
use crate::mesh::{Element, LightingMesh, MeshVertex, VertexIlluminance, subdivision};

/// Bytes an element costs a run: itself, its direct and indirect photon buckets, and a
/// batch's two bucket sums for it.
pub const ELEMENT_BYTES: u64 = (size_of::<Element>() + 2 * size_of::<Bucket>() + 2 * size_of::<BucketSum>()) as u64;

/// Bytes a vertex costs a run besides its neighbourhood: itself, its illuminance, and its
/// entries in the build's welding table (about 48 bytes with the table's slack) and surface
/// labelling.
pub const VERTEX_BYTES: u64 = (size_of::<MeshVertex>() + size_of::<VertexIlluminance>() + 48 + 8) as u64;

/// Vertices a split adds per element it adds, about: a split adds four elements and three
/// edge midpoints, each shared with the neighbour across its edge.
pub const VERTICES_PER_ADDED_ELEMENT: f64 = 1.5 / 4.0;

/// The mesh [`LightingMesh::build`] would make, counted without building it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MeshPlan {
    /// Elements (level 0).
    pub elements: u64,
    /// Vertices, counted before shared edges are welded (an upper bound).
    pub vertices: u64,
}

impl MeshPlan {
    /// The mesh of `scene` at element size `element_size` (m).
    pub fn of(scene: &Scene, element_size: f32) -> Self {
        scene.triangles().iter().fold(Self { elements: 0, vertices: 0 }, |plan, tri| {
            let n = u64::from(subdivision(tri, element_size));
            Self { elements: plan.elements + n * n, vertices: plan.vertices + (n + 1) * (n + 2) / 2 }
        })
    }

    /// Bytes the mesh costs a run, without a photon tracer's neighbourhoods.
    pub fn bytes(&self) -> u64 {
        self.elements.saturating_mul(ELEMENT_BYTES).saturating_add(self.vertices.saturating_mul(VERTEX_BYTES))
    }
}

/// [`LightingMesh::build`] when the mesh fits in `budget` (bytes; `None` for no limit)
/// beside the scene, counted by its [`MeshPlan`] before any element is made.
///
/// # Errors
/// [`LightingError::OverBudget`] when it would not fit.
pub fn build_within(scene: &Scene, element_size: f32, budget: Option<u64>) -> Result<LightingMesh, LightingError> {
    let plan = MeshPlan::of(scene, element_size);
    let estimate = scene_bytes(scene).saturating_add(plan.bytes());
    if let Some(budget) = budget
        && estimate > budget
    {
        return Err(LightingError::OverBudget {
            quantity: format!(
                "the lighting mesh at element size {element_size} m ({} elements, up to {} vertices)",
                plan.elements, plan.vertices
            ),
            estimate,
            budget,
        });
    }
    Ok(LightingMesh::build(scene, element_size))
}

/// Bytes a built mesh costs a run, without a photon tracer's neighbourhoods (and without
/// the scene's: [`scene_bytes`]).
pub fn mesh_bytes(mesh: &LightingMesh) -> u64 {
    mesh.elements().len() as u64 * ELEMENT_BYTES + mesh.vertices().len() as u64 * VERTEX_BYTES
}

/// Bytes each element a refinement adds costs, with the neighbourhoods of its vertices
/// (`neighbourhoods` of a photon tracer, if the run has one), counted twice: the lists grow
/// by doubling their capacity, and a split's edge midpoints are kept in a table besides.
pub fn added_element_bytes(neighbourhoods: Option<&Neighbourhoods>) -> u64 {
    let vertex = VERTEX_BYTES as f64 + 2.0 * neighbourhoods.map_or(0.0, Neighbourhoods::bytes_per_vertex);
    (ELEMENT_BYTES as f64 + VERTICES_PER_ADDED_ELEMENT * vertex).ceil() as u64
}

/// Bytes the process holds besides the lighting: its code, threads' stacks and the scene
/// (positions, normals and texture coordinates per corner and the ray-tracing tree: 466
/// bytes per triangle measured on a 10 M-triangle building, 480 with a margin).
pub fn scene_bytes(scene: &Scene) -> u64 {
    PROCESS_BYTES + scene.triangles().len() as u64 * 480
}

/// The process's own code, data and threads, about (measured: 7 to 11 MB at the start of a
/// run), with a margin.
const PROCESS_BYTES: u64 = 24 << 20;
