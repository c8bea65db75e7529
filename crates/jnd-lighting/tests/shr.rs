//! Hierarchical radiosity (SHR) run by the solver: energy balance, a furnace, and where
//! receivers are refined.

use glam::Vec3;
use jnd_image::luminance;
use jnd_lighting::{LightingMesh, Shr, ShrConfig, Solver};
use jnd_scene::{Light, Scene, SurfaceMaterial, axis_aligned_box};

fn scene(emission: f32, lights: Vec<Light>, with_block: bool) -> Scene {
    let walls = SurfaceMaterial::lambertian("walls", [0.5; 3], [emission; 3]);
    let mut triangles = axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    if with_block {
        triangles.extend(axis_aligned_box(Vec3::new(-0.5, -1.0, -0.5), Vec3::new(0.3, 0.2, 0.4), false, 0));
    }
    Scene::new(triangles, vec![walls], lights, vec![])
}

fn solve(scene: &Scene, h: f32, max_level: u8) -> LightingMesh {
    let mesh = LightingMesh::build(scene, h);
    let config = ShrConfig { max_level, ..ShrConfig::for_element_size(h) };
    let shr = Shr::new(scene, &mesh, config);
    let mut solver = Solver::with_methods(scene, mesh, vec![Box::new(shr)]).unwrap();
    while !solver.step().complete {}
    solver.into_mesh()
}

/// Energy balance of a closed grey enclosure (a cube with a block standing in it): the
/// mean indirect illuminance is `Φ ρ / (A (1 − ρ))` whatever the form factors and the
/// shadows, with receivers refined or not.
#[test]
fn a_closed_enclosure_balances_its_energy() {
    let light = Light::Point { position: Vec3::new(0.1, 0.6, -0.3), intensity: [100.0; 3] };
    let scene = scene(0.0, vec![light], true);
    for level in [0, 1] {
        let mesh = solve(&scene, 0.1, level);
        let area: f32 = mesh.leaves().map(|(_, e)| e.area).sum();
        let mean = luminance(mesh.mean_illuminance().indirect);
        let expected = 400.0 * std::f32::consts::PI * 0.5 / (area * 0.5);
        assert!((mean / expected - 1.0).abs() < 0.005, "level {level}: mean indirect {mean} lx, expected {expected}");
    }
}

/// A furnace: every wall emits L and reflects ρ, so every point reads `π L / (1 − ρ)`
/// in all, `π L ρ / (1 − ρ)` of it indirect, at the vertices in the corners too.
#[test]
fn a_furnace_is_uniform() {
    let mesh = solve(&scene(10.0, vec![], false), 0.25, 0);
    let expected = std::f32::consts::PI * 10.0;
    let worst =
        mesh.illuminance().iter().map(|s| (luminance(s.indirect.lux) / expected - 1.0).abs()).fold(0.0f32, f32::max);
    assert!(worst < 0.02, "indirect off by up to {:.2} %", 100.0 * worst);
}

/// Receivers are refined where a shot varies across an element (towards the room's
/// edges, where the walls meet), not in the middle of the walls, and the vertices it
/// makes keep the field continuous with their neighbours.
#[test]
fn receivers_are_refined_where_the_transfer_varies() {
    let light = Light::Point { position: Vec3::new(0.0, 0.0, 0.0), intensity: [100.0; 3] };
    let mesh = solve(&scene(0.0, vec![light], false), 0.25, 1);
    let (mut near_edges, mut central) = (0, 0);
    for (id, _) in mesh.leaves().filter(|(_, e)| e.level == 1) {
        let c = mesh.centroid(id);
        // The second largest coordinate says how close to an edge of its wall it is.
        let mut sorted = [c.x.abs(), c.y.abs(), c.z.abs()];
        sorted.sort_by(f32::total_cmp);
        if sorted[1] > 0.75 {
            near_edges += 1;
        } else if sorted[1] < 0.5 {
            central += 1;
        }
    }
    assert!(near_edges > 0, "nothing refined near the edges");
    assert!(central * 10 < near_edges, "{central} refined in the walls' middles, {near_edges} near edges");
}
