//! Photon tracing and final-pass throughput on the bundled Cornell box and furnished room:
//! photons per second (a whole batch: emission, tracing, bucketing and the vertex update)
//! and camera samples per second (direct light by shadow rays, indirect from the mesh);
//! and what a run costs before its first photon on the furnished room and the theatre: the
//! lighting mesh and every vertex's neighbourhood for density estimation.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use jnd_lighting::density::Neighbourhoods;
use jnd_lighting::{Dept, DeptConfig, LightingMesh, PhotonTracing, RenderSettings, render};
use jnd_scene::Scene;

fn scene(name: &str) -> Scene {
    Scene::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(name)).unwrap()
}

fn bench(c: &mut Criterion) {
    for name in ["cornell-box.gltf", "point-room.gltf"] {
        let scene = scene(name);
        let mut mesh = LightingMesh::build(&scene, LightingMesh::default_element_size(&scene));
        let mut config = DeptConfig::for_mesh(&mesh, 1);
        config.photons_per_batch = 1 << 16;

        let mut group = c.benchmark_group(format!("dept/{name}"));
        group.throughput(Throughput::Elements(u64::from(config.photons_per_batch)));
        group.sample_size(10).measurement_time(Duration::from_secs(8));
        let mut dept = Dept::new(&scene, &mesh, config).unwrap();
        group.bench_function("batch", |b| b.iter(|| dept.run_batch(&mut mesh)));
        group.finish();

        // The final pass over a converged-enough mesh.
        while dept.batches() < 16 {
            dept.run_batch(&mut mesh);
        }
        let camera = scene.camera(None).unwrap();
        let settings = RenderSettings { width: 128, height: 128, samples_per_pixel: 4, ..RenderSettings::default() };
        let mut group = c.benchmark_group(format!("final_pass/{name}"));
        group.throughput(Throughput::Elements((settings.width * settings.height) as u64 * 4));
        group.sample_size(10).measurement_time(Duration::from_secs(8));
        group.bench_function("render", |b| b.iter(|| render(&scene, &mesh, &camera, &settings)));
        group.finish();
    }
}

fn setup(c: &mut Criterion) {
    for name in ["point-room.gltf", "theater.gltf"] {
        let scene = scene(name);
        let element_size = LightingMesh::default_element_size(&scene);
        let mesh = LightingMesh::build(&scene, element_size);
        let radius = DeptConfig::for_mesh(&mesh, 1).filter.max_radius;
        let mut group = c.benchmark_group(format!("setup/{name}"));
        group.sample_size(10).measurement_time(Duration::from_secs(8));
        group.bench_function("mesh", |b| b.iter(|| LightingMesh::build(&scene, element_size)));
        group.bench_function("neighbourhoods", |b| b.iter(|| Neighbourhoods::new(&mesh, radius)));
        group.finish();
    }
}

criterion_group!(benches, bench, setup);
criterion_main!(benches);
