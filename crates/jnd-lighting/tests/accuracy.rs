//! Time to accuracy: replicate solutions state an error that covers the true one.

use glam::Vec3;
use jnd_lighting::{LightingMesh, Method, Replicates, Sensor, SensorSettings, SolverConfig};
use jnd_scene::{Scene, SurfaceMaterial, axis_aligned_box};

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

/// `count` sensors at points of the ball of radius `r` about the origin, facing every way
/// (golden-ratio sequences, so the sets are the same on every run).
fn sensors_in_ball(count: usize, r: f32) -> Vec<Sensor> {
    (0..count)
        .map(|i| {
            let f = |k: f32| ((i as f32 + 0.5) * k).fract();
            let direction = |u: f32, v: f32| {
                let z = 1.0 - 2.0 * u;
                let phi = std::f32::consts::TAU * v;
                let s = (1.0 - z * z).sqrt();
                Vec3::new(s * phi.cos(), s * phi.sin(), z)
            };
            let position = direction(f(0.618_034), f(0.754_878)) * r * f(0.569_840).cbrt();
            Sensor { position, normal: direction(f(0.341_164), f(0.882_497)) }
        })
        .collect()
}

/// The share of `sensors` whose reading under the default method, run to 1 %, lies within
/// its stated error of `exact(sensor)`.
fn covered_share(scene: &Scene, h: f32, sensors: &[Sensor], exact: impl Fn(&Sensor) -> f32) -> f64 {
    let mesh = LightingMesh::build(scene, h);
    let config = SolverConfig::for_mesh(&mesh, 3);
    let mut replicates = Replicates::new(scene, &mesh, Method::Hybrid, config).unwrap();
    let settings = SensorSettings { gather_rays: 256, ..SensorSettings::default() };
    let run = replicates.run_to_accuracy(sensors, &settings, 0.01, |photons, _| photons < 40_000_000);
    assert!(run.reached, "1 % within the budget");
    let covered = sensors.iter().zip(&run.estimates).filter(|(s, e)| (e.reading.lux() - exact(s)).abs() <= e.lux_error);
    covered.count() as f64 / sensors.len() as f64
}

#[test]
fn the_stated_error_covers_the_analytic_answer_at_nine_sensors_in_ten() {
    // The furnace: a closed cube of ρ = 0.5 emitting L = 10 cd/m² has walls of luminance
    // L / (1 − ρ) = 20 cd/m², so a sensor anywhere inside, facing anywhere, reads 20π lux.
    let walls = axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    let furnace = Scene::new(walls, vec![SurfaceMaterial::lambertian("glowing", [0.5; 3], [10.0; 3])], vec![], vec![]);
    let mut shares = vec![covered_share(&furnace, 0.25, &sensors_in_ball(48, 0.7), |_| 20.0 * std::f32::consts::PI)];
    // The diffuse sphere of the test above: 100 lux of indirect light at every sensor, and
    // I cos θ / d² of direct light from the 100 cd at the centre.
    if let Some(path) = workspace_scene("sphere.gltf") {
        let sphere = Scene::load(&path).unwrap();
        let direct = |s: &Sensor| {
            let to = -s.position;
            100.0 * s.normal.dot(to.normalize()).max(0.0) / to.length_squared()
        };
        shares.push(covered_share(&sphere, 0.1, &sensors_in_ball(48, 0.6), |s| direct(s) + 100.0));
    }
    let share = shares.iter().sum::<f64>() / shares.len() as f64;
    eprintln!("covered: {shares:?}, {:.0} % in all", 100.0 * share);
    assert!(share >= 0.9, "the 95 % error covers the analytic answer at {:.0} % of the sensors", 100.0 * share);
}
