//! The analytic scenes crossed with every method of [`Method::ALL`]: each schedule must get
//! the physics right on its own, not only the photon tracer the other tests exercise.
//!
//! | case | answer (ρ = 0.5 everywhere) |
//! |---|---|
//! | furnace: a closed cube emitting L = 10 cd/m² | `E = π L / (1 − ρ)` at every point |
//! | cube energy: a 100 cd point light at the centre | area mean `Φ / (A (1 − ρ))`, Φ = 400π lm, A = 24 m² |
//! | sphere: R = 1 m, the light at the centre | indirect `Φ ρ / (4π R² (1 − ρ))` = 100 lx, uniform |
//! | mirror hemisphere: closed by a perfect mirror | indirect `2 Φ ρ / (4π R² (1 − ρ))` = 200 lx on the diffuse part |
//!
//! A method that states a [`Method::limitation`] for a scene (SHR with a mirror) is held to
//! saying so (a test below), not to the answer.
//!
//! Tolerances (1 % for the means of total illuminance, 1.5 % for the indirect) cover the
//! photon noise of a few hundred thousand photons on meshes of 0.1–0.25 m and the linear
//! field's error between vertices; every method lands within 0.6 %. The furnace caught DDL
//! lighting the vertices on a room's concave edges with half the light of their elements (the
//! wall beside them lies in their plane): 2.0 % low before they were lit from just inside.

use std::f32::consts::PI;
use std::ops::ControlFlow;

use glam::Vec3;
use jnd_image::luminance;
use jnd_lighting::{LightingMesh, Method, PhotonBudget, SolverConfig};
use jnd_scene::{Material, Scene, SurfaceMaterial, axis_aligned_box};

mod common;

/// `method`'s solution of `scene` on a mesh of element size `h` after `photons` photons
/// (a deterministic schedule runs to completion), refinement kept to one level.
fn solved(scene: &Scene, method: Method, h: f32, photons: u64) -> LightingMesh {
    let mesh = LightingMesh::build(scene, h);
    let mut config = SolverConfig::for_mesh(&mesh, 7);
    config.ddl.max_level = 1;
    let mut solver = method.solver(scene, mesh, config).unwrap();
    solver.run::<()>(&mut PhotonBudget(photons), |_, _| ControlFlow::Continue(())).unwrap();
    solver.into_mesh()
}

fn bundled(name: &str) -> Option<Scene> {
    common::workspace_scene(name).map(|path| Scene::load(&path).unwrap())
}

/// The relative error of `value` against `expected`, as a message when above `tolerance`.
fn within(what: &str, value: f32, expected: f32, tolerance: f32) -> Result<(), String> {
    let error = (value / expected - 1.0).abs();
    if error <= tolerance {
        Ok(())
    } else {
        Err(format!("{what}: {value:.2} lx for {expected:.2} ({:.1} % > {:.1} %)", 100.0 * error, 100.0 * tolerance))
    }
}

/// The mean indirect illuminance at the centroids of the Lambertian triangles of `scene`.
fn mean_indirect_on_diffuse(scene: &Scene, mesh: &LightingMesh) -> f32 {
    let diffuse: Vec<u32> = (0..scene.triangles().len() as u32)
        .filter(|&t| matches!(scene.material_of(t).material, Material::Lambertian { .. }))
        .collect();
    diffuse.iter().map(|&t| luminance(mesh.illuminance_at(t, (1.0 / 3.0, 1.0 / 3.0)).indirect)).sum::<f32>()
        / diffuse.len() as f32
}

fn furnace(method: Method) -> Result<(), String> {
    let walls = axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    let glowing = SurfaceMaterial::lambertian("glowing", [0.5; 3], [10.0; 3]);
    let scene = Scene::new(walls, vec![glowing], Vec::new(), Vec::new());
    let mesh = solved(&scene, method, 0.25, 400_000);
    within("mean total", luminance(mesh.mean_illuminance().total()), PI * 10.0 / 0.5, 0.01)
}

fn cube_energy(method: Method) -> Result<(), String> {
    let Some(scene) = bundled("analytic-cube.gltf") else { return Ok(()) };
    let mesh = solved(&scene, method, 0.125, 400_000);
    within("mean total", luminance(mesh.mean_illuminance().total()), 400.0 * PI / (24.0 * 0.5), 0.01)
}

fn sphere(method: Method) -> Result<(), String> {
    let Some(scene) = bundled("sphere.gltf") else { return Ok(()) };
    let mesh = solved(&scene, method, 0.1, 400_000);
    within("mean indirect", mean_indirect_on_diffuse(&scene, &mesh), 100.0, 0.015)
}

fn mirror_hemisphere(method: Method) -> Result<(), String> {
    let Some(scene) = bundled("mirror-hemisphere.gltf") else { return Ok(()) };
    // A method that cannot carry the mirror's light must say so rather than answer.
    if method.limitation(&scene).is_some() {
        return Ok(());
    }
    let mesh = solved(&scene, method, 0.1, 400_000);
    within("mean indirect", mean_indirect_on_diffuse(&scene, &mesh), 200.0, 0.015)
}

/// A case: its answer for a method's solution, or what is wrong with it.
type Case = fn(Method) -> Result<(), String>;

#[test]
fn every_method_passes_every_analytic_case() {
    let cases: [(&str, Case); 4] = [
        ("furnace", furnace),
        ("cube energy", cube_energy),
        ("sphere", sphere),
        ("mirror hemisphere", mirror_hemisphere),
    ];
    let failures: Vec<String> = cases
        .iter()
        .flat_map(|(name, case)| Method::ALL.map(|m| case(m).map_err(|e| format!("{name} × {m}: {e}"))))
        .filter_map(Result::err)
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
}

/// SHR carries no light through mirrors: `ddl+shr` says so for the mirror scenes, and no
/// other method claims a limitation there.
#[test]
fn only_ddl_shr_declares_that_mirrors_absorb() {
    let Some(mirror) = bundled("mirror-hemisphere.gltf") else { return };
    let Some(diffuse) = bundled("analytic-cube.gltf") else { return };
    for m in Method::ALL {
        assert_eq!(m.limitation(&mirror).is_some(), m == Method::DdlShr, "{m}");
        assert_eq!(m.limitation(&diffuse), None, "{m}");
    }
}
