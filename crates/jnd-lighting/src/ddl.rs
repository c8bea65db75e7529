//! DDL: deterministic direct lighting with perceptually based adaptive mesh subdivision
//! (Myszkowski 2002, §1.2 and §1.4.1; Myszkowski, Khodulev and Kopylov's perceptual
//! subdivision; Volevich, Myszkowski, Khodulev and Kopylov 2000 for the use of the indirect
//! estimate).
//!
//! At every vertex of the mesh, the direct illuminance from every light is computed exactly:
//! one shadow ray for point, spot, goniometric and directional lights (`E = I(ω) cos θ / d²`,
//! `E = E⊥ cos θ`); for area lights Lambert's polygon formula times the visible share from
//! stratified shadow feelers, with more feelers where the share is partial (a penumbra).
//!
//! Then the mesh is refined. Each leaf edge is judged from the luminance its points will
//! have on the display: `L = ρ E / π`, through the Tumblin–Rushmeier operator (scene
//! adaptation: the mesh's area-weighted log-mean luminance) and clipped to the display. The
//! direct light is computed exactly at the edge's midpoint (or read at the vertices a split
//! of the neighbour already made inside it) and compared with what linear interpolation
//! between the edge's ends shows there; the elements along the edge are split when the two
//! differ by more than a number of brightness JNDs ([`jnd_hvs::BrightnessJnd`]). Comparing
//! the exact value with the interpolated one, rather than the two ends with each other,
//! leaves smooth gradients (which interpolation reproduces) coarse and refines shadow
//! boundaries and highlights, where it fails; the trial values become the new vertices'
//! values when the split happens. The luminance judged may add an estimate of the indirect
//! light ([`IndirectEstimate`]), which washes out discontinuities that direct light alone
//! would call visible, and so spares elements: the three perceptual criteria Myszkowski
//! (2002, §1.2) compares are direct light alone (Myszkowski, Khodulev and Kopylov), a
//! uniform ambient term (Gibson and Hubbold, "Perceptually-driven radiosity", 1997, after
//! Cohen, Chen, Wallace and Greenberg's ambient correction, 1988),
//!
//! ```text
//! E_ambient = Σ_e ρ_e Φ_e / ((1 − ρ̄) Σ_e A_e),    Φ_e = A_e E_direct,e,  ρ̄ = Σ_e ρ_e A_e / Σ_e A_e,
//! ```
//!
//! the first reflection of the direct flux spread evenly and multiplied by the bounces of a
//! closed room of mean reflectance ρ̄, and the indirect illuminance another method has put on
//! the mesh (Volevich, Myszkowski, Khodulev and Kopylov 2000). A radiometric criterion
//! (relative illuminance difference) is there to compare.
//!
//! DDL writes the direct component only. It is complete when a refinement pass splits
//! nothing. Every vertex's value is exact and deterministic: no random numbers are drawn.

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use glam::Vec3;
use jnd_hvs::BrightnessJnd;
use jnd_image::{DisplayModel, Rgb, luminance, tumblin_rushmeier_display_luminance};
use jnd_scene::Scene;
use rayon::prelude::*;

use crate::direct::{RIM_NUDGE, direct_illuminance_refined, inside};
use crate::ids::{ElementId, VertexId};
use crate::mesh::{Estimate, LightingMesh, Split};
use crate::method::{Components, LightingMethod, MethodMesh, StepReport, VertexDirect};

/// When an edge's ends differ too much.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Criterion {
    /// Predicted brightness on the display differs by more than `jnd` JNDs.
    Brightness {
        /// JNDs an edge may span.
        jnd: f64,
        /// The indirect light added to the direct.
        indirect: IndirectEstimate,
    },
    /// The direct illuminance differs from its interpolation by more than this fraction of
    /// the larger of the two.
    Radiometric {
        /// Relative difference an edge may span.
        relative: f64,
    },
}

/// The indirect light a brightness criterion adds to the direct light it judges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IndirectEstimate {
    /// None: direct light alone.
    None,
    /// The uniform ambient term `E_ambient` (see the module's documentation).
    Ambient,
    /// The indirect illuminance on the mesh, from another method.
    Mesh,
}

/// DDL's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DdlConfig {
    /// The subdivision criterion.
    pub criterion: Criterion,
    /// Shadow feelers per area-light triangle.
    pub area_light_rays: u32,
    /// Shadow feelers where an area light is partly hidden.
    pub penumbra_rays: u32,
    /// Splits below the uniform mesh at most.
    pub max_level: u8,
    /// Edges shorter than this (m) are not split.
    pub min_edge_m: f32,
    /// Vertices computed per step.
    pub vertices_per_step: usize,
    /// The display the criterion judges for.
    pub display: DisplayModel,
}

impl DdlConfig {
    /// Defaults for a mesh of element size `h`: one brightness JND with the indirect
    /// estimate, 16 feelers (256 in penumbrae), four levels of refinement (h/16) and edges
    /// no shorter than 1 mm.
    pub fn for_element_size(h: f32) -> Self {
        Self {
            criterion: Criterion::Brightness { jnd: 1.0, indirect: IndirectEstimate::Mesh },
            area_light_rays: 16,
            penumbra_rays: 256,
            max_level: 4,
            min_edge_m: (h / 64.0).max(1e-3),
            vertices_per_step: 8192,
            display: DisplayModel::default(),
        }
    }
}

/// Deterministic direct lighting on the mesh, refining it where the eye would notice.
#[derive(Debug)]
pub struct Ddl<'s> {
    scene: &'s Scene,
    config: DdlConfig,
    jnd: BrightnessJnd,
    /// Exact direct illuminance per vertex, once computed.
    direct: Vec<Option<Rgb>>,
    /// Luminance of the diffuse reflectance per vertex.
    reflectance: Vec<f32>,
    /// Per vertex, the sum of unit vectors into the leaves around it when it was made: where
    /// a vertex on a rim is lit ([`inside`]).
    inward: Vec<Vec3>,
    /// Vertices still to compute, in id order.
    pending: Vec<VertexId>,
    /// Direct illuminance at the midpoints of edges tried and not split yet.
    trials: HashMap<(VertexId, VertexId), Rgb>,
    complete: bool,
}

impl<'s> Ddl<'s> {
    /// DDL for `scene` on `mesh`, every vertex still to compute.
    pub fn new(scene: &'s Scene, mesh: &LightingMesh, config: DdlConfig) -> Self {
        let mut ddl = Self {
            scene,
            config,
            jnd: BrightnessJnd::new(f64::from(config.display.adaptation_luminance())),
            direct: Vec::new(),
            reflectance: Vec::new(),
            inward: Vec::new(),
            pending: Vec::new(),
            trials: HashMap::default(),
            complete: false,
        };
        ddl.grow(mesh);
        ddl
    }

    /// Takes in the vertices `mesh` has beyond those known: to compute, with the
    /// reflectance of an element using them.
    fn grow(&mut self, mesh: &LightingMesh) {
        let (known, n) = (self.direct.len(), mesh.vertices().len());
        if n == known {
            return;
        }
        self.direct.resize(n, None);
        self.reflectance.resize(n, 0.0);
        self.inward.resize(n, Vec3::ZERO);
        for (id, e) in mesh.leaves() {
            let rho = luminance(self.scene.material_of(e.triangle).material.diffuse_reflectance());
            let centroid = mesh.centroid(id);
            for &v in &e.vertices {
                if v.index() >= known {
                    self.reflectance[v.index()] = rho;
                    self.inward[v.index()] += (centroid - mesh.vertices()[v.index()].position).normalize_or_zero();
                }
            }
        }
        // Midpoints tried by a refinement pass are known already.
        let split: Vec<((VertexId, VertexId), VertexId)> =
            self.trials.keys().filter_map(|&(p, q)| mesh.midpoint(p, q).map(|m| ((p, q), m))).collect();
        for (edge, m) in split {
            if let Some(e) = self.trials.remove(&edge) {
                self.direct[m.index()] = Some(e);
            }
        }
        self.pending.extend((known..n).filter(|&v| self.direct[v].is_none()).map(VertexId::from_index));
    }

    /// The leaf elements the criterion splits, with the shadow rays its trials cast.
    fn refinement(&mut self, mesh: &LightingMesh) -> (Vec<ElementId>, u64) {
        let min_edge = self.config.min_edge_m;
        let position = |v: VertexId| mesh.vertices()[v.index()].position;
        // The edges of refinable leaves, each once.
        let mut edges: Vec<(VertexId, VertexId)> = Vec::new();
        let mut seen = HashSet::default();
        for (_, e) in mesh.leaves().filter(|(_, e)| e.level < self.config.max_level) {
            let [a, b, c] = e.vertices;
            for (p, q) in [(a, b), (b, c), (c, a)] {
                let key = (p.min(q), p.max(q));
                if position(p).distance(position(q)) >= 2.0 * min_edge && seen.insert(key) {
                    edges.push(key);
                }
            }
        }
        // Exact direct light at the midpoints of edges nothing has split or tried yet.
        let (rays, partial) = (self.config.area_light_rays, self.config.penumbra_rays);
        let nudge = RIM_NUDGE * mesh.element_size();
        let fresh: Vec<(VertexId, VertexId)> = edges
            .iter()
            .copied()
            .filter(|&(p, q)| mesh.midpoint(p, q).is_none() && !self.trials.contains_key(&(p, q)))
            .collect();
        let tried: Vec<(Rgb, u64)> = fresh
            .par_iter()
            .map(|&(p, q)| {
                let normal = mesh.vertices()[p.index()].normal;
                let (at, inward) =
                    (0.5 * (position(p) + position(q)), 0.5 * (self.inward[p.index()] + self.inward[q.index()]));
                direct_illuminance_refined(self.scene, inside(at, normal, inward, nudge), normal, rays, partial)
            })
            .collect();
        let cast = tried.iter().map(|t| t.1).sum();
        self.trials.extend(fresh.into_iter().zip(tried.into_iter().map(|t| t.0)));

        let values = mesh.illuminance();
        let direct = |v: VertexId| self.direct[v.index()].map_or(0.0, luminance);
        let estimate = match self.config.criterion {
            Criterion::Brightness { indirect, .. } => indirect,
            Criterion::Radiometric { .. } => IndirectEstimate::None,
        };
        let ambient = match estimate {
            IndirectEstimate::Ambient => ambient_illuminance(mesh, &direct, &self.reflectance),
            _ => 0.0,
        };
        let indirect = |v: VertexId| match estimate {
            IndirectEstimate::None => 0.0,
            IndirectEstimate::Ambient => ambient,
            IndirectEstimate::Mesh => luminance(values[v.index()].indirect.lux),
        };
        let adaptation = log_mean_luminance(mesh, &|v: VertexId| {
            f64::from(self.reflectance[v.index()] * (direct(v) + indirect(v))) / std::f64::consts::PI
        });
        let display = self.config.display;
        let lda = f64::from(display.adaptation_luminance());
        let shown = |rho: f32, illuminance: f32| {
            let scene = f64::from(rho * illuminance) / std::f64::consts::PI;
            tumblin_rushmeier_display_luminance(scene, adaptation, lda)
                .clamp(f64::from(display.black_level), f64::from(display.peak_luminance))
        };
        // Does the exact direct light `exact` at parameter `t` of edge (p, q) differ visibly
        // from the interpolation of its ends?
        let visible = |p: VertexId, q: VertexId, t: f32, exact: f32| {
            let lerp = |f: &dyn Fn(VertexId) -> f32| (1.0 - t) * f(p) + t * f(q);
            let (interpolated, between) = (lerp(&direct), lerp(&indirect));
            match self.config.criterion {
                Criterion::Brightness { jnd, .. } => {
                    let rho = self.reflectance[p.index()];
                    self.jnd.difference(shown(rho, exact + between), shown(rho, interpolated + between)) > jnd
                }
                Criterion::Radiometric { relative } => {
                    f64::from((exact - interpolated).abs()) > relative * f64::from(exact.max(interpolated)).max(1e-6)
                }
            }
        };
        let flagged: HashSet<(VertexId, VertexId)> = edges
            .par_iter()
            .copied()
            .filter(|&(p, q)| {
                if let Some(e) = self.trials.get(&(p, q)) {
                    return visible(p, q, 0.5, luminance(*e));
                }
                let along = mesh.edge_vertices(p, q);
                let n = along.len() - 1;
                // Vertices a neighbour's splits put inside the edge: exact values already.
                along[1..n].iter().any(|&m| {
                    let t = position(p).distance(position(m)) / position(p).distance(position(q));
                    visible(p, q, t, direct(m))
                })
            })
            .collect();
        let split = mesh
            .leaves()
            .filter(|(_, e)| e.level < self.config.max_level)
            .filter(|(_, e)| {
                let [a, b, c] = e.vertices;
                [(a, b), (b, c), (c, a)].iter().any(|&(p, q)| flagged.contains(&(p.min(q), p.max(q))))
            })
            .map(|(id, _)| id)
            .collect();
        (split, cast)
    }
}

/// `E_ambient` over the mesh's leaves, from the direct illuminance at their vertices and the
/// reflectance there (lux; 0 when the mean reflectance is 1 or more, an open bound).
fn ambient_illuminance(mesh: &LightingMesh, direct: &dyn Fn(VertexId) -> f32, reflectance: &[f32]) -> f32 {
    let (mut reflected, mut rho_area, mut area) = (0.0f64, 0.0f64, 0.0f64);
    for (_, e) in mesh.leaves() {
        let mean = |f: &dyn Fn(VertexId) -> f32| e.vertices.iter().map(|&v| f64::from(f(v))).sum::<f64>() / 3.0;
        let rho = mean(&|v| reflectance[v.index()]);
        let a = f64::from(e.area);
        reflected += rho * a * mean(direct);
        rho_area += rho * a;
        area += a;
    }
    let mean_rho = rho_area / area;
    if area > 0.0 && mean_rho < 1.0 { (reflected / ((1.0 - mean_rho) * area)) as f32 } else { 0.0 }
}

/// The area-weighted log-mean of `luminance` (cd/m²) over the leaves, at least 10⁻⁴.
fn log_mean_luminance(mesh: &LightingMesh, luminance: &dyn Fn(VertexId) -> f64) -> f64 {
    let (mut sum, mut area) = (0.0f64, 0.0f64);
    for (_, e) in mesh.leaves() {
        let mean = e.vertices.iter().map(|&v| luminance(v)).sum::<f64>() / 3.0;
        sum += f64::from(e.area) * (mean.max(1e-4)).ln();
        area += f64::from(e.area);
    }
    if area > 0.0 { (sum / area).exp() } else { 1.0 }
}

impl LightingMethod for Ddl<'_> {
    fn name(&self) -> &'static str {
        "ddl"
    }

    fn writes(&self) -> Components {
        Components::DIRECT
    }

    fn step(&mut self, mesh: &mut MethodMesh<'_>) -> StepReport {
        let mut report = StepReport::default();
        if !self.pending.is_empty() {
            report.shadow_rays = self.compute_pending(mesh, self.config.vertices_per_step);
        } else if mesh.element_room() < 4 {
            // The memory budget allows no further split: the vertices known are the answer.
            self.complete = true;
        } else {
            let (split, cast) = self.refinement(mesh);
            report.shadow_rays = cast;
            if split.is_empty() {
                self.complete = true;
            }
            report.refine = split;
        }
        // Every known value, hanging vertices included: the solver constrains those after.
        let rays = u64::from(self.config.area_light_rays);
        for (v, d) in self.direct.iter().enumerate() {
            if let Some(lux) = *d {
                mesh.set_direct(VertexId::from_index(v), Estimate { lux, samples: rays, variance: 0.0 });
            }
        }
        report
    }

    fn is_complete(&self) -> bool {
        self.complete
    }

    fn follow_splits(&mut self, mesh: &LightingMesh, _: &[Split]) {
        self.grow(mesh);
    }
}

impl VertexDirect for Ddl<'_> {
    fn compute_pending(&mut self, mesh: &LightingMesh, count: usize) -> u64 {
        let take = self.pending.len().min(count.max(1));
        let batch: Vec<VertexId> = self.pending.drain(..take).collect();
        let (rays, partial) = (self.config.area_light_rays, self.config.penumbra_rays);
        let nudge = RIM_NUDGE * mesh.element_size();
        let values: Vec<(Rgb, u64)> = batch
            .par_iter()
            .map(|&v| {
                let vertex = &mesh.vertices()[v.index()];
                let at = inside(vertex.position, vertex.normal, self.inward[v.index()], nudge);
                direct_illuminance_refined(self.scene, at, vertex.normal, rays, partial)
            })
            .collect();
        let mut cast = 0;
        for (&v, (e, n)) in batch.iter().zip(values) {
            self.direct[v.index()] = Some(e);
            cast += n;
        }
        cast
    }

    /// The pass over the vertices is done (a refinement pass may follow).
    fn vertices_done(&self) -> bool {
        self.pending.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;
    use jnd_scene::{Light, SurfaceMaterial, axis_aligned_box};

    use super::*;

    fn position(mesh: &LightingMesh, v: VertexId) -> Vec3 {
        mesh.vertices()[v.index()].position
    }

    fn grey() -> SurfaceMaterial {
        SurfaceMaterial::lambertian("grey", [0.5; 3], [0.0; 3])
    }

    /// The closed grey cube from −1 to 1 m, facing in, lit by a 100 cd point light at `light_at`.
    fn grey_cube(light_at: Vec3) -> Scene {
        let light = Light::Point { position: light_at, intensity: [100.0; 3] };
        Scene::new(axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0), vec![grey()], vec![light], vec![])
    }

    /// Direct light at every vertex equals `I cos θ / d²` for a point light inside a cube, to
    /// within what lighting the cube's rim vertices from [`RIM_NUDGE`] element sizes inside
    /// their elements moves it (0.5 mm here; `E = I h / d³` then changes by at most
    /// `3 · 0.5 mm / d`, 0.15 % at the nearest edge, 1 m away).
    #[test]
    fn direct_light_at_vertices_is_exact_for_a_point_light() {
        let light_at = Vec3::new(0.2, 0.5, -0.1);
        let scene = grey_cube(light_at);
        let mesh = LightingMesh::build(&scene, 0.5);
        let mut config = DdlConfig::for_element_size(0.5);
        config.max_level = 0;
        let mut ddl = Ddl::new(&scene, &mesh, config);
        let mut mesh = mesh;
        // Nothing is refined at level 0: the method alone writes every vertex.
        while !ddl.is_complete() {
            assert!(ddl.step(&mut MethodMesh::new(&mut mesh, Components::DIRECT)).refine.is_empty());
        }
        let mesh = &mesh;
        for (v, s) in mesh.illuminance().iter().enumerate() {
            let vertex = &mesh.vertices()[v];
            let d = light_at - position(mesh, VertexId::from_index(v));
            let expected = 100.0 * vertex.normal.dot(d.normalize()).max(0.0) / d.length_squared();
            let got = s.direct.lux[0];
            assert!((got - expected).abs() <= 2e-3 * expected.max(1.0), "vertex {v}: {got} lx, expected {expected}");
            assert_eq!(s.direct.variance, 0.0);
        }
    }

    /// In a closed grey cube (ρ = ½) every lumen of a 100 cd point light lands directly on
    /// the walls, so the ambient term is `ρ Φ / ((1 − ρ) A) = ½ · 400π / (½ · 24 m²)`, the mean
    /// indirect illuminance of such a room.
    #[test]
    fn the_ambient_term_is_the_mean_indirect_illuminance_of_a_closed_grey_room() {
        let scene = grey_cube(Vec3::new(0.2, 0.5, -0.1));
        let mesh = LightingMesh::build(&scene, 0.1);
        let mut ddl = Ddl::new(&scene, &mesh, DdlConfig::for_element_size(0.1));
        ddl.compute_pending(&mesh, usize::MAX);
        let direct = |v: VertexId| ddl.direct[v.index()].map_or(0.0, luminance);
        let ambient = ambient_illuminance(&mesh, &direct, &ddl.reflectance);
        let expected = 400.0 * std::f32::consts::PI / 24.0;
        assert!((ambient / expected - 1.0).abs() < 0.01, "{ambient} lx, expected {expected}");
    }
}
