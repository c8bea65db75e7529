//! Time to accuracy: replicate solutions state an error that covers the true one.

use glam::Vec3;
use jnd_lighting::{LightingMesh, Method, Replicates, Sensor, SensorSettings, SolverConfig};
use jnd_scene::Scene;

mod common;
use common::workspace_scene;

#[test]
fn the_stated_error_covers_the_true_error_in_a_diffuse_sphere() {
    // Inside a diffuse sphere (R = 1 m, ρ = 0.5, 100 cd at the centre) every wall point has
    // E_d = 100 lux and E_i = Φ ρ / (4π R² (1 − ρ)) = 100 lux, so its luminance is
    // ρ · 200 / π and a sensor anywhere inside, facing anywhere, gathers E_i = 100 lux.
    let Some(path) = workspace_scene("sphere.gltf") else { return };
    let scene = Scene::load(&path).unwrap();
    let sensors: Vec<Sensor> = [
        (Vec3::new(0.3, -0.2, 0.1), Vec3::Y),
        (Vec3::new(-0.4, 0.3, 0.2), Vec3::X),
        (Vec3::new(0.0, 0.5, -0.3), Vec3::new(0.3, -1.0, 0.2).normalize()),
        (Vec3::new(0.2, 0.1, 0.6), Vec3::NEG_Z),
    ]
    .into_iter()
    .map(|(position, normal)| Sensor { position, normal })
    .collect();
    let mesh = LightingMesh::build(&scene, 0.1);
    let config = SolverConfig::for_mesh(&mesh, 5);
    let mut replicates = Replicates::new(&scene, &mesh, Method::Dept, config).unwrap();
    let settings = SensorSettings { gather_rays: 256, ..SensorSettings::default() };
    let target = 0.01;
    let run = replicates.run_to_accuracy(&sensors, &settings, target, |photons, _| photons < 40_000_000);
    assert!(run.reached, "1 % was reached within the budget: {:?}", run.estimates);
    for (s, e) in sensors.iter().zip(&run.estimates) {
        let indirect = jnd_image::luminance(e.reading.indirect);
        // Facets sit up to 5 · 10⁻⁴ R inside the sphere: their direct light is up to 0.1 %
        // higher than on the sphere and their area 0.1 % smaller, so the faceted enclosure's
        // indirect light lies up to about 0.25 % above the sphere's.
        let bias = 0.0025 * 100.0;
        assert!(e.lux_error <= target * e.reading.lux(), "{:?}: the target holds", s.position);
        assert!(
            (indirect - 100.0).abs() <= e.lux_error + bias,
            "{:?}: indirect {indirect} lux ± {} (95 %), exact 100",
            s.position,
            e.lux_error
        );
    }
}
