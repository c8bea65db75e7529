//! Exact direct light at a point: what every method that does not sample it stochastically
//! (deterministic direct lighting, the sensors, hierarchical radiosity's first shot, the
//! exact-direct view) computes, and the one place that knows how each kind of light is
//! seen.
//!
//! - Point, spot and goniometric lights: one shadow ray, `E = I(ω) cos θ / d²`.
//! - Directional lights: one shadow ray to beyond the scene, `E = E⊥ cos θ`.
//! - The same lights seen in planar mirrors: their images ([`jnd_scene::mirror_images`]),
//!   `E = ρ I(ω') cos θ / d'²`, a shadow ray per segment of the reflected path.
//! - Area lights: the triangle is clipped to the half-space in front of the point and its
//!   unoccluded illuminance is Lambert's polygon formula, `E = π L F` with the
//!   point-to-polygon configuration factor ([`configuration_factor`]; Howell's catalogue,
//!   factor B-3); the share of it that reaches the point is estimated from stratified shadow
//!   rays to the triangle, each weighted by its contribution `cos θ cos θ' / d²` (so a fully
//!   visible or fully hidden source is exact).

use std::f32::consts::PI;

use glam::Vec3;
use jnd_image::Rgb;
use jnd_scene::{Light, Scene};
use rand::{Rng, RngExt};

use crate::lightcuts::{CutSize, Lit, Pick, direct_from_tree};

/// How far inside its elements a vertex on a surface's rim is lit, in element sizes. At a
/// vertex on a concave edge the surface beside it lies in a plane through the point, where
/// Lambert's formula gives nothing, and half the hemisphere looks out through that surface:
/// the value a linear field needs there is the limit from inside its elements.
pub(crate) const RIM_NUDGE: f32 = 1e-3;

/// The point `nudge` from `p` along the part of `inward` (a sum of unit vectors into the
/// elements around `p`) in the tangent plane of normal `n`. Only a vertex on a rim has a
/// clear inward direction; inside a surface the vectors cancel and `p` stays.
pub(crate) fn inside(p: Vec3, n: Vec3, inward: Vec3, nudge: f32) -> Vec3 {
    let tangent = inward - n * n.dot(inward);
    if tangent.length() < 0.25 { p } else { p + nudge * tangent.normalize() }
}

/// Up to this many lights with a position every one is computed; beyond, those lights are
/// read through a lightcut ([`crate::lightcuts`]).
pub(crate) const EVERY_LIGHT_UP_TO: usize = 64;

/// The cut at mesh vertices and sensors: brightest representatives, every cluster's bound
/// below 0.2 % of the total (1 000 luminaires over a floor of rooms: within 0.1 % of the
/// exact sum, see the tests).
const BOUNDED_CUT: CutSize = CutSize { relative_error: 2e-3, max_clusters: 4096 };

/// The cut at a gather's hits, with drawn representatives: Walter et al.'s 2 %, at most 32
/// shadow rays, unbiased.
pub(crate) const DRAWN_CUT: CutSize = CutSize { relative_error: 0.02, max_clusters: 32 };

/// Direct illuminance at the point `p` with unit normal `n` from every light (lux, RGB),
/// each area light sampled with `rays` stratified shadow feelers and, where it is partly
/// hidden (a penumbra), again with `partial_rays`; with the number of shadow rays cast.
/// Beyond [`EVERY_LIGHT_UP_TO`] lights, through a cut of fixed representatives.
pub(crate) fn direct_illuminance_refined(scene: &Scene, p: Vec3, n: Vec3, rays: u32, partial_rays: u32) -> (Rgb, u64) {
    direct_illuminance_with(scene, p, n, AreaLightRays { rays, partial_rays }, BOUNDED_CUT, Pick::Brightest)
}

/// [`direct_illuminance_refined`] with the lightcut's representatives drawn from `rng`: an
/// unbiased estimate, for points whose values are averaged (a gather's hits).
pub(crate) fn direct_illuminance_drawn(
    scene: &Scene,
    p: Vec3,
    n: Vec3,
    rays: u32,
    partial_rays: u32,
    rng: &mut impl Rng,
) -> (Rgb, u64) {
    let mut u = || rng.random::<f32>();
    direct_illuminance_with(scene, p, n, AreaLightRays { rays, partial_rays }, DRAWN_CUT, Pick::Drawn(&mut u))
}

fn direct_illuminance_with(
    scene: &Scene,
    p: Vec3,
    n: Vec3,
    rays: AreaLightRays,
    cut: CutSize,
    pick: Pick<'_>,
) -> (Rgb, u64) {
    let mut cast = 0u64;
    let lights = scene.lights();
    let tree = scene.light_tree();
    let mut e = [0.0f32; 3];
    let mut add = |x: Rgb| e = std::array::from_fn(|k| e[k] + x[k]);
    // A light and its images, in the order a light-by-light sum has always taken.
    let with_images = |light: &Light, cast: &mut u64| {
        let mut lit = light_illuminance(scene, p, n, light, rays, cast);
        add_mirror_images(scene, p, n, light, &mut lit, cast);
        lit
    };
    if tree.len() > EVERY_LIGHT_UP_TO {
        let mut from_tree = direct_from_tree(tree, p, n, cut, pick, |j| {
            Lit::illuminance(light_illuminance(scene, p, n, &lights[j as usize], rays, &mut cast))
        });
        for light in lights {
            // A light at infinity has no place in the tree.
            if light.bounds().is_none() {
                add(with_images(light, &mut cast));
            } else {
                add_mirror_images(scene, p, n, light, &mut from_tree, &mut cast);
            }
        }
        add(from_tree);
    } else {
        for light in lights {
            add(with_images(light, &mut cast));
        }
    }
    (e, cast)
}

/// Shadow rays per area light, and where it is partly hidden.
#[derive(Debug, Clone, Copy)]
struct AreaLightRays {
    rays: u32,
    partial_rays: u32,
}

/// One light's direct illuminance at `p` (normal `n`), counting the shadow rays in `cast`.
fn light_illuminance(scene: &Scene, p: Vec3, n: Vec3, light: &Light, rays: AreaLightRays, cast: &mut u64) -> Rgb {
    let AreaLightRays { rays, partial_rays } = rays;
    match light {
        Light::Area { vertices, luminance: l, .. } => {
            let (mut lit, visible, mut used) = area_illuminance(scene, p, n, vertices, *l, rays);
            if visible > 0.0 && visible < 1.0 && partial_rays > rays {
                let (finer, _, more) = area_illuminance(scene, p, n, vertices, *l, partial_rays);
                (lit, used) = (finer, used + more);
            }
            *cast += used;
            lit
        }
        _ => {
            let s = light.sample_towards(p, [0.5, 0.5]);
            let cos = n.dot(s.direction);
            if cos > 0.0 {
                *cast += 1;
            }
            let blocked = cos <= 0.0 || !scene.reaches(p, n, &s);
            if blocked { [0.0; 3] } else { s.illuminance.map(|x| x * cos) }
        }
    }
}

/// Adds to `lit` the illuminance from `light`'s images in the scene's planar mirrors.
fn add_mirror_images(scene: &Scene, p: Vec3, n: Vec3, light: &Light, lit: &mut Rgb, cast: &mut u64) {
    let mirrors = scene.planar_mirrors();
    mirrors.images(scene, p, light, |image| {
        let cos = n.dot(image.direction);
        if cos > 0.0 {
            *cast += 1 + image.reflections() as u64;
            if mirrors.visible(scene, p, n, &image) {
                *lit = std::array::from_fn(|k| lit[k] + image.illuminance[k] * cos);
            }
        }
    });
}

/// Illuminance from a Lambertian triangle of luminance `l`: Lambert's formula for the part
/// in front of the sensor, times the visible share of it; with that share (1 when nothing
/// is in front) and the shadow rays cast.
fn area_illuminance(scene: &Scene, p: Vec3, n: Vec3, vertices: &[Vec3; 3], l: Rgb, rays: u32) -> (Rgb, f32, u64) {
    let light_normal = (vertices[1] - vertices[0]).cross(vertices[2] - vertices[0]).normalize_or_zero();
    if light_normal.dot(p - vertices[0]) <= 0.0 {
        return ([0.0; 3], 1.0, 0);
    }
    let clipped = clip_above(vertices, p, n);
    if clipped.len() < 3 {
        return ([0.0; 3], 1.0, 0);
    }
    let f = configuration_factor(p, n, &clipped);
    if f <= 0.0 {
        return ([0.0; 3], 1.0, 0);
    }
    let tri = jnd_scene::Triangle::flat(*vertices, 0);
    let side = (rays.max(1) as f32).sqrt().ceil() as u32;
    let (mut seen, mut all, mut cast) = (0.0f64, 0.0f64, 0u64);
    for i in 0..side {
        for j in 0..side {
            let q = tri.sample_uniform((i as f32 + 0.5) / side as f32, (j as f32 + 0.5) / side as f32);
            let d = q - p;
            let d2 = d.length_squared();
            let w = f64::from((n.dot(d).max(0.0) * light_normal.dot(-d).max(0.0)) / (d2 * d2).max(1e-20));
            if w <= 0.0 {
                continue;
            }
            all += w;
            cast += 1;
            if !scene.bvh().occluded(p, n, q) {
                seen += w;
            }
        }
    }
    let visible = if all > 0.0 { (seen / all) as f32 } else { 1.0 };
    (l.map(|x| PI * x * f * visible), visible, cast)
}

/// The part of a convex polygon in front of the plane through `p` with normal `n`
/// (Sutherland–Hodgman).
pub fn clip_above(polygon: &[Vec3], p: Vec3, n: Vec3) -> Vec<Vec3> {
    let height = |q: Vec3| n.dot(q - p);
    let mut out = Vec::with_capacity(polygon.len() + 1);
    for (i, &a) in polygon.iter().enumerate() {
        let b = polygon[(i + 1) % polygon.len()];
        let (ha, hb) = (height(a), height(b));
        if ha > 0.0 {
            out.push(a);
        }
        if (ha > 0.0) != (hb > 0.0) {
            out.push(a + (b - a) * (ha / (ha - hb)));
        }
    }
    out
}

/// The point-to-polygon configuration factor for a receiver at `p` with unit normal `n` and
/// a polygon entirely in front of it (Lambert; e.g. Howell's catalogue, factor B-3):
/// `F = (1/2π) |Σ_k γ_k n · (R_k × R_{k+1}) / |R_k × R_{k+1}||`, with `R_k` the vectors to the
/// vertices and `γ_k` the angle between consecutive ones.
pub fn configuration_factor(p: Vec3, n: Vec3, polygon: &[Vec3]) -> f32 {
    let mut sum = 0.0f64;
    for (i, &a) in polygon.iter().enumerate() {
        let b = polygon[(i + 1) % polygon.len()];
        let (ra, rb) = ((a - p).as_dvec3(), (b - p).as_dvec3());
        let c = ra.cross(rb);
        let len = c.length();
        if len <= 0.0 {
            continue;
        }
        let gamma = c.length().atan2(ra.dot(rb));
        sum += gamma * n.as_dvec3().dot(c) / len;
    }
    (sum.abs() / (2.0 * std::f64::consts::PI)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use jnd_scene::generated::{floor_of_rooms, receivers};
    use rand_pcg::Pcg64;

    fn every_light(scene: &Scene, p: Vec3, n: Vec3) -> f32 {
        let mut cast = 0;
        scene
            .lights()
            .iter()
            .map(|l| {
                jnd_image::luminance(light_illuminance(
                    scene,
                    p,
                    n,
                    l,
                    AreaLightRays { rays: 16, partial_rays: 16 },
                    &mut cast,
                ))
            })
            .sum()
    }

    #[test]
    fn a_thousand_luminaires_read_through_the_cut_are_within_a_percent_of_the_exact_sum() {
        // 100 rooms, 10 luminaires in each.
        let scene = floor_of_rooms(10, 10);
        assert_eq!(scene.light_tree().len(), 1000);
        let points = receivers(&scene, 400);
        let mut rays = 0u64;
        let mut worst = 0.0f32;
        for &(p, n) in &points {
            let exact = every_light(&scene, p, n);
            let (cut, cast) = direct_illuminance_refined(&scene, p, n, 16, 16);
            rays += cast;
            if exact > 0.0 {
                worst = worst.max((jnd_image::luminance(cut) / exact - 1.0).abs());
            } else {
                assert_eq!(jnd_image::luminance(cut), 0.0);
            }
        }
        assert!(worst < 0.01, "worst relative error {worst}");
        // A shadow ray per light would be 1 000 per receiver.
        let mean = rays as f32 / points.len() as f32;
        assert!(mean < 400.0, "{mean} shadow rays per receiver");
    }

    #[test]
    fn drawn_representatives_are_unbiased() {
        let scene = floor_of_rooms(4, 8);
        let mut rng = Pcg64::new(11, 3);
        for &(p, n) in &receivers(&scene, 12) {
            let exact = every_light(&scene, p, n);
            let draws = 2000;
            let mean = (0..draws)
                .map(|_| jnd_image::luminance(direct_illuminance_drawn(&scene, p, n, 16, 16, &mut rng).0))
                .sum::<f32>()
                / draws as f32;
            assert!((mean - exact).abs() <= 0.01 * exact + 1e-3, "{mean} vs {exact}");
        }
    }

    #[test]
    fn the_unit_square_corner_factor_is_the_catalogues() {
        // A 1 × 1 square parallel to the receiver at distance 1, normal through a corner.
        let square =
            [Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 1.0), Vec3::new(1.0, 1.0, 1.0), Vec3::new(0.0, 1.0, 1.0)];
        let f = configuration_factor(Vec3::ZERO, Vec3::Z, &square);
        assert!((f - 0.138_532).abs() < 1e-5, "{f}");
    }

    #[test]
    fn clipping_keeps_only_what_is_in_front() {
        let tri = [Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 1.0)];
        let clipped = clip_above(&tri, Vec3::ZERO, Vec3::Z);
        assert_eq!(clipped.len(), 3);
        assert!(clipped.iter().all(|q| q.z >= -1e-6));
        // A hemisphere-filling polygon has F → 1: a huge square just above the receiver.
        let big = [
            Vec3::new(-1e3, -1e3, 1.0),
            Vec3::new(1e3, -1e3, 1.0),
            Vec3::new(1e3, 1e3, 1.0),
            Vec3::new(-1e3, 1e3, 1.0),
        ];
        assert!((configuration_factor(Vec3::ZERO, Vec3::Z, &big) - 1.0).abs() < 2e-3);
    }
}
