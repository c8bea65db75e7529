//! `jnd merge part-*.lighting -o scene.lighting`: the partial solutions of a sharded DEPT run
//! (`jnd render --method dept --photons N --shard I/K --save-partial part-I.lighting`)
//! merged into the lighting solution one machine would have made of the same batches, bit
//! for bit, for `render`, `lux` and `walkthrough`'s `--lighting`.

use std::path::PathBuf;

use anyhow::anyhow;
use jnd_lighting::shard::Partial;

use crate::failure::Failure;

/// Flags of `jnd merge`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The partial solutions, one per shard, in any order.
    #[arg(required = true, value_name = "PART.lighting")]
    pub parts: Vec<PathBuf>,
    /// The merged lighting solution.
    #[arg(short, long, value_name = "OUT.lighting")]
    pub output: PathBuf,
    /// The scene the shards traced (by default the path each shard was given).
    #[arg(long, value_name = "SCENE")]
    pub scene: Option<PathBuf>,
}

/// Runs `jnd merge`.
pub fn run(args: &Args, scenes: &jnd_scene::LoadOptions) -> Result<(), Failure> {
    let inputs: Vec<&std::path::Path> = args.parts.iter().map(PathBuf::as_path).collect();
    super::check_outputs(&inputs, &[(&args.output, &["lighting"])])?;
    let parts = args
        .parts
        .iter()
        .map(|p| Partial::load(p).map(|part| (p.clone(), part)).map_err(Failure::input))
        .collect::<Result<Vec<_>, _>>()?;
    let scene_path = args.scene.clone().unwrap_or_else(|| parts[0].1.scene.clone());
    let scene = super::load_scene(&scene_path, scenes)
        .map_err(|e| Failure::input(anyhow!("{}: the shards' scene: {e}", scene_path.display())))?;
    let (mesh, provenance) = Partial::merge(&scene, &parts).map_err(|e| Failure::input(anyhow!(e)))?;
    mesh.save(&scene, &provenance, &args.output).map_err(Failure::input)?;
    if !super::quiet() {
        eprintln!(
            "{}: {} shards, {} photons (seed {}) merged into {}",
            scene_path.display(),
            parts.len(),
            provenance.photons,
            provenance.seed,
            args.output.display()
        );
    }
    Ok(())
}
