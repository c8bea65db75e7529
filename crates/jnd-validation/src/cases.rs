//! The validation cases: each names what it checks, where its reference comes from and its
//! tolerance, and computes its points with the lighting crate as a user would (DEPT on the
//! lighting mesh, then `jnd lux`'s sensor readings or the mesh's values).

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::{DVec3, Vec3};
use jnd_image::luminance;
use jnd_lighting::density::DensityFilter;
use jnd_lighting::sensors::direct_illuminance;
use jnd_lighting::{
    Dept, DeptConfig, Illuminance, LightingMesh, Method, PhotonBudget, Replicates, Sensor, SensorEstimate,
    SensorSettings, SolverConfig, TimeLimit, read_sensors,
};
use jnd_scene::{Light, Material, MerlBrdf, Ray, Scene, SurfaceMaterial, axis_aligned_box};

use crate::ValidationError;
use crate::analytic;
use crate::summary::{Summary, Tolerance};

/// How hard to work.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Effort {
    /// The reduced set for CI: fewer photons, fewer mesh sizes.
    pub quick: bool,
    /// The folder holding the bundled scenes.
    pub scenes: PathBuf,
    /// Seed of every run.
    pub seed: u64,
    /// A MERL `.binary` file for the KDKS study, if there is one.
    pub merl: Option<PathBuf>,
}

impl Effort {
    /// Photons for a case whose full run traces `full` (an eighth in quick mode).
    fn photons(&self, full: u64) -> u64 {
        if self.quick { full / 8 } else { full }
    }
}

/// One computed value beside its reference.
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    /// What the point is (position or face coordinates).
    pub label: String,
    /// Its coordinate along the case's line of points (for plots).
    pub x: f64,
    /// The computed value (lux).
    pub computed: f64,
    /// The reference value (lux).
    pub reference: f64,
    /// The error the computation states for itself (95 % half-width, lux), where it does.
    pub stated_error: Option<f64>,
    /// The reference's own error (95 % half-width, lux; 0 for analytic answers).
    pub reference_error: f64,
}

impl PointResult {
    /// Whether the difference lies within the two stated errors, when there is one.
    pub fn covered(&self) -> Option<bool> {
        self.stated_error.map(|e| (self.computed - self.reference).abs() <= e + self.reference_error)
    }
}

/// A case that ran.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    /// Short name.
    pub name: String,
    /// What it checks.
    pub checks: String,
    /// Where the reference comes from.
    pub reference: String,
    /// Its tolerance.
    pub tolerance: Tolerance,
    /// The axis label when the points lie along a line, for the plot.
    pub line: Option<String>,
    /// Every point.
    pub points: Vec<PointResult>,
    /// The errors.
    pub summary: Summary,
    /// Wall time (s).
    pub seconds: f64,
}

/// What running a case gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// It ran.
    Ran(CaseResult),
    /// It could not run here, and why.
    Skipped {
        /// The case.
        name: String,
        /// Why.
        reason: String,
    },
}

/// What a case's computation returns.
#[derive(Debug)]
pub enum Computed {
    /// Its points.
    Points(Vec<PointResult>),
    /// Why it did not run.
    Skipped(String),
}

type Compute = fn(&Effort) -> Result<Computed, ValidationError>;

/// A validation case.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    /// Short name.
    pub name: &'static str,
    /// What it checks.
    pub checks: &'static str,
    /// Where the reference comes from.
    pub reference: &'static str,
    /// How far it may be off.
    pub tolerance: Tolerance,
    /// The axis label when its points lie along a line.
    pub line: Option<&'static str>,
    compute: Compute,
}

impl Case {
    /// Runs the case.
    ///
    /// # Errors
    /// When its scene or data cannot be read, or the simulation refuses it.
    pub fn run(&self, effort: &Effort) -> Result<Outcome, ValidationError> {
        let start = Instant::now();
        Ok(match (self.compute)(effort)? {
            Computed::Skipped(reason) => Outcome::Skipped { name: self.name.into(), reason },
            Computed::Points(points) => {
                let computed: Vec<f64> = points.iter().map(|p| p.computed).collect();
                let reference: Vec<f64> = points.iter().map(|p| p.reference).collect();
                Outcome::Ran(CaseResult {
                    name: self.name.into(),
                    checks: self.checks.into(),
                    reference: self.reference.into(),
                    tolerance: self.tolerance,
                    line: self.line.map(String::from),
                    summary: Summary::of(&computed, &reference, self.tolerance),
                    points,
                    seconds: start.elapsed().as_secs_f64(),
                })
            }
        })
    }
}

const fn within(mean: f64, max: f64) -> Tolerance {
    Tolerance { mean, max }
}

/// Every case, in the order of the report.
pub fn all_cases() -> Vec<Case> {
    vec![
        Case {
            name: "cube-direct",
            checks: "Direct illuminance at 20 points on the walls of the 2 m cube with a 100 cd point source at its centre (exact shadow-ray computation of `jnd lux`).",
            reference: "Analytic: E = I cos θ / d².",
            tolerance: within(0.005, 0.01),
            line: None,
            compute: cube_direct,
        },
        Case {
            name: "cube-energy",
            checks: "Area-mean total illuminance over the lighting mesh of the same cube (ρ = 0.5) after DEPT: the energy balance of the interreflections.",
            reference: "Analytic: Φ / (A (1 − ρ)) with Φ = 400π lm, A = 24 m².",
            tolerance: within(0.02, 0.02),
            line: None,
            compute: cube_energy,
        },
        Case {
            name: "furnace",
            checks: "Total illuminance at 20 points of a closed cube whose every surface emits 10 cd/m² and reflects ρ = 0.5.",
            reference: "Analytic: M / (1 − ρ) with M = π L.",
            tolerance: within(0.02, 0.02),
            line: None,
            compute: furnace,
        },
        Case {
            name: "sphere",
            checks: "Indirect illuminance at 10 points inside a diffuse sphere (R = 1 m, ρ = 0.5, 100 cd at the centre), gathered over the DEPT mesh.",
            reference: "Analytic: Φ ρ / (4π R² (1 − ρ)) = 100 lx.",
            tolerance: within(0.03, 0.03),
            line: None,
            compute: sphere,
        },
        Case {
            name: "cube-energy-shr",
            checks: "The cube's energy balance (as cube-energy) with `--method ddl+shr`: DDL's direct light and hierarchical radiosity's indirect light, run until the unshot power is 10⁻³ of the first reflected.",
            reference: "Analytic: Φ / (A (1 − ρ)) with Φ = 400π lm, A = 24 m².",
            tolerance: within(0.02, 0.02),
            line: None,
            compute: cube_energy_shr,
        },
        Case {
            name: "furnace-shr",
            checks: "The furnace (as furnace) with `--method ddl+shr`, read at the same 20 sensors.",
            reference: "Analytic: M / (1 − ρ) with M = π L.",
            tolerance: within(0.02, 0.02),
            line: None,
            compute: furnace_shr,
        },
        Case {
            name: "sphere-shr",
            checks: "Indirect illuminance at the sphere's 10 points (as sphere) with `--method ddl+shr`: a curved surface shooting at itself through its clusters.",
            reference: "Analytic: Φ ρ / (4π R² (1 − ρ)) = 100 lx.",
            tolerance: within(0.02, 0.03),
            line: None,
            compute: sphere_shr,
        },
        Case {
            name: "cornell-shr",
            checks: "Area-mean indirect illuminance of each of the Cornell box's 16 surfaces with `--method ddl+shr`, on the default mesh.",
            reference: "DEPT on the same mesh, 16.8 M photons: the flux its IDEPT buckets received on each surface over its area, unfiltered (computed in the run).",
            tolerance: within(0.02, 0.05),
            line: Some("surface (index among the box's 16)"),
            compute: cornell_shr,
        },
        Case {
            name: "mirror-hemisphere",
            checks: "Total illuminance at 12 points along a meridian of a diffuse hemisphere closed by a perfect mirror, the source 0.3 m above the mirror: exact direct light plus the mesh's indirect light, which holds what the mirror reflects.",
            reference: "Analytic by image sources: Σ I cos θ / d² over the source and its image, plus 2 Φ ρ / (4π R² (1 − ρ)).",
            tolerance: within(0.02, 0.03),
            line: Some("polar angle from the top (°)"),
            compute: mirror_hemisphere,
        },
        Case {
            name: "mirror-quarter-sphere",
            checks: "Total illuminance at 12 points along the quarter circle z = 0 of a diffuse quarter sphere closed by two perpendicular mirrors, the source 0.3 m off both.",
            reference: "Analytic by image sources: the source and three images, plus 4 Φ ρ / (4π R² (1 − ρ)).",
            tolerance: within(0.02, 0.03),
            line: Some("angle from the y axis (°)"),
            compute: mirror_quarter_sphere,
        },
        Case {
            name: "rectangle-source",
            checks: "Direct illuminance along a line on a black floor under a 1 m × 1 m Lambertian emitter (1000 cd/m²) 1 m above it.",
            reference: "Analytic: π L F with F from corner rectangles (Howell's catalogue, factor B-3).",
            tolerance: within(0.005, 0.01),
            line: Some("x (m)"),
            compute: rectangle_source,
        },
        Case {
            name: "khodulev-cube",
            checks: "Total illuminance at 8 floor points of the CUBE test: a 10 m cube, a 50 000 cd isotropic source at its centre, white diffuse walls ρ = 2/3.",
            reference: "Khodulev and Kopylov's CUBE test, totals computed by an established lighting simulation program (data/khodulev-cube.csv).",
            tolerance: within(0.02, 0.02),
            line: Some("floor point"),
            compute: khodulev_cube,
        },
        Case {
            name: "office-radiance",
            checks: "Total illuminance at 47 sensors of a furnished office (scenes/office.gltf): asymmetric IES downlights turned different ways, a partition casting shadows, a wall mirror reflecting a spot's beam across the work plane, a luminous ceiling panel and a point light; `jnd lux --method dept --target-error 0.005`, whose stated 95 % error is tabled.",
            reference: "Radiance 6.0a, `rtrace -I` without the irradiance cache, independent runs averaged (data/radiance-office.csv, written by data/radiance-office/make_office_reference.py; its provenance in the file's header).",
            tolerance: within(0.01, 0.02),
            line: Some("sensor"),
            compute: office_radiance,
        },
        Case {
            name: "kdks",
            checks: "Floor illuminance of the CUBE test with a measured BRDF on the floor, computed with the BRDF and with its averaged diffuse and specular coefficients (the KDKS approximation of Myszkowski 2002, §3.2).",
            reference: "The same simulation with the measured BRDF; CIE tolerances (10 % mean, 20 % per point).",
            tolerance: within(0.10, 0.20),
            line: Some("floor point"),
            compute: kdks,
        },
    ]
}

pub(crate) fn load(effort: &Effort, name: &str) -> Result<Scene, ValidationError> {
    Ok(Scene::load(&effort.scenes.join(name))?)
}

/// Runs DEPT on `scene` and returns the mesh.
pub(crate) fn solve(
    scene: &Scene,
    h: f32,
    photons: u64,
    seed: u64,
    filter: Option<DensityFilter>,
) -> Result<LightingMesh, ValidationError> {
    let mesh = LightingMesh::build(scene, h);
    let mut config = DeptConfig::for_mesh(&mesh, seed);
    if let Some(f) = filter {
        config.filter = f;
    }
    let config = SolverConfig { dept: config, ..SolverConfig::for_mesh(&mesh, seed) };
    let mut solver = Method::Dept.solver(scene, mesh, config)?;
    let Ok(_) =
        solver.run::<std::convert::Infallible>(&mut PhotonBudget(photons), |_, _| std::ops::ControlFlow::Continue(()));
    Ok(solver.into_mesh())
}

/// Runs `--method ddl+shr` on `scene` to completion and returns the mesh.
fn solve_shr(scene: &Scene, h: f32) -> Result<LightingMesh, ValidationError> {
    let mesh = LightingMesh::build(scene, h);
    let config = SolverConfig::for_mesh(&mesh, 1);
    let mut solver = Method::DdlShr.solver(scene, mesh, config)?;
    let Ok(_) = solver.run::<std::convert::Infallible>(&mut TimeLimit(std::time::Duration::from_secs(3600)), |_, _| {
        std::ops::ControlFlow::Continue(())
    });
    Ok(solver.into_mesh())
}

/// `jnd lux --method dept --target-error target` on a uniform mesh of element size `h`:
/// replicate solutions until every sensor's 95 % error is within `target` of its reading,
/// or `photons` are traced.
fn lux_to_accuracy(
    scene: &Scene,
    sensors: &[Sensor],
    h: f32,
    filter: Option<DensityFilter>,
    (target, photons): (f32, u64),
    seed: u64,
) -> Result<Vec<SensorEstimate>, ValidationError> {
    let mesh = LightingMesh::build(scene, h);
    let mut config = SolverConfig::for_mesh(&mesh, seed);
    if let Some(f) = filter {
        config.dept.filter = f;
    }
    let mut replicates = Replicates::new(scene, &mesh, Method::Dept, config)?;
    let settings = SensorSettings { seed, ..SensorSettings::default() };
    Ok(replicates.run_to_accuracy(sensors, &settings, target, |n, _| n < photons).estimates)
}

/// The relative error (95 %) the cases that state their error run to.
const ACCURACY_TARGET: f32 = 0.005;

/// A wide filter for fields known to be smooth.
fn smooth(h: f32, max_radius: f32) -> DensityFilter {
    DensityFilter { target_relative_error: 0.01, min_radius: 1.5 * h, max_radius }
}

/// The mesh's values at the surface a sensor lies on (found by a short ray against its normal).
fn on_mesh(scene: &Scene, mesh: &LightingMesh, s: &Sensor) -> Illuminance {
    let ray = Ray { origin: s.position + 1e-3 * s.normal, direction: -s.normal, t_min: 0.0, t_max: 1e-2 };
    scene.bvh().closest_hit(&ray).map(|h| mesh.illuminance_at(h.triangle, h.barycentrics)).unwrap_or_default()
}

/// Points on the 2 m cube's walls away from the edges, with inward normals.
pub fn cube_wall_points(count: usize) -> Vec<Sensor> {
    (0..count)
        .map(|i| {
            let axis = i % 3;
            let side = if (i / 3) % 2 == 0 { -1.0 } else { 1.0 };
            let mut p = [0.0f32; 3];
            p[axis] = side;
            p[(axis + 1) % 3] = (i as f32 * 0.618_034).fract() * 1.6 - 0.8;
            p[(axis + 2) % 3] = (i as f32 * 0.381_966 + 0.2).fract() * 1.6 - 0.8;
            let mut n = [0.0f32; 3];
            n[axis] = -side;
            Sensor { position: Vec3::from(p), normal: Vec3::from(n) }
        })
        .collect()
}

fn label(p: Vec3) -> String {
    format!("({:.3}, {:.3}, {:.3})", p.x, p.y, p.z)
}

fn cube_direct(effort: &Effort) -> Result<Computed, ValidationError> {
    let scene = load(effort, "analytic-cube.gltf")?;
    Ok(Computed::Points(
        cube_wall_points(20)
            .iter()
            .enumerate()
            .map(|(i, s)| PointResult {
                label: label(s.position),
                x: i as f64,
                computed: f64::from(luminance(direct_illuminance(&scene, s, 64))),
                reference: analytic::point_source(100.0, DVec3::ZERO, s.position.as_dvec3(), s.normal.as_dvec3()),
                stated_error: None,
                reference_error: 0.0,
            })
            .collect(),
    ))
}

fn cube_energy(effort: &Effort) -> Result<Computed, ValidationError> {
    let scene = load(effort, "analytic-cube.gltf")?;
    Ok(cube_energy_of(&solve(&scene, 0.1, effort.photons(4_000_000), effort.seed, None)?))
}

fn cube_energy_shr(effort: &Effort) -> Result<Computed, ValidationError> {
    let scene = load(effort, "analytic-cube.gltf")?;
    Ok(cube_energy_of(&solve_shr(&scene, 0.1)?))
}

fn cube_energy_of(mesh: &LightingMesh) -> Computed {
    let flux = 400.0 * std::f64::consts::PI;
    Computed::Points(vec![PointResult {
        label: "area mean".into(),
        x: 0.0,
        computed: f64::from(luminance(mesh.mean_illuminance().total())),
        reference: flux / 24.0 + analytic::enclosure_mean_indirect(flux, 24.0, 0.5),
        stated_error: None,
        reference_error: 0.0,
    }])
}

fn grey(rho: f32, emission: f32) -> SurfaceMaterial {
    SurfaceMaterial::lambertian(format!("rho {rho}"), [rho; 3], [emission; 3])
}

fn sensor_points(scene: &Scene, mesh: &LightingMesh, sensors: &[Sensor], seed: u64) -> Vec<(Sensor, f64, f64, f64)> {
    let settings = SensorSettings { seed, ..SensorSettings::default() };
    sensors
        .iter()
        .zip(read_sensors(scene, mesh, sensors, &settings))
        .map(|(s, r)| (*s, f64::from(r.lux()), f64::from(luminance(r.direct)), f64::from(luminance(r.indirect))))
        .collect()
}

fn furnace_scene() -> Scene {
    let walls = axis_aligned_box(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    Scene::new(walls, vec![grey(0.5, 10.0)], Vec::new(), Vec::new())
}

fn furnace(effort: &Effort) -> Result<Computed, ValidationError> {
    let scene = furnace_scene();
    let mesh = solve(&scene, 0.2, effort.photons(4_000_000), effort.seed, Some(smooth(0.2, 1.0)))?;
    Ok(furnace_points(&scene, &mesh, effort.seed))
}

fn furnace_shr(effort: &Effort) -> Result<Computed, ValidationError> {
    let scene = furnace_scene();
    Ok(furnace_points(&scene, &solve_shr(&scene, 0.2)?, effort.seed))
}

fn furnace_points(scene: &Scene, mesh: &LightingMesh, seed: u64) -> Computed {
    let expected = analytic::furnace(std::f64::consts::PI * 10.0, 0.5);
    let points = sensor_points(scene, mesh, &cube_wall_points(20), seed);
    Computed::Points(
        points
            .into_iter()
            .enumerate()
            .map(|(i, (s, total, _, _))| PointResult {
                label: label(s.position),
                x: i as f64,
                computed: total,
                reference: expected,
                stated_error: None,
                reference_error: 0.0,
            })
            .collect(),
    )
}

/// The point of a facetted sphere's surface in direction `d` from `from`, facing `from`.
fn sphere_point(scene: &Scene, from: Vec3, d: Vec3) -> Option<Sensor> {
    let hit = scene.bvh().closest_hit(&Ray::new(from, d.normalize()))?;
    let n = if hit.geometric_normal.dot(d) < 0.0 { hit.geometric_normal } else { -hit.geometric_normal };
    Some(Sensor { position: hit.point, normal: n })
}

/// Ten points spread over the sphere's inside.
fn sphere_sensors(scene: &Scene) -> Vec<Sensor> {
    (0..10)
        .filter_map(|i| {
            let t = i as f32 / 10.0;
            let d = Vec3::new((7.0 * t).cos(), 1.8 * t - 0.9, (7.0 * t).sin());
            sphere_point(scene, Vec3::ZERO, d)
        })
        .collect()
}

fn sphere_indirect(sensors: &[Sensor], indirect: impl Iterator<Item = (f64, Option<f64>)>) -> Computed {
    let expected = analytic::sphere_indirect(400.0 * std::f64::consts::PI, 1.0, 0.5);
    Computed::Points(
        sensors
            .iter()
            .zip(indirect)
            .enumerate()
            .map(|(i, (s, (computed, stated_error)))| PointResult {
                label: label(s.position),
                x: i as f64,
                computed,
                reference: expected,
                stated_error,
                reference_error: 0.0,
            })
            .collect(),
    )
}

fn sphere(effort: &Effort) -> Result<Computed, ValidationError> {
    let scene = load(effort, "sphere.gltf")?;
    let sensors = sphere_sensors(&scene);
    let budget = (ACCURACY_TARGET, effort.photons(8_000_000));
    let estimates = lux_to_accuracy(&scene, &sensors, 0.1, Some(smooth(0.1, 0.6)), budget, effort.seed)?;
    let indirect = estimates.iter().map(|e| (f64::from(luminance(e.reading.indirect)), Some(f64::from(e.lux_error))));
    Ok(sphere_indirect(&sensors, indirect))
}

fn sphere_shr(effort: &Effort) -> Result<Computed, ValidationError> {
    let scene = load(effort, "sphere.gltf")?;
    let sensors = sphere_sensors(&scene);
    let mesh = solve_shr(&scene, 0.1)?;
    let readings = sensor_points(&scene, &mesh, &sensors, effort.seed);
    Ok(sphere_indirect(&sensors, readings.into_iter().map(|(_, _, _, indirect)| (indirect, None))))
}

/// The area-mean indirect illuminance of each surface of `mesh` (lux, luminance).
fn surface_means(mesh: &LightingMesh) -> Vec<f64> {
    let mut sums = vec![(0.0f64, 0.0f64); mesh.surface_count() as usize];
    for (_, e) in mesh.leaves() {
        let mean = e.vertices.iter().map(|&v| luminance(mesh.illuminance()[v.index()].indirect.lux)).sum::<f32>() / 3.0;
        let s = &mut sums[e.surface.index()];
        s.0 += f64::from(e.area) * f64::from(mean);
        s.1 += f64::from(e.area);
    }
    sums.into_iter().map(|(lit, area)| lit / area.max(f64::MIN_POSITIVE)).collect()
}

fn cornell_shr(effort: &Effort) -> Result<Computed, ValidationError> {
    let scene = load(effort, "cornell-box.gltf")?;
    let h = LightingMesh::default_element_size(&scene);
    let mut mesh = LightingMesh::build(&scene, h);
    let mut dept = Dept::new(&scene, &mesh, DeptConfig::for_mesh(&mesh, effort.seed))?;
    for _ in 0..256 {
        dept.run_batch(&mut mesh);
    }
    let reference = dept.indirect_by_surface(&mesh);
    let computed = surface_means(&solve_shr(&scene, h)?);
    Ok(Computed::Points(
        computed
            .into_iter()
            .zip(reference)
            .enumerate()
            .map(|(i, (computed, reference))| PointResult {
                label: format!("surface {i}"),
                x: i as f64,
                computed,
                reference,
                stated_error: None,
                reference_error: 0.0,
            })
            .collect(),
    ))
}

/// Points along a great circle of a mirrored sphere, shaded as exact direct light from the
/// real source plus the mesh's indirect light.
fn mirrored(
    effort: &Effort,
    file: &str,
    source: DVec3,
    mirrors: &[DVec3],
    along: impl Fn(f32) -> Vec3,
) -> Result<Computed, ValidationError> {
    let scene = load(effort, file)?;
    let mesh = solve(&scene, 0.05, effort.photons(16_000_000), effort.seed, Some(smooth(0.05, 0.3)))?;
    let images = analytic::image_sources(source, mirrors);
    let flux = 400.0 * std::f64::consts::PI;
    let uniform = images.len() as f64 * analytic::sphere_indirect(flux, 1.0, 0.5);
    let mut points = Vec::new();
    for k in 0..12 {
        let degrees = 5.0 + 80.0 * k as f32 / 11.0;
        let Some(s) = sphere_point(&scene, source.as_vec3(), along(degrees.to_radians()) - source.as_vec3()) else {
            continue;
        };
        let direct = f64::from(luminance(direct_illuminance(&scene, &s, 64)));
        let indirect = f64::from(luminance(on_mesh(&scene, &mesh, &s).indirect));
        let (p, n) = (s.position.as_dvec3(), s.normal.as_dvec3());
        let reference = images.iter().map(|&m| analytic::point_source(100.0, m, p, n)).sum::<f64>() + uniform;
        points.push(PointResult {
            label: label(s.position),
            x: f64::from(degrees),
            computed: direct + indirect,
            reference,
            stated_error: None,
            reference_error: 0.0,
        });
    }
    Ok(Computed::Points(points))
}

fn mirror_hemisphere(effort: &Effort) -> Result<Computed, ValidationError> {
    mirrored(effort, "mirror-hemisphere.gltf", DVec3::new(0.0, 0.3, 0.0), &[DVec3::Y], |a| {
        Vec3::new(a.sin(), a.cos(), 0.0)
    })
}

fn mirror_quarter_sphere(effort: &Effort) -> Result<Computed, ValidationError> {
    mirrored(effort, "mirror-quarter-sphere.gltf", DVec3::new(0.3, 0.3, 0.0), &[DVec3::Y, DVec3::X], |a| {
        Vec3::new(a.sin(), a.cos(), 0.0)
    })
}

fn rectangle_source(_: &Effort) -> Result<Computed, ValidationError> {
    let l = 1000.0f32;
    let floor = jnd_scene::quad(
        Vec3::new(-3.0, 0.0, -3.0),
        Vec3::new(-3.0, 0.0, 3.0),
        Vec3::new(3.0, 0.0, 3.0),
        Vec3::new(3.0, 0.0, -3.0),
        0,
    );
    // Wound to face down.
    let lamp = jnd_scene::quad(
        Vec3::new(-0.5, 1.0, -0.5),
        Vec3::new(0.5, 1.0, -0.5),
        Vec3::new(0.5, 1.0, 0.5),
        Vec3::new(-0.5, 1.0, 0.5),
        1,
    );
    let triangles: Vec<_> = floor.into_iter().chain(lamp).collect();
    debug_assert!(triangles[0].geometric_normal().y > 0.0 && triangles[2].geometric_normal().y < 0.0);
    let scene = Scene::new(triangles, vec![grey(0.0, 0.0), grey(0.0, l)], Vec::new(), Vec::new());
    let points = (0..13)
        .map(|k| {
            let x = -1.5 + 0.25 * k as f32;
            let s = Sensor { position: Vec3::new(x, 0.0, 0.2), normal: Vec3::Y };
            let f = analytic::rectangle_factor(f64::from(x), 0.2, (-0.5, 0.5), (-0.5, 0.5), 1.0);
            PointResult {
                label: label(s.position),
                x: f64::from(x),
                computed: f64::from(luminance(direct_illuminance(&scene, &s, 64))),
                reference: std::f64::consts::PI * f64::from(l) * f,
                stated_error: None,
                reference_error: 0.0,
            }
        })
        .collect();
    Ok(Computed::Points(points))
}

/// A sensor and Radiance's reading there: total lux and its 95 % error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadianceReading {
    /// Where and facing what.
    pub sensor: Sensor,
    /// Total illuminance (lux), the mean of the runs.
    pub lux: f64,
    /// 95 % half-width of that mean (lux).
    pub error: f64,
}

/// The office's Radiance reference (data/radiance-office.csv): columns
/// `x,y,z,nx,ny,nz,lux,spread_lux,…`, `spread_lux` the standard deviation across the `runs`
/// the header's `# runs:` line gives.
pub fn radiance_office_reference() -> Result<Vec<RadianceReading>, ValidationError> {
    let path = Path::new("data/radiance-office.csv");
    let bad = |line: usize, reason: String| ValidationError::Data { path: path.into(), line, reason };
    let text = include_str!("../data/radiance-office.csv");
    let runs: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("# runs:"))
        .and_then(|r| r.trim().parse().ok())
        .ok_or_else(|| bad(0, "no `# runs: N` line".into()))?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| bad(0, "no header".into()))?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    let column =
        |name: &str| columns.iter().position(|c| *c == name).ok_or_else(|| bad(1, format!("no `{name}` column")));
    let at: Vec<usize> =
        ["x", "y", "z", "nx", "ny", "nz", "lux", "spread_lux"].into_iter().map(column).collect::<Result<_, _>>()?;
    let mut rows = Vec::new();
    for (i, line) in lines {
        let fields: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad(i + 1, "not numbers".into()))?;
        let get = |k: usize| fields.get(at[k]).copied().ok_or_else(|| bad(i + 1, "too few fields".into()));
        let v = |a: usize| -> Result<Vec3, ValidationError> {
            Ok(Vec3::new(get(a)? as f32, get(a + 1)? as f32, get(a + 2)? as f32))
        };
        let sensor = Sensor { position: v(0)?, normal: v(3)?.normalize() };
        // Student's t for the runs' degrees of freedom is near 2 for the 8 or more runs used.
        let error = 2.0 * get(7)? / runs.sqrt();
        rows.push(RadianceReading { sensor, lux: get(6)?, error });
    }
    Ok(rows)
}

fn office_radiance(effort: &Effort) -> Result<Computed, ValidationError> {
    let scene = load(effort, "office.gltf")?;
    let reference = radiance_office_reference()?;
    let sensors: Vec<Sensor> = reference.iter().map(|r| r.sensor).collect();
    let h = LightingMesh::default_element_size(&scene);
    let budget = (ACCURACY_TARGET, effort.photons(400_000_000));
    let estimates = lux_to_accuracy(&scene, &sensors, h, None, budget, effort.seed)?;
    Ok(Computed::Points(
        reference
            .iter()
            .zip(estimates)
            .enumerate()
            .map(|(i, (r, e))| PointResult {
                label: label(r.sensor.position),
                x: i as f64,
                computed: f64::from(e.reading.lux()),
                reference: r.lux,
                stated_error: Some(f64::from(e.lux_error)),
                reference_error: r.error,
            })
            .collect(),
    ))
}

/// The CUBE test's reference points: face-local (u, v) and total lux.
pub fn khodulev_reference() -> Result<Vec<(f32, f32, f64)>, ValidationError> {
    let path = Path::new("data/khodulev-cube.csv");
    let bad = |line: usize, reason: &str| ValidationError::Data { path: path.into(), line, reason: reason.into() };
    let mut rows = Vec::new();
    let text = include_str!("../data/khodulev-cube.csv");
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
    match lines.next() {
        Some((_, "u,v,lux")) => {}
        other => return Err(bad(other.map_or(0, |(i, _)| i + 1), "the header must be `u,v,lux`")),
    }
    for (i, line) in lines {
        let f: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad(i + 1, "not three numbers"))?;
        let [u, v, lux] = f[..] else { return Err(bad(i + 1, "not three numbers")) };
        rows.push((u as f32, v as f32, lux));
    }
    Ok(rows)
}

/// The CUBE test's scene, with `floor` as the material of the face y = 0.
fn khodulev_scene(floor: Material) -> Scene {
    let mut walls = axis_aligned_box(Vec3::ZERO, Vec3::splat(10.0), true, 0);
    for t in &mut walls {
        if t.vertices.iter().all(|v| v.y == 0.0) {
            t.material = 1;
        }
    }
    let white = grey(2.0 / 3.0, 0.0);
    let floor = SurfaceMaterial { name: "floor".into(), material: floor, ..white.clone() };
    let light = Light::Point { position: Vec3::splat(5.0), intensity: [50_000.0; 3] };
    Scene::new(walls, vec![white, floor], vec![light], Vec::new())
}

fn khodulev_floor(effort: &Effort, floor: Material) -> Result<Vec<(String, f64)>, ValidationError> {
    let scene = khodulev_scene(floor);
    let mesh = solve(&scene, 0.25, effort.photons(16_000_000), effort.seed, None)?;
    let reference = khodulev_reference()?;
    let sensors: Vec<Sensor> = reference
        .iter()
        .map(|&(u, v, _)| Sensor { position: Vec3::new(5.0 + 5.0 * u, 0.0, 5.0 + 5.0 * v), normal: Vec3::Y })
        .collect();
    Ok(sensor_points(&scene, &mesh, &sensors, effort.seed)
        .into_iter()
        .zip(&reference)
        .map(|((_, total, _, _), &(u, v, _))| (format!("({u}, {v})"), total))
        .collect())
}

fn khodulev_cube(effort: &Effort) -> Result<Computed, ValidationError> {
    let reference = khodulev_reference()?;
    let computed = khodulev_floor(effort, Material::Lambertian { reflectance: [2.0 / 3.0; 3] })?;
    Ok(Computed::Points(
        computed
            .into_iter()
            .zip(reference)
            .enumerate()
            .map(|(i, ((label, c), (_, _, r)))| PointResult {
                label,
                x: i as f64,
                computed: c,
                reference: r,
                stated_error: None,
                reference_error: 0.0,
            })
            .collect(),
    ))
}

fn kdks(effort: &Effort) -> Result<Computed, ValidationError> {
    let Some(path) = &effort.merl else {
        return Ok(Computed::Skipped("no MERL file: pass --merl FILE.binary (or set JND_MERL) to run it".into()));
    };
    let brdf = MerlBrdf::load(path).map_err(|e| ValidationError::Merl { path: path.clone(), reason: e.to_string() })?;
    let (kd, ks) = brdf.averaged_coefficients();
    let measured = khodulev_floor(effort, Material::measured(brdf))?;
    // Averaged coefficients: Lambertian k_d plus a mirror-like lobe of k_s.
    let approximated = khodulev_floor(effort, Material::Glossy { diffuse: kd, specular: ks, exponent: 10_000.0 })?;
    Ok(Computed::Points(
        approximated
            .into_iter()
            .zip(measured)
            .enumerate()
            .map(|(i, ((label, a), (_, m)))| PointResult {
                label,
                x: i as f64,
                computed: a,
                reference: m,
                stated_error: None,
                reference_error: 0.0,
            })
            .collect(),
    ))
}

/// One mesh size of the discretisation study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyRow {
    /// Target element size (m).
    pub element_size: f32,
    /// Elements in the mesh.
    pub elements: usize,
    /// Photons traced.
    pub photons: u64,
    /// Mean relative error of the mesh's direct illuminance at the cube's wall points.
    pub mean_relative_error: f64,
    /// Largest relative error there.
    pub max_relative_error: f64,
}

/// Myszkowski's (2002, §3.2) discretisation study: the error of a non-adaptive mesh's direct illuminance
/// (DDEPT, a filter one element ring wide) against `I cos θ / d²` in the analytic cube, at
/// several element sizes with the same photon count.
///
/// # Errors
/// When the bundled cube cannot be read.
pub fn discretisation_study(effort: &Effort) -> Result<Vec<StudyRow>, ValidationError> {
    let scene = load(effort, "analytic-cube.gltf")?;
    let sizes: &[f32] = if effort.quick { &[0.5, 0.25, 0.125] } else { &[0.5, 0.25, 0.125, 0.0625] };
    let photons = effort.photons(8_000_000);
    let sensors = cube_wall_points(20);
    sizes
        .iter()
        .map(|&h| {
            let filter = DensityFilter { target_relative_error: 1e-4, min_radius: 1.5 * h, max_radius: 1.5 * h };
            let mesh = solve(&scene, h, photons, effort.seed, Some(filter))?;
            let computed: Vec<f64> =
                sensors.iter().map(|s| f64::from(luminance(on_mesh(&scene, &mesh, s).direct))).collect();
            let reference: Vec<f64> = sensors
                .iter()
                .map(|s| analytic::point_source(100.0, DVec3::ZERO, s.position.as_dvec3(), s.normal.as_dvec3()))
                .collect();
            let summary = Summary::of(&computed, &reference, Tolerance { mean: 1.0, max: 1.0 });
            Ok(StudyRow {
                element_size: h,
                elements: mesh.leaves().count(),
                photons,
                mean_relative_error: summary.mean_relative_error,
                max_relative_error: summary.max_relative_error,
            })
        })
        .collect()
}
