//! A calculation grid under a point source: every point reads `E = I cos θ / d²`, and the
//! grid's uniformity is the closed form's.

use glam::Vec3;
use jnd_lighting::{Grid, GridSummary, LightingMesh, SensorSettings, read_sensors_with_errors};
use jnd_scene::{Bounds, Light, Scene, SurfaceMaterial, Triangle};

#[test]
fn a_square_metre_under_a_point_source_reads_the_inverse_square_law() {
    // A black floor (no reflected light) and 100 cd 1 m above the grid's plane.
    let floor = [
        Triangle::flat([Vec3::new(-2.0, 0.0, -2.0), Vec3::new(-2.0, 0.0, 2.0), Vec3::new(2.0, 0.0, 2.0)], 0),
        Triangle::flat([Vec3::new(-2.0, 0.0, -2.0), Vec3::new(2.0, 0.0, 2.0), Vec3::new(2.0, 0.0, -2.0)], 0),
    ];
    let (intensity, h) = (100.0f32, 1.0f32);
    let light = Light::Point { position: Vec3::new(0.0, 0.2 + h, 0.0), intensity: [intensity; 3] };
    let black = SurfaceMaterial::lambertian("black", [0.0; 3], [0.0; 3]);
    let scene = Scene::new(floor.to_vec(), vec![black], vec![light], vec![]);
    let area = Bounds { min: Vec3::new(-0.5, 0.0, -0.5), max: Vec3::new(0.5, 1.0, 0.5) };
    let grid = Grid::lay("plane:z=0.2".parse().unwrap(), &area, 0.0, None).unwrap();
    // EN 12464-1 for a 1 m area: cells of 0.2 m, 5 × 5 points.
    assert_eq!((grid.columns, grid.rows), (5, 5));
    let mesh = LightingMesh::build(&scene, 0.5);
    let estimates = read_sensors_with_errors(&scene, &mesh, &grid.sensors, &SensorSettings::default());
    let exact = |p: Vec3| {
        let r2 = p.x * p.x + p.z * p.z;
        f64::from(intensity * h / (h * h + r2).powf(1.5))
    };
    for (s, e) in grid.sensors.iter().zip(&estimates) {
        let (got, want) = (f64::from(e.reading.lux()), exact(s.position));
        assert!((got - want).abs() < 1e-4 * want, "at {}: {got} lx against {want}", s.position);
    }
    let summary = GridSummary::of(&estimates).unwrap();
    let values: Vec<f64> = grid.sensors.iter().map(|s| exact(s.position)).collect();
    let mean = values.iter().sum::<f64>() / 25.0;
    // The corners are the farthest points: r² = 2 · 0.4².
    let corner = f64::from(intensity) / (1.0f64 + 0.32).powf(1.5);
    assert!((summary.min - corner).abs() < 1e-4 * corner, "{} vs {corner}", summary.min);
    assert!((summary.max - f64::from(intensity)).abs() < 1e-4 * 100.0, "the centre point is under the light");
    assert!((summary.uniformity - corner / mean).abs() < 1e-4, "U0 {} vs {}", summary.uniformity, corner / mean);
    assert!((summary.diversity - corner / 100.0).abs() < 1e-4, "Ud {}", summary.diversity);
}
