//! Ray queries against hand-computed answers.

use glam::{Vec3, vec3};

use jnd_scene::{Bvh, Ray, Scene, axis_aligned_box};
use rand::{RngExt, SeedableRng};

mod common;
use common::workspace_scene;

/// The analytic cube: 2 m on a side, centred at the origin, walls facing in.
fn cube() -> (Vec<jnd_scene::Triangle>, Bvh) {
    let tris = axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    let bvh = Bvh::build(&tris);
    (tris, bvh)
}

#[test]
fn box_faces_point_in_for_an_enclosure_and_out_for_a_block() {
    for (inward, sign) in [(true, -1.0), (false, 1.0)] {
        for t in axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), inward, 0) {
            let centre = (t.vertices[0] + t.vertices[1] + t.vertices[2]) / 3.0;
            assert!(t.geometric_normal().dot(centre) * sign > 0.0);
        }
    }
}

#[test]
fn rays_from_the_centre_hit_the_expected_wall_at_the_expected_distance() {
    let (tris, bvh) = cube();
    // −Vec3::X is (−1, −0, −0): signed zeros must not change the answer.
    for axis in [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z] {
        let hit = bvh.closest_hit(&Ray::new(Vec3::ZERO, axis)).unwrap();
        assert!((hit.distance - 1.0).abs() < 1e-6, "{axis}: {}", hit.distance);
        assert!((hit.geometric_normal + axis).length() < 1e-6, "{axis}: normal {}", hit.geometric_normal);
        assert!(
            (tris[hit.triangle as usize].point(hit.barycentrics.0, hit.barycentrics.1) - hit.point).length() < 1e-5
        );
    }
    // Oblique: towards (1, 0.5, 0.25) the x = 1 wall is met at distance |(1, 0.5, 0.25)|.
    let d = vec3(1.0, 0.5, 0.25);
    let hit = bvh.closest_hit(&Ray::new(Vec3::ZERO, d.normalize())).unwrap();
    assert!((hit.distance - d.length()).abs() < 1e-5 && (hit.point - d).length() < 1e-5);
    // Through a cube edge and corner: still a hit (no cracks between triangles).
    for d in [vec3(1.0, 1.0, 0.0), vec3(1.0, 1.0, 1.0), vec3(0.3, 0.3, 1.0)] {
        assert!(bvh.closest_hit(&Ray::new(Vec3::ZERO, d.normalize())).is_some(), "{d}");
    }
}

#[test]
fn shadow_rays_are_blocked_by_occluders_and_never_by_their_own_surface() {
    let mut tris = axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    // A small block between the floor centre and the light at the top.
    tris.extend(axis_aligned_box(vec3(-0.1, -0.6, -0.1), vec3(0.1, -0.4, 0.1), false, 0));
    let bvh = Bvh::build(&tris);
    let light = vec3(0.0, 0.9, 0.0);
    let floor_n = Vec3::Y;
    assert!(bvh.occluded(vec3(0.0, -1.0, 0.0), floor_n, light));
    assert!(!bvh.occluded(vec3(0.7, -1.0, 0.0), floor_n, light));

    let empty = cube().1;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
    for _ in 0..2000 {
        let (a, b): (f32, f32) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        // Points exactly on each wall, with the wall's inward normal.
        for (p, n) in [
            (vec3(a, -1.0, b), Vec3::Y),
            (vec3(a, 1.0, b), -Vec3::Y),
            (vec3(-1.0, a, b), Vec3::X),
            (vec3(a, b, 1.0), -Vec3::Z),
        ] {
            assert!(!empty.occluded(p, n, Vec3::ZERO), "self-shadowed at {p}");
        }
    }
}

#[test]
fn batch_queries_agree_with_single_ones() {
    let (_, bvh) = cube();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(9);
    let rays: Vec<Ray> = (0..500)
        .map(|_| {
            let d = vec3(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            Ray::new(vec3(0.1, -0.2, 0.3), d.normalize())
        })
        .collect();
    let batch = bvh.closest_hits(&rays);
    for (r, h) in rays.iter().zip(batch) {
        assert_eq!(h, bvh.closest_hit(r));
        let h = h.unwrap();
        // Every hit lies on the cube's surface.
        assert!((h.point.abs().max_element() - 1.0).abs() < 1e-5);
    }
}

#[test]
fn the_bundled_analytic_cube_is_hit_where_its_walls_are() {
    let Some(path) = workspace_scene("analytic-cube.gltf") else { return };
    let scene = jnd_scene::Scene::load(&path).unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(21);
    for _ in 0..1000 {
        let d = vec3(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)).normalize();
        let hit = scene.bvh().closest_hit(&Ray::new(Vec3::ZERO, d)).unwrap();
        // The wall met is the one of the largest direction component, at 1 / |d_max|.
        let expect = 1.0 / d.abs().max_element();
        assert!((hit.distance - expect).abs() < 1e-5, "{d}: {} vs {expect}", hit.distance);
        assert!(hit.geometric_normal.dot(d) < -0.99 * d.abs().max_element());
    }
}

#[test]
fn rays_along_shared_facet_edges_still_hit() {
    // The bundled sphere's facets meet along the meridian φ = 0 (z = 0, x > 0): rays from the
    // centre straight down that seam must find the surface at R = 1 m.
    let Some(path) = workspace_scene("sphere.gltf") else { return };
    let scene = Scene::load(&path).unwrap();
    for k in 1..48 {
        let theta = std::f32::consts::PI * k as f32 / 48.0;
        let d = Vec3::new(theta.sin(), theta.cos(), 0.0);
        let hit = scene.bvh().closest_hit(&Ray::new(Vec3::ZERO, d));
        let hit = hit.unwrap_or_else(|| panic!("the ray at θ = {theta} slipped through the seam"));
        assert!((hit.distance - 1.0).abs() < 2e-3, "{}", hit.distance);
    }
}

/// A soup of triangles of every size and orientation, some in the axis planes.
fn soup(n: usize, seed: u64) -> Vec<jnd_scene::Triangle> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut p = || vec3(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
    let mut tris: Vec<_> = (0..n)
        .map(|i| {
            let (c, size) = (p(), if i % 50 == 0 { 1.0 } else { 0.05 });
            jnd_scene::Triangle::flat([c, c + size * p(), c + size * p()], 0)
        })
        .collect();
    tris.extend(axis_aligned_box(Vec3::splat(-0.5), Vec3::splat(0.5), false, 0));
    tris
}

#[test]
fn closest_hits_and_shadow_queries_agree_with_testing_every_triangle() {
    let tris = soup(3000, 5);
    // Both outcomes are exercised.
    let hits = agreeing_hits(&tris);
    assert!(hits > 300 && hits < 2700, "{hits} hits");
    // A tree of one leaf: the unit box's twelve triangles but three.
    assert!(agreeing_hits(&tris[tris.len() - 3..]) > 0);
}

/// Traces rays of every kind through a tree over `tris` and through every triangle in
/// turn, asserts that both find the same; returns the number of hits.
fn agreeing_hits(tris: &[jnd_scene::Triangle]) -> usize {
    let bvh = Bvh::build(tris);
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(6);
    let mut hits = 0;
    for i in 0..3000 {
        let origin = vec3(rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5));
        // Every tenth ray runs along an axis, where the slab test meets 0 · ∞.
        let direction = if i % 10 == 0 {
            [Vec3::X, -Vec3::Y, Vec3::Z][i / 10 % 3]
        } else {
            vec3(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)).normalize()
        };
        let t_max = if i % 3 == 0 { 0.7 } else { f32::INFINITY };
        let ray = Ray { t_max, ..Ray::new(origin, direction) };
        let brute =
            tris.iter().filter_map(|t| t.intersect(origin, direction, 0.0, t_max).map(|h| h.0)).min_by(f32::total_cmp);
        let found = bvh.closest_hit(&ray);
        match (brute, found) {
            (Some(d), Some(h)) => {
                assert!((h.distance - d).abs() <= 1e-5 * d.max(1.0), "ray {i}: {} against {d}", h.distance);
                let t = &tris[h.triangle as usize];
                assert!((t.point(h.barycentrics.0, h.barycentrics.1) - h.point).length() < 1e-4, "ray {i}");
                hits += 1;
            }
            (None, None) => {}
            (brute, found) => panic!("ray {i}: every triangle says {brute:?}, the tree {found:?}"),
        }
        let to = origin + 0.6 * direction;
        let blocked = tris.iter().any(|t| t.intersect(origin, direction, 1e-4, 0.6 - 1e-4).is_some());
        assert_eq!(bvh.occluded(origin, direction, to), blocked, "segment {i}");
    }
    hits
}
