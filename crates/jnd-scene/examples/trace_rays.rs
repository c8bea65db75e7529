//! Traces incoherent rays on a bundled scene in a loop on one thread, for profilers.
//!
//! `cargo run --release -p jnd-scene --example trace_rays -- [SCENE.gltf] [ROUNDS]`

use std::time::Instant;

use jnd_scene::sampling::cosine_hemisphere;
use jnd_scene::{Ray, Scene};
use rand::{RngExt, SeedableRng};

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "theater.gltf".into());
    let rounds: usize = args.next().and_then(|r| r.parse().ok()).unwrap_or(20);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(&name);
    let scene = Scene::load(&path).expect("bundled scene");
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
    let tris = scene.triangles();
    let rays: Vec<Ray> = (0..1 << 16)
        .map(|_| {
            let t = &tris[rng.random_range(0..tris.len())];
            let n = t.geometric_normal();
            let p = t.sample_uniform(rng.random(), rng.random()) + scene.bvh().epsilon() * n;
            Ray { t_min: scene.bvh().epsilon(), ..Ray::new(p, cosine_hemisphere(n, rng.random(), rng.random())) }
        })
        .collect();
    let start = Instant::now();
    let mut hits = 0;
    for _ in 0..rounds {
        hits += rays.iter().filter(|r| scene.bvh().closest_hit(r).is_some()).count();
    }
    let rate = (rounds * rays.len()) as f64 / start.elapsed().as_secs_f64() / 1e6;
    println!("{name}: {rate:.2} Mrays/s on one thread ({hits} hits)");
}
