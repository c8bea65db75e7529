//! What photon tracing costs as a scene grows from ten thousand to a million triangles:
//! a 24 m × 24 m hall lit by 16 point lights, its triangle budget spent on finely
//! tessellated balls (about 5 000 triangles each, 0.24 m across, the objects whose
//! filter neighbourhoods once grew as the square of their triangles).
//!
//! For each size it reports, besides criterion's photons per second for a whole batch
//! (emission, tracing, bucketing and the vertex update), the set-up before the first photon
//! (the lighting mesh and the filter's neighbourhoods) and, on stderr, the neighbourhoods'
//! memory per triangle and the buckets the filter reads.

use std::f32::consts::PI;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use jnd_lighting::density::Neighbourhoods;
use jnd_lighting::{Dept, DeptConfig, LightingMesh};
use jnd_scene::{Light, Scene, SurfaceMaterial, Triangle, axis_aligned_box};

/// Side of the hall (m).
const HALL: f32 = 24.0;

/// A UV sphere of `rings × 2·rings` quads (two triangles each), facing out.
fn ball(centre: Vec3, radius: f32, rings: usize, material: u32) -> Vec<Triangle> {
    let point = |i: usize, j: usize| {
        let (theta, phi) = (PI * i as f32 / rings as f32, 2.0 * PI * j as f32 / (2 * rings) as f32);
        centre + radius * Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
    };
    (0..rings)
        .flat_map(|i| (0..2 * rings).map(move |j| (i, j)))
        .flat_map(|(i, j)| {
            let [a, b, c, d] = [point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)];
            [Triangle::flat([a, c, b], material), Triangle::flat([a, d, c], material)]
        })
        .filter(|t| t.area() > 0.0)
        .collect()
}

/// The hall with about `triangles` triangles.
fn hall(triangles: usize) -> Scene {
    let mut all = axis_aligned_box(Vec3::ZERO, Vec3::new(HALL, 3.0, HALL), true, 0);
    let per_ball = ball(Vec3::ZERO, 1.0, 50, 1).len();
    let balls = (triangles / per_ball).max(1);
    let side = (balls as f32).sqrt().ceil() as usize;
    for k in 0..balls {
        let (i, j) = (k / side, k % side);
        let at = |n: usize| (n as f32 + 0.5) / side as f32 * HALL;
        all.extend(ball(Vec3::new(at(i), 0.75, at(j)), 0.12, 50, 1));
    }
    let lights = (0..16)
        .map(|k| {
            let at = |n: usize| (n as f32 + 0.5) / 4.0 * HALL;
            Light::Point { position: Vec3::new(at(k / 4), 2.8, at(k % 4)), intensity: [600.0; 3] }
        })
        .collect();
    let materials = vec![
        SurfaceMaterial::lambertian("walls", [0.6; 3], [0.0; 3]),
        SurfaceMaterial::lambertian("balls", [0.5; 3], [0.0; 3]),
    ];
    Scene::new(all, materials, lights, Vec::new())
}

fn scale(c: &mut Criterion) {
    for triangles in [10_000, 100_000, 1_000_000] {
        let scene = hall(triangles);
        let count = scene.triangles().len();
        let element_size = LightingMesh::default_element_size(&scene);
        let mut mesh = LightingMesh::build(&scene, element_size);
        let config = DeptConfig::for_mesh(&mesh, 1);
        let neighbourhoods = Neighbourhoods::new(&mesh, config.filter.max_radius);
        eprintln!(
            "scale/{count} triangles: {} elements, {} buckets, neighbourhoods {:.1} B per triangle",
            mesh.elements().len(),
            neighbourhoods.cluster_count(),
            neighbourhoods.heap_bytes() as f64 / count as f64,
        );
        let mut group = c.benchmark_group(format!("scale/{count}"));
        group.sample_size(10).measurement_time(Duration::from_secs(10));
        group.bench_function("setup", |b| {
            b.iter(|| {
                let mesh = LightingMesh::build(&scene, element_size);
                Neighbourhoods::new(&mesh, config.filter.max_radius)
            })
        });
        group.throughput(Throughput::Elements(u64::from(config.photons_per_batch)));
        let mut dept = Dept::new(&scene, &mesh, config).unwrap();
        group.bench_function("batch", |b| b.iter(|| dept.run_batch(&mut mesh)));
        group.finish();
    }
}

criterion_group!(benches, scale);
criterion_main!(benches);
