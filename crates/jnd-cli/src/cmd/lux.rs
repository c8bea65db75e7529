//! `jnd lux SCENE --points POINTS.csv -o OUT.csv`: what lux meters at sensor points read.

use std::path::PathBuf;

use anyhow::anyhow;
use jnd_lighting::{LightingError, SensorSettings, parse_points, read_sensors, readings_csv};
use jnd_scene::Scene;

use super::solve::SolveArgs;
use crate::failure::{Failure, usage};

/// Flags of `jnd lux`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scene (glTF 2.0, .gltf or .glb).
    pub scene: PathBuf,
    /// Sensors: CSV with the header `x,y,z,nx,ny,nz` (metres; the sensing surface's normal).
    #[arg(long, value_name = "POINTS.csv")]
    pub points: PathBuf,
    /// Output CSV: the sensor columns plus `lux,direct_lux,indirect_lux`.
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
    let solution = args.solve.solution(&scene, &args.scene, &mut budget, |_, _| Ok(()))?;
    let settings =
        SensorSettings { area_light_rays: args.area_light_rays, gather_rays: args.gather_rays, seed: args.solve.seed };
    let readings = read_sensors(&scene, &solution.mesh, &sensors, &settings);
    jnd_image::write_bytes_atomically(&args.output, readings_csv(&sensors, &readings).as_bytes())?;
    Ok(())
}
