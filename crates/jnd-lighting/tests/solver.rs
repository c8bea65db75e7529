//! The solver with real and mock methods: its schedule's contract, photon buckets that
//! follow a refinement, and an observer that stops or fails a run.

use std::ops::ControlFlow;

use glam::Vec3;
use jnd_lighting::{
    Components, Dept, DeptConfig, Halt, LightingError, LightingMesh, LightingMethod, Method, MethodMesh, PhotonBudget,
    Solver, SolverConfig, Split, StepReport, StopReason,
};
use jnd_scene::{Light, Scene, SurfaceMaterial, axis_aligned_box};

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
    fn step(&mut self, mesh: &mut MethodMesh<'_>) -> StepReport {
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
            let leaves: Vec<jnd_lighting::ElementId> =
                mesh.leaves().filter(|(_, e)| e.triangle < 4).map(|(id, _)| id).collect();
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

/// A solver's photon tracer estimates its vertices at its own pace, counted in photons, and
/// the run ends with every batch's estimate: its mesh is bit for bit that of a tracer
/// estimating after every batch.
#[test]
fn a_paced_estimate_ends_the_run_with_every_batchs_photons() {
    let scene = grey_cube();
    let mesh = LightingMesh::build(&scene, 0.05);
    let mut config = DeptConfig::for_mesh(&mesh, 5);
    // Batches far smaller than the mesh: the vertices are estimated every few batches.
    config.photons_per_batch = 1 << 12;
    let vertices = mesh.vertices().len() as f64;
    assert!(
        f64::from(config.photons_per_batch) < jnd_lighting::dept::PHOTONS_PER_VERTEX_ESTIMATE * vertices,
        "{vertices} vertices: the test needs batches smaller than the pace"
    );
    let batches = 7;
    let mut every = mesh.clone();
    let mut dept = Dept::new(&scene, &every, config).unwrap();
    for _ in 0..batches {
        dept.run_batch(&mut every);
    }
    let paced = Dept::new(&scene, &mesh, config).unwrap();
    let mut solver = Solver::with_methods(&scene, mesh, vec![Box::new(paced)]).unwrap();
    let mut budget = PhotonBudget(batches * u64::from(config.photons_per_batch));
    solver.run(&mut budget, |_, _| ControlFlow::<Halt<()>>::Continue(())).unwrap();
    assert_eq!(solver.progress().batches, batches);
    assert_eq!(solver.mesh().illuminance(), every.illuminance());
}
