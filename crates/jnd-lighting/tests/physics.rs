//! Physics of the lighting mesh and DEPT against analytic answers (docs/validation.md).

use std::f32::consts::PI;

use glam::Vec3;
use jnd_image::luminance;
use jnd_lighting::density::DensityFilter;
use jnd_lighting::sensors::direct_illuminance;
use jnd_lighting::{
    Components, Dept, DeptConfig, Estimate, LightingMesh, LightingMethod, MethodMesh, PhotonTracing, RenderSettings,
    Sensor, SensorSettings, Solver, Split, StepReport, VertexId, read_sensors,
};
use jnd_scene::{Light, Scene, SurfaceMaterial, axis_aligned_box};

mod common;

/// A bundled scene, or `None` when the crate is built outside its workspace.
fn bundled(name: &str) -> Option<Scene> {
    common::workspace_scene(name).map(|path| Scene::load(&path).unwrap())
}

fn lambertian(rho: f32, emission: f32) -> SurfaceMaterial {
    SurfaceMaterial::lambertian(format!("rho {rho}"), [rho; 3], [emission; 3])
}

/// The inside of a 2 m cube centred at the origin.
fn cube(rho: f32, emission: f32, lights: Vec<Light>) -> Scene {
    let walls = axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    Scene::new(walls, vec![lambertian(rho, emission)], lights, Vec::new())
}

/// A wide filter for fields known to be smooth, so that a vertex's estimate holds
/// thousands of photons.
fn smooth_filter(target: f32, max_radius: f32, h: f32) -> DensityFilter {
    DensityFilter { target_relative_error: target, min_radius: 1.5 * h, max_radius }
}

/// DEPT on a uniform mesh of element size `h` until `photons` are traced.
fn solve<'s>(scene: &'s Scene, h: f32, photons: u64, filter: Option<DensityFilter>) -> (Dept<'s>, LightingMesh) {
    let mut mesh = LightingMesh::build(scene, h);
    let mut config = DeptConfig::for_mesh(&mesh, 11);
    if let Some(f) = filter {
        config.filter = f;
    }
    let mut dept = Dept::new(scene, &mesh, config).unwrap();
    let mut traced = 0;
    while traced < photons {
        traced += dept.run_batch(&mut mesh);
    }
    (dept, mesh)
}

/// Points on the cube's walls away from the edges, with inward normals.
fn wall_points(count: usize) -> Vec<Sensor> {
    (0..count)
        .map(|i| {
            let axis = i % 3;
            let side = if (i / 3) % 2 == 0 { -1.0 } else { 1.0 };
            let s = (i as f32 * 0.618_034).fract() * 1.6 - 0.8;
            let t = (i as f32 * 0.381_966 + 0.2).fract() * 1.6 - 0.8;
            let mut p = [0.0f32; 3];
            p[axis] = side;
            p[(axis + 1) % 3] = s;
            p[(axis + 2) % 3] = t;
            let mut n = [0.0f32; 3];
            n[axis] = -side;
            Sensor { position: Vec3::from(p), normal: Vec3::from(n) }
        })
        .collect()
}

/// Final-pass settings for a small test image, four bounces deep.
fn image_settings(
    (width, height): (usize, usize),
    samples_per_pixel: u32,
    seed: u64,
    final_gather_rays: u32,
) -> RenderSettings {
    RenderSettings { width, height, samples_per_pixel, seed, max_depth: 4, final_gather_rays, ..Default::default() }
}

#[test]
fn furnace_every_surface_reads_exitance_over_one_minus_rho() {
    // L = 10 cd/m² emitted everywhere: M = πL; E = M / (1 − ρ) with ρ = 0.5.
    let scene = cube(0.5, 10.0, Vec::new());
    let expected = PI * 10.0 / 0.5;
    let (_, mesh) = solve(&scene, 0.2, 2_000_000, Some(smooth_filter(0.01, 1.0, 0.2)));
    let mesh = &mesh;
    let worst = mesh
        .illuminance()
        .iter()
        .map(|s| ((luminance(s.direct.lux) + luminance(s.indirect.lux)) / expected - 1.0).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 0.02, "worst vertex off by {:.2} %", 100.0 * worst);
    // Sensors: exact direct (πL from the enclosure) plus the gather.
    let sensors = wall_points(20);
    for (s, r) in sensors.iter().zip(read_sensors(&scene, mesh, &sensors, &SensorSettings::default())) {
        assert!((luminance(r.direct) / (PI * 10.0) - 1.0).abs() < 0.01, "direct {:?} at {:?}", r.direct, s.position);
        assert!((r.lux() / expected - 1.0).abs() < 0.02, "{} lx at {:?}, expected {expected}", r.lux(), s.position);
    }
}

#[test]
fn the_final_gather_neither_loses_nor_double_counts_light_in_a_furnace() {
    // Every surface emits L_e = 10 cd/m² and reflects ρ = 0.5, so every surface's
    // luminance is L_e / (1 − ρ) = 20 cd/m²; a camera inside sees 20 everywhere. The
    // emission is seen directly, the first reflection comes from light sampling, the rest
    // from the gather (its near hits one bounce further).
    let scene = cube(0.5, 10.0, Vec::new());
    let (_, mesh) = solve(&scene, 0.2, 2_000_000, Some(smooth_filter(0.01, 1.0, 0.2)));
    let forward = Vec3::new(-0.5, 0.1, -1.0).normalize();
    let camera = jnd_scene::Camera {
        name: "inside".into(),
        position: Vec3::new(0.3, -0.2, 0.9),
        forward,
        up: (Vec3::Y - forward.y * forward).normalize(),
        projection: jnd_scene::Projection::Perspective { vertical_fov: 1.2 },
        aspect_ratio: None,
    };
    for rays in [0, 4] {
        let settings = image_settings((24, 24), 16, 3, rays);
        let image = jnd_lighting::render(&scene, &mesh, &camera, &settings).beauty.luminance();
        let mean = image.pixels().iter().sum::<f32>() / image.pixels().len() as f32;
        assert!((mean / 20.0 - 1.0).abs() < 0.01, "{rays} gather rays: mean {mean} cd/m², expected 20");
    }
}

/// A method of one step that triples the direct light already on the mesh.
struct TripleDirect;

impl LightingMethod for TripleDirect {
    fn name(&self) -> &'static str {
        "triple-direct"
    }
    fn writes(&self) -> Components {
        Components::DIRECT
    }
    fn step(&mut self, mesh: &mut MethodMesh<'_>) -> StepReport {
        let tripled: Vec<Estimate> =
            mesh.illuminance().iter().map(|v| Estimate { lux: v.direct.lux.map(|c| 3.0 * c), ..v.direct }).collect();
        for (v, estimate) in tripled.into_iter().enumerate() {
            mesh.set_direct(VertexId::from_index(v), estimate);
        }
        StepReport::default()
    }
    fn follow_splits(&mut self, _: &LightingMesh, _: &[Split]) {}
}

#[test]
fn the_final_gather_computes_direct_light_where_its_rays_land_instead_of_reading_the_mesh() {
    // The mesh's direct light is blurred across shadow edges; a gather that read it would
    // carry the blur into the converged image. Tripling the mesh's direct light must change
    // the illumination-map preview, and leave the gathered image bit for bit the same.
    let Some(scene) = bundled("cornell-box.gltf") else { return };
    let (_, mesh) = solve(&scene, LightingMesh::default_element_size(&scene), 100_000, None);
    let mut tripling = Solver::with_methods(&scene, mesh.clone(), vec![Box::new(TripleDirect)]).unwrap();
    tripling.step();
    let brighter = tripling.into_mesh();
    let camera = scene.camera(None).unwrap();
    let settings = image_settings((16, 16), 4, 5, 4);
    let gathered = |m: &LightingMesh| jnd_lighting::render(&scene, m, &camera, &settings).beauty;
    let preview = |m: &LightingMesh| jnd_lighting::render_preview(&scene, m, &camera, 16, 16).beauty;
    assert_ne!(preview(&mesh).pixels(), preview(&brighter).pixels(), "the preview reads the mesh's direct light");
    assert_eq!(gathered(&mesh).pixels(), gathered(&brighter).pixels());
}

#[test]
fn analytic_cube_direct_is_inverse_square_and_the_mean_balances_energy() {
    let Some(scene) = bundled("analytic-cube.gltf") else { return };
    let intensity = 100.0f32;
    for s in wall_points(20) {
        let d = s.position.length();
        let cos = s.normal.dot(-s.position / d);
        let expected = intensity * cos / (d * d);
        let e = luminance(direct_illuminance(&scene, &s, 64));
        assert!((e / expected - 1.0).abs() < 0.01, "{e} lx vs {expected} at {:?}", s.position);
    }
    // Area mean of direct + indirect: Φ / (A (1 − ρ)) with Φ = 400π lm, A = 24 m², ρ = 0.5.
    let (_, mesh) = solve(&scene, 0.125, 500_000, None);
    let mean = mesh.mean_illuminance();
    let total = luminance(mean.total());
    let expected = 400.0 * PI / (24.0 * 0.5);
    assert!((total / expected - 1.0).abs() < 0.02, "mean {total} lx, expected {expected}");
}

#[test]
fn the_exact_direct_view_is_inverse_square_at_every_pixel_whatever_the_mesh_holds() {
    // The analytic cube: a 100 cd point light at the centre, ρ = 0.5. On a mesh that holds
    // no light at all, every pixel still shows ρ I cos θ / (π d²) at the point it sees.
    let Some(scene) = bundled("analytic-cube.gltf") else { return };
    let mesh = LightingMesh::build(&scene, 0.5);
    let camera = scene.camera(None).unwrap();
    let image = jnd_lighting::render_exact_direct(&scene, &mesh, &camera, 24, 16).beauty;
    let mut seen = 0;
    for y in 0..16 {
        for x in 0..24 {
            let ray = camera.ray(x as f32 + 0.5, y as f32 + 0.5, 24, 16);
            let Some(hit) = scene.bvh().closest_hit(&ray) else { continue };
            let d = hit.point.length();
            let expected = 0.5 * 100.0 * hit.geometric_normal.dot(-hit.point / d).abs() / (PI * d * d);
            let l = luminance(image.pixels()[y * 24 + x]);
            assert!((l / expected - 1.0).abs() < 0.005, "pixel ({x}, {y}): {l} cd/m² for {expected}");
            seen += 1;
        }
    }
    assert!(seen > 300, "the camera sees the walls");
}

#[test]
fn sphere_indirect_is_uniform() {
    // ρΦ / (4πR² (1 − ρ)) = 0.5 · 400π / (4π · 0.5) = 100 lux.
    let Some(scene) = bundled("sphere.gltf") else { return };
    let expected = 100.0f32;
    let (_, mesh) = solve(&scene, 0.1, 2_000_000, Some(smooth_filter(0.01, 0.6, 0.1)));
    let mesh = &mesh;
    let triangles = scene.triangles().len() as u32;
    let mut sensors = Vec::new();
    for i in 0..10u32 {
        let t = (i * 977 + 13) % triangles;
        let e = mesh.illuminance_at(t, (0.3, 0.3));
        let indirect = luminance(e.indirect);
        assert!((indirect / expected - 1.0).abs() < 0.03, "mesh indirect {indirect} lx on triangle {t}");
        let tri = &scene.triangles()[t as usize];
        sensors.push(Sensor { position: tri.point(0.3, 0.3), normal: tri.geometric_normal() });
    }
    for r in read_sensors(&scene, mesh, &sensors, &SensorSettings::default()) {
        let indirect = luminance(r.indirect);
        assert!((indirect / expected - 1.0).abs() < 0.03, "gathered indirect {indirect} lx");
    }
}

#[test]
fn black_walls_absorb_all_the_flux_and_reflect_none() {
    let light = Light::Point { position: Vec3::new(0.2, -0.3, 0.1), intensity: [100.0; 3] };
    let scene = cube(0.0, 0.0, vec![light]);
    let (dept, mesh) = solve(&scene, 0.25, 200_000, None);
    let (direct, indirect) = dept.received_flux();
    let emitted = scene.total_flux();
    assert!((direct / emitted - 1.0).abs() < 0.01, "received {direct} of {emitted} lm");
    assert_eq!(indirect, 0.0);
    assert!(mesh.illuminance().iter().all(|s| s.indirect.lux == [0.0; 3]));
}

#[test]
fn grey_walls_absorb_what_the_light_emits() {
    // Each lumen is received 1/(1 − ρ) times in all; the walls absorb (1 − ρ) of it.
    let light = Light::Point { position: Vec3::new(0.2, -0.3, 0.1), intensity: [100.0; 3] };
    let scene = cube(0.5, 0.0, vec![light]);
    let (dept, _) = solve(&scene, 0.25, 400_000, None);
    let (direct, indirect) = dept.received_flux();
    let absorbed = 0.5 * (direct + indirect);
    let emitted = scene.total_flux();
    assert!((absorbed / emitted - 1.0).abs() < 0.01, "absorbed {absorbed} of {emitted} lm");
    // The batches' spread gives an error estimate that is small and finite.
    let (_, relative) = dept.indirect_rms_error();
    assert!(relative.is_finite() && relative < 0.2, "relative error {relative}");
}

/// A solver schedule on the Cornell box (coarse mesh, small batches) run on `threads`
/// threads until `batches` photon batches: its element count and vertex values.
fn scheduled(
    scene: &Scene,
    method: jnd_lighting::Method,
    batches: u64,
    threads: usize,
) -> (usize, Vec<jnd_lighting::VertexIlluminance>) {
    use jnd_lighting::{PhotonBudget, SolverConfig};
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mesh = LightingMesh::build(scene, 0.1);
        let mut config = SolverConfig::for_mesh(&mesh, 5);
        config.dept.photons_per_batch = 4096;
        config.ddl.max_level = 2;
        let mut solver = method.solver(scene, mesh, config).unwrap();
        solver.run::<()>(&mut PhotonBudget(batches * 4096), |_, _| std::ops::ControlFlow::Continue(())).unwrap();
        let mesh = solver.into_mesh();
        (mesh.leaves().count(), mesh.illuminance().to_vec())
    })
}

/// Every schedule gives the same bits at any thread count: photon batches draw from streams
/// per chunk, the hybrid's switch-over is driven by work rather than the clock, and DDL's and
/// SHR's passes are deterministic. By the end of the hybrid DDL owns the direct component
/// (no variance at any vertex); DDL and SHR run to completion with no variance anywhere.
#[test]
fn every_method_gives_the_same_solution_at_any_thread_count() {
    use jnd_lighting::Method;
    let Some(scene) = bundled("cornell-box.gltf") else { return };
    for method in Method::ALL {
        let batches = match method {
            Method::Hybrid => 40,
            // No photons: the budget never ends it.
            Method::DdlShr => 1 << 40,
            Method::Dept | Method::DdlIdept => 6,
        };
        let one = scheduled(&scene, method, batches, 1);
        assert!(one.0 > 500, "{method}: {} elements", one.0);
        assert_eq!(one, scheduled(&scene, method, batches, 2), "{method}");
        let exact = |f: fn(&jnd_lighting::VertexIlluminance) -> f32| one.1.iter().all(|s| f(s) == 0.0);
        match method {
            Method::Hybrid => assert!(exact(|s| s.direct.variance), "DDL owns the direct light by the end"),
            Method::DdlShr => {
                assert!(exact(|s| s.direct.variance) && exact(|s| s.indirect.variance));
                assert!(one.1.iter().any(|s| s.indirect.lux[0] > 0.0));
            }
            Method::Dept | Method::DdlIdept => {}
        }
    }
}

#[test]
fn a_pixel_traced_alone_has_the_bits_it_has_in_the_whole_image() {
    let Some(scene) = bundled("cornell-box.gltf") else { return };
    let (_, mesh) = solve(&scene, 0.1, 20_000, None);
    let camera = scene.camera(None).unwrap();
    let settings = image_settings((40, 30), 4, 5, 0);
    let whole = jnd_lighting::render(&scene, &mesh, &camera, &settings);
    let picked = [0, 17, 40 * 15 + 20, 40 * 30 - 1];
    let alone = jnd_lighting::render_pixels(&scene, &mesh, &camera, &settings, &picked);
    for (&i, p) in picked.iter().zip(&alone) {
        let (x, y) = (i % 40, i / 40);
        assert_eq!(p.beauty(), whole.beauty[(x, y)], "pixel {x},{y}");
        assert_eq!(p.depth.to_bits(), whole.depth[(x, y)].to_bits());
        assert_eq!(p.material_id, whole.material_id[(x, y)]);
    }
}

#[test]
fn a_saved_solution_loads_as_the_same_mesh_and_renders_the_same_bits() {
    use jnd_lighting::{Method, PhotonBudget, Provenance, SolverConfig};
    let Some(scene) = bundled("cornell-box.gltf") else { return };
    let mesh = LightingMesh::build(&scene, 0.1);
    let mut config = SolverConfig::for_mesh(&mesh, 5);
    config.dept.photons_per_batch = 4096;
    config.ddl.max_level = 2;
    let mut solver = Method::DdlIdept.solver(&scene, mesh, config).unwrap();
    solver.run::<()>(&mut PhotonBudget(6 * 4096), |_, _| std::ops::ControlFlow::Continue(())).unwrap();
    let mesh = solver.into_mesh();
    assert!(mesh.elements().iter().any(|e| e.level > 0), "the test needs a refined mesh");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cornell.lighting");
    let provenance = Provenance { method: "ddl+idept".into(), photons: 6 * 4096, seed: 5 };
    mesh.save(&scene, &provenance, &path).unwrap();
    let (loaded, read) = LightingMesh::load(&scene, &path).unwrap();
    assert_eq!(read, provenance);
    assert_eq!(loaded.elements(), mesh.elements());
    assert_eq!(loaded.vertices(), mesh.vertices());
    assert_eq!(loaded.illuminance(), mesh.illuminance());
    let camera = scene.camera(None).unwrap();
    let settings = image_settings((24, 24), 2, 1, 0);
    let (a, b) = (
        jnd_lighting::render(&scene, &mesh, &camera, &settings),
        jnd_lighting::render(&scene, &loaded, &camera, &settings),
    );
    assert_eq!(a.beauty, b.beauty);

    // A damaged file, a file of another scene and a file that is not one are refused, by name.
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[100] ^= 1;
    let damaged = dir.path().join("damaged.lighting");
    std::fs::write(&damaged, &bytes).unwrap();
    let err = LightingMesh::load(&scene, &damaged).unwrap_err().to_string();
    assert!(err.contains("damaged.lighting") && err.contains("checksum"), "{err}");
    let err = LightingMesh::load(&bundled("sphere.gltf").unwrap(), &path).unwrap_err().to_string();
    assert!(err.contains("another scene"), "{err}");
    let bin = common::workspace_scene("cornell-box.bin").unwrap();
    let err = LightingMesh::load(&scene, &bin).unwrap_err().to_string();
    assert!(err.contains("JNDLIGHT"), "{err}");
}

/// Stratified points on an area light: a floor seen from straight above under a square
/// lamp, rendered twice with different seeds, differs at 16 spp by well under a sixteenth
/// of what it differs by at 1 spp (the variance of independent samples falls as 1/N;
/// stratified ones, for the smooth integrand an unoccluded lamp gives, faster).
#[test]
fn points_on_area_lights_are_stratified_over_a_pixels_samples() {
    let quad = |y: f32, half: f32, material: u32, down: bool| {
        let c = [[-half, -half], [half, -half], [half, half], [-half, half]].map(|[x, z]| Vec3::new(x, y, z));
        let t = [[c[0], c[2], c[1]], [c[0], c[3], c[2]]];
        t.map(|v| jnd_scene::Triangle::flat(if down { [v[0], v[2], v[1]] } else { v }, material))
    };
    let mut triangles = quad(0.0, 5.0, 0, false).to_vec();
    triangles.extend(quad(1.0, 0.5, 1, true));
    let scene = Scene::new(triangles, vec![lambertian(0.5, 0.0), lambertian(0.0, 1000.0)], Vec::new(), Vec::new());
    let mesh = LightingMesh::build(&scene, 1.0);
    let camera = jnd_scene::Camera {
        name: "above".into(),
        position: Vec3::new(0.0, 0.9, 0.0),
        forward: Vec3::NEG_Y,
        up: Vec3::Z,
        projection: jnd_scene::Projection::Perspective { vertical_fov: 1.0 },
        aspect_ratio: None,
    };
    let variance = |spp: u32| {
        let render = |seed: u64| {
            let settings = RenderSettings { max_depth: 1, ..image_settings((24, 24), spp, seed, 0) };
            jnd_lighting::render(&scene, &mesh, &camera, &settings).direct.luminance()
        };
        let (a, b) = (render(1), render(2));
        a.pixels().iter().zip(b.pixels()).map(|(x, y)| f64::from(x - y).powi(2) / 2.0).sum::<f64>()
            / a.pixels().len() as f64
    };
    let (one, sixteen) = (variance(1), variance(16));
    assert!(sixteen < 0.5 * one / 16.0, "variance {sixteen} at 16 spp, {one} at 1 spp");
}
