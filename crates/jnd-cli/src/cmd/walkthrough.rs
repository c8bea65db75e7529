//! `jnd walkthrough SCENE -o DIR`: the frames of an animated camera, the lighting solved
//! once on the view-independent mesh, keyframes ray traced and the frames between them
//! derived by image-based rendering where the AQM says the shortcut cannot be seen.

use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use indicatif::ProgressStyle;
use jnd_ibr::{
    Frame, OutputFrame, PixelTracer, Report, Statistics, TemporalWindow, TracedPixel, ViewDependence, Walkthrough,
    WalkthroughConfig,
};
use jnd_image::{Layer, RgbImage, ToneMap, TumblinRushmeier};
use jnd_lighting::{LightingMesh, RenderSettings, render, render_pixels};
use jnd_scene::{Camera, Kind, Scene};
use serde_json::json;

use super::solve::{self, SolveArgs};
use crate::failure::{Failure, usage};

/// Flags of `jnd walkthrough`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scene (glTF 2.0) with an animated camera.
    pub scene: PathBuf,
    /// Directory for the frames (`frame-NNNN.exr`, `.png`), `walkthrough.json` and `frames.csv`.
    #[arg(short, long, value_name = "FRAMES_DIR")]
    pub output: PathBuf,
    /// The animated camera (the file's first one by default).
    #[arg(long)]
    pub camera: Option<String>,
    /// Frames to render, `A..B` (A up to B − 1), of the whole path by default.
    #[arg(long, value_name = "A..B")]
    pub frames: Option<String>,
    /// Render shard I of N (`I/N`, I from 0): whole initial segments, so that the shards'
    /// frames together are the frames of one run, bit for bit. Needs `--lighting` (or
    /// `--photons`).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Frames per second of the path.
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
    /// Frames between the initial keyframes.
    #[arg(long, default_value_t = 25)]
    pub keyframe_every: usize,
    /// Check every K-th frame that is derived against a fully traced one (AQM and VDP),
    /// writing its heat map; 0 for none.
    #[arg(long, value_name = "K", default_value_t = 50)]
    pub check_every: usize,
    /// Image width in pixels.
    #[arg(long, default_value_t = 320)]
    pub width: usize,
    /// Image height in pixels (from the width and the camera's aspect ratio by default).
    #[arg(long)]
    pub height: Option<usize>,
    /// Camera rays per pixel of the traced pixels.
    #[arg(long, default_value_t = 16)]
    pub spp: u32,
    /// Motion-compensated spatiotemporal antialiasing: each frame written is averaged along
    /// the pixel flow with the R frames before and after it (tent weights; 0 for none).
    /// Refused with --shard, whose first and last frames would lack their neighbours.
    #[arg(long, value_name = "R", default_value_t = 0)]
    pub temporal_aa: usize,
    /// Also write each frame tone-mapped (Tumblin–Rushmeier, one adaptation for the whole
    /// walkthrough so it does not flicker).
    #[arg(long)]
    pub png: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// The simulation.
    #[command(flatten)]
    pub solve: SolveArgs,
    /// The display the frames are for and how they are seen (the AQM's observer).
    #[command(flatten)]
    pub viewing: super::ViewingArgs,
}

/// The final pass as image-based rendering's tracer.
struct FinalPass<'a> {
    scene: &'a Scene,
    mesh: &'a LightingMesh,
    settings: RenderSettings,
}

impl PixelTracer for FinalPass<'_> {
    fn size(&self) -> (usize, usize) {
        (self.settings.width, self.settings.height)
    }

    fn trace_frame(&self, camera: &Camera) -> Frame {
        let r = render(self.scene, self.mesh, camera, &self.settings);
        Frame { camera: camera.clone(), colour: r.beauty, depth: r.unfolded_depth, item: r.unfolded_material_id }
    }

    fn trace_pixels(&self, camera: &Camera, indices: &[usize]) -> Vec<TracedPixel> {
        render_pixels(self.scene, self.mesh, camera, &self.settings, indices)
            .into_iter()
            .map(|p| TracedPixel { colour: p.beauty(), depth: p.unfolded_depth, item: p.unfolded_material_id })
            .collect()
    }

    fn view_dependence(&self, item: u32) -> ViewDependence {
        let kind = item.checked_sub(1).and_then(|i| self.scene.materials().get(i as usize)).map(|m| m.material.kind());
        match kind {
            Some(Kind::Specular) => ViewDependence::Specular,
            Some(Kind::Glossy) => ViewDependence::Glossy,
            _ => ViewDependence::Diffuse,
        }
    }
}

/// Parses `A..B`.
fn parse_range(text: &str, frames: usize) -> Result<Range<usize>, Failure> {
    let bad = || usage(format!("--frames takes A..B with 0 ≤ A < B ≤ {frames} (got {text:?})"));
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let a: usize = if a.is_empty() { 0 } else { a.trim().parse().map_err(|_| bad())? };
    let b: usize = if b.is_empty() { frames } else { b.trim().parse().map_err(|_| bad())? };
    if a >= b || b > frames {
        return Err(bad());
    }
    Ok(a..b)
}

/// Parses `I/N`.
fn parse_shard(text: &str) -> Result<(usize, usize), Failure> {
    let bad = || usage(format!("--shard takes I/N with 0 ≤ I < N (got {text:?})"));
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// The frames of shard `i` of `n` within `frames`: whole initial segments (of `every`
/// frames), so no segment is split between shards.
fn shard_frames(frames: &Range<usize>, every: usize, (i, n): (usize, usize)) -> Range<usize> {
    let first_segment = frames.start / every;
    let segments = (frames.end - 1) / every + 1 - first_segment;
    let bound = |k: usize| {
        if k == n {
            frames.end
        } else {
            (((first_segment + k * segments / n) * every).max(frames.start)).min(frames.end)
        }
    };
    bound(i)..bound(i + 1)
}

/// Runs `jnd walkthrough`: checks the flags, solves the lighting once, runs the keyframe
/// walkthrough over the frames asked for, writes each frame as it is ready and the run's
/// summary last.
pub fn run(args: &Args, scenes: &jnd_scene::LoadOptions) -> Result<(), Failure> {
    let budget = args.solve.validate()?;
    let display = args.viewing.display.model()?;
    let shard = check_flags(args)?;
    let viewing = args.viewing.conditions()?;
    let started = Instant::now();
    let scene = super::load_scene(&args.scene, scenes)?;
    let path = find_path(&scene, args)?;
    let count = path.frame_count(args.fps);
    let frames = match &args.frames {
        Some(t) => parse_range(t, count)?,
        None => 0..count,
    };
    let frames = match shard {
        Some(s) => shard_frames(&frames, args.keyframe_every, s),
        None => frames,
    };
    let cameras: Vec<Camera> = (0..count).map(|f| path.frame(f, args.fps)).collect();
    let aspect = path.camera.aspect_ratio.unwrap_or(1.0);
    let (width, height) =
        (args.width, args.height.unwrap_or_else(|| ((args.width as f32 / aspect).round() as usize).max(1)));
    super::check_image_size(width, height)?;
    // The frames' directory once the inputs are known to be good, so a refused run leaves
    // nothing behind.
    std::fs::create_dir_all(&args.output)
        .map_err(|e| Failure::input(anyhow!("{}: cannot create the frames directory: {e}", args.output.display())))?;

    // A perceptual stop judges the path's first frame, whatever the shard, so every shard
    // stops the lighting where a one-machine run does.
    let view = solve::View {
        camera: cameras[0].clone(),
        size: (width, height),
        keep_images: false,
        viewing,
        csf: args.viewing.csf(),
    };
    let mut budget = budget.with_view(Some(view))?;
    let solution = args.solve.solution(&scene, &args.scene, &mut budget, |_, _| Ok(()))?;
    let lighting_seconds = started.elapsed().as_secs_f64();

    let settings = RenderSettings {
        width,
        height,
        samples_per_pixel: args.spp,
        seed: args.solve.seed,
        illuminance_layers: false,
        ..RenderSettings::default()
    };
    let tracer = FinalPass { scene: &scene, mesh: &solution.mesh, settings };
    // One adaptation for every frame (and every shard): the log-mean of the path's first
    // frame seen by the mesh preview, so shards agree without talking to each other.
    let preview = jnd_lighting::render_preview(&scene, &solution.mesh, &cameras[0], width, height);
    let scene_adaptation = preview.beauty.luminance().luminance_stats().map_or(1.0, |s| s.log_mean).max(1e-3);
    let operator = TumblinRushmeier { display, scene_adaptation: Some(scene_adaptation as f32) };
    let config = WalkthroughConfig {
        fps: args.fps,
        keyframe_every: args.keyframe_every,
        ..WalkthroughConfig::for_viewing(viewing, args.viewing.csf())
    };
    let walkthrough = Walkthrough::new(&tracer, cameras.clone(), config, &operator);

    let mut writer = FrameWriter::new(args, &operator, (width, height), frames.len())?;
    let mut filter = TemporalWindow::new(args.temporal_aa);
    let view_dependent = |item: u32| tracer.view_dependence(item) != ViewDependence::Diffuse;
    let check = |f: usize| args.check_every > 0 && f % args.check_every == args.check_every / 2;
    let report = walkthrough.run(frames.clone(), check, |out| -> Result<(), Failure> {
        if crate::failure::interrupted() {
            return Err(Failure::interrupted(format!(
                "the frames before frame {} are written; walkthrough.json is not",
                out.index.saturating_sub(args.temporal_aa)
            )));
        }
        if args.temporal_aa == 0 {
            return writer.write(out, &out.colour);
        }
        let frame = Frame {
            camera: cameras[out.index].clone(),
            colour: out.colour.clone(),
            depth: out.depth.clone(),
            item: out.item.clone(),
        };
        filter.push(out.clone(), frame);
        filter.write_ready(false, &view_dependent, &mut |o, c| writer.write(o, c))
    })?;
    filter.write_ready(true, &view_dependent, &mut |o, c| writer.write(o, c))?;
    let csv = writer.finish();
    for c in &report.checked {
        jnd_image::write_png(
            &args.output.join(format!("check-{:04}.png", c.index)),
            &jnd_image::heat_map(&c.probability, None),
        )?;
    }
    let mut summary = summary_json(
        args,
        &report,
        &frames,
        (width, height),
        filter.filtering_time().as_secs_f64(),
        lighting_seconds,
        started.elapsed().as_secs_f64(),
    );
    summary["method"] = json!(solution.method);
    summary["photons"] = json!(solution.progress.photons);
    summary["stop_reason"] = json!(solution.end.code());
    jnd_image::write_bytes_atomically(&args.output.join("frames.csv"), csv.as_bytes())?;
    let text = serde_json::to_string_pretty(&summary).map_err(|e| anyhow!(e))?;
    jnd_image::write_bytes_atomically(&args.output.join("walkthrough.json"), format!("{text}\n").as_bytes())?;
    if args.json {
        println!("{summary}");
    } else if !super::quiet() {
        print_summary(args, &report, &frames, filter.filtering_time().as_secs_f64(), &args.output);
    }
    Ok(())
}

/// Refuses flag combinations that cannot run, before any work, and returns the shard asked
/// for.
fn check_flags(args: &Args) -> Result<Option<(usize, usize)>, Failure> {
    if args.spp == 0 {
        return Err(usage("--spp must be at least 1"));
    }
    if !(args.fps.is_finite() && args.fps > 0.0) || args.keyframe_every == 0 {
        return Err(usage("--fps must be positive and --keyframe-every at least 1"));
    }
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if shard.is_some() && args.temporal_aa > 0 {
        return Err(usage("--temporal-aa filters across frames, so it cannot be split into --shard runs"));
    }
    if shard.is_some() && args.solve.photons.is_none() && args.solve.lighting.is_none() {
        return Err(usage(
            "--shard needs --lighting FILE (or --photons N): every shard must use the same lighting, which a time limit cannot promise",
        ));
    }
    if let Some(file) = &args.solve.save_lighting {
        let mut inputs = vec![args.scene.as_path()];
        inputs.extend(args.solve.lighting.as_deref());
        super::check_outputs(&inputs, &[(file, &["lighting"])])?;
    }
    Ok(shard)
}

/// The animated camera `--camera` names (the file's first by default), or an error listing
/// them.
fn find_path<'s>(scene: &'s Scene, args: &Args) -> Result<&'s jnd_scene::CameraPath, Failure> {
    scene.camera_path(args.camera.as_deref()).ok_or_else(|| {
        let names: Vec<&str> = scene.camera_paths().iter().map(|p| p.camera.name.as_str()).collect();
        Failure::input(anyhow!(
            "{}: {} (animated cameras: {})",
            args.scene.display(),
            match &args.camera {
                Some(n) => format!("no animated camera named `{n}`"),
                None => "no animated camera: a walkthrough needs a camera node moved by an animation".to_string(),
            },
            if names.is_empty() { "none".to_string() } else { names.join(", ") }
        ))
    })
}

/// Writes each frame as it is ready (EXR, and PNG with `--png`), keeps `frames.csv`'s rows
/// and shows the frames done on a bar.
struct FrameWriter<'a> {
    args: &'a Args,
    operator: &'a TumblinRushmeier,
    size: (usize, usize),
    csv: String,
    bar: indicatif::ProgressBar,
}

impl<'a> FrameWriter<'a> {
    fn new(
        args: &'a Args,
        operator: &'a TumblinRushmeier,
        size: (usize, usize),
        frames: usize,
    ) -> Result<Self, Failure> {
        let bar = super::progress_bar(frames as u64).with_style(
            ProgressStyle::with_template("{spinner} frames [{bar:30}] {pos}/{len} {msg}").map_err(|e| anyhow!(e))?,
        );
        let csv = String::from(
            "frame,kind,slow_motion_percent,specular_percent,holes_percent,keyframe_percent,traced_percent\n",
        );
        Ok(Self { args, operator, size, csv, bar })
    }

    /// Writes frame `out` with the colour `colour` (its own, or temporally filtered).
    fn write(&mut self, out: &OutputFrame, colour: &RgbImage) -> Result<(), Failure> {
        let (width, height) = self.size;
        let name = format!("frame-{:04}", out.index);
        let velocity = RgbImage::from_fn(width, height, |x, y| [out.velocity.x[(x, y)], out.velocity.y[(x, y)], 0.0]);
        let depth = out.depth.map(|d| if d.is_finite() { d } else { jnd_ibr::warp::FAR });
        jnd_image::write_exr(
            &self.args.output.join(format!("{name}.exr")),
            &[Layer::rgb("beauty", colour.clone()), Layer::gray("depth", depth), Layer::rgb("velocity", velocity)],
        )?;
        if self.args.png {
            jnd_image::write_png(&self.args.output.join(format!("{name}.png")), &self.operator.tone_map(colour))?;
        }
        let s = &out.statistics;
        let _ = writeln!(
            self.csv,
            "{},{},{:.3},{:.3},{:.3},{:.3},{:.3}",
            out.index,
            if out.keyframe { "keyframe" } else { "derived" },
            s.percent(s.slow_motion),
            s.percent(s.specular),
            s.percent(s.holes),
            s.percent(s.keyframe),
            s.percent(s.traced())
        );
        self.bar.inc(1);
        self.bar.set_message(format!("{:.0} % traced", s.percent(s.traced())));
        Ok(())
    }

    /// Clears the bar and returns `frames.csv`.
    fn finish(self) -> String {
        self.bar.finish_and_clear();
        self.csv
    }
}

/// The statistics of Myszkowski's (2002) Table 2.1 and the cost, as JSON (docs/walkthroughs.md).
fn summary_json(
    args: &Args,
    report: &Report,
    frames: &Range<usize>,
    (width, height): (usize, usize),
    temporal_aa_seconds: f64,
    lighting_seconds: f64,
    seconds: f64,
) -> serde_json::Value {
    let s: &Statistics = &report.statistics;
    let t = &report.timing;
    let every_frame = t.per_full_frame().as_secs_f64() * report.frames as f64;
    let cost = t.cost().as_secs_f64() + temporal_aa_seconds;
    json!({
        "scene": args.scene.display().to_string(),
        "frames": [frames.start, frames.end],
        "frames_written": report.frames,
        "width": width,
        "height": height,
        "spp": args.spp,
        "fps": args.fps,
        "viewing": args.viewing.json(
            args.viewing.conditions().map_or(f64::NAN, |v| v.pixels_per_degree(width, height))
        ),
        "keyframe_every": args.keyframe_every,
        "keyframes": report.keyframes,
        "table": {
            "slow_motion_percent": s.percent(s.slow_motion),
            "specular_percent": s.percent(s.specular),
            "holes_percent": s.percent(s.holes),
            "keyframes_percent": s.percent(s.keyframe),
            "total_percent": s.percent(s.traced()),
        },
        "seconds": seconds,
        "lighting_seconds": lighting_seconds,
        "frames_seconds": cost,
        "keyframe_trace_seconds": t.keyframes.as_secs_f64(),
        "pixel_trace_seconds": t.pixels.as_secs_f64(),
        "image_based_seconds": t.image_based.as_secs_f64(),
        "temporal_aa": args.temporal_aa,
        "temporal_aa_seconds": temporal_aa_seconds,
        "trace_every_frame_seconds": every_frame,
        "cost_ratio": if every_frame > 0.0 { cost / every_frame } else { 0.0 },
        "segments": report.segments.iter().map(|d| json!({
            "frames": [d.frames.0, d.frames.1],
            "differing_percent": d.differing_percent,
            "split": d.split,
            "specular_items": d.specular_items,
        })).collect::<Vec<_>>(),
        "checked": report.checked.iter().map(|c| json!({
            "frame": c.index,
            "aqm_percent_above_threshold": c.aqm_percent,
            "vdp_percent_above_threshold": c.vdp_percent,
        })).collect::<Vec<_>>(),
        "output": args.output.display().to_string(),
    })
}

fn print_summary(args: &Args, report: &Report, frames: &Range<usize>, temporal_aa_seconds: f64, dir: &Path) {
    let s = &report.statistics;
    let t = &report.timing;
    let every_frame = t.per_full_frame().as_secs_f64() * report.frames as f64;
    let cost = t.cost().as_secs_f64() + temporal_aa_seconds;
    println!(
        "{}: frames {}..{} ({} written, {} keyframes) in {}",
        args.scene.display(),
        frames.start,
        frames.end,
        report.frames,
        report.keyframes.len(),
        dir.display()
    );
    println!(
        "  pixels ray traced: slow motion {:.1} %, specular {:.1} %, holes {:.1} %, keyframes {:.1} %, total {:.1} %",
        s.percent(s.slow_motion),
        s.percent(s.specular),
        s.percent(s.holes),
        s.percent(s.keyframe),
        s.percent(s.traced())
    );
    if every_frame > 0.0 {
        println!(
            "  frames in {:.1} s against {:.1} s to trace every frame: {:.0} % of the cost",
            cost,
            every_frame,
            100.0 * cost / every_frame
        );
    }
    for c in &report.checked {
        println!(
            "  frame {}: derived vs traced, AQM {:.2} %, VDP {:.2} % of pixels above 1 JND",
            c.index, c.aqm_percent, c.vdp_percent
        );
    }
}

#[cfg(test)]
mod tests {
    use glam::{Mat4, Vec3};
    use jnd_lighting::LightingMesh;
    use jnd_scene::{Light, Material, SurfaceMaterial, Triangle, quad};

    use super::*;

    /// The two triangles of `q`, turned to face `towards`.
    fn facing(q: [Triangle; 2], towards: Vec3) -> Vec<Triangle> {
        let flip = |t: Triangle| Triangle::flat([t.vertices[0], t.vertices[2], t.vertices[1]], t.material);
        if q[0].geometric_normal().dot(towards) > 0.0 { q.to_vec() } else { q.map(flip).to_vec() }
    }

    /// A 3 m mirror in z = −3 facing a camera that looks down −z; behind the camera, a wall
    /// of vertical stripes (0.9 m, ρ = 0.2 and 0.8) in z = 2, lit by a point light. Every
    /// pixel sees the stripes in the mirror, 8 m away unfolded.
    fn mirror_room() -> Scene {
        let mut triangles = facing(
            quad(
                Vec3::new(-1.5, -1.5, -3.0),
                Vec3::new(1.5, -1.5, -3.0),
                Vec3::new(1.5, 1.5, -3.0),
                Vec3::new(-1.5, 1.5, -3.0),
                0,
            ),
            Vec3::Z,
        );
        for k in 0..14 {
            let x = -6.3 + 0.9 * k as f32;
            let stripe = quad(
                Vec3::new(x, -4.0, 2.0),
                Vec3::new(x + 0.9, -4.0, 2.0),
                Vec3::new(x + 0.9, 4.0, 2.0),
                Vec3::new(x, 4.0, 2.0),
                1 + (k % 2),
            );
            triangles.extend(facing(stripe, Vec3::NEG_Z));
        }
        let mirror = SurfaceMaterial {
            material: Material::Mirror { reflectance: [0.9; 3] },
            ..SurfaceMaterial::lambertian("mirror", [0.0; 3], [0.0; 3])
        };
        let dark = SurfaceMaterial::lambertian("dark", [0.2; 3], [0.0; 3]);
        let light = SurfaceMaterial::lambertian("light", [0.8; 3], [0.0; 3]);
        Scene::new(
            triangles,
            vec![mirror, dark, light],
            vec![Light::Point { position: Vec3::new(0.0, 0.5, 0.5), intensity: [200.0; 3] }],
            Vec::new(),
        )
    }

    /// The mean relative luminance error of `warped` against `truth` over the pixels the warp
    /// filled away from the edges of what `truth` shows (the walkthrough traces those), and
    /// how many those are.
    fn warp_error(warped: &jnd_ibr::Warped, truth: &Frame) -> (f64, usize) {
        let (a, b) = (warped.colour.luminance(), truth.colour.luminance());
        let (w, h) = (truth.width(), truth.height());
        let inside = |i: usize| {
            let (x, y) = (i % w, i / w);
            x > 0 && y > 0 && x + 1 < w && y + 1 < h && {
                let item = truth.item[(x, y)];
                (y - 1..y + 2).all(|ny| (x - 1..x + 2).all(|nx| truth.item[(nx, ny)] == item))
            }
        };
        let judged: Vec<usize> = (0..w * h).filter(|&i| warped.filled[i] && inside(i)).collect();
        let sum: f64 = judged.iter().map(|&i| ((a.pixels()[i] - b.pixels()[i]).abs() / b.pixels()[i]) as f64).sum();
        (sum / judged.len() as f64, judged.len())
    }

    #[test]
    fn a_planar_mirror_shows_a_virtual_scene_that_warps_like_any_other() {
        let scene = mirror_room();
        let mesh = LightingMesh::build(&scene, 0.5);
        let settings =
            RenderSettings { width: 64, height: 64, samples_per_pixel: 4, seed: 3, max_depth: 4, ..Default::default() };
        let tracer = FinalPass { scene: &scene, mesh: &mesh, settings };
        let camera = |x: f32| {
            Camera::from_world(
                "c".into(),
                Mat4::from_translation(Vec3::new(x, 0.0, 0.0)),
                jnd_scene::Projection::Perspective { vertical_fov: 40f32.to_radians() },
                None,
            )
        };
        let (key, target) = (camera(0.0), camera(0.15));
        let keyframe = tracer.trace_frame(&key);
        let truth = tracer.trace_frame(&target);
        assert!(keyframe.item.pixels().iter().all(|&i| i == 2.0 || i == 3.0), "every pixel shows a stripe");
        let (error, filled) = warp_error(&jnd_ibr::warp(&keyframe, &target), &truth);
        assert!(filled > 64 * 64 / 2, "{filled} pixels judged");
        assert!(error < 0.01, "the reflection warped with unfolded distances is {:.2} % off", 100.0 * error);
        // Warped as a picture on the mirror's surface, the stripes slip by the parallax
        // between the mirror (3 m) and their image (8 m): almost 3 pixels here.
        let render = jnd_lighting::render(&scene, &mesh, &key, &settings);
        let on_the_glass = Frame { depth: render.depth, item: render.material_id, ..keyframe };
        let (error, _) = warp_error(&jnd_ibr::warp(&on_the_glass, &target), &truth);
        assert!(error > 0.1, "warped on the mirror's surface, the reflection is only {:.2} % off", 100.0 * error);
    }
}
