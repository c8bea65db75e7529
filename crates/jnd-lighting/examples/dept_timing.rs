//! Where a DEPT batch spends its time on a bundled scene: tracing, or the vertex update.
//!
//! `cargo run --release -p jnd-lighting --example dept_timing -- scenes/point-room.gltf`

use std::path::PathBuf;
use std::time::Instant;

use jnd_lighting::{Dept, DeptConfig, LightingMesh, PhotonTracing};
use jnd_scene::Scene;

fn main() {
    let path = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "scenes/cornell-box.gltf".into()));
    let scene = Scene::load(&path).expect("a scene");
    let t = Instant::now();
    let mut mesh = LightingMesh::build(&scene, LightingMesh::default_element_size(&scene));
    println!(
        "mesh: {} vertices, {} elements in {:.3} s",
        mesh.vertices().len(),
        mesh.elements().len(),
        t.elapsed().as_secs_f64()
    );
    let config = DeptConfig::for_mesh(&mesh, 1);
    let t = Instant::now();
    let mut dept = Dept::new(&scene, &mesh, config).expect("lights");
    println!("neighbourhoods: {:.3} s", t.elapsed().as_secs_f64());
    for _ in 0..5 {
        let t = Instant::now();
        dept.run_batch(&mut mesh);
        let total = t.elapsed().as_secs_f64();
        let t = Instant::now();
        dept.update_vertices(&mut mesh);
        let update = t.elapsed().as_secs_f64();
        println!("batch {}: {total:.3} s, then a vertex update alone {update:.3} s", dept.batches());
    }
}
