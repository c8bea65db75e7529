//! Light by way of planar mirrors: image sources at sensors against `ρ I cos θ' / d'²`, and
//! the photon tracer's bookkeeping of the same light as direct.

use glam::Vec3;
use jnd_image::luminance;
use jnd_lighting::sensors::direct_illuminance;
use jnd_lighting::{Dept, DeptConfig, LightingMesh, Sensor};
use jnd_scene::{Light, Material, Scene, SurfaceMaterial, quad};

fn mirror(r: f32) -> SurfaceMaterial {
    SurfaceMaterial {
        material: Material::Mirror { reflectance: [r; 3] },
        ..SurfaceMaterial::lambertian("mirror", [0.0; 3], [0.0; 3])
    }
}

/// `I cos θ / d²` at `p` (normal `n`) from a source of `candela` at `source`.
fn inverse_square(candela: f32, source: Vec3, p: Vec3, n: Vec3) -> f32 {
    let to = source - p;
    candela * n.dot(to.normalize()).max(0.0) / to.length_squared()
}

#[test]
fn a_finite_mirror_adds_its_image_inside_the_reflected_beam_and_nothing_outside() {
    // A 1 m × 1 m mirror of ρ = 0.8 in y = 0 facing up; 100 cd 1 m above its centre. The
    // image sits at (0, −1, 0); the beam through the mirror's outline covers |x|, |z| ≤ 1.5
    // at y = 2, where the sensors face down.
    let square = quad(
        Vec3::new(-0.5, 0.0, -0.5),
        Vec3::new(-0.5, 0.0, 0.5),
        Vec3::new(0.5, 0.0, 0.5),
        Vec3::new(0.5, 0.0, -0.5),
        0,
    );
    assert!(square[0].geometric_normal().y > 0.9);
    let (rho, candela, source) = (0.8, 100.0, Vec3::new(0.0, 1.0, 0.0));
    let scene = Scene::new(
        square.to_vec(),
        vec![mirror(rho)],
        vec![Light::Point { position: source, intensity: [candela; 3] }],
        Vec::new(),
    );
    let image = Vec3::new(0.0, -1.0, 0.0);
    for (x, z, inside) in [
        (0.3, 0.2, true),
        (1.2, -0.9, true),
        (1.49, 0.0, true),
        (1.51, 0.0, false),
        (0.0, -1.52, false),
        (2.5, 0.4, false),
    ] {
        let s = Sensor { position: Vec3::new(x, 2.0, z), normal: Vec3::NEG_Y };
        let e = luminance(direct_illuminance(&scene, &s, 64));
        let direct = inverse_square(candela, source, s.position, s.normal);
        let mirrored = if inside { rho * inverse_square(candela, image, s.position, s.normal) } else { 0.0 };
        let expect = direct + mirrored;
        assert!((e - expect).abs() <= 0.005 * expect, "({x}, {z}): {e} lux, expected {expect} ({direct} direct)");
    }
}

#[test]
fn two_mirrors_at_a_right_angle_show_three_images() {
    // Mirrors in y = 0 and x = 0 (10 m wide, ρ = 0.9) close a quarter space; from inside it
    // a source has three images, the one in the corner dimmed twice.
    let big = 10.0;
    let floor = quad(
        Vec3::new(0.0, 0.0, -big),
        Vec3::new(0.0, 0.0, big),
        Vec3::new(big, 0.0, big),
        Vec3::new(big, 0.0, -big),
        0,
    );
    let wall = quad(
        Vec3::new(0.0, 0.0, -big),
        Vec3::new(0.0, big, -big),
        Vec3::new(0.0, big, big),
        Vec3::new(0.0, 0.0, big),
        0,
    );
    assert!(floor[0].geometric_normal().y > 0.9 && wall[0].geometric_normal().x > 0.9);
    let (rho, candela, source) = (0.9, 50.0, Vec3::new(0.5, 0.5, 0.0));
    let scene = Scene::new(
        [floor, wall].concat(),
        vec![mirror(rho)],
        vec![Light::Point { position: source, intensity: [candela; 3] }],
        Vec::new(),
    );
    assert_eq!(scene.planar_mirrors().relays(), 2);
    let images = [
        (source, 1.0),
        (Vec3::new(0.5, -0.5, 0.0), rho),
        (Vec3::new(-0.5, 0.5, 0.0), rho),
        (Vec3::new(-0.5, -0.5, 0.0), rho * rho),
    ];
    for (p, n) in [
        (Vec3::new(1.2, 0.7, 0.3), Vec3::new(-1.0, -1.0, 0.0).normalize()),
        (Vec3::new(2.0, 1.5, -0.4), Vec3::new(-1.0, -0.2, 0.1).normalize()),
        (Vec3::new(0.3, 2.0, 0.5), Vec3::new(0.2, -1.0, 0.0).normalize()),
    ] {
        let e = luminance(direct_illuminance(&scene, &Sensor { position: p, normal: n }, 64));
        let expect: f32 = images.iter().map(|&(q, w)| w * inverse_square(candela, q, p, n)).sum();
        assert!((e - expect).abs() <= 0.005 * expect, "{p}: {e} lux, expected {expect}");
    }
}

#[test]
fn photons_by_way_of_a_planar_mirror_are_direct_light_and_match_the_image() {
    // A black floor (nothing is reflected diffusely) beside a 2 m × 1 m mirror wall in
    // x = 1 facing −x, 100 cd at (0, 1, 0). Everything the floor gets is direct: from the
    // source and from its image at (2, 1, 0). The photon tracer must file what the mirror
    // reflects under direct light, as the image does, and leave indirect light empty.
    let floor = quad(
        Vec3::new(-2.0, 0.0, -2.0),
        Vec3::new(-2.0, 0.0, 2.0),
        Vec3::new(0.99, 0.0, 2.0),
        Vec3::new(0.99, 0.0, -2.0),
        0,
    );
    let wall = quad(
        Vec3::new(1.0, 0.01, -1.0),
        Vec3::new(1.0, 0.01, 1.0),
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(1.0, 1.0, -1.0),
        1,
    );
    let floor = if floor[0].geometric_normal().y > 0.0 { floor.to_vec() } else { floor.map(flip).to_vec() };
    let wall = if wall[0].geometric_normal().x < 0.0 { wall.to_vec() } else { wall.map(flip).to_vec() };
    let scene = Scene::new(
        [floor, wall].concat(),
        vec![SurfaceMaterial::lambertian("black", [0.0; 3], [0.0; 3]), mirror(1.0)],
        vec![Light::Point { position: Vec3::new(0.0, 1.0, 0.0), intensity: [100.0; 3] }],
        Vec::new(),
    );
    let mut mesh = LightingMesh::build(&scene, 0.1);
    let mut dept =
        Dept::new(&scene, &mesh, DeptConfig { photons_per_batch: 1 << 20, ..DeptConfig::for_mesh(&mesh, 3) }).unwrap();
    for _ in 0..4 {
        dept.run_batch(&mut mesh);
    }
    let (mut mesh_direct, mut exact, mut indirect) = (0.0f64, 0.0f64, 0.0f64);
    for (v, e) in mesh.vertices().iter().zip(mesh.illuminance()) {
        // Floor vertices away from the edges, where the filter sees a whole neighbourhood.
        if v.normal.y < 0.9 || v.position.x.abs() > 0.8 || v.position.z.abs() > 1.5 {
            continue;
        }
        let s = Sensor { position: v.position, normal: v.normal };
        mesh_direct += f64::from(luminance(e.direct.lux));
        indirect += f64::from(luminance(e.indirect.lux));
        exact += f64::from(luminance(direct_illuminance(&scene, &s, 16)));
    }
    let mirrored_share = {
        let image = Vec3::new(2.0, 1.0, 0.0);
        inverse_square(100.0, image, Vec3::ZERO, Vec3::Y)
            / inverse_square(100.0, Vec3::new(0.0, 1.0, 0.0), Vec3::ZERO, Vec3::Y)
    };
    assert!(mirrored_share > 0.05, "the image matters: {mirrored_share}");
    assert!((mesh_direct / exact - 1.0).abs() < 0.02, "mesh direct {mesh_direct} vs exact {exact}");
    assert_eq!(indirect, 0.0, "a black floor reflects nothing");
}

fn flip(t: jnd_scene::Triangle) -> jnd_scene::Triangle {
    jnd_scene::Triangle::flat([t.vertices[0], t.vertices[2], t.vertices[1]], t.material)
}

#[test]
fn a_planar_mirror_pixel_unfolds_to_the_virtual_scene_behind_the_mirror() {
    // A 2 m × 2 m mirror in z = −2 facing the camera at the origin, which looks down −z; a
    // wall in z = 3 behind the camera. Through the mirror the camera sees the wall's image
    // in z = −7: along a centre ray of direction d, the unfolded distance is 7/|d_z|.
    // Centre rays that miss the mirror leave the scene.
    let facing = |q: [jnd_scene::Triangle; 2], towards_z: f32| {
        if q[0].geometric_normal().z * towards_z > 0.0 { q.to_vec() } else { q.map(flip).to_vec() }
    };
    let mirror_quad = quad(
        Vec3::new(-1.0, -1.0, -2.0),
        Vec3::new(1.0, -1.0, -2.0),
        Vec3::new(1.0, 1.0, -2.0),
        Vec3::new(-1.0, 1.0, -2.0),
        0,
    );
    let wall = quad(
        Vec3::new(-9.0, -9.0, 3.0),
        Vec3::new(9.0, -9.0, 3.0),
        Vec3::new(9.0, 9.0, 3.0),
        Vec3::new(-9.0, 9.0, 3.0),
        1,
    );
    let scene = Scene::new(
        [facing(mirror_quad, 1.0), facing(wall, -1.0)].concat(),
        vec![mirror(0.9), SurfaceMaterial::lambertian("wall", [0.5; 3], [0.0; 3])],
        vec![Light::Point { position: Vec3::new(0.0, 0.0, 1.0), intensity: [100.0; 3] }],
        Vec::new(),
    );
    let mesh = LightingMesh::build(&scene, 0.5);
    let camera = jnd_scene::Camera::from_world(
        "c".into(),
        glam::Mat4::IDENTITY,
        jnd_scene::Projection::Perspective { vertical_fov: 70f32.to_radians() },
        None,
    );
    let (w, h) = (24, 24);
    let settings = jnd_lighting::RenderSettings {
        width: w,
        height: h,
        samples_per_pixel: 1,
        seed: 1,
        max_depth: 4,
        ..Default::default()
    };
    let r = jnd_lighting::render(&scene, &mesh, &camera, &settings);
    let (mut through, mut past) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let d = camera.ray(x as f32 + 0.5, y as f32 + 0.5, w, h).direction;
            let at_mirror = d * (2.0 / -d.z);
            if at_mirror.x.abs() < 0.99 && at_mirror.y.abs() < 0.99 {
                through += 1;
                let (first, unfolded) = (r.depth[(x, y)], r.unfolded_depth[(x, y)]);
                assert!((first - 2.0 / -d.z).abs() < 1e-4 * first, "({x}, {y}): mirror at {first} m");
                assert!((unfolded - 7.0 / -d.z).abs() < 1e-4 * unfolded, "({x}, {y}): image at {unfolded} m");
                assert_eq!((r.material_id[(x, y)], r.unfolded_material_id[(x, y)]), (1.0, 2.0), "({x}, {y})");
            } else if at_mirror.x.abs() > 1.01 || at_mirror.y.abs() > 1.01 {
                past += 1;
                assert!(r.depth[(x, y)].is_infinite() && r.unfolded_depth[(x, y)].is_infinite(), "({x}, {y})");
                assert_eq!(r.unfolded_material_id[(x, y)], 0.0);
            }
        }
    }
    assert!(through > 200 && past > 50, "{through} pixels through the mirror, {past} past it");
}
