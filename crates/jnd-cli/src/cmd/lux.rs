//! `jnd lux SCENE --points POINTS.csv -o OUT.csv`: what lux meters at sensor points read;
//! `--grid plane:z=H` lays a calculation grid on a work plane instead and reports its
//! Em, Emin, Emax, U0 and Ud (`jnd_lighting::grid`).
//!
//! By default the run goes on until every sensor's reading is within 1 % (relative, 95 %
//! confidence) by its own error estimate (replicate solutions; see
//! `jnd_lighting::accuracy`), or 600 s; `--target-error E` asks for another accuracy.
//! `--time-limit` or `--photons` alone bound one solution's run instead, as do `--lighting`,
//! `--save-lighting` and `--stop energy`. Every row has its `lux_error`: the replicates'
//! 95 % error, or, for one solution, its gather's own (the photon noise fixed in the
//! solution is not in it; `lux_error_covers` in `--json` says which).
//!
//! `-` as the points or the output is standard input or output, as Radiance's `rtrace`
//! reads points and writes values, so `jnd lux` sits in a pipeline.

use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::anyhow;
use serde_json::json;

use jnd_lighting::{
    Grid, GridSummary, Reading, Replicates, SensorEstimate, SensorSettings, WorkPlane, largest_relative_error,
    read_sensors_with_errors,
};

use super::solve::{PERCEPTUAL_TIME_CAP, RunEnd, SolveArgs, Stop, lighting_failure};
use crate::failure::{Failure, usage};
use crate::sensor_table::SensorTable;

/// Flags of `jnd lux`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scene (glTF 2.0, .gltf or .glb).
    pub scene: PathBuf,
    /// Sensors: CSV whose header names the columns `x,y,z,nx,ny,nz` (metres; the sensing
    /// surface's normal) in any order; other columns pass through, `#` starts a comment.
    /// `-` reads standard input.
    #[arg(long, value_name = "POINTS.csv", required_unless_present = "grid", conflicts_with = "grid")]
    pub points: Option<PathBuf>,
    /// A calculation grid instead of points: a horizontal work plane `plane:z=HEIGHT` (m,
    /// along the scene's up axis, glTF's +Y), over the scene's plan less `--grid-margin`,
    /// with cells of EN 12464-1's size `0.2 · 5^log10(d)` m (`d` the longer side) unless
    /// `--grid-spacing` says; its Em, Emin, Emax, U0 and Ud are reported.
    #[arg(long, value_name = "plane:z=HEIGHT")]
    pub grid: Option<String>,
    /// The grid's largest cell (m).
    #[arg(long, requires = "grid")]
    pub grid_spacing: Option<f32>,
    /// The band left out along the plan's edges (m), as a wall zone.
    #[arg(long, requires = "grid", default_value_t = 0.5)]
    pub grid_margin: f32,
    /// Write the grid as a false-colour plan (PNG): lux interpolated between the points on a
    /// linear scale from 0, isolux lines, a legend in lx and a scale bar; north (glTF's −Z)
    /// up.
    #[arg(long, requires = "grid", value_name = "PLAN.png")]
    pub plan: Option<PathBuf>,
    /// The plan's isolux levels (lx, comma-separated); by default the legend's ticks.
    #[arg(long, requires = "plan", value_delimiter = ',')]
    pub isolux: Vec<f32>,
    /// Output CSV: the input's columns plus `lux,direct_lux,indirect_lux,lux_error` (the
    /// reading's 95 % error, lux). `-` writes standard output.
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: PathBuf,
    /// Print a JSON summary on standard output instead of the summary line.
    #[arg(long)]
    pub json: bool,
    /// Rays per sensor gathering the indirect light from the mesh (per replicate when
    /// running to an accuracy, which doubles them as it goes).
    #[arg(long, default_value_t = 1024)]
    pub gather_rays: u32,
    /// Shadow rays per area-light triangle for the direct light.
    #[arg(long, default_value_t = 64)]
    pub area_light_rays: u32,
    /// The simulation.
    #[command(flatten)]
    pub solve: SolveArgs,
}

/// Runs `jnd lux`.
pub fn run(args: &Args, scenes: &jnd_scene::LoadOptions) -> Result<(), Failure> {
    let mut budget = args.solve.validate()?.with_view(None)?;
    if args.gather_rays == 0 || args.area_light_rays == 0 {
        return Err(usage("--gather-rays and --area-light-rays must be at least 1"));
    }
    let target = args.solve.target_error;
    if target.is_some() && args.solve.stop != Stop::Time {
        return Err(usage(
            "in `jnd lux`, --target-error is every sensor's error and ends the run itself: leave out --stop",
        ));
    }
    if target.is_some() && (args.solve.lighting.is_some() || args.solve.save_lighting.is_some()) {
        return Err(usage(
            "--target-error runs independent replicate solutions: it cannot use --lighting or --save-lighting",
        ));
    }
    let from_stdin = args.points.as_deref().is_some_and(is_stdio);
    let to_stdout = is_stdio(&args.output);
    if to_stdout && args.json {
        return Err(usage("--json and `-o -` would both write standard output: name an output file"));
    }
    let mut outputs: Vec<(&Path, &[&str])> = Vec::new();
    if !to_stdout {
        outputs.push((&args.output, &["csv"]));
    }
    if let Some(file) = &args.solve.save_lighting {
        outputs.push((file, &["lighting"]));
    }
    if let Some(file) = &args.plan {
        outputs.push((file, &["png"]));
    }
    if let Some(l) = args.isolux.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
        return Err(usage(format!("--isolux levels must be positive lux (got {l})")));
    }
    let inputs: Vec<&Path> =
        [Some(args.scene.as_path()), args.points.as_deref()].into_iter().flatten().filter(|p| !is_stdio(p)).collect();
    super::check_outputs(&inputs, &outputs)?;
    let plane = args.grid.as_deref().map(str::parse::<WorkPlane>).transpose().map_err(usage)?;
    let (table, grid, scene) = match (plane, &args.points) {
        (Some(plane), _) => {
            let scene = super::load_scene(&args.scene, scenes)?;
            let grid = Grid::over(&scene, plane, args.grid_margin, args.grid_spacing)
                .map_err(|e| Failure::input(anyhow!("{}: {e}", args.scene.display())))?;
            (SensorTable::of_grid(&grid), Some(grid), scene)
        }
        (None, Some(path)) => {
            let points = if from_stdin { "standard input".into() } else { path.display().to_string() };
            let mut text = Vec::new();
            let read = if from_stdin {
                std::io::stdin().lock().read_to_end(&mut text)
            } else {
                std::fs::File::open(path).and_then(|mut f| f.read_to_end(&mut text))
            };
            read.map_err(|e| Failure::input(anyhow!("{points}: cannot read the sensor points: {e}")))?;
            let table = SensorTable::read(text.as_slice()).map_err(|e| Failure::input(anyhow!("{points}: {e:#}")))?;
            (table, None, super::load_scene(&args.scene, scenes)?)
        }
        (None, None) => return Err(usage("give the sensors as --points POINTS.csv or a --grid")),
    };
    let sensors = &table.sensors;
    warn_outside(&scene, sensors, &args.scene);
    let settings =
        SensorSettings { area_light_rays: args.area_light_rays, gather_rays: args.gather_rays, seed: args.solve.seed };
    let started = Instant::now();
    let one_solution =
        args.solve.lighting.is_some() || args.solve.save_lighting.is_some() || args.solve.stop != Stop::Time;
    let bounded = args.solve.time_limit.is_some() || args.solve.photons.is_some();
    let target = target.or((!bounded && !one_solution).then_some(DEFAULT_TARGET_ERROR));
    let (estimates, summary) = if let Some(target) = target {
        let (mesh, config) = args.solve.mesh_and_config(&scene, &args.scene)?;
        let mut replicates =
            Replicates::new(&scene, &mesh, args.solve.method, config).map_err(|e| lighting_failure(e, &args.scene))?;
        let time = args.solve.time_limit.unwrap_or(PERCEPTUAL_TIME_CAP);
        let limit = Duration::try_from_secs_f64(time).unwrap_or(Duration::MAX);
        let photons = args.solve.photons.unwrap_or(u64::MAX);
        let run = replicates.run_to_accuracy(sensors, &settings, target, |n, t| n < photons && t < limit);
        let summary = Summary {
            method: args.solve.method.name().into(),
            end: RunEnd::Accuracy { reached: run.reached },
            photons: run.photons,
            photon_seconds: run.elapsed.as_secs_f64(),
            readings: run.estimates.iter().map(|e| e.reading).collect(),
            largest_relative_error: largest_relative_error(&run.estimates),
            target_error: Some(target),
            target_reached: Some(run.reached),
            error_covers: "replicates",
        };
        (run.estimates, summary)
    } else {
        let solution = args.solve.solution(&scene, &args.scene, &mut budget, |_, _| Ok(()))?;
        let estimates = read_sensors_with_errors(&scene, &solution.mesh, sensors, &settings);
        let summary = Summary {
            method: solution.method,
            end: solution.end,
            photons: solution.progress.photons,
            photon_seconds: solution.progress.elapsed.as_secs_f64(),
            readings: estimates.iter().map(|e| e.reading).collect(),
            largest_relative_error: largest_relative_error(&estimates),
            target_error: None,
            target_reached: None,
            error_covers: "gather",
        };
        (estimates, summary)
    };
    let bytes = table.write_estimates(&estimates);
    if to_stdout {
        super::write_stdout(&bytes)?;
    } else {
        jnd_image::write_bytes_atomically(&args.output, &bytes)?;
    }
    let output = if to_stdout { "standard output".into() } else { args.output.display().to_string() };
    if let (Some(path), Some(g)) = (&args.plan, &grid) {
        jnd_image::write_png(path, &plan(g, &estimates, &args.isolux))?;
    }
    let grid = grid.map(|g| (g, GridSummary::of(&estimates)));
    summary.report(args, &output, started.elapsed().as_secs_f64(), grid.as_ref());
    Ok(())
}

/// Warns of sensors outside the scene's bounds: no surface there reflects light to them,
/// so they read the direct light alone (nothing, when no light reaches that far).
fn warn_outside(scene: &jnd_scene::Scene, sensors: &[jnd_lighting::Sensor], path: &Path) {
    let bounds = scene.bounds();
    let margin = 1e-3 * bounds.size().length().max(1e-3);
    let inside = |p: glam::Vec3| p.cmpge(bounds.min - margin).all() && p.cmple(bounds.max + margin).all();
    let mut outside = sensors.iter().enumerate().filter(|(_, s)| !inside(s.position));
    if let Some((first, s)) = outside.next() {
        eprintln!(
            "warning: {}: {} sensor(s) lie outside the scene (the first, number {}, at {}): no surface there \
             reflects light to them, so they read the direct light alone",
            path.display(),
            1 + outside.count(),
            first + 1,
            s.position
        );
    }
}

/// Pixels across a plan, about.
const PLAN_WIDTH: usize = 480;

/// The false-colour plan of `grid`'s readings: lux interpolated bilinearly between the
/// points (the cells' centres; a point inside an object leaves its cell grey where it is
/// the nearest), on a linear scale from 0, with isolux lines at `isolux` (the legend's
/// ticks when empty).
fn plan(grid: &Grid, estimates: &[SensorEstimate], isolux: &[f32]) -> jnd_image::DisplayImage {
    let (columns, rows) = (grid.columns, grid.rows);
    let mut lux = vec![f32::NAN; columns * rows];
    for (&(r, c), e) in grid.cells.iter().zip(estimates) {
        lux[r * columns + c] = e.reading.lux();
    }
    let at = |r: usize, c: usize| lux[r.min(rows - 1) * columns + c.min(columns - 1)];
    // Square pixels of `metres` m: k along a column's width, as many as the depth needs.
    let k = (PLAN_WIDTH / columns).max(2);
    let (sx, sz) = grid.spacing;
    let metres = sx / k as f32;
    let height = ((rows as f32 * sz / metres).round() as usize).max(1);
    let values = jnd_image::GrayImage::from_fn(columns * k, height, |x, y| {
        let (u, v) = ((x as f32 + 0.5) * metres / sx - 0.5, (y as f32 + 0.5) * metres / sz - 0.5);
        let (c0, r0) = (u.floor().max(0.0) as usize, v.floor().max(0.0) as usize);
        let (fu, fv) = ((u - c0 as f32).clamp(0.0, 1.0), (v - r0 as f32).clamp(0.0, 1.0));
        if at(v.round().max(0.0) as usize, u.round().max(0.0) as usize).is_nan() {
            return f32::NAN;
        }
        let corners = [
            (r0, c0, (1.0 - fu) * (1.0 - fv)),
            (r0, c0 + 1, fu * (1.0 - fv)),
            (r0 + 1, c0, (1.0 - fu) * fv),
            (r0 + 1, c0 + 1, fu * fv),
        ];
        let (sum, weight) = corners
            .iter()
            .map(|&(r, c, w)| (at(r, c), w))
            .filter(|(v, _)| v.is_finite())
            .fold((0.0, 0.0), |(s, t), (v, w)| (s + v * w, t + w));
        sum / weight
    });
    let max = lux.iter().copied().filter(|v| v.is_finite()).fold(0.0f32, f32::max);
    let scale = jnd_image::FalseColourScale::linear_to(max, jnd_image::Quantity::Illuminance);
    let ticks: Vec<f32> = scale.ticks().into_iter().filter(|&t| t > 0.0 && t < scale.high).collect();
    let levels = if isolux.is_empty() { ticks.as_slice() } else { isolux };
    jnd_image::false_colour(&values, &scale, levels, Some(metres))
}

/// The accuracy `jnd lux` runs to when no budget is given: every sensor within 1 % (95 %).
const DEFAULT_TARGET_ERROR: f32 = 0.01;

/// `-`, the conventional name of standard input or output.
fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// What a run did, for the summary line and `--json`.
struct Summary {
    method: String,
    end: RunEnd,
    photons: u64,
    photon_seconds: f64,
    readings: Vec<Reading>,
    /// The largest sensor's 95 % error relative to its reading.
    largest_relative_error: f64,
    /// The accuracy run to, if any.
    target_error: Option<f32>,
    /// With a target: whether every sensor reached it.
    target_reached: Option<bool>,
    /// What `lux_error` covers: the spread of replicate solutions, or one solution's gather.
    error_covers: &'static str,
}

impl Summary {
    fn report(&self, args: &Args, output: &str, seconds: f64, grid: Option<&(Grid, Option<GridSummary>)>) {
        if let (Some(target), Some(false)) = (self.target_error, self.target_reached) {
            eprintln!(
                "warning: {}: the budget ended before every sensor was within {:.2} %: the largest error is {:.2} % (95 %)",
                args.scene.display(),
                100.0 * target,
                100.0 * self.largest_relative_error
            );
        }
        let lux: Vec<f64> = self.readings.iter().map(|r| f64::from(r.lux())).collect();
        let min = lux.iter().copied().fold(f64::INFINITY, f64::min);
        let max = lux.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mean = lux.iter().sum::<f64>() / lux.len().max(1) as f64;
        if args.json {
            let mut v = json!({
                "scene": args.scene.display().to_string(),
                "method": self.method,
                "seconds": seconds,
                "photon_seconds": self.photon_seconds,
                "stop_reason": self.end.code(),
                "photons": self.photons,
                "sensors": lux.len(),
                "lux_min": if lux.is_empty() { None } else { Some(min) },
                "lux_mean": if lux.is_empty() { None } else { Some(mean) },
                "lux_max": if lux.is_empty() { None } else { Some(max) },
                "target_error": self.target_error,
                "target_reached": self.target_reached,
                "largest_relative_error": self.largest_relative_error,
                "lux_error_covers": self.error_covers,
                "seed": args.solve.seed,
                "output": output,
            });
            if let Some((g, s)) = grid {
                v["grid"] = json!({
                    "plane": g.plane.spec,
                    "height_m": g.plane.height,
                    "columns": g.columns,
                    "rows": g.rows,
                    "spacing_m": [g.spacing.0, g.spacing.1],
                    "margin_m": args.grid_margin,
                    "points": g.sensors.len(),
                    "em": s.map(|s| s.mean),
                    "emin": s.map(|s| s.min),
                    "emax": s.map(|s| s.max),
                    "u0": s.map(|s| s.uniformity),
                    "ud": s.map(|s| s.diversity),
                    "em_error": s.map(|s| s.errors.mean),
                    "emin_error": s.map(|s| s.errors.min),
                    "emax_error": s.map(|s| s.errors.max),
                    "u0_error": s.map(|s| s.errors.uniformity),
                    "ud_error": s.map(|s| s.errors.diversity),
                });
            }
            println!("{v}");
        } else if !super::quiet() {
            let covers = if self.error_covers == "gather" { ", the gather's alone" } else { "" };
            let error =
                format!("; the largest sensor error is {:.2} % (95 %{covers})", 100.0 * self.largest_relative_error);
            eprintln!(
                "{}: {}, {} photons in {:.1} s ({}){error}",
                args.scene.display(),
                self.method,
                self.photons,
                self.photon_seconds,
                self.end.words()
            );
            if lux.is_empty() {
                eprintln!("  wrote {output}: no sensors");
            } else {
                eprintln!(
                    "  wrote {output}: {} sensors, {min:.1} … {max:.1} lx (mean {mean:.1}) in {seconds:.1} s",
                    lux.len()
                );
            }
            if let Some((g, Some(s))) = grid {
                let e = &s.errors;
                eprintln!(
                    "  grid {}: {} × {} points, cells {:.2} × {:.2} m: Em {:.1} ± {:.1} lx, Emin {:.1} ± {:.1}, \
                     Emax {:.1} ± {:.1}, U0 {:.3} ± {:.3}, Ud {:.3} ± {:.3} (95 %)",
                    g.plane.spec,
                    g.columns,
                    g.rows,
                    g.spacing.0,
                    g.spacing.1,
                    s.mean,
                    e.mean,
                    s.min,
                    e.min,
                    s.max,
                    e.max,
                    s.uniformity,
                    e.uniformity,
                    s.diversity,
                    e.diversity
                );
            }
        }
    }
}
