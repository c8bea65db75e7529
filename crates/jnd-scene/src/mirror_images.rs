//! Light by way of planar mirrors: virtual (image) light sources.
//!
//! A point light at `L` seen in a plane mirror is a light at its mirror image
//! `L' = L − 2 ((L − q₀) · n) n`, dimmed by the mirror's reflectance ρ and visible only
//! through the mirror's outline. At a receiver `p` the image gives the illuminance
//!
//! `E = ρ I(ω') cos θ / d'²`,
//!
//! with `d' = |L' − p|` the unfolded length of the path, `θ` the angle at the receiver
//! between its normal and the direction to the image, and `ω'` the direction the light
//! leaves the source in (towards the mirror point). A chain of mirrors reflects the image
//! again at each one (reflectances multiply); a directional light's image is its reflected
//! direction. This is the virtual-source method of Rushmeier's and Ward's programs
//! (Radiance's `-dr` "direct relays"; Ward, "The RADIANCE lighting simulation and rendering
//! system", 1994), and it is exact: no noise, the reflected beam's edge exactly where the
//! mirror's outline puts it.
//!
//! What counts as a planar mirror: a triangle of [`Material::Mirror`] whose shading normals
//! all equal its geometric normal (a faceted curved mirror with interpolated normals is not
//! planar, and its light reaches receivers through the photons instead). Coplanar mirror
//! triangles form one mirror plane. Mirrors reflect on the side their geometric normal
//! faces, as everywhere in jnd. Area lights have no images here: a ray that meets a mirror
//! and then the emitter finds their light.
//!
//! How far chains go: [`PlanarMirrors::relays`] reflections, two (Radiance's default) when
//! the scene has at most [`MAX_PLANES_FOR_TWO_RELAYS`] mirror planes, one up to
//! [`MAX_PLANES`], none beyond. A photon tracer must treat exactly these paths as direct
//! light ([`PlanarMirrors::carries_image`]) and leave every other mirror path to indirect
//! light, so that nothing is counted twice or lost.
//!
//! Finding an image is geometry alone ([`PlanarMirrors::images`]: the front sides, and the
//! path through each mirror's outline); its visibility ([`PlanarMirrors::visible`]) costs a
//! shadow ray per segment, so a caller choosing among many lights can weigh images by their
//! unoccluded contribution first.

use glam::Vec3;
use jnd_image::Rgb;

use crate::{Light, Material, Scene, SurfaceMaterial, Triangle};

/// Mirror planes up to which chains of two reflections are followed.
pub const MAX_PLANES_FOR_TWO_RELAYS: usize = 16;

/// Mirror planes up to which single reflections are followed.
pub const MAX_PLANES: usize = 1024;

/// Normals closer than this (1 − cos) are parallel; offsets closer than this share a plane
/// (as a fraction of the scene's extent).
const PLANE_TOLERANCE: f32 = 1e-5;

/// One mirror plane: the points x with `normal · x = offset`, reflecting on the side
/// `normal` faces.
#[derive(Debug, Clone)]
struct MirrorPlane {
    normal: Vec3,
    offset: f32,
    /// Its triangles (scene indices).
    triangles: Vec<u32>,
    /// Bounds of its triangles, for a quick rejection.
    min: Vec3,
    max: Vec3,
}

impl MirrorPlane {
    fn height(&self, x: Vec3) -> f32 {
        self.normal.dot(x) - self.offset
    }

    fn reflect_point(&self, x: Vec3) -> Vec3 {
        x - 2.0 * self.height(x) * self.normal
    }

    fn reflect_direction(&self, d: Vec3) -> Vec3 {
        d - 2.0 * d.dot(self.normal) * self.normal
    }
}

/// Where a light is: a position, or (at infinity) the unit direction towards it.
#[derive(Debug, Clone, Copy)]
enum Source {
    At(Vec3),
    Towards(Vec3),
}

/// The planar mirrors of a scene.
#[derive(Debug, Clone, Default)]
pub struct PlanarMirrors {
    planes: Vec<MirrorPlane>,
    /// Per scene triangle, its mirror plane.
    plane_of: Vec<Option<u32>>,
    /// `faces[a · P + b]`: some part of plane b lies in front of plane a and some part of a
    /// in front of b, so light can go from one to the other.
    faces: Vec<bool>,
    relays: usize,
}

/// A light seen by way of one or more mirrors from a receiver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MirrorImage {
    /// Unit direction from the receiver to the first mirror point (towards the image).
    pub direction: Vec3,
    /// Unfolded length of the path (m); infinite for a directional light.
    pub distance: f32,
    /// Illuminance (lux, RGB) on a surface perpendicular to `direction`, reflectances
    /// included, were nothing in the way: multiply by the receiver's cos θ.
    pub illuminance: Rgb,
    /// The mirror points, from the receiver's side, and how many there are.
    points: [Vec3; 2],
    /// Normals of the mirrors at those points.
    normals: [Vec3; 2],
    count: usize,
    /// Where the light is: a position, or for a directional light the unit direction back
    /// towards it.
    light: Vec3,
    at_infinity: bool,
}

impl MirrorImage {
    /// How many mirrors the light reflects in on its way.
    pub fn reflections(&self) -> usize {
        self.count
    }
}

impl PlanarMirrors {
    /// Finds the planar mirrors among `triangles`.
    pub fn new(triangles: &[Triangle], materials: &[SurfaceMaterial]) -> Self {
        let extent = triangles
            .iter()
            .flat_map(|t| t.vertices)
            .fold(1.0f32, |m, v| m.max(v.x.abs()).max(v.y.abs()).max(v.z.abs()));
        let mut planes: Vec<MirrorPlane> = Vec::new();
        let mut plane_of = vec![None; triangles.len()];
        for (i, t) in triangles.iter().enumerate() {
            if !matches!(materials[t.material as usize].material, Material::Mirror { .. }) {
                continue;
            }
            let n = t.geometric_normal();
            if n == Vec3::ZERO || t.normals.iter().any(|s| s.dot(n) < 1.0 - PLANE_TOLERANCE) {
                continue;
            }
            let offset = n.dot(t.vertices[0]);
            let found = planes.iter().position(|p| {
                p.normal.dot(n) > 1.0 - PLANE_TOLERANCE && (p.offset - offset).abs() < PLANE_TOLERANCE * extent
            });
            let k = found.unwrap_or_else(|| {
                planes.push(MirrorPlane {
                    normal: n,
                    offset,
                    triangles: Vec::new(),
                    min: Vec3::INFINITY,
                    max: Vec3::NEG_INFINITY,
                });
                planes.len() - 1
            });
            let plane = &mut planes[k];
            plane.triangles.push(i as u32);
            for v in t.vertices {
                plane.min = plane.min.min(v);
                plane.max = plane.max.max(v);
            }
            plane_of[i] = Some(k as u32);
        }
        let relays = match planes.len() {
            0 => 0,
            n if n <= MAX_PLANES_FOR_TWO_RELAYS => 2,
            n if n <= MAX_PLANES => 1,
            _ => 0,
        };
        let count = planes.len();
        let mut faces = vec![false; if relays >= 2 { count * count } else { 0 }];
        if relays >= 2 {
            let in_front = |a: &MirrorPlane, b: &MirrorPlane| {
                b.triangles.iter().flat_map(|&t| triangles[t as usize].vertices).any(|v| a.height(v) > 0.0)
            };
            for a in 0..count {
                for b in 0..count {
                    faces[a * count + b] =
                        a != b && in_front(&planes[a], &planes[b]) && in_front(&planes[b], &planes[a]);
                }
            }
        }
        Self { planes, plane_of, faces, relays }
    }

    /// How many reflections chains follow (0 without planar mirrors).
    pub fn relays(&self) -> usize {
        self.relays
    }

    /// `true` when `triangle` is a planar mirror that images are formed in.
    pub fn is_imaging(&self, triangle: u32) -> bool {
        self.relays > 0 && self.plane_of.get(triangle as usize).is_some_and(Option::is_some)
    }

    /// `true` when a path from a point-like light that has been reflected `reflections`
    /// times, every time by an imaging mirror, is what the images account for.
    pub fn carries_image(&self, reflections: usize) -> bool {
        reflections <= self.relays
    }

    /// Calls `found` with every image of `light` that the receiver at `p` could see, were
    /// nothing in the way: each mirror faced from its front, the path through each mirror's
    /// outline.
    pub fn images(&self, scene: &Scene, p: Vec3, light: &Light, mut found: impl FnMut(MirrorImage)) {
        if self.relays == 0 {
            return;
        }
        let source = match light {
            Light::Point { position, .. } | Light::Spot { position, .. } | Light::Goniometric { position, .. } => {
                Source::At(*position)
            }
            Light::Directional { direction, .. } => Source::Towards(-*direction),
            Light::Area { .. } => return,
        };
        let count = self.planes.len();
        for a in 0..count {
            self.chain(scene, p, light, source, &[a as u32], &mut found);
            if self.relays >= 2 {
                for b in 0..count {
                    if self.faces[a * count + b] {
                        self.chain(scene, p, light, source, &[a as u32, b as u32], &mut found);
                    }
                }
            }
        }
    }

    /// The image of the light through `mirrors` (light's side first), if the receiver at
    /// `p` sees it through their outlines.
    fn chain(
        &self,
        scene: &Scene,
        p: Vec3,
        light: &Light,
        source: Source,
        mirrors: &[u32],
        found: &mut impl FnMut(MirrorImage),
    ) {
        let (source, at_infinity) = match source {
            Source::At(position) => (position, false),
            Source::Towards(direction) => (direction, true),
        };
        // Images along the chain: each must lie in front of the next mirror.
        let mut image = source;
        let mut images = [source; 3];
        for (k, &m) in mirrors.iter().enumerate() {
            let plane = &self.planes[m as usize];
            let facing = if at_infinity { plane.normal.dot(image) > 0.0 } else { plane.height(image) > 0.0 };
            if !facing {
                return;
            }
            image = if at_infinity { plane.reflect_direction(image) } else { plane.reflect_point(image) };
            images[k + 1] = image;
        }
        let last = &self.planes[*mirrors.last().expect("chains are not empty") as usize];
        if last.height(p) <= 0.0 {
            return;
        }
        // Unfold from the receiver: through the last mirror first.
        let mut image = MirrorImage {
            direction: Vec3::ZERO,
            distance: f32::INFINITY,
            illuminance: [0.0; 3],
            points: [Vec3::ZERO; 2],
            normals: [Vec3::ZERO; 2],
            count: mirrors.len(),
            light: source,
            at_infinity,
        };
        let mut from = p;
        let mut reflectance = [1.0f32; 3];
        for (step, k) in (0..mirrors.len()).rev().enumerate() {
            let plane = &self.planes[mirrors[k] as usize];
            let target = images[k + 1];
            let direction = if at_infinity { target } else { (target - from).normalize_or_zero() };
            let Some((q, rho)) = self.cross(scene, plane, from, direction) else { return };
            if step == 0 {
                image.direction = direction;
            }
            image.points[step] = q;
            image.normals[step] = plane.normal;
            reflectance = std::array::from_fn(|c| reflectance[c] * rho[c]);
            from = q;
        }
        let illuminance = if at_infinity {
            match light {
                Light::Directional { illuminance, .. } => *illuminance,
                _ => return,
            }
        } else {
            let d2 = (images[mirrors.len()] - p).length_squared().max(1e-12);
            image.distance = d2.sqrt();
            let leaving = (from - source).normalize_or_zero();
            light.intensity_towards(leaving).map(|i| i / d2)
        };
        image.illuminance = std::array::from_fn(|c| illuminance[c] * reflectance[c]);
        if image.illuminance.iter().any(|&e| e > 0.0) {
            found(image);
        }
    }

    /// Where the ray from `from` in unit `direction` crosses `plane` from its front inside
    /// one of its triangles, and the mirror's reflectance there.
    fn cross(&self, scene: &Scene, plane: &MirrorPlane, from: Vec3, direction: Vec3) -> Option<(Vec3, Rgb)> {
        let approach = plane.normal.dot(direction);
        if approach >= 0.0 {
            return None;
        }
        let t = -plane.height(from) / approach;
        if !(t > 0.0 && t.is_finite()) {
            return None;
        }
        let q = from + t * direction;
        let slack = Vec3::splat(PLANE_TOLERANCE * (1.0 + q.abs().max_element()));
        if q.cmplt(plane.min - slack).any() || q.cmpgt(plane.max + slack).any() {
            return None;
        }
        plane.triangles.iter().find_map(|&i| {
            let tri = &scene.triangles()[i as usize];
            let (_, u, v) = tri.intersect(from, direction, 0.0, f32::INFINITY)?;
            match scene.material_of(i).at(tri.uv(u, v)) {
                Material::Mirror { reflectance } => Some((q, reflectance)),
                _ => None,
            }
        })
    }

    /// `true` when nothing blocks any segment of `image`'s path: receiver (at `p`, surface
    /// normal `normal`) to the first mirror, mirror to mirror, last mirror to the light.
    pub fn visible(&self, scene: &Scene, p: Vec3, normal: Vec3, image: &MirrorImage) -> bool {
        let bvh = scene.bvh();
        let mut from = (p, normal);
        for k in 0..image.count {
            if bvh.occluded(from.0, from.1, image.points[k]) {
                return false;
            }
            from = (image.points[k], image.normals[k]);
        }
        if image.at_infinity {
            !bvh.occluded_towards(from.0, from.1, image.light, scene.distance_beyond(from.0))
        } else {
            !bvh.occluded(from.0, from.1, image.light)
        }
    }
}
