//! SHR: shooting hierarchical radiosity, link-less and cluster-based (Myszkowski 2002,
//! §1.4.1, after Myszkowski and Kunii's cluster-based progressive radiosity), for the
//! indirect light of diffuse scenes with few polygons.
//!
//! **What it computes.** Progressive radiosity (Cohen, Chen, Wallace and Greenberg 1988):
//! every surface holds the power it has received but not yet reflected, `Φ = Σ ρ ∫ E_unshot
//! dA`. A step takes the surface with the most unshot power, and every surface with at least
//! [`ShrConfig::shoot_share`] of that, and shoots all of their power to every vertex of the
//! mesh at once; what each vertex receives is added to its indirect illuminance and to its
//! own unshot store. (Shooting the brightest alone, as classic progressive radiosity does,
//! costs a walk of every receiver per surface: three times slower on a room of 800
//! surfaces; shooting all at once, a Jacobi sweep, wastes steps on dim ones.) The first shot comes from the lights: the exact
//! direct illuminance at every vertex (shadow rays for point-like lights and their mirror
//! images, Lambert's formula and stratified feelers for area lights), which is the unshot
//! store the surfaces start with. The solution is deterministic, and the unshot power left
//! bounds what is still missing: a mean indirect illuminance short by about
//! `Φ_unshot / (A (1 − ρ̄))`, which is the error [`Shr`] reports and the run stops on.
//!
//! **Hierarchy without links.** Nothing is stored between shots. Each surface's elements form
//! a binary tree of clusters (median splits of their centroids), and the surfaces' trees are
//! clustered in turn into one for the scene, so that the small surfaces of a distant piece of
//! furniture shoot as one cluster when they face the same way; a cluster
//! carries its power's centroid, a bounding radius about it, its area and the cone of its
//! normals. For each receiver vertex the tree is walked from the root: a cluster whose radius
//! is below [`ShrConfig::size_ratio`] of its distance, wholly above the receiver's horizon,
//! and whose elements all face the receiver (or all turn away), shoots as a point, `E = (Σ Φ_i n_i · ω) cos θ_r / (π d²)`
//! (the sum makes the emission cosine exact for a curved cluster whose elements all face the
//! receiver), with one shadow ray to the cluster's element with the most power. A cluster too
//! large or too curved for that is opened. An element the walk reaches shoots by Lambert's
//! exact point-to-polygon factor; near the receiver it is cut in four, down to
//! [`ShrConfig::max_shooter_depth`], so that the pieces of an element a nearby occluder
//! shades in part each get their own shadow ray. Clusters of small patches are thus secondary
//! emitters for distant receivers, and only nearby receivers pay for the detail. (The disc
//! form factor of Wallace, Elmquist and Haines, `Φ cos θ_s cos θ_r / (π d² + A)`, was tried
//! for the clusters: it undercounts off its axis, 1.3 % on a furnace's mean against the
//! point's 0.6 % over.)
//!
//! **Rims and planes.** A vertex on a surface's rim receives a hair inside its elements
//! (10⁻³ of an element size): exactly on the rim it would see the surface meeting it there
//! edge-on and receive nothing from it, where its elements' points next to it see half their
//! sky filled by it. A receiver closer than a quarter of that to a shooter's plane counts as
//! in it, so that where one surface passes through another, rounding does not decide which
//! side a vertex on the line of intersection is on.
//!
//! **Receivers refined by the transfer error.** After a shot, a leaf whose three vertices
//! received amounts differing by more than [`ShrConfig::transfer_error`] of the light already
//! there is split (to [`ShrConfig::max_level`]): linear interpolation would misplace that
//! shot's light over the element. The new vertices get the earlier shots' light interpolated
//! (pushed down the hierarchy) plus this shot's, computed exactly, and every later shot
//! computes them. Vertices another method's refinement makes (DDL's) follow by
//! interpolation from their edge's ends: SHR keeps its own, coarser hierarchy, as the
//! paper's SHR stored its light on a fixed mesh.
//!
//! SHR transports diffuse reflection only: the diffuse part of glossy and measured materials
//! reflects, mirrors and glass absorb. Scenes with specular transport belong to IDEPT.

use glam::Vec3;
use jnd_image::{Rgb, luminance};
use jnd_scene::Scene;
use rayon::prelude::*;

use crate::direct::{RIM_NUDGE, clip_above, configuration_factor, direct_illuminance_refined, inside};
use crate::ids::{ElementId, VertexId};
use crate::mesh::{Estimate, LightingMesh, Split};
use crate::method::{Components, LightingMethod, MethodMesh, StepReport};

/// An element is cut in four for its shadow rays when its radius exceeds this share of its
/// distance to the receiver: the shadow of a nearby occluder then falls across it in pieces.
const VISIBILITY_RATIO: f32 = 0.5;

/// SHR's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShrConfig {
    /// Unshot power, as a share of the power first reflected, at which SHR is complete.
    pub residual: f64,
    /// A step shoots every surface whose unshot power is at least this share of the
    /// brightest's (1: the brightest alone, classic progressive radiosity; 0: all at once,
    /// a Jacobi sweep).
    pub shoot_share: f64,
    /// A cluster shoots as a point when its radius is below this share of its distance.
    pub size_ratio: f32,
    /// Times an element near a receiver may be cut in four for its shadow rays.
    pub max_shooter_depth: u8,
    /// A receiver leaf is split when a shot's illuminance at its vertices differs by more
    /// than this share of the illuminance already there.
    pub transfer_error: f32,
    /// Splits below the uniform mesh at most, for receiver refinement.
    pub max_level: u8,
    /// Edges shorter than this (m) are not split.
    pub min_edge_m: f32,
    /// Shadow feelers per area-light triangle in the light shot.
    pub area_light_rays: u32,
    /// Shadow feelers where an area light is partly hidden.
    pub penumbra_rays: u32,
}

impl ShrConfig {
    /// Defaults for a mesh of element size `h`: complete at 10⁻³ of the first reflected
    /// power unshot, clusters as points below a quarter of their distance, elements cut to a
    /// quarter of their side near a receiver, receivers refined one level where a shot varies
    /// by 10 % of the light there across a leaf.
    pub fn for_element_size(h: f32) -> Self {
        Self {
            residual: 1e-3,
            shoot_share: 0.25,
            size_ratio: 0.25,
            max_shooter_depth: 2,
            transfer_error: 0.1,
            max_level: 1,
            min_edge_m: (h / 16.0).max(1e-3),
            area_light_rays: 16,
            penumbra_rays: 256,
        }
    }
}

/// A cluster of a surface's elements.
#[derive(Debug, Clone)]
struct Cluster {
    /// Total area (m²).
    area: f32,
    /// Area-weighted mean unit normal.
    normal: Vec3,
    /// Largest angle between an element's normal and `normal` (rad).
    cone: f32,
    /// Two sub-clusters, or the base element it is.
    content: Content,
}

#[derive(Debug, Clone, Copy)]
enum Content {
    Inner([u32; 2]),
    Element(ElementId),
}

/// A cluster's power for one shot.
#[derive(Debug, Clone, Copy, Default)]
struct Power {
    /// `Σ Φ_i n_i` per colour channel (lm): the cluster's intensity towards `ω` is
    /// `S · ω / π` where every element faces `ω`.
    moment: [Vec3; 3],
    /// Luminous power (lm), the luminance of `Σ Φ_i`.
    luminous: f32,
    /// The power's centroid (m).
    centre: Vec3,
    /// Radius about `centre` bounding the cluster (m).
    radius: f32,
    /// The base element with the most power, which shadow rays aim at.
    anchor: ElementId,
    /// That element's luminous power (lm).
    anchor_power: f32,
}

/// The scene's cluster tree: each surface's elements clustered, the surfaces' clusters
/// clustered in turn.
#[derive(Debug, Clone)]
struct ClusterTree {
    /// Children before parents.
    clusters: Vec<Cluster>,
    root: Option<u32>,
}

/// A point that receives light: a vertex, pushed off its surface, and its unit normal.
#[derive(Debug, Clone, Copy)]
struct Receiver {
    point: Vec3,
    normal: Vec3,
}

/// What a receiver gathers from a shot.
#[derive(Debug, Clone, Copy, Default)]
struct Gathered {
    /// Illuminance (lux, RGB).
    lux: Rgb,
    /// Shadow rays cast for it.
    rays: u64,
}

/// The shot last made, kept so that vertices its refinement creates receive it exactly.
#[derive(Debug)]
struct Shot {
    power: Vec<Power>,
    /// What each vertex received from it (lux, RGB).
    received: Vec<Rgb>,
}

/// Shooting hierarchical radiosity on the lighting mesh, writing the indirect component.
#[derive(Debug)]
pub struct Shr<'s> {
    scene: &'s Scene,
    config: ShrConfig,
    tree: ClusterTree,
    /// Base (level 0) elements' flat normals, by element id.
    base_normal: Vec<Vec3>,
    /// Where each vertex receives: moved a little into its elements, so that a vertex on
    /// a surface's rim sees the surface meeting it there as its elements' points next to
    /// it do (not edge-on).
    receivers: Vec<Vec3>,
    /// The vertices SHR computes: the uniform mesh's and those its own refinement makes.
    receiving: Vec<VertexId>,
    /// Every other vertex (made by another method's refinement) with its edge's ends, in
    /// the order they were made: their values are interpolated, as on a fixed mesh.
    followers: Vec<[VertexId; 3]>,
    /// Direct illuminance per vertex from the light shot (lux, luminance).
    direct: Vec<f32>,
    /// A receiver this close to a shooter's plane (m) is in it: vertices on the line where
    /// one surface passes through another get nothing from it, whichever side rounding puts
    /// them on (a quarter of the rim's shift, which must still see its neighbour).
    on_plane: f32,
    /// Indirect illuminance received per vertex (lux, RGB).
    received: Vec<Rgb>,
    /// Illuminance received and not yet reflected per vertex (lux, RGB).
    unshot: Vec<Rgb>,
    /// Diffuse reflectance per leaf element, by element id.
    reflectance: Vec<Rgb>,
    /// Luminous power reflected after the light shot (lm): the scale of the residual.
    first_power: f64,
    /// Luminous power still unshot (lm).
    unshot_power: f64,
    /// Area-weighted mean diffuse reflectance (luminance).
    mean_reflectance: f64,
    total_area: f64,
    shots: u64,
    last: Option<Shot>,
    complete: bool,
}

impl<'s> Shr<'s> {
    /// SHR for `scene` on `mesh`; its first step shoots the lights.
    pub fn new(scene: &'s Scene, mesh: &LightingMesh, config: ShrConfig) -> Self {
        let elements = mesh.elements();
        let base_normal: Vec<Vec3> =
            elements.iter().map(|e| scene.triangles()[e.triangle as usize].geometric_normal()).collect();
        let mut by_surface: Vec<Vec<ElementId>> = vec![Vec::new(); mesh.surface_count() as usize];
        for (id, e) in elements.iter().enumerate().filter(|(_, e)| e.parent.is_none()) {
            by_surface[e.surface.index()].push(ElementId::from_index(id));
        }
        let tree = ClusterTree::build(mesh, &base_normal, by_surface);
        let mut shr = Self {
            scene,
            config,
            tree,
            base_normal,
            receivers: Vec::new(),
            receiving: (0..mesh.vertices().len()).map(VertexId::from_index).collect(),
            followers: Vec::new(),
            direct: Vec::new(),
            on_plane: 0.25 * RIM_NUDGE * mesh.element_size(),
            received: Vec::new(),
            unshot: Vec::new(),
            reflectance: Vec::new(),
            first_power: 0.0,
            unshot_power: f64::INFINITY,
            mean_reflectance: 0.0,
            total_area: 0.0,
            shots: 0,
            last: None,
            complete: false,
        };
        // The mean direction from each vertex into the elements around it.
        let mut inward = vec![Vec3::ZERO; mesh.vertices().len()];
        for (id, e) in elements.iter().enumerate().filter(|(_, e)| e.parent.is_none()) {
            let c = mesh.centroid(ElementId::from_index(id));
            for &v in &e.vertices {
                inward[v.index()] += (c - mesh.vertices()[v.index()].position).normalize_or_zero();
            }
        }
        let nudge = RIM_NUDGE * mesh.element_size();
        shr.receivers =
            mesh.vertices().iter().zip(inward).map(|(v, d)| inside(v.position, v.normal, d, nudge)).collect();
        shr.received = vec![[0.0; 3]; mesh.vertices().len()];
        shr.direct = vec![0.0; mesh.vertices().len()];
        shr.unshot = shr.received.clone();
        shr.grow_reflectance(mesh);
        let (mut weighted, mut area) = (0.0f64, 0.0f64);
        for (id, e) in mesh.leaves() {
            weighted += f64::from(e.area * luminance(shr.reflectance[id.index()]));
            area += f64::from(e.area);
        }
        shr.mean_reflectance = weighted / area.max(f64::MIN_POSITIVE);
        shr.total_area = area;
        shr
    }

    /// Whether vertex `v` takes its values from its edge's ends rather than from shots.
    fn follows(&self, v: VertexId) -> bool {
        self.followers.binary_search_by_key(&v, |f| f[0]).is_ok()
    }

    /// The diffuse reflectance of the leaves `mesh` has beyond those known.
    fn grow_reflectance(&mut self, mesh: &LightingMesh) {
        let known = self.reflectance.len();
        self.reflectance.resize(mesh.elements().len(), [0.0; 3]);
        for (id, e) in mesh.elements().iter().enumerate().skip(known) {
            let tri = &self.scene.triangles()[e.triangle as usize];
            let c = (e.corners[0] + e.corners[1] + e.corners[2]) / 3.0;
            self.reflectance[id] = self.scene.material_of(e.triangle).at(tri.uv(c.x, c.y)).diffuse_reflectance();
        }
    }

    /// The light shot: exact direct illuminance at every vertex, all of it unshot.
    fn shoot_lights(&mut self, mesh: &LightingMesh) -> u64 {
        let (rays, partial) = (self.config.area_light_rays, self.config.penumbra_rays);
        let direct: Vec<(Rgb, u64)> = self
            .receiving
            .par_iter()
            .map(|&v| {
                let normal = mesh.vertices()[v.index()].normal;
                direct_illuminance_refined(self.scene, self.receivers[v.index()], normal, rays, partial)
            })
            .collect();
        let mut cast = 0;
        for (&v, (lux, rays)) in self.receiving.iter().zip(direct) {
            self.unshot[v.index()] = lux;
            self.direct[v.index()] = luminance(lux);
            cast += rays;
        }
        self.interpolate_followers();
        cast
    }

    /// Sets every follower's values to the mean of its edge's ends.
    fn interpolate_followers(&mut self) {
        for &[m, p, q] in &self.followers {
            let (m, p, q) = (m.index(), p.index(), q.index());
            self.received[m] = std::array::from_fn(|k| 0.5 * (self.received[p][k] + self.received[q][k]));
            self.unshot[m] = std::array::from_fn(|k| 0.5 * (self.unshot[p][k] + self.unshot[q][k]));
            self.direct[m] = 0.5 * (self.direct[p] + self.direct[q]);
        }
    }

    /// Unshot luminous power per surface, and each base element's unshot power (lm, RGB).
    fn unshot_powers(&self, mesh: &LightingMesh) -> (Vec<f64>, Vec<Rgb>) {
        let elements = mesh.elements();
        let mut surface = vec![0.0f64; mesh.surface_count() as usize];
        let mut base = vec![[0.0f32; 3]; elements.len()];
        for (id, e) in mesh.leaves() {
            let rho = self.reflectance[id.index()];
            let flux: Rgb = std::array::from_fn(|k| {
                rho[k] * e.area * e.vertices.iter().map(|&v| self.unshot[v.index()][k]).sum::<f32>() / 3.0
            });
            let mut root = id;
            while let Some(p) = elements[root.index()].parent {
                root = p;
            }
            for k in 0..3 {
                base[root.index()][k] += flux[k];
            }
            surface[e.surface.index()] += f64::from(luminance(flux));
        }
        (surface, base)
    }

    /// Vertex `v` as a receiver.
    fn receiver(&self, mesh: &LightingMesh, v: VertexId) -> Receiver {
        Receiver { point: self.receivers[v.index()], normal: mesh.vertices()[v.index()].normal }
    }

    /// What the shot `shot` brings to `receiver`.
    fn receive(&self, mesh: &LightingMesh, shot: &Shot, receiver: Receiver) -> Gathered {
        let mut e = Gathered::default();
        if let Some(root) = self.tree.root {
            self.cluster_light(mesh, &shot.power, root, receiver, &mut e);
        }
        e
    }

    /// What the cluster `id` shoots to `receiver`: as a whole where it is small against the
    /// distance and wholly in front, else by its children, down to elements.
    fn cluster_light(&self, mesh: &LightingMesh, power: &[Power], id: u32, receiver: Receiver, e: &mut Gathered) {
        let Receiver { point: p, normal: n } = receiver;
        let (c, w) = (&self.tree.clusters[id as usize], &power[id as usize]);
        if w.luminous <= 0.0 {
            return;
        }
        let to_p = p - w.centre;
        let d = to_p.length();
        // The receiver faces away from every point of the cluster, or a flat cluster
        // (every element in one plane) faces away from the receiver.
        if n.dot(-to_p) <= -w.radius || (c.cone == 0.0 && c.normal.dot(to_p) <= self.on_plane) {
            return;
        }
        if w.radius < self.config.size_ratio * d {
            let omega = to_p / d;
            let (facing, sin_cone) = (c.normal.dot(omega), c.cone.min(std::f32::consts::FRAC_PI_2).sin());
            if facing <= -sin_cone {
                return;
            }
            let cos_r = -n.dot(omega);
            // A cluster across the receiver's horizon is only partly seen: it is opened, down
            // to elements, whose Lambert factor clips them to the horizon exactly.
            let coherent = facing >= sin_cone || c.cone == 0.0;
            if coherent && cos_r * d > w.radius {
                let scale = cos_r / (std::f32::consts::PI * d * d);
                let lit = std::array::from_fn(|k| w.moment[k].dot(omega) * scale);
                self.add_if_visible(receiver, mesh.centroid(w.anchor), self.base_normal[w.anchor.index()], lit, e);
                return;
            }
        }
        match c.content {
            Content::Inner([a, b]) => {
                self.cluster_light(mesh, power, a, receiver, e);
                self.cluster_light(mesh, power, b, receiver, e);
            }
            Content::Element(el) => {
                let corners = mesh.elements()[el.index()].vertices.map(|v| mesh.vertices()[v.index()].position);
                let normal = self.base_normal[el.index()];
                let area = mesh.elements()[el.index()].area;
                let exitance: Rgb = std::array::from_fn(|k| w.moment[k].dot(normal) / area);
                self.piece_light(corners, normal, exitance, 0, receiver, e);
            }
        }
    }

    /// Adds `lit` (lux, RGB) when `receiver` sees the shooter's point `at` (normal
    /// `normal`). The ray ends a little off the shooter's surface: rays that graze it (from a
    /// receiver at the edge where the two meet) must not hit it.
    fn add_if_visible(&self, receiver: Receiver, at: Vec3, normal: Vec3, lit: Rgb, e: &mut Gathered) {
        if lit.iter().all(|&x| x <= 0.0) {
            return;
        }
        let bvh = self.scene.bvh();
        e.rays += 1;
        if !bvh.occluded(receiver.point, receiver.normal, at + 4.0 * bvh.epsilon() * normal) {
            for k in 0..3 {
                e.lux[k] += lit[k].max(0.0);
            }
        }
    }

    /// A flat triangle of uniform `exitance` (lm/m², RGB) shooting by Lambert's factor, cut
    /// in four while it is large against its distance so that each piece has its own
    /// shadow ray.
    fn piece_light(&self, t: [Vec3; 3], normal: Vec3, exitance: Rgb, depth: u8, receiver: Receiver, e: &mut Gathered) {
        let Receiver { point: p, normal: n } = receiver;
        let centre = (t[0] + t[1] + t[2]) / 3.0;
        let to_p = p - centre;
        if normal.dot(to_p) <= self.on_plane {
            return;
        }
        let radius = t.iter().map(|c| c.distance(centre)).fold(0.0f32, f32::max);
        if radius < VISIBILITY_RATIO * to_p.length() || depth >= self.config.max_shooter_depth {
            // Lambert's exact point-to-polygon factor for the part above the receiver, with
            // one shadow ray.
            let clipped = clip_above(&t, p, n);
            if clipped.len() >= 3 {
                let f = configuration_factor(p, n, &clipped);
                self.add_if_visible(receiver, centre, normal, exitance.map(|m| m * f), e);
            }
            return;
        }
        let m = [(t[0] + t[1]) / 2.0, (t[1] + t[2]) / 2.0, (t[2] + t[0]) / 2.0];
        for piece in [[t[0], m[0], m[2]], [m[0], t[1], m[1]], [m[2], m[1], t[2]], m] {
            self.piece_light(piece, normal, exitance, depth + 1, receiver, e);
        }
    }

    /// Shoots the unshot power of the surfaces `shooting` (`base`: per base element) to
    /// every vertex it computes; with the shadow rays cast.
    fn shoot(&mut self, mesh: &LightingMesh, shooting: &[bool], base: &[Rgb]) -> (Shot, u64) {
        let elements = mesh.elements();
        let shot_base: Vec<Rgb> =
            base.iter().zip(elements).map(|(b, e)| if shooting[e.surface.index()] { *b } else { [0.0; 3] }).collect();
        let power = self.tree.powers(mesh, &self.base_normal, &shot_base);
        for (v, vertex) in mesh.vertices().iter().enumerate() {
            if shooting[vertex.surface.index()] {
                self.unshot[v] = [0.0; 3];
            }
        }
        let mut shot = Shot { power, received: Vec::new() };
        let got: Vec<Gathered> =
            self.receiving.par_iter().map(|&v| self.receive(mesh, &shot, self.receiver(mesh, v))).collect();
        shot.received = vec![[0.0; 3]; mesh.vertices().len()];
        let mut rays = 0;
        for (&v, g) in self.receiving.iter().zip(got) {
            shot.received[v.index()] = g.lux;
            rays += g.rays;
        }
        (shot, rays)
    }

    /// The leaves a shot's `received` values vary too much across, against `before` (the
    /// total illuminance at the vertices before it).
    fn refinement(&self, mesh: &LightingMesh, received: &[Rgb], before: &[f32]) -> Vec<ElementId> {
        let position = |v: VertexId| mesh.vertices()[v.index()].position;
        mesh.leaves()
            .filter(|(_, e)| e.level < self.config.max_level)
            .filter(|(_, e)| e.vertices.iter().all(|&v| !self.follows(v)))
            .filter(|(_, e)| {
                let [a, b, c] = e.vertices;
                let shortest = position(a)
                    .distance(position(b))
                    .min(position(b).distance(position(c)))
                    .min(position(c).distance(position(a)));
                if shortest < 2.0 * self.config.min_edge_m {
                    return false;
                }
                let got = e.vertices.map(|v| luminance(received[v.index()]));
                let spread = got.iter().fold(f32::MIN, |m, &x| m.max(x)) - got.iter().fold(f32::MAX, |m, &x| m.min(x));
                let there = e.vertices.iter().map(|&v| before[v.index()]).sum::<f32>() / 3.0;
                spread > self.config.transfer_error * there.max(f32::MIN_POSITIVE)
            })
            .map(|(id, _)| id)
            .collect()
    }

    /// Writes the indirect illuminance received into `mesh`.
    fn write(&self, mesh: &mut MethodMesh<'_>) {
        for (v, lux) in self.received.iter().enumerate() {
            mesh.set_indirect(VertexId::from_index(v), Estimate { lux: *lux, samples: self.shots, variance: 0.0 });
        }
    }
}

impl ClusterTree {
    /// The tree over the base elements of each surface (`by_surface`), then over the
    /// surfaces.
    fn build(mesh: &LightingMesh, normals: &[Vec3], by_surface: Vec<Vec<ElementId>>) -> Self {
        let mut tree = Self { clusters: Vec::new(), root: None };
        let mut surfaces = Vec::new();
        for ids in by_surface.into_iter().filter(|ids| !ids.is_empty()) {
            let leaves: Vec<(u32, Vec3)> = ids
                .iter()
                .map(|&id| {
                    let e = &mesh.elements()[id.index()];
                    let leaf =
                        Cluster { area: e.area, normal: normals[id.index()], cone: 0.0, content: Content::Element(id) };
                    tree.clusters.push(leaf);
                    (tree.clusters.len() as u32 - 1, mesh.centroid(id))
                })
                .collect();
            let centre = leaves.iter().map(|l| l.1).sum::<Vec3>() / leaves.len() as f32;
            surfaces.push((tree.group(leaves), centre));
        }
        if !surfaces.is_empty() {
            tree.root = Some(tree.group(surfaces));
        }
        tree
    }

    /// Clusters `items` (clusters and their centres) by median splits along the longest
    /// axis of the centres.
    fn group(&mut self, mut items: Vec<(u32, Vec3)>) -> u32 {
        if let [(id, _)] = items[..] {
            return id;
        }
        let (lo, hi) = items.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), (_, c)| (lo.min(*c), hi.max(*c)));
        let axis = (hi - lo).max_position();
        let half = items.len() / 2;
        items.select_nth_unstable_by(half, |a, b| a.1[axis].total_cmp(&b.1[axis]).then(a.0.cmp(&b.0)));
        let rest = items.split_off(half);
        let (a, b) = (self.group(items), self.group(rest));
        let (ca, cb) = (&self.clusters[a as usize], &self.clusters[b as usize]);
        let area = ca.area + cb.area;
        let normal = (ca.normal * ca.area + cb.normal * cb.area).normalize_or_zero();
        let spread = |c: &Cluster| c.normal.dot(normal).clamp(-1.0, 1.0).acos() + c.cone;
        // Exactly flat when both halves are flat and parallel.
        let cone = if ca.cone == 0.0 && cb.cone == 0.0 && ca.normal == cb.normal {
            0.0
        } else if normal == Vec3::ZERO {
            std::f32::consts::PI
        } else {
            spread(ca).max(spread(cb))
        };
        self.clusters.push(Cluster { area, normal, cone, content: Content::Inner([a, b]) });
        self.clusters.len() as u32 - 1
    }

    /// Every cluster's power for a shot of the base elements' powers `base` (lm, RGB),
    /// children before parents (the order they were built in).
    fn powers(&self, mesh: &LightingMesh, normals: &[Vec3], base: &[Rgb]) -> Vec<Power> {
        let mut out = vec![Power::default(); self.clusters.len()];
        for (i, c) in self.clusters.iter().enumerate() {
            out[i] = match c.content {
                Content::Element(id) => {
                    let phi = base[id.index()];
                    let centre = mesh.centroid(id);
                    let radius = mesh.elements()[id.index()]
                        .vertices
                        .iter()
                        .map(|&v| mesh.vertices()[v.index()].position.distance(centre))
                        .fold(0.0f32, f32::max);
                    let luminous = luminance(phi).max(0.0);
                    Power {
                        moment: phi.map(|x| x * normals[id.index()]),
                        luminous,
                        centre,
                        radius,
                        anchor: id,
                        anchor_power: luminous,
                    }
                }
                Content::Inner([a, b]) => {
                    let (pa, pb) = (out[a as usize], out[b as usize]);
                    let luminous = pa.luminous + pb.luminous;
                    let centre = if luminous > 0.0 {
                        (pa.centre * pa.luminous + pb.centre * pb.luminous) / luminous
                    } else {
                        (pa.centre + pb.centre) / 2.0
                    };
                    let radius = (pa.centre.distance(centre) + pa.radius).max(pb.centre.distance(centre) + pb.radius);
                    let strongest = if pa.anchor_power >= pb.anchor_power { pa } else { pb };
                    Power {
                        moment: std::array::from_fn(|k| pa.moment[k] + pb.moment[k]),
                        luminous,
                        centre,
                        radius,
                        anchor: strongest.anchor,
                        anchor_power: strongest.anchor_power,
                    }
                }
            };
        }
        out
    }
}

impl LightingMethod for Shr<'_> {
    fn name(&self) -> &'static str {
        "shr"
    }

    fn writes(&self) -> Components {
        Components::INDIRECT
    }

    fn step(&mut self, mesh: &mut MethodMesh<'_>) -> StepReport {
        let mut report = StepReport::default();
        if self.shots == 0 {
            report.shadow_rays = self.shoot_lights(mesh);
            self.shots = 1;
            let (surface, _) = self.unshot_powers(mesh);
            self.first_power = surface.iter().sum();
            self.unshot_power = self.first_power;
            self.complete = self.first_power <= 0.0;
            self.write(mesh);
            return report;
        }
        let (surface, base) = self.unshot_powers(mesh);
        let brightest = surface.iter().copied().fold(0.0f64, f64::max);
        if brightest <= 0.0 {
            self.complete = true;
            return report;
        }
        let shooting: Vec<bool> =
            surface.iter().map(|&p| p > 0.0 && p >= self.config.shoot_share * brightest).collect();
        let before: Vec<f32> = self.direct.iter().zip(&self.received).map(|(d, r)| d + luminance(*r)).collect();
        let (shot, rays) = self.shoot(mesh, &shooting, &base);
        report.shadow_rays = rays;
        for &v in &self.receiving {
            let got = shot.received[v.index()];
            for k in 0..3 {
                self.received[v.index()][k] += got[k];
                self.unshot[v.index()][k] += got[k];
            }
        }
        self.interpolate_followers();
        self.shots += 1;
        report.refine = self.refinement(mesh, &shot.received, &before);
        self.last = (!report.refine.is_empty()).then_some(shot);
        let (surface, _) = self.unshot_powers(mesh);
        self.unshot_power = surface.iter().sum();
        self.complete = self.unshot_power <= self.config.residual * self.first_power;
        self.write(mesh);
        report
    }

    fn is_complete(&self) -> bool {
        self.complete
    }

    fn follow_splits(&mut self, mesh: &LightingMesh, splits: &[Split]) {
        let known = self.received.len();
        let n = mesh.vertices().len();
        self.received.resize(n, [0.0; 3]);
        self.unshot.resize(n, [0.0; 3]);
        self.direct.resize(n, 0.0);
        self.receivers.resize(n, Vec3::ZERO);
        self.grow_reflectance(mesh);
        let elements = mesh.elements();
        // New midpoints and their edges' ends, each once.
        let mut fresh: Vec<(VertexId, VertexId, VertexId)> = Vec::new();
        let mut seen = rustc_hash::FxHashSet::default();
        for s in splits {
            let [a, b, c] = elements[s.parent.index()].vertices;
            for (p, q) in [(a, b), (b, c), (c, a)] {
                if let Some(m) = mesh.midpoint(p, q).filter(|&m| m.index() >= known && seen.insert(m)) {
                    for k in 0..3 {
                        self.received[m.index()][k] = 0.5 * (self.received[p.index()][k] + self.received[q.index()][k]);
                        self.unshot[m.index()][k] = 0.5 * (self.unshot[p.index()][k] + self.unshot[q.index()][k]);
                    }
                    self.direct[m.index()] = 0.5 * (self.direct[p.index()] + self.direct[q.index()]);
                    // On a rim when both ends are: the ends' shifts carry over.
                    let shift = |v: VertexId| self.receivers[v.index()] - mesh.vertices()[v.index()].position;
                    self.receivers[m.index()] = mesh.vertices()[m.index()].position + 0.5 * (shift(p) + shift(q));
                    fresh.push((m, p, q));
                }
            }
        }
        // Vertices the shot's own refinement made receive that shot exactly, in place of its
        // interpolation, and are computed from then on; other methods' vertices follow.
        let Some(shot) = self.last.take() else {
            self.followers.extend(fresh.iter().map(|&(m, p, q)| [m, p, q]));
            return;
        };
        let exact: Vec<Rgb> = fresh
            .par_iter()
            .map(|&(m, p, q)| {
                let got = self.receive(mesh, &shot, self.receiver(mesh, m)).lux;
                let (at_p, at_q) = (shot.received[p.index()], shot.received[q.index()]);
                std::array::from_fn(|k| got[k] - 0.5 * (at_p[k] + at_q[k]))
            })
            .collect();
        for (&(m, _, _), delta) in fresh.iter().zip(exact) {
            for k in 0..3 {
                self.received[m.index()][k] += delta[k];
                self.unshot[m.index()][k] += delta[k];
            }
            self.receiving.push(m);
        }
    }

    fn indirect_error(&self) -> Option<(f32, f32)> {
        if self.shots == 0 || !self.unshot_power.is_finite() {
            return None;
        }
        let missing = self.unshot_power / (self.total_area * (1.0 - self.mean_reflectance).max(1e-3));
        let received: f64 =
            self.received.iter().map(|r| f64::from(luminance(*r))).sum::<f64>() / self.received.len().max(1) as f64;
        Some((missing as f32, (missing / received.max(f64::MIN_POSITIVE)) as f32))
    }
}
