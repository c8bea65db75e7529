//! Rays per second for closest-hit and shadow queries, coherent (camera) and incoherent
//! (cosine-distributed from surface points), and BVH build time, on the bundled scenes.
//!
//! `cargo bench -p jnd-scene --bench rays`

use std::path::Path;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use jnd_scene::sampling::cosine_hemisphere;
use jnd_scene::{Ray, Scene};
use rand::{RngExt, SeedableRng};

const RAYS: usize = 1 << 16;

fn load(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(name);
    Scene::load(&path).expect("bundled scene")
}

fn camera_rays(scene: &Scene) -> Vec<Ray> {
    let camera = scene.camera(None).expect("a camera");
    let n = (RAYS as f64).sqrt() as usize;
    (0..n * n).map(|i| camera.ray((i % n) as f32 + 0.5, (i / n) as f32 + 0.5, n, n)).collect()
}

/// Rays leaving random surface points in cosine-distributed directions.
fn diffuse_rays(scene: &Scene) -> Vec<Ray> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
    let tris = scene.triangles();
    (0..RAYS)
        .map(|_| {
            let t = &tris[rng.random_range(0..tris.len())];
            let p = t.sample_uniform(rng.random(), rng.random());
            let n = t.geometric_normal();
            let mut r = Ray::new(p + scene.bvh().epsilon() * n, cosine_hemisphere(n, rng.random(), rng.random()));
            r.t_min = scene.bvh().epsilon();
            r
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("rays");
    group.throughput(Throughput::Elements(RAYS as u64));
    for name in ["cornell-box.gltf", "theater.gltf"] {
        let scene = load(name);
        for (kind, rays) in [("coherent", camera_rays(&scene)), ("incoherent", diffuse_rays(&scene))] {
            group.bench_function(BenchmarkId::new(format!("closest-hit/{kind}"), name), |b| {
                b.iter(|| rays.iter().filter(|r| scene.bvh().closest_hit(r).is_some()).count())
            });
            let segments: Vec<_> = rays.iter().map(|r| (r.origin, r.direction, r.origin + 0.3 * r.direction)).collect();
            group.bench_function(BenchmarkId::new(format!("shadow/{kind}"), name), |b| {
                b.iter(|| segments.iter().filter(|&&(a, n, p)| scene.bvh().occluded(a, n, p)).count())
            });
        }
    }
    group.finish();
    let theater = load("theater.gltf");
    let mut build = c.benchmark_group("bvh-build");
    build.sample_size(20);
    build.bench_function("theater.gltf", |b| b.iter(|| jnd_scene::Bvh::build(theater.triangles())));
    build.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
