//! The memory budget: the mesh is counted before it is built, a photon tracer's
//! neighbourhoods are refused before they are allocated when they would not fit, and
//! refinement stops at the elements the budget allows.

use std::ops::ControlFlow;

use glam::Vec3;
use jnd_lighting::density::Neighbourhoods;
use jnd_lighting::memory::{MeshPlan, added_element_bytes, mesh_bytes, scene_bytes};
use jnd_lighting::{LightingError, LightingMesh, Method, PhotonBudget, SolverConfig};
use jnd_scene::{Light, Scene, SurfaceMaterial, axis_aligned_box};

/// A closed grey cube of side 2 m around a 100 cd point light.
fn grey_cube() -> Scene {
    let walls = axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    let grey = SurfaceMaterial::lambertian("grey", [0.5; 3], [0.0; 3]);
    Scene::new(
        walls,
        vec![grey],
        vec![Light::Point { position: Vec3::new(0.2, 0.5, -0.1), intensity: [100.0; 3] }],
        Vec::new(),
    )
}

#[test]
fn the_plan_counts_the_elements_build_makes_and_bounds_its_vertices() {
    let scene = grey_cube();
    for h in [0.5, 0.13, 0.04] {
        let plan = MeshPlan::of(&scene, h);
        let mesh = LightingMesh::build(&scene, h);
        assert_eq!(plan.elements, mesh.elements().len() as u64, "h = {h}");
        let vertices = mesh.vertices().len() as u64;
        // Welding shares the cube's edges between its faces: fewer, but not many fewer.
        assert!(plan.vertices >= vertices && plan.vertices < 2 * vertices, "h = {h}: {plan:?}, {vertices} built");
        assert_eq!(plan.bytes(), mesh_bytes(&mesh) + (plan.vertices - vertices) * jnd_lighting::memory::VERTEX_BYTES);
    }
}

#[test]
fn neighbourhoods_are_refused_before_they_are_built_and_their_estimate_is_close() {
    let scene = grey_cube();
    let mesh = LightingMesh::build(&scene, 0.05);
    let radius = SolverConfig::for_mesh(&mesh, 1).dept.filter.max_radius;
    let built = Neighbourhoods::new(&mesh, radius).heap_bytes() as u64;
    let held = 1 << 20;
    // The estimate is no less than 0.9 of what the lists take, and no more than 4 times
    // (a chunk's found lists are alive while they are copied in).
    match Neighbourhoods::within(&mesh, radius, Some(held + built * 9 / 10), held) {
        Err(LightingError::OverBudget { estimate, budget, quantity }) => {
            assert!(estimate > budget && quantity.contains("neighbourhoods"), "{quantity}");
        }
        other => panic!("expected a refusal, got {:?}", other.map(|n| n.heap_bytes())),
    }
    let within = Neighbourhoods::within(&mesh, radius, Some(held + 4 * built), held).expect("within four times");
    assert_eq!(within.heap_bytes() as u64, built, "the same lists as without a budget");
}

#[test]
fn refinement_stops_at_the_budget_and_a_budget_below_the_scene_is_refused() {
    let scene = grey_cube();
    let run = |budget: Option<u64>| {
        let mesh = LightingMesh::build(&scene, 0.25);
        let mut config = SolverConfig::for_mesh(&mesh, 2);
        config.dept.photons_per_batch = 1 << 14;
        config.memory_budget = budget;
        let mut solver = Method::DdlIdept.solver(&scene, mesh, config)?;
        solver.run::<()>(&mut PhotonBudget(40 << 14), |_, _| ControlFlow::Continue(())).unwrap();
        Ok::<_, LightingError>((solver.mesh().elements().len(), solver.progress()))
    };
    let (free, progress) = run(None).unwrap();
    assert!(!progress.element_budget_reached);
    // Room for the neighbourhoods as estimated (four times their lists, at most) and for a
    // tenth of the refinement the free run made.
    let mesh = LightingMesh::build(&scene, 0.25);
    let neighbourhoods = Neighbourhoods::new(&mesh, SolverConfig::for_mesh(&mesh, 2).dept.filter.max_radius);
    let refinement = (free - mesh.elements().len()) as u64 / 10 * added_element_bytes(Some(&neighbourhoods));
    let budget = scene_bytes(&scene) + mesh_bytes(&mesh) + 4 * neighbourhoods.heap_bytes() as u64 + refinement;
    let (capped, progress) = run(Some(budget)).unwrap();
    assert!(progress.element_budget_reached, "{progress:?}");
    assert!(capped < free, "{capped} elements under the budget, {free} without");
    assert!(run(Some(1 << 20)).is_err(), "a budget below the scene's own is refused");
}
