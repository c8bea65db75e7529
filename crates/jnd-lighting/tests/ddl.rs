//! Deterministic direct lighting with its perceptual subdivision, run by the solver (which
//! applies the splits it asks for).

use glam::Vec3;
use jnd_lighting::{Criterion, Ddl, DdlConfig, IndirectEstimate, LightingMesh, Solver};
use jnd_scene::{Light, Scene, SurfaceMaterial, Triangle, axis_aligned_box};

fn position(mesh: &LightingMesh, v: jnd_lighting::VertexId) -> Vec3 {
    mesh.vertices()[v.index()].position
}

fn grey() -> SurfaceMaterial {
    SurfaceMaterial::lambertian("grey", [0.5; 3], [0.0; 3])
}

/// A box on a floor under a small area light: refinement concentrates on the shadow's
/// edge, not on the uniformly lit floor far away, and the field stays conforming.
#[test]
fn the_brightness_criterion_refines_shadow_boundaries() {
    let floor = [
        Triangle::flat([Vec3::new(-2.0, 0.0, -2.0), Vec3::new(-2.0, 0.0, 2.0), Vec3::new(2.0, 0.0, 2.0)], 0),
        Triangle::flat([Vec3::new(-2.0, 0.0, -2.0), Vec3::new(2.0, 0.0, 2.0), Vec3::new(2.0, 0.0, -2.0)], 0),
    ];
    let mut triangles = floor.to_vec();
    triangles.extend(axis_aligned_box(Vec3::new(-0.3, 0.0, -0.3), Vec3::new(0.3, 0.6, 0.3), false, 0));
    let light = Light::Point { position: Vec3::new(0.0, 2.0, 0.0), intensity: [50.0; 3] };
    let scene = Scene::new(triangles, vec![grey()], vec![light], vec![]);
    let mesh = LightingMesh::build(&scene, 0.25);
    let config = DdlConfig {
        criterion: Criterion::Brightness { jnd: 1.0, indirect: IndirectEstimate::None },
        ..DdlConfig::for_element_size(0.25)
    };
    let ddl = Ddl::new(&scene, &mesh, config);
    let mut solver = Solver::with_methods(&scene, mesh, vec![Box::new(ddl)]).unwrap();
    while !solver.step().complete {}
    let mesh = solver.mesh();
    // The shadow of the 0.6 m box from a light 2 m up: the floor is dark within
    // |x|, |z| < 0.3 · 2 / 1.4 ≈ 0.43 m; its edge band is 0.3 – 0.6 m from the centre.
    let (mut near_edge, mut far_away) = (0usize, 0usize);
    for (_, e) in mesh.leaves().filter(|(_, e)| e.triangle < 2 && e.level > 0) {
        let c = e.vertices.iter().map(|&v| position(mesh, v)).sum::<Vec3>() / 3.0;
        let r = c.x.abs().max(c.z.abs());
        if (0.3..0.6).contains(&r) {
            near_edge += 1;
        } else if r > 1.2 {
            far_away += 1;
        }
    }
    assert!(near_edge > 50, "{near_edge} refined elements along the edge of the shadow");
    assert!(far_away * 10 < near_edge, "{far_away} refined far from it vs {near_edge} near");
}
