//! Scenes exported by Blender's glTF exporter (Blender 3.4.1, exporter 3.4.50), built and
//! exported by `tests/data/blender/make_fixtures.py`, read as Blender meant them: every
//! light's intensity and lumens under both lighting modes, the emissive luminaire that stands
//! in for the area light the exporter drops, and the camera (see `docs/blender.md`).

use std::f32::consts::PI;
use std::path::PathBuf;

use glam::Vec3;
use jnd_image::luminance;
use jnd_scene::{Light, Scene};
use serde_json::Value;

/// Blender's luminous efficacy in its "Standard" mode: 683 lm/W.
const WATTS_TO_LUMENS: f32 = 683.0;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/blender").join(name)
}

fn expected() -> Value {
    serde_json::from_str(&std::fs::read_to_string(fixture("expected.json")).unwrap()).unwrap()
}

/// Blender's Z-up coordinates in glTF's Y-up frame: (x, y, z) → (x, z, −y).
fn y_up(v: &Value) -> Vec3 {
    let c = |k: usize| v[k].as_f64().unwrap() as f32;
    Vec3::new(c(0), c(2), -c(1))
}

fn f(v: &Value) -> f32 {
    v.as_f64().unwrap() as f32
}

fn close(a: f32, b: f32, relative: f32) -> bool {
    (a - b).abs() <= relative * b.abs().max(1e-6)
}

fn near(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-4
}

/// The lights and camera of a file exported with `export_lights` and `export_cameras`,
/// `efficacy` lumens per Blender watt (1 in "Unitless", 683 in "Standard").
fn check_exported_scene(scene: &Scene, efficacy: f32) {
    let e = expected();
    let lights = scene.lights();
    let point = lights.iter().find_map(|l| match l {
        Light::Point { position, intensity } => Some((*position, *intensity)),
        _ => None,
    });
    let (position, intensity) = point.expect("the point light");
    assert!(near(position, y_up(&e["point"]["location"])), "point light at {position}");
    let lumens = lights.iter().find(|l| matches!(l, Light::Point { .. })).unwrap().flux().unwrap() as f32;
    // A Blender point light of P watts emits P lumens ("Unitless") or 683 P ("Standard").
    let watts = f(&e["point"]["watts"]);
    assert!(close(lumens, efficacy * watts, 1e-5), "point light: {lumens} lm from {watts} W");
    assert!(close(luminance(intensity), efficacy * watts / (4.0 * PI), 1e-5));

    let spot = lights.iter().find_map(|l| match l {
        Light::Spot { position, direction, intensity, cos_inner, cos_outer } => {
            Some((*position, *direction, *intensity, *cos_inner, *cos_outer))
        }
        _ => None,
    });
    let (position, direction, intensity, cos_inner, cos_outer) = spot.expect("the spot light");
    assert!(near(position, y_up(&e["spot"]["location"])));
    assert!(near(direction, Vec3::NEG_Y), "an unrotated Blender spot shines down, not {direction}");
    // Blender gives a spot's power as if it were a point light: the axis intensity is P/4π.
    let watts = f(&e["spot"]["watts"]);
    assert!(close(luminance(intensity), efficacy * watts / (4.0 * PI), 1e-5));
    let half_angle = 0.5 * f(&e["spot"]["spot_size_rad"]);
    assert!(close(cos_outer, half_angle.cos(), 1e-6));
    assert!(close(cos_inner, (half_angle * (1.0 - f(&e["spot"]["spot_blend"]))).cos(), 1e-6));

    let sun = lights.iter().find_map(|l| match l {
        Light::Directional { direction, illuminance } => Some((*direction, *illuminance)),
        _ => None,
    });
    let (direction, illuminance) = sun.expect("the sun");
    let tilt = f(&e["sun"]["rotation_x_rad"]);
    // Blender's sun shines down its local −Z, here turned about X by `tilt`.
    assert!(near(direction, y_up(&serde_json::json!([0.0, tilt.sin(), -tilt.cos()]))), "sun travels {direction}");
    // A strength in W/m² becomes lux one for one ("Unitless") or times 683 ("Standard").
    assert!(close(luminance(illuminance), efficacy * f(&e["sun"]["strength_w_per_m2"]), 1e-5));

    let camera = scene.camera(Some("Camera")).expect("the camera");
    assert!(near(camera.position, y_up(&e["camera"]["location"])));
    assert!(near(camera.forward, Vec3::NEG_Z), "the camera looks along Blender's +Y");
    let [w, h] = [0, 1].map(|k| f(&e["camera"]["resolution"][k]));
    let horizontal_half = (0.5 * f(&e["camera"]["sensor_width_mm"]) / f(&e["camera"]["lens_mm"])).atan();
    let vertical_fov = 2.0 * (horizontal_half.tan() * h / w).atan();
    let jnd_scene::Projection::Perspective { vertical_fov: fov } = camera.projection else {
        panic!("a perspective camera")
    };
    assert!(close(fov, vertical_fov, 1e-5), "vertical field of view {fov}");
    assert!(close(camera.aspect_ratio.unwrap(), w / h, 1e-5));
}

/// The exporter drops area lights; the emissive panel that replaces one is an area light to
/// jnd, its emission strength read as luminance (cd/m²) in every mode.
fn check_luminaire(scene: &Scene) {
    let e = expected();
    assert!(scene.lights().iter().all(|l| !matches!(l, Light::Goniometric { .. })));
    let panel: Vec<&Light> = scene.lights().iter().filter(|l| matches!(l, Light::Area { .. })).collect();
    assert_eq!(panel.len(), 2, "the luminaire's two triangles, and nothing of Blender's area light");
    let side = f(&e["luminaire"]["side_m"]);
    let strength = f(&e["luminaire"]["emission_strength"]);
    let lumens: f64 = panel.iter().map(|l| l.flux().unwrap()).sum();
    // A one-sided Lambertian emitter: Φ = π L A.
    assert!(close(lumens as f32, PI * strength * side * side, 1e-5), "luminaire: {lumens} lm");
    for light in panel {
        let Light::Area { vertices, luminance: l, .. } = light else { unreachable!() };
        let normal = (vertices[1] - vertices[0]).cross(vertices[2] - vertices[0]).normalize();
        assert!(near(normal, Vec3::NEG_Y), "the luminaire faces the floor, not {normal}");
        assert!(close(luminance(*l), strength, 1e-5));
        let centre = (vertices[0] + vertices[1] + vertices[2]) / 3.0;
        assert!((centre.y - y_up(&e["luminaire"]["location"]).y).abs() < 1e-4);
    }
}

#[test]
fn unitless_lighting_mode_exports_watts_as_lumens() {
    let scene = Scene::load(&fixture("room-unitless.gltf")).unwrap();
    check_exported_scene(&scene, 1.0);
    check_luminaire(&scene);
}

#[test]
fn standard_lighting_mode_exports_683_lumens_per_watt() {
    let scene = Scene::load(&fixture("room-standard.glb")).unwrap();
    check_exported_scene(&scene, WATTS_TO_LUMENS);
    // Emission strength is written as it is in either mode.
    check_luminaire(&scene);
}

#[test]
fn the_exporters_defaults_drop_lamps_and_camera() {
    let scene = Scene::load(&fixture("room-defaults.glb")).unwrap();
    assert!(scene.cameras().is_empty());
    assert!(scene.lights().iter().all(|l| matches!(l, Light::Area { .. })), "only the emissive panel is left");
    check_luminaire(&scene);
    let unitless = Scene::load(&fixture("room-unitless.gltf")).unwrap();
    assert_eq!(scene.triangles().len(), unitless.triangles().len(), "the same geometry");
}
