//! `jnd render SCENE -o OUT.exr`: simulate the light, then ray trace the image.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use indicatif::ProgressStyle;
use jnd_image::{ToneMap, TumblinRushmeier, luminance};
use jnd_lighting::shard::Partial;
use jnd_lighting::{Method, RenderSettings, Rendering, render_preview, render_with_progress};
use jnd_scene::{Camera, Scene};
use serde_json::json;

use super::solve::{self, SolveArgs};
use crate::failure::{Failure, usage};

/// Flags of `jnd render`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scene (glTF 2.0, .gltf or .glb).
    pub scene: PathBuf,
    /// Output EXR with layers beauty, direct, indirect (cd/m²), depth (m), object_id,
    /// triangle_id, material_id; the header records the software, method, seed and samples.
    #[arg(short, long, value_name = "OUT.exr", required_unless_present = "shard")]
    pub output: Option<PathBuf>,
    /// Trace only shard I of K (from 0) of a DEPT run's photon batches (`--method dept
    /// --photons N`) and write them to --save-partial, for `jnd merge`; no image is made.
    #[arg(long, value_name = "I/K", value_parser = parse_shard, requires = "save_partial", conflicts_with_all = ["output", "png", "lighting", "save_lighting"])]
    pub shard: Option<(u32, u32)>,
    /// Where --shard writes its partial solution.
    #[arg(long, value_name = "PART.lighting", requires = "shard")]
    pub save_partial: Option<PathBuf>,
    /// Also write the beauty layer tone-mapped for the display (Tumblin–Rushmeier). Only
    /// beside `-o`: the EXR is the render (luminance in cd/m², its layers and provenance) and
    /// the PNG one view of it, which `jnd tonemap OUT.exr` can make again at any exposure.
    #[arg(long, value_name = "OUT.png")]
    pub png: Option<PathBuf>,
    /// Make the PNG a false-colour picture with a legend instead: `lux` (the illuminance
    /// on the surface each pixel sees, linear from 0) or `luminance` (cd/m², logarithmic).
    #[arg(long, value_enum, requires = "png")]
    pub falsecolor: Option<FalseColour>,
    /// The camera node to render from (the file's first camera by default).
    #[arg(long)]
    pub camera: Option<String>,
    /// Image width in pixels (512 by default, or from the height and the camera's aspect).
    #[arg(long)]
    pub width: Option<usize>,
    /// Image height in pixels (from the width and the camera's aspect ratio by default).
    #[arg(long)]
    pub height: Option<usize>,
    /// Camera rays per pixel, stratified.
    #[arg(long, default_value_t = 16)]
    pub spp: u32,
    /// Final-gather rays per camera sample: indirect light gathered from the mesh one
    /// bounce away instead of read from it where the camera looks (removes the mesh's bias
    /// at edges and contacts from converged images; 0 reads the mesh).
    #[arg(long, value_name = "RAYS", default_value_t = 0)]
    pub final_gather: u32,
    /// Write the illumination-map preview (EXR) into this directory after every photon
    /// batch, named by the tracing time so far.
    #[arg(long, value_name = "DIR")]
    pub progress_dir: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// The simulation.
    #[command(flatten)]
    pub solve: SolveArgs,
    /// The display the PNG is for, and how the view is seen (perceptual stopping's
    /// observer).
    #[command(flatten)]
    pub viewing: super::ViewingArgs,
}

/// `I/K` with `I < K`.
fn parse_shard(text: &str) -> Result<(u32, u32), String> {
    let (i, k) = text.split_once('/').ok_or("expected I/K, such as 0/3")?;
    let (i, k): (u32, u32) =
        (i.trim().parse().map_err(|e| format!("I: {e}"))?, k.trim().parse().map_err(|e| format!("K: {e}"))?);
    if i >= k {
        return Err(format!("shard {i} of {k}: shards are numbered 0 to K − 1"));
    }
    Ok((i, k))
}

/// Runs `jnd render`: checks the flags and files, simulates the light with the view as the
/// perceptual rule's observer, traces the image, writes it and reports.
pub fn run(args: &Args, scenes: &jnd_scene::LoadOptions) -> Result<(), Failure> {
    if let (Some(shard), Some(part)) = (args.shard, &args.save_partial) {
        return run_shard(args, shard, part, scenes);
    }
    let output = args.output.as_deref().expect("clap asks for -o unless --shard is given");
    let budget = args.solve.validate()?;
    let display = args.viewing.display.model()?;
    let viewing = args.viewing.conditions()?;
    check_files(args, output)?;
    let started = Instant::now();
    let scene = super::load_scene(&args.scene, scenes)?;
    let camera = find_camera(&scene, args)?;
    let (width, height) = image_size(args, &camera)?;
    let keep_images = args.progress_dir.is_some();
    let view =
        solve::View { camera: camera.clone(), size: (width, height), keep_images, viewing, csf: args.viewing.csf() };
    let mut budget = budget.with_view(Some(view))?;
    let solution = args.solve.solution(&scene, &args.scene, &mut budget, |s, p| {
        if let Some(dir) = &args.progress_dir {
            let preview = render_preview(&scene, s.mesh(), &camera, width, height);
            let path = dir.join(format!("preview-{:08}ms.exr", p.elapsed.as_millis()));
            jnd_image::write_exr(&path, &preview.into_layers())?;
        }
        Ok(())
    })?;
    if let (Some(dir), Some(rule)) = (&args.progress_dir, &budget.perceptual) {
        for (t, image) in rule.images() {
            let path = dir.join(format!("perceptual-{:08}ms.exr", t.as_millis()));
            jnd_image::write_exr(&path, &[jnd_image::Layer::rgb("beauty", image.clone())])?;
        }
    }
    let settings = RenderSettings {
        width,
        height,
        samples_per_pixel: args.spp,
        seed: args.solve.seed,
        final_gather_rays: args.final_gather,
        ..RenderSettings::default()
    };
    let image = final_pass(&scene, &solution, &camera, &settings)?;
    if let Some(cause) = black_image_cause(&scene, &camera, &image) {
        eprintln!("warning: {}: the image is black: {cause}", args.scene.display());
    }
    if let Some(png) = &args.png {
        let shown = match args.falsecolor {
            None => TumblinRushmeier { display, scene_adaptation: None }.tone_map(&image.beauty),
            Some(quantity) => false_colour(&image, quantity),
        };
        jnd_image::write_png(png, &shown)?;
    }
    let provenance = [
        ("scene", args.scene.display().to_string()),
        ("method", solution.method.clone()),
        ("seed", args.solve.seed.to_string()),
        ("photons", solution.progress.photons.to_string()),
        ("spp", args.spp.to_string()),
        ("final_gather", args.final_gather.to_string()),
        ("stop_reason", solution.end.code().to_string()),
    ];
    let software = format!("jnd {}", env!("CARGO_PKG_VERSION"));
    jnd_image::write_exr_with_provenance(output, &image.into_layers(), &software, &provenance)?;
    let finished = Finished {
        solution: &solution,
        camera: &camera,
        settings: &settings,
        checks: perceptual_checks(&budget),
        pixels_per_degree: viewing.pixels_per_degree(width, height),
        seconds: started.elapsed().as_secs_f64(),
    };
    report(args, output, finished);
    Ok(())
}

/// Refuses flags that make no image and outputs that would overwrite an input, before any
/// work; makes the progress directory.
fn check_files(args: &Args, output: &Path) -> Result<(), Failure> {
    if args.spp == 0 {
        return Err(usage("--spp must be at least 1"));
    }
    if args.width == Some(0) || args.height == Some(0) {
        return Err(usage("--width and --height must be at least 1 pixel"));
    }
    let mut outputs: Vec<(&Path, &[&str])> = vec![(output, &["exr"])];
    if let Some(png) = &args.png {
        outputs.push((png, &["png"]));
    }
    if let Some(file) = &args.solve.save_lighting {
        outputs.push((file, &["lighting"]));
    }
    let mut inputs = vec![args.scene.as_path()];
    inputs.extend(args.solve.lighting.as_deref());
    super::check_outputs(&inputs, &outputs)?;
    if let Some(dir) = &args.progress_dir {
        std::fs::create_dir_all(dir)
            .map_err(|e| Failure::input(anyhow!("{}: cannot create the progress directory: {e}", dir.display())))?;
    }
    Ok(())
}

/// The camera `--camera` names (the file's first by default), or an error listing them.
fn find_camera(scene: &Scene, args: &Args) -> Result<Camera, Failure> {
    scene.camera(args.camera.as_deref()).ok_or_else(|| {
        let names: Vec<&str> = scene.cameras().iter().map(|c| c.name.as_str()).collect();
        Failure::input(anyhow!(
            "{}: no camera named `{}` (the file has: {})",
            args.scene.display(),
            args.camera.as_deref().unwrap_or_default(),
            if names.is_empty() { "none".to_string() } else { names.join(", ") }
        ))
    })
}

/// The image size from `--width`/`--height`, the missing one from the camera's aspect ratio
/// (512 wide when neither is given).
fn image_size(args: &Args, camera: &Camera) -> Result<(usize, usize), Failure> {
    let aspect = camera.aspect_ratio.unwrap_or(1.0);
    let (width, height) = match (args.width, args.height) {
        (Some(w), Some(h)) => (w, h),
        (Some(w), None) => (w, ((w as f32 / aspect).round() as usize).max(1)),
        (None, Some(h)) => (((h as f32 * aspect).round() as usize).max(1), h),
        (None, None) => (512, ((512.0 / aspect).round() as usize).max(1)),
    };
    super::check_image_size(width, height)?;
    Ok((width, height))
}

/// The ray-traced image of `solution`, with a bar of tiles done.
fn final_pass(
    scene: &Scene,
    solution: &solve::Solution,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<Rendering, Failure> {
    let bar = super::progress_bar(0).with_style(
        ProgressStyle::with_template("{spinner} final pass [{bar:30}] {pos}/{len} tiles").map_err(|e| anyhow!(e))?,
    );
    let image = render_with_progress(scene, &solution.mesh, camera, settings, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    Ok(image)
}

/// What a finished render reports.
struct Finished<'a> {
    solution: &'a solve::Solution,
    camera: &'a Camera,
    settings: &'a RenderSettings,
    /// The perceptual rule's checks, as JSON objects (none under another rule).
    checks: Vec<serde_json::Value>,
    pixels_per_degree: f64,
    seconds: f64,
}

/// The perceptual rule's checks in `budget`, as JSON objects.
fn perceptual_checks(budget: &solve::Budget) -> Vec<serde_json::Value> {
    budget
        .perceptual
        .iter()
        .flat_map(|r| r.checks())
        .map(|c| {
            json!({
                "seconds": c.seconds,
                "photons": c.photons,
                "percent_above_threshold": c.percent_above_threshold,
                "extrapolation": c.extrapolation,
                "indirect_relative_error": finite(c.indirect_relative_error),
            })
        })
        .collect()
}

/// Prints what the run did: one JSON object with `--json`, else two lines.
fn report(args: &Args, output: &Path, done: Finished<'_>) {
    let Finished { solution, camera, settings, checks, pixels_per_degree, seconds } = done;
    let (progress, end, mesh) = (&solution.progress, solution.end, &solution.mesh);
    let (width, height) = (settings.width, settings.height);
    if args.json {
        let v = json!({
            "scene": args.scene.display().to_string(),
            "method": solution.method,
            "seconds": seconds,
            "photon_seconds": progress.elapsed.as_secs_f64(),
            "longest_step_seconds": progress.longest_step.as_secs_f64(),
            "stop_reason": end.code(),
            "photons": progress.photons,
            "steps": progress.steps,
            "batches": progress.batches,
            "shadow_rays": progress.shadow_rays,
            "perceptual_checks": checks,
            "indirect_rms_error_lux": finite(progress.indirect_rms_error),
            "indirect_relative_error": finite(progress.indirect_relative_error),
            "mesh_vertices": mesh.vertices().len(),
            "mesh_elements": mesh.leaves().count(),
            "element_budget_reached": progress.element_budget_reached,
            "element_size": mesh.element_size(),
            "camera": camera.name,
            "viewing": args.viewing.json(pixels_per_degree),
            "width": width,
            "height": height,
            "spp": args.spp,
            "final_gather": args.final_gather,
            "seed": args.solve.seed,
            "output": output.display().to_string(),
            "png": args.png.as_ref().map(|p| p.display().to_string()),
        });
        println!("{v}");
    } else if !super::quiet() {
        let error = if progress.indirect_relative_error.is_finite() {
            format!("indirect RMS error {:.2} %", 100.0 * progress.indirect_relative_error)
        } else {
            "indirect error not yet estimated (one batch)".to_string()
        };
        println!(
            "{}: {}, {} photons in {:.1} s ({}), {error}, {} vertices",
            args.scene.display(),
            solution.method,
            progress.photons,
            progress.elapsed.as_secs_f64(),
            end.words(),
            mesh.vertices().len()
        );
        let png = args.png.as_ref().map(|p| format!(" and {}", p.display())).unwrap_or_default();
        println!("  wrote {}{png} ({width}×{height}, {} spp) in {seconds:.1} s", output.display(), args.spp);
    }
}

/// Why a rendering came out black, in words a user can act on; `None` when any pixel is lit.
fn black_image_cause(scene: &Scene, camera: &Camera, image: &Rendering) -> Option<String> {
    if image.beauty.pixels().iter().any(|&p| luminance(p) > 0.0) {
        return None;
    }
    let from = if scene.cameras().is_empty() {
        "the default camera (the file has none; Blender writes its cameras only with export_cameras)".to_string()
    } else {
        format!("camera `{}`", camera.name)
    };
    Some(if scene.lights().is_empty() {
        "the scene has no lights (Blender writes its lamps only with export_lights; see docs/blender.md)".into()
    } else if image.material_id.pixels().iter().all(|&m| m == 0.0) {
        format!("{from} sees no surface")
    } else {
        format!("{from} sees only surfaces no light reaches, such as the outside of a closed room")
    })
}

/// JSON has no infinity: an error not yet estimated is `null`.
fn finite(x: f32) -> Option<f32> {
    x.is_finite().then_some(x)
}

/// `jnd render --shard I/K --save-partial PART.lighting`: one shard's photon batches.
fn run_shard(args: &Args, shard: (u32, u32), part: &Path, scenes: &jnd_scene::LoadOptions) -> Result<(), Failure> {
    args.solve.validate()?;
    if args.solve.method != Method::Dept {
        return Err(usage("--shard splits photon batches, which only `--method dept` traces alone: add --method dept"));
    }
    let Some(photons) = args.solve.photons else {
        return Err(usage("--shard needs --photons N: every shard traces its share of the same N photons"));
    };
    super::check_outputs(&[args.scene.as_path()], &[(part, &["lighting"])])?;
    let started = Instant::now();
    let scene = super::load_scene(&args.scene, scenes)?;
    let (mesh, config) = args.solve.mesh_and_config(&scene, &args.scene)?;
    let partial = Partial::trace(&scene, &args.scene, &mesh, config.dept, photons, shard)
        .map_err(|e| solve::lighting_failure(e, &args.scene))?;
    partial.save(part).map_err(Failure::input)?;
    let seconds = started.elapsed().as_secs_f64();
    if args.json {
        let v = json!({
            "scene": args.scene.display().to_string(),
            "shard": shard.0,
            "shards": shard.1,
            "batches": partial.batches(),
            "photons": partial.batches() * u64::from(config.dept.photons_per_batch),
            "seed": args.solve.seed,
            "seconds": seconds,
            "output": part.display().to_string(),
        });
        println!("{v}");
    } else if !super::quiet() {
        eprintln!(
            "{}: shard {} of {}: {} of the run's batches traced in {seconds:.1} s; wrote {}",
            args.scene.display(),
            shard.0,
            shard.1,
            partial.batches(),
            part.display()
        );
    }
    Ok(())
}

/// What `--falsecolor` shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FalseColour {
    /// Illuminance on the surface each pixel sees (lux, the `illuminance` layer).
    Lux,
    /// Luminance reaching the camera (cd/m², the beauty layer).
    Luminance,
}

/// The false-colour picture of `image`: lux on a linear scale from 0 to a round number at
/// or above the largest, or luminance over whole decades.
fn false_colour(image: &Rendering, quantity: FalseColour) -> jnd_image::DisplayImage {
    use jnd_image::{FalseColourScale, Quantity};
    let (values, scale) = match quantity {
        FalseColour::Lux => {
            let max = image.illuminance.pixels().iter().copied().fold(0.0f32, f32::max);
            (image.illuminance.clone(), FalseColourScale::linear_to(max, Quantity::Illuminance))
        }
        FalseColour::Luminance => {
            let l = image.beauty.luminance();
            let positive = l.pixels().iter().copied().filter(|&v| v > 0.0);
            let (min, max) = positive.fold((f32::INFINITY, 0.0f32), |(a, b), v| (a.min(v), b.max(v)));
            (l, FalseColourScale::logarithmic_over(min.min(max), max, Quantity::Luminance))
        }
    };
    jnd_image::false_colour(&values, &scale, &[], None)
}
