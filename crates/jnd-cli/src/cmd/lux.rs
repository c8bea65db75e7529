//! `jnd lux SCENE --points POINTS.csv -o OUT.csv`: what lux meters at sensor points read.
//!
//! With `--target-error E`, the run goes on until every sensor's reading is within E
//! (relative, 95 % confidence) by its own error estimate (replicate solutions; see
//! `jnd_lighting::accuracy`), and the output gains a `lux_error` column.

use std::path::PathBuf;

use anyhow::anyhow;
use std::time::Duration;

use jnd_lighting::{
    LightingError, Replicates, SensorSettings, estimates_csv, parse_points, read_sensors, readings_csv,
};
use jnd_scene::Scene;

use super::solve::{PERCEPTUAL_TIME_CAP, SolveArgs, Stop, no_lights};
use crate::failure::{Failure, usage};

/// Flags of `jnd lux`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scene (glTF 2.0, .gltf or .glb).
    pub scene: PathBuf,
    /// Sensors: CSV with the header `x,y,z,nx,ny,nz` (metres; the sensing surface's normal).
    #[arg(long, value_name = "POINTS.csv")]
    pub points: PathBuf,
    /// Output CSV: the sensor columns plus `lux,direct_lux,indirect_lux` (and `lux_error`
    /// with --target-error).
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: PathBuf,
    /// Rays per sensor gathering the indirect light from the mesh.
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
    let mut outputs: Vec<(&std::path::Path, &[&str])> = vec![(&args.output, &["csv"])];
    if let Some(file) = &args.solve.save_lighting {
        outputs.push((file, &["lighting"]));
    }
    super::check_outputs(&[&args.scene, &args.points], &outputs)?;
    let text = std::fs::read_to_string(&args.points)
        .map_err(|e| Failure::input(anyhow!("{}: cannot read the sensor points: {e}", args.points.display())))?;
    let sensors = parse_points(&text).map_err(|e| match e {
        LightingError::Points { .. } => Failure::input(anyhow!("{}: {e}", args.points.display())),
        other => Failure::input(other),
    })?;
    let scene = Scene::load_with(&args.scene, scenes)?;
    let settings =
        SensorSettings { area_light_rays: args.area_light_rays, gather_rays: args.gather_rays, seed: args.solve.seed };
    if let Some(target) = target {
        let (mesh, config) = args.solve.mesh_and_config(&scene)?;
        let mut replicates = Replicates::new(&scene, &mesh, config).map_err(|e| no_lights(e, &args.scene))?;
        let time = Duration::from_secs_f64(args.solve.time_limit.unwrap_or(PERCEPTUAL_TIME_CAP));
        let photons = args.solve.photons.unwrap_or(u64::MAX);
        let run = replicates.run_to_accuracy(&sensors, &settings, target, |n, t| n < photons && t < time);
        let worst = run
            .estimates
            .iter()
            .map(|e| f64::from(e.lux_error) / f64::from(e.reading.lux()).max(1e-12))
            .fold(0.0f64, f64::max);
        if !super::quiet() {
            eprintln!(
                "{}: {} photons in {:.1} s; the largest sensor error is {:.2} % (95 %)",
                if run.reached { "every sensor is within the target" } else { "the budget ended before the target" },
                run.photons,
                run.elapsed.as_secs_f64(),
                100.0 * worst
            );
        }
        jnd_image::write_bytes_atomically(&args.output, estimates_csv(&sensors, &run.estimates).as_bytes())?;
        return Ok(());
    }
    let solution = args.solve.solution(&scene, &args.scene, &mut budget, |_, _| Ok(()))?;
    let readings = read_sensors(&scene, &solution.mesh, &sensors, &settings);
    jnd_image::write_bytes_atomically(&args.output, readings_csv(&sensors, &readings).as_bytes())?;
    Ok(())
}
