//! One module per subcommand, and the flags they share.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::ProgressBar;
use jnd_hvs::{CsfModel, ImageSize, ViewingConditions};
use jnd_image::DisplayModel;

use crate::failure::{Failure, usage};

static QUIET: AtomicBool = AtomicBool::new(false);

/// Applies the global `--threads` and `--quiet`.
pub fn configure(threads: Option<usize>, quiet: bool) -> Result<(), Failure> {
    QUIET.store(quiet, Ordering::Relaxed);
    if let Some(n) = threads {
        if n == 0 {
            return Err(usage("--threads must be at least 1"));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| usage(format!("--threads {n}: {e}")))?;
    }
    Ok(())
}

/// Whether `--quiet` asked for no summary text.
pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// A progress bar of `length` steps, hidden under `--quiet`.
pub fn progress_bar(length: u64) -> ProgressBar {
    if quiet() { ProgressBar::hidden() } else { ProgressBar::new(length) }
}

/// The display images are shown on (the VDP's observer looks at it too).
#[derive(Debug, clap::Args)]
pub struct DisplayArgs {
    /// Display peak luminance (cd/m²).
    #[arg(long, default_value_t = 100.0)]
    pub peak_luminance: f32,
    /// Display black level (cd/m²).
    #[arg(long, default_value_t = 0.5)]
    pub black_level: f32,
}

impl DisplayArgs {
    /// The display model, refusing impossible ones.
    pub fn model(&self) -> Result<DisplayModel, Failure> {
        if !(self.peak_luminance > self.black_level && self.black_level >= 0.0 && self.peak_luminance.is_finite()) {
            return Err(usage(format!(
                "the display needs 0 ≤ black level < peak luminance (got {} and {} cd/m²)",
                self.black_level, self.peak_luminance
            )));
        }
        Ok(DisplayModel {
            peak_luminance: self.peak_luminance,
            black_level: self.black_level,
            ..DisplayModel::default()
        })
    }
}

/// How the observer sees the images a command judges (the VDP, the AQM, perceptual
/// stopping): the display, the viewing distance, and the image's size on the display or its
/// pixels per degree.
#[derive(Debug, clap::Args)]
pub struct ViewingArgs {
    /// The display.
    #[command(flatten)]
    pub display: DisplayArgs,
    /// Viewing distance (m).
    #[arg(long, default_value_t = 0.5)]
    pub viewing_distance: f64,
    /// Diagonal of the display the image fills (m).
    #[arg(long, default_value_t = 0.2, conflicts_with = "ppd")]
    pub display_diagonal: f64,
    /// Pixels per degree of visual angle, instead of distance and diagonal.
    #[arg(long)]
    pub ppd: Option<f64>,
    /// Contrast sensitivity function of the observer.
    #[arg(long, value_enum, default_value_t = CsfArg::Daly)]
    pub csf: CsfArg,
}

/// CSF choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CsfArg {
    /// Daly (1993).
    Daly,
    /// Barten (1992), with luminance adaptation.
    Barten,
    /// Mannos and Sakrison (1974), without luminance adaptation.
    MannosSakrison,
}

impl ViewingArgs {
    /// The viewing conditions, refusing impossible ones.
    pub fn conditions(&self) -> Result<ViewingConditions, Failure> {
        let display = self.display.model()?;
        let viewing = ViewingConditions {
            peak_luminance: display.peak_luminance,
            black_level: display.black_level,
            viewing_distance_m: self.viewing_distance,
            size: match self.ppd {
                Some(p) => ImageSize::PixelsPerDegree(p),
                None => ImageSize::DisplayDiagonal(self.display_diagonal),
            },
        };
        viewing.validate().map_err(usage)?;
        Ok(viewing)
    }

    /// The observer's contrast sensitivity function.
    pub fn csf(&self) -> CsfModel {
        match self.csf {
            CsfArg::Daly => CsfModel::Daly,
            CsfArg::Barten => CsfModel::Barten,
            CsfArg::MannosSakrison => CsfModel::MannosSakrison,
        }
    }

    /// The viewing as every judging command reports it (`"viewing"` in its JSON), with the
    /// pixels per degree of the image judged.
    pub fn json(&self, pixels_per_degree: f64) -> serde_json::Value {
        use clap::ValueEnum;
        serde_json::json!({
            "pixels_per_degree": pixels_per_degree,
            "ppd_given": self.ppd.is_some(),
            "viewing_distance_m": self.viewing_distance,
            "display_diagonal_m": if self.ppd.is_some() { None } else { Some(self.display_diagonal) },
            "peak_luminance": self.display.peak_luminance,
            "black_level": self.display.black_level,
            "csf": self.csf.to_possible_value().map(|v| v.get_name().to_owned()),
        })
    }
}

/// Loads the scene at `path`, printing what its importer skipped (a camera jnd cannot use)
/// as warnings naming the file.
pub fn load_scene(path: &Path, options: &jnd_scene::LoadOptions) -> Result<jnd_scene::Scene, jnd_scene::SceneError> {
    let scene = jnd_scene::Scene::load_with(path, options)?;
    if !quiet() {
        for warning in scene.warnings() {
            eprintln!("warning: {}: {warning}", path.display());
        }
    }
    Ok(scene)
}

/// The largest image `render` and `walkthrough` make: 2²⁶ pixels (64 Mpx; the final pass
/// keeps about 60 bytes per pixel), at most 65 536 on a side.
pub const MAX_RENDER_PIXELS: usize = 1 << 26;

/// Bytes the final pass keeps per pixel of the image it renders (its layers and sample
/// sums).
pub const RENDER_BYTES_PER_PIXEL: u64 = 60;

/// Refuses an image size the renderer cannot allocate, or not within the memory budget.
pub fn check_image_size(width: usize, height: usize) -> Result<(), Failure> {
    let bytes = (width as u64).saturating_mul(height as u64).saturating_mul(RENDER_BYTES_PER_PIXEL);
    if width == 0 || height == 0 || width > 65_536 || height > 65_536 || width * height > MAX_RENDER_PIXELS {
        return Err(usage(format!(
            "an image of {width} × {height} pixels: each side must be 1 to 65 536 pixels and the whole at most {MAX_RENDER_PIXELS} pixels (about {} to render)",
            jnd_image::human_bytes(bytes)
        )));
    }
    if let Some(budget) = crate::memory::budget_bytes()
        && bytes > budget
    {
        return Err(usage(format!(
            "an image of {width} × {height} pixels would need about {} of memory to render, more than the budget of {}: {}",
            jnd_image::human_bytes(bytes),
            jnd_image::human_bytes(budget),
            crate::memory::hint("render a smaller image")
        )));
    }
    Ok(())
}

/// Checks a command's outputs before any work: each has one of its allowed extensions (the
/// format is the one the extension names), its directory exists, none is one of the inputs,
/// and no file is named twice.
pub fn check_outputs(inputs: &[&Path], outputs: &[(&Path, &[&str])]) -> Result<(), Failure> {
    let same = |a: &Path, b: &Path| match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    for (k, &(path, extensions)) in outputs.iter().enumerate() {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        if !ext.as_deref().is_some_and(|e| extensions.contains(&e)) {
            return Err(usage(format!(
                "{}: this output is written as {}; name it with that extension",
                path.display(),
                extensions.iter().map(|e| format!(".{e}")).collect::<Vec<_>>().join(" or ")
            )));
        }
        jnd_image::output_directory(path)?;
        if let Some(input) = inputs.iter().find(|i| same(i, path)) {
            return Err(usage(format!(
                "{}: an output must not overwrite the input {}",
                path.display(),
                input.display()
            )));
        }
        if outputs[..k].iter().any(|(other, _)| same(other, path)) {
            return Err(usage(format!("{}: named as two outputs", path.display())));
        }
    }
    Ok(())
}

/// Writes a result to standard output. A reader that closed the pipe ends the command
/// quietly, as the panic hook does for `println!`.
pub fn write_stdout(bytes: &[u8]) -> Result<(), Failure> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(bytes).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        r => r.map_err(|e| Failure::from(anyhow::anyhow!("standard output: {e}"))),
    }
}

/// Refuses scene luminance below zero: no light is negative, and a metric or a tone mapping
/// would read it as darker than black.
pub fn refuse_negative(path: &Path, image: &jnd_image::RgbImage) -> Result<(), Failure> {
    if let Some((count, (x, y))) = image.negative() {
        return Err(usage(format!(
            "{}: {count} pixel(s) have negative values (the first at x = {x}, y = {y}): luminance cannot be negative",
            path.display()
        )));
    }
    Ok(())
}

pub mod aqm;
pub mod info;
pub mod lux;
pub mod merge;
pub mod render;
pub mod shell;
pub mod solve;
pub mod tonemap;
pub mod vdp;
pub mod walkthrough;
