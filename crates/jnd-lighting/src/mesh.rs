//! The view-independent lighting mesh: where every method of this crate stores its answer.
//!
//! Built from the scene's triangles by uniform subdivision: a triangle whose longest edge
//! is `ℓ` is cut into `n²` congruent elements with `n = ⌈ℓ / h⌉` for the target element size
//! `h`. Each vertex stores the illuminance arriving at the surface, **direct and indirect
//! apart** (RGB lux), each with its sample count and variance, so that the methods of
//! Myszkowski (2002, §1.4: DEPT, DDL, SHR) can hand over to one another.
//!
//! Vertices are shared only within one *surface*: corners at the same position are welded
//! when they belong to the same material and their faces' normals differ by less than
//! [`CREASE_ANGLE_DEG`]. A cube's walls, the two sides of a thin wall, or a table standing on
//! a floor therefore never share a vertex, and no interpolation or filter carries light from
//! one to the other. Surfaces are the connected components of welded elements.
//!
//! Elements can be split at their edge midpoints into four ([`LightingMesh::split_many`]):
//! the new vertices receive the values interpolated along their edges, so the stored field
//! does not change until a method refines it. This is the hook for adaptive subdivision
//! (DDL); point location descends the split tree, so interpolation always uses the finest
//! element. Each element knows its parent and level, and each split is reported as a
//! [`Split`], so tables a method keeps per element (DEPT's photon buckets) can follow it.
//!
//! The refined mesh stays **conforming**: where a split element meets an unsplit neighbour,
//! the midpoint on their shared edge is a *hanging vertex* of the neighbour's edge. Its
//! values are constrained to the linear interpolation along that edge
//! ([`LightingMesh::constrain_hanging_vertices`], which the solver applies after every
//! update), so the interpolated field is continuous across every edge, with no crack where
//! a fine element meets a coarse one. A vertex is free once every element along its edge is
//! split.
//!
//! Each element knows the share of its area light can reach ([`Element::exposed`]), probed
//! once when the mesh is built: less than 1 under an object resting on it or behind a lamp
//! or mirror mounted flush with it, so that density estimation counts only the area photons
//! can land on.
//!
//! A Lambertian point of reflectance ρ under illuminance E has luminance `ρ E / π`.

use rustc_hash::FxHashMap as HashMap;

use glam::{DVec3, Vec2, Vec3};
use jnd_image::Rgb;
use jnd_scene::Scene;
use rayon::prelude::*;

use crate::ids::{ElementId, SurfaceId, VertexId};

/// Faces whose normals differ by more than this do not share vertices (degrees).
pub const CREASE_ANGLE_DEG: f32 = 30.0;

/// The longest a *fine* element is, in element sizes: a model triangle below the mesh's
/// resolution (a subdivided triangle's elements are longer than half the element size, so
/// only a triangle the mesh leaves whole can be fine). A fine element's exposure is probed
/// once, and density estimation reads fine elements in clusters of this size: a finely
/// tessellated object costs what its size, not its tessellation, asks for.
pub const FINE_ELEMENT: f32 = 0.5;

/// Whether the triangle `corners` is a fine element of a mesh of element size `h`.
pub(crate) fn is_fine(corners: [Vec3; 3], h: f32) -> bool {
    let [a, b, c] = corners;
    a.distance(b).max(b.distance(c)).max(c.distance(a)) <= FINE_ELEMENT * h
}

/// Largest subdivision of one scene triangle per edge (`n ≤ 1024`, about a million elements).
const MAX_SUBDIVISION: u32 = 1024;

/// Subdivisions per edge of `tri` at element size `h`: `⌈longest edge / h⌉`, 1 to 1024.
pub(crate) fn subdivision(tri: &jnd_scene::Triangle, h: f32) -> u32 {
    let [a, b, c] = tri.vertices;
    let longest = (b - a).length().max((c - b).length()).max((a - c).length());
    ((longest / h).ceil() as u32).clamp(1, MAX_SUBDIVISION)
}

/// A vertex of the lighting mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshVertex {
    /// Position (m).
    pub position: Vec3,
    /// Unit normal of the face it was first created on (the side that receives light).
    pub normal: Vec3,
    /// The surface (connected set of welded elements) it belongs to.
    pub surface: SurfaceId,
}

/// One component of a vertex's illuminance: the estimate, how many samples made it, and
/// its variance.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Estimate {
    /// Illuminance (lux) per colour channel.
    pub lux: Rgb,
    /// Samples behind the estimate (photons in the filter's support, shadow rays, …).
    pub samples: u64,
    /// Variance of the estimate's luminance (lux²); 0 for exact values.
    pub variance: f32,
}

/// The illuminance stored at a vertex, direct and indirect apart.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VertexIlluminance {
    /// Light straight from the sources.
    pub direct: Estimate,
    /// Light after at least one reflection or transmission.
    pub indirect: Estimate,
}

/// Illuminance at a surface point, interpolated from the mesh.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Illuminance {
    /// Direct illuminance (lux, RGB).
    pub direct: Rgb,
    /// Indirect illuminance (lux, RGB).
    pub indirect: Rgb,
}

impl Illuminance {
    /// Direct plus indirect (lux, RGB).
    pub fn total(&self) -> Rgb {
        std::array::from_fn(|k| self.direct[k] + self.indirect[k])
    }
}

/// A triangular element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Element {
    /// Its corner vertices, counter-clockwise seen from the lit side.
    pub vertices: [VertexId; 3],
    /// The scene triangle it subdivides.
    pub triangle: u32,
    /// Barycentric coordinates `(u, v)` of its corners in the scene triangle.
    pub corners: [Vec2; 3],
    /// Area (m²).
    pub area: f32,
    /// The share of its area light can reach (0, ¼, ½, ¾ or 1): less than 1 where an object
    /// rests on it or a lamp or mirror is mounted flush with it. Split elements keep their
    /// parent's.
    pub exposed: f32,
    /// The surface it belongs to.
    pub surface: SurfaceId,
    /// Its four children once split.
    pub children: Option<[ElementId; 4]>,
    /// The element it was split from (`None` for the elements of the uniform mesh).
    pub parent: Option<ElementId>,
    /// Splits between it and the uniform mesh (0 for the uniform mesh's elements).
    pub level: u8,
}

/// One element split into four, as [`LightingMesh::split_many`] reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Split {
    /// The element split.
    pub parent: ElementId,
    /// Its children: corner 0, corner 1, corner 2, middle; each a quarter of its area.
    pub children: [ElementId; 4],
}

impl Element {
    /// `true` while it has not been split.
    pub fn is_leaf(&self) -> bool {
        self.children.is_none()
    }

    /// Barycentric coordinates `(l1, l2)` of scene-triangle coordinates `uv` relative to the
    /// element's corners (`p = c0 + l1 (c1 − c0) + l2 (c2 − c0)`).
    fn local(&self, uv: Vec2) -> Vec2 {
        let [c0, c1, c2] = self.corners;
        let (e1, e2, d) = (c1 - c0, c2 - c0, uv - c0);
        let det = e1.perp_dot(e2);
        Vec2::new(d.perp_dot(e2) / det, e1.perp_dot(d) / det)
    }
}

/// The uniform subdivision of one scene triangle: its first element and `n`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Root {
    first: u32,
    n: u32,
}

/// The lighting mesh of a scene.
#[derive(Debug, Clone)]
pub struct LightingMesh {
    vertices: Vec<MeshVertex>,
    illuminance: Vec<VertexIlluminance>,
    elements: Vec<Element>,
    roots: Vec<Root>,
    surfaces: u32,
    element_size: f32,
    midpoints: HashMap<(VertexId, VertexId), VertexId>,
    /// Hanging vertices and the edge ends they are constrained to, in creation order;
    /// `None` after a split until recomputed.
    hanging: Option<Vec<[VertexId; 3]>>,
}

impl LightingMesh {
    /// The element size used when none is given: 1/50 of the scene's bounding-box diagonal
    /// (at least 1 mm).
    pub fn default_element_size(scene: &Scene) -> f32 {
        (scene.bounds().size().length() / 50.0).max(1e-3)
    }

    /// Subdivides every scene triangle into elements no longer than `element_size` (m).
    ///
    /// # Panics
    /// When `element_size` is not positive and finite.
    pub fn build(scene: &Scene, element_size: f32) -> Self {
        assert!(element_size > 0.0 && element_size.is_finite(), "element size must be positive");
        let cos_crease = CREASE_ANGLE_DEG.to_radians().cos();
        let mut vertices: Vec<MeshVertex> = Vec::new();
        let mut elements = Vec::new();
        let mut roots = Vec::with_capacity(scene.triangles().len());
        // Welding candidates by exact position and material.
        let mut welded: HashMap<([u32; 3], u32), Vec<VertexId>> = HashMap::default();
        for (t, tri) in scene.triangles().iter().enumerate() {
            let [a, b, c] = tri.vertices;
            let n = subdivision(tri, element_size);
            let normal = tri.geometric_normal();
            let (da, db, dc) = (DVec3::from(a), DVec3::from(b), DVec3::from(c));
            // Grid vertex (i, j) sits at barycentrics (i/n, j/n). Computing it as
            // ((n−i−j) a + i b + j c) / n in f64 gives bit-identical points on an edge
            // shared by two triangles, whichever way round they list it.
            let mut grid = Vec::with_capacity(((n + 1) * (n + 2) / 2) as usize);
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let k = n - i - j;
                    let p = ((f64::from(k) * da + f64::from(i) * db) + f64::from(j) * dc) / f64::from(n);
                    let position = p.as_vec3();
                    let key = (position.to_array().map(f32::to_bits), tri.material);
                    let candidates = welded.entry(key).or_default();
                    let id = match candidates.iter().find(|&&v| vertices[v.index()].normal.dot(normal) >= cos_crease) {
                        Some(&v) => v,
                        None => {
                            let v = VertexId::from_index(vertices.len());
                            vertices.push(MeshVertex { position, normal, surface: SurfaceId::default() });
                            candidates.push(v);
                            v
                        }
                    };
                    grid.push(id);
                }
            }
            let at = |i: u32, j: u32| grid[(i * (n + 1) - i * (i.saturating_sub(1)) / 2 + j) as usize];
            let bary = |i: u32, j: u32| Vec2::new(i as f32, j as f32) / n as f32;
            roots.push(Root { first: elements.len() as u32, n });
            let mut push = |ids: [VertexId; 3], corners: [Vec2; 3]| {
                let area = area_of(ids.map(|v| vertices[v.index()].position));
                elements.push(Element {
                    vertices: ids,
                    triangle: t as u32,
                    corners,
                    area,
                    exposed: 1.0,
                    surface: SurfaceId::default(),
                    children: None,
                    parent: None,
                    level: 0,
                });
            };
            for i in 0..n {
                for j in 0..(n - i) {
                    push([at(i, j), at(i + 1, j), at(i, j + 1)], [bary(i, j), bary(i + 1, j), bary(i, j + 1)]);
                    if i + j + 1 < n {
                        push(
                            [at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)],
                            [bary(i + 1, j), bary(i + 1, j + 1), bary(i, j + 1)],
                        );
                    }
                }
            }
        }
        elements.par_iter_mut().for_each(|e| {
            let corners = e.vertices.map(|v| vertices[v.index()].position);
            let fine = is_fine(corners, element_size);
            let normal = scene.triangles()[e.triangle as usize].geometric_normal();
            e.exposed = crate::exposure::exposed_share(scene, corners, normal, fine);
        });
        let mut mesh = Self {
            illuminance: vec![VertexIlluminance::default(); vertices.len()],
            vertices,
            elements,
            roots,
            surfaces: 0,
            element_size,
            midpoints: HashMap::default(),
            hanging: Some(Vec::new()),
        };
        mesh.label_surfaces();
        mesh
    }

    /// Connected components of elements joined by shared vertices.
    fn label_surfaces(&mut self) {
        let mut parent: Vec<u32> = (0..self.vertices.len() as u32).collect();
        fn find(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        for e in &self.elements {
            let r0 = find(&mut parent, e.vertices[0].0);
            for &v in &e.vertices[1..] {
                let r = find(&mut parent, v.0);
                if r != r0 {
                    parent[r as usize] = r0;
                }
            }
        }
        let mut label = HashMap::default();
        for v in 0..self.vertices.len() as u32 {
            let root = find(&mut parent, v);
            let next = SurfaceId::from_index(label.len());
            self.vertices[v as usize].surface = *label.entry(root).or_insert(next);
        }
        self.surfaces = label.len() as u32;
        for e in &mut self.elements {
            e.surface = self.vertices[e.vertices[0].index()].surface;
        }
    }

    /// The target element size it was built with (m).
    pub fn element_size(&self) -> f32 {
        self.element_size
    }

    /// The vertices.
    pub fn vertices(&self) -> &[MeshVertex] {
        &self.vertices
    }

    /// Every element ever made, split ones included (see [`Element::is_leaf`]).
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    /// The elements in use: those not split.
    pub fn leaves(&self) -> impl Iterator<Item = (ElementId, &Element)> {
        self.elements.iter().enumerate().filter(|(_, e)| e.is_leaf()).map(|(i, e)| (ElementId::from_index(i), e))
    }

    /// How many surfaces (sets of welded elements) there are.
    pub fn surface_count(&self) -> u32 {
        self.surfaces
    }

    /// The illuminance stored at each vertex.
    pub fn illuminance(&self) -> &[VertexIlluminance] {
        &self.illuminance
    }

    /// The stored illuminance, for the crate's own methods and lighting files to write.
    pub(crate) fn illuminance_mut(&mut self) -> &mut [VertexIlluminance] {
        &mut self.illuminance
    }

    /// The centroid of an element (m).
    pub fn centroid(&self, element: ElementId) -> Vec3 {
        let e = &self.elements[element.index()];
        e.vertices.iter().map(|&v| self.vertices[v.index()].position).sum::<Vec3>() / 3.0
    }

    /// The finest element of scene triangle `triangle` containing the point at the scene
    /// triangle's barycentrics `(u, v)`.
    pub fn locate(&self, triangle: u32, (u, v): (f32, f32)) -> ElementId {
        let Root { first, n } = self.roots[triangle as usize];
        let (x, y) = (u * n as f32, v * n as f32);
        let i = (x.floor().max(0.0) as u32).min(n - 1);
        let j = (y.floor().max(0.0) as u32).min(n - 1 - i);
        let upper = (x - i as f32) + (y - j as f32) > 1.0 && i + j + 1 < n;
        // Row i holds 2(n − i) − 1 elements, lower and upper interleaved.
        let mut e = ElementId(first + i * (2 * n - i) + 2 * j + u32::from(upper));
        let uv = Vec2::new(u, v);
        while let Some(children) = self.elements[e.index()].children {
            let l = self.elements[e.index()].local(uv);
            e = children[if l.x + l.y < 0.5 {
                0
            } else if l.x > 0.5 {
                1
            } else if l.y > 0.5 {
                2
            } else {
                3
            }];
        }
        e
    }

    /// Illuminance at the point of scene triangle `triangle` with barycentrics `(u, v)`,
    /// interpolated linearly over the finest element there.
    pub fn illuminance_at(&self, triangle: u32, uv: (f32, f32)) -> Illuminance {
        let e = &self.elements[self.locate(triangle, uv).index()];
        let l = e.local(Vec2::new(uv.0, uv.1));
        let w = [1.0 - l.x - l.y, l.x, l.y].map(|w| w.clamp(0.0, 1.0));
        let mut out = Illuminance::default();
        for (&v, w) in e.vertices.iter().zip(w) {
            let s = &self.illuminance[v.index()];
            for k in 0..3 {
                out.direct[k] += w * s.direct.lux[k];
                out.indirect[k] += w * s.indirect.lux[k];
            }
        }
        out
    }

    /// The area-weighted mean illuminance over all elements in use (lux, RGB), with the
    /// piecewise-linear field integrated exactly.
    pub fn mean_illuminance(&self) -> Illuminance {
        let mut sum = [[0.0f64; 3]; 2];
        let mut area = 0.0f64;
        for (_, e) in self.leaves() {
            area += f64::from(e.area);
            for &v in &e.vertices {
                let s = &self.illuminance[v.index()];
                for k in 0..3 {
                    sum[0][k] += f64::from(e.area) / 3.0 * f64::from(s.direct.lux[k]);
                    sum[1][k] += f64::from(e.area) / 3.0 * f64::from(s.indirect.lux[k]);
                }
            }
        }
        let mean = |s: [f64; 3]| s.map(|x| (x / area.max(f64::MIN_POSITIVE)) as f32);
        Illuminance { direct: mean(sum[0]), indirect: mean(sum[1]) }
    }

    /// Splits each of `elements` (leaves, each listed once) at its edge midpoints into four
    /// and reports the splits in the order given. A midpoint is shared with the neighbour
    /// across its edge when that one splits too, and starts with the average of the edge's
    /// two vertices, so the interpolated field is unchanged.
    ///
    /// # Panics
    /// When an element is already split.
    pub fn split_many(&mut self, elements: &[ElementId]) -> Vec<Split> {
        elements.iter().map(|&e| Split { parent: e, children: self.split(e) }).collect()
    }

    /// Splits one leaf element (see [`split_many`](Self::split_many)) and returns its children
    /// (corner-0, corner-1, corner-2, middle).
    ///
    /// # Panics
    /// When `element` is already split.
    pub fn split(&mut self, element: ElementId) -> [ElementId; 4] {
        let e = self.elements[element.index()];
        assert!(e.is_leaf(), "element {element} is already split");
        let [v0, v1, v2] = e.vertices;
        let [c0, c1, c2] = e.corners;
        let m01 = self.midpoint_or_new(v0, v1);
        let m12 = self.midpoint_or_new(v1, v2);
        let m20 = self.midpoint_or_new(v2, v0);
        let children = [
            ([v0, m01, m20], [c0, (c0 + c1) / 2.0, (c2 + c0) / 2.0]),
            ([m01, v1, m12], [(c0 + c1) / 2.0, c1, (c1 + c2) / 2.0]),
            ([m20, m12, v2], [(c2 + c0) / 2.0, (c1 + c2) / 2.0, c2]),
            ([m01, m12, m20], [(c0 + c1) / 2.0, (c1 + c2) / 2.0, (c2 + c0) / 2.0]),
        ];
        let first = self.elements.len();
        for (vertices, corners) in children {
            let area = area_of(vertices.map(|v| self.vertices[v.index()].position));
            self.elements.push(Element {
                vertices,
                triangle: e.triangle,
                corners,
                area,
                exposed: e.exposed,
                surface: e.surface,
                children: None,
                parent: Some(element),
                level: e.level.saturating_add(1),
            });
        }
        let ids = std::array::from_fn(|k| ElementId::from_index(first + k));
        self.elements[element.index()].children = Some(ids);
        self.hanging = None;
        ids
    }

    /// The hanging vertices: `[v, a, b]` for every vertex `v` made at the midpoint of edge
    /// `(a, b)` that lies inside an edge of a leaf element, in creation order (so `a` and
    /// `b` come before `v`).
    pub fn hanging_vertices(&mut self) -> &[[VertexId; 3]] {
        if self.hanging.is_none() {
            // Leaves in parallel; an edge two leaves share yields its vertices twice, and
            // sorting and dedup keep each once, in creation order.
            let mut found: Vec<[VertexId; 3]> = self
                .elements
                .par_iter()
                .filter(|e| e.is_leaf())
                .flat_map_iter(|e| {
                    let [a, b, c] = e.vertices;
                    let mut inside = Vec::new();
                    for (p, q) in [(a, b), (b, c), (c, a)] {
                        self.collect_inside(p, q, &mut inside);
                    }
                    inside
                })
                .collect();
            found.sort_unstable();
            found.dedup();
            self.hanging = Some(found);
        }
        self.hanging.as_deref().unwrap_or_default()
    }

    /// The vertices along the segment from `p` to `q`, both included, in order: the
    /// midpoints made inside it by splits on either side.
    pub fn edge_vertices(&self, p: VertexId, q: VertexId) -> Vec<VertexId> {
        let mut out = vec![p];
        self.push_inside(p, q, &mut out);
        out.push(q);
        out
    }

    fn push_inside(&self, p: VertexId, q: VertexId, out: &mut Vec<VertexId>) {
        if let Some(&m) = self.midpoints.get(&(p.min(q), p.max(q))) {
            self.push_inside(p, m, out);
            out.push(m);
            self.push_inside(m, q, out);
        }
    }

    /// Every midpoint vertex strictly inside the segment `(p, q)`, recursively, as
    /// `[v, a, b]` with `a < b` the ends of the edge it was made on.
    fn collect_inside(&self, p: VertexId, q: VertexId, found: &mut Vec<[VertexId; 3]>) {
        if let Some(&m) = self.midpoints.get(&(p.min(q), p.max(q))) {
            found.push([m, p.min(q), p.max(q)]);
            self.collect_inside(p, m, found);
            self.collect_inside(m, q, found);
        }
    }

    /// Sets every hanging vertex's values (direct and indirect) to the average of its
    /// edge's ends, so the field is continuous where fine elements meet coarse ones.
    pub fn constrain_hanging_vertices(&mut self) {
        self.hanging_vertices();
        let hanging = self.hanging.take().unwrap_or_default();
        for &[m, a, b] in &hanging {
            let (ia, ib) = (self.illuminance[a.index()], self.illuminance[b.index()]);
            self.illuminance[m.index()] =
                VertexIlluminance { direct: mix(ia.direct, ib.direct), indirect: mix(ia.indirect, ib.indirect) };
        }
        self.hanging = Some(hanging);
    }

    /// The vertex made at the midpoint of edge `(a, b)`, if a split made one.
    pub fn midpoint(&self, a: VertexId, b: VertexId) -> Option<VertexId> {
        self.midpoints.get(&(a.min(b), a.max(b))).copied()
    }

    fn midpoint_or_new(&mut self, a: VertexId, b: VertexId) -> VertexId {
        let key = (a.min(b), a.max(b));
        if let Some(&m) = self.midpoints.get(&key) {
            return m;
        }
        let (va, vb) = (self.vertices[a.index()], self.vertices[b.index()]);
        let m = VertexId::from_index(self.vertices.len());
        self.vertices.push(MeshVertex { position: (va.position + vb.position) / 2.0, ..va });
        let (ia, ib) = (self.illuminance[a.index()], self.illuminance[b.index()]);
        self.illuminance
            .push(VertexIlluminance { direct: mix(ia.direct, ib.direct), indirect: mix(ia.indirect, ib.indirect) });
        self.midpoints.insert(key, m);
        m
    }
}

/// The estimate at an edge's midpoint from its ends'.
fn mix(x: Estimate, y: Estimate) -> Estimate {
    Estimate {
        lux: std::array::from_fn(|k| 0.5 * (x.lux[k] + y.lux[k])),
        samples: x.samples.min(y.samples),
        variance: 0.5 * (x.variance + y.variance),
    }
}

fn area_of(p: [Vec3; 3]) -> f32 {
    0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length()
}

#[cfg(test)]
mod tests {
    use super::*;
    use jnd_scene::{SurfaceMaterial, Triangle, axis_aligned_box};

    fn grey(name: &str) -> SurfaceMaterial {
        SurfaceMaterial::lambertian(name, [0.5; 3], [0.0; 3])
    }

    fn cube() -> Scene {
        let tris = axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
        Scene::new(tris, vec![grey("walls")], Vec::new(), Vec::new())
    }

    #[test]
    fn elements_tile_each_triangle_and_walls_do_not_share_vertices() {
        let scene = cube();
        let mesh = LightingMesh::build(&scene, 0.25);
        // Each wall's diagonal is 2√2 m: n = 12, 144 elements per triangle.
        assert_eq!(mesh.elements().len(), 12 * 144);
        let area: f32 = mesh.elements().iter().map(|e| e.area).sum();
        assert!((area - 24.0).abs() < 1e-3, "area {area}");
        // Six walls, six surfaces; a wall's two triangles share their diagonal.
        assert_eq!(mesh.surface_count(), 6);
        assert_eq!(mesh.vertices().len(), 6 * 13 * 13);
    }

    #[test]
    fn a_thin_wall_keeps_its_two_sides_apart() {
        let front = Triangle::flat([Vec3::ZERO, Vec3::X, Vec3::Y], 0);
        let back = Triangle::flat([Vec3::ZERO, Vec3::Y, Vec3::X], 0);
        let scene = Scene::new(vec![front, back], vec![grey("wall")], Vec::new(), Vec::new());
        let mesh = LightingMesh::build(&scene, 2.0);
        assert_eq!(mesh.vertices().len(), 6);
        assert_eq!(mesh.surface_count(), 2);
    }

    #[test]
    fn location_finds_the_element_that_contains_the_point() {
        let scene = cube();
        let mut mesh = LightingMesh::build(&scene, 0.3);
        mesh.split(mesh.locate(5, (0.2, 0.3)));
        for t in 0..12u32 {
            for &(u, v) in &[(0.01, 0.02), (0.2, 0.3), (0.7, 0.29), (0.33, 0.33), (0.0, 0.999), (0.5, 0.5)] {
                let e = &mesh.elements()[mesh.locate(t, (u, v)).index()];
                assert!(e.is_leaf() && e.triangle == t);
                let l = e.local(Vec2::new(u, v));
                assert!(l.x >= -1e-5 && l.y >= -1e-5 && l.x + l.y <= 1.0 + 1e-5, "{t} {u} {v}: {l}");
            }
        }
    }

    #[test]
    fn splitting_keeps_the_interpolated_field() {
        let scene = cube();
        let mut mesh = LightingMesh::build(&scene, 0.5);
        // A linear field, E = 10 + 3x + 2y + z, on the vertices.
        for (v, s) in mesh.vertices.clone().iter().zip(mesh.illuminance_mut()) {
            let p = v.position;
            s.indirect.lux = [10.0 + 3.0 * p.x + 2.0 * p.y + p.z; 3];
        }
        let probe = [(2u32, (0.31, 0.42)), (7, (0.05, 0.6)), (11, (0.5, 0.25))];
        let before: Vec<f32> = probe.iter().map(|&(t, uv)| mesh.illuminance_at(t, uv).indirect[0]).collect();
        for &(t, uv) in &probe {
            let e = mesh.locate(t, uv);
            let children = mesh.split(e);
            mesh.split(children[3]);
        }
        for (&(t, uv), b) in probe.iter().zip(before) {
            let after = mesh.illuminance_at(t, uv).indirect[0];
            assert!((after - b).abs() < 1e-4, "{after} vs {b}");
            let p = scene.triangles()[t as usize].point(uv.0, uv.1);
            assert!((after - (10.0 + 3.0 * p.x + 2.0 * p.y + p.z)).abs() < 1e-4);
        }
        let leaf_area: f32 = mesh.leaves().map(|(_, e)| e.area).sum();
        assert!((leaf_area - 24.0).abs() < 1e-3);
    }

    /// A deterministic pseudo-random number in [0, 1) for `i`.
    fn hash01(i: u64) -> f32 {
        let mut z = i.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Refines a cube wall irregularly (three levels, neighbours left coarse), puts an
    /// arbitrary value on every vertex, and compares the interpolated field on both sides of
    /// every leaf edge inside a scene triangle.
    #[test]
    fn the_refined_field_is_continuous_across_every_edge() {
        let scene = cube();
        let mut mesh = LightingMesh::build(&scene, 0.5);
        for round in 0..3u64 {
            let picks: Vec<ElementId> = mesh
                .leaves()
                .filter(|(_, e)| e.triangle < 2)
                .map(|(id, _)| id)
                .filter(|&id| hash01(round * 7919 + u64::from(id.0)) < 0.35)
                .collect();
            let splits = mesh.split_many(&picks);
            assert_eq!(splits.len(), picks.len());
            for s in &splits {
                for &c in &s.children {
                    let child = &mesh.elements()[c.index()];
                    assert_eq!(child.parent, Some(s.parent));
                    assert_eq!(child.level, mesh.elements()[s.parent.index()].level + 1);
                }
            }
        }
        assert!(!mesh.hanging_vertices().is_empty(), "the refinement leaves hanging vertices");
        for (v, s) in mesh.illuminance_mut().iter_mut().enumerate() {
            s.direct.lux = [hash01(v as u64); 3];
            s.indirect.lux = [hash01(1_000_003 + v as u64); 3];
        }
        mesh.constrain_hanging_vertices();
        let delta = 1e-5f32;
        let mut compared = 0;
        for (_, e) in mesh.leaves().filter(|(_, e)| e.triangle < 2) {
            for k in 0..3 {
                let (p, q) = (e.corners[k], e.corners[(k + 1) % 3]);
                let on_edge = p + 0.3 * (q - p);
                let normal = (q - p).perp().normalize() * delta;
                let (a, b) = (on_edge + normal, on_edge - normal);
                let inside = |x: Vec2| x.x >= 0.0 && x.y >= 0.0 && x.x + x.y <= 1.0;
                if !(inside(a) && inside(b)) {
                    continue;
                }
                let fa = mesh.illuminance_at(e.triangle, (a.x, a.y));
                let fb = mesh.illuminance_at(e.triangle, (b.x, b.y));
                assert!((fa.direct[0] - fb.direct[0]).abs() < 2e-3, "direct crack at {on_edge}: {fa:?} vs {fb:?}");
                assert!((fa.indirect[0] - fb.indirect[0]).abs() < 2e-3, "indirect crack at {on_edge}");
                compared += 1;
            }
        }
        assert!(compared > 100, "{compared} edges compared");
    }
}
