//! `jnd`: the command-line face of the jnd crates. It holds no algorithm: every
//! subcommand parses its flags, calls the libraries, and reports.

mod cmd;
mod failure;
mod memory;
mod sensor_table;

use std::process::ExitCode;

use clap::{CommandFactory as _, Parser, Subcommand};

use crate::failure::Failure;

/// Perception-driven global illumination, the Visible Differences Predictor, and HDR
/// image tools.
#[derive(Debug, Parser)]
#[command(name = "jnd", version, about, long_about = None, propagate_version = true)]
struct Cli {
    /// Refuse input images, and scene textures, whose headers declare more pixels than this.
    #[arg(long, global = true, default_value_t = 1 << 28, value_name = "PIXELS")]
    max_pixels: u64,

    /// The most memory a run may take: bytes, or with K, M, G or T (powers of 1024); 80 % of
    /// physical memory by default. A mesh, a photon tracer's neighbourhoods, an image or a
    /// metric's buffers that would not fit are refused before they are allocated, and
    /// adaptive refinement stops where the budget is spent (with a warning).
    #[arg(long, global = true, value_name = "SIZE")]
    max_memory: Option<String>,

    /// Let scenes reference files outside their own folder (absolute paths, `..`).
    #[arg(long, global = true)]
    allow_external_paths: bool,

    /// Worker threads (all cores by default). Results do not depend on it.
    #[arg(long, global = true, value_name = "N")]
    threads: Option<usize>,

    /// No progress bars and no summary text: only files, `--json` output, warnings and
    /// errors (`info`, whose text is its result, is not affected).
    #[arg(short, long, global = true)]
    quiet: bool,

    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Summarise an image (size, layers, luminance statistics, NaN and infinite pixels) or a
    /// glTF scene (triangles, materials, lights and their lumens, cameras, bounds).
    Info(cmd::info::Args),
    /// Tone-map a scene-referred image (EXR or Radiance HDR, cd/m²) to an 8-bit PNG.
    Tonemap(cmd::tonemap::Args),
    /// Predict where a person sees differences between two images (Daly's VDP).
    Vdp(cmd::vdp::Args),
    /// The animation quality metric: the VDP for two frames whose patterns move at the
    /// image velocity of their pixel flow (an EXR `velocity` layer).
    Aqm(cmd::aqm::Args),
    /// Render an animated camera's walkthrough: the lighting solved once, keyframes ray
    /// traced, the frames between them warped where the AQM says it cannot be seen.
    Walkthrough(cmd::walkthrough::Args),
    /// Simulate the light in a glTF scene and ray trace an image (EXR layers, PNG).
    Render(cmd::render::Args),
    /// Illuminance (lux) at sensor points, direct and indirect.
    Lux(cmd::lux::Args),
    /// Merge the partial solutions of a sharded photon-tracing run (`render --shard`) into
    /// the lighting solution one machine would have made, bit for bit.
    Merge(cmd::merge::Args),
    /// Print a shell completion script for bash, zsh, fish, elvish or PowerShell.
    Completions(cmd::shell::CompletionArgs),
    /// Print the manual page (roff), or write one per subcommand into a folder.
    Man(cmd::shell::ManArgs),
}

/// Bytes `info` and `tonemap` hold per pixel of an image they read, besides the decoder's:
/// its linear RGB (12) and what is made of it (a luminance or an 8-bit image).
const IMAGE_BYTES_PER_PIXEL: u64 = 20;

fn main() -> ExitCode {
    failure::install_panic_hook();
    failure::install_interrupt_handler();
    let cli = Cli::parse();
    if let Err(failure) = cmd::configure(cli.threads, cli.quiet) {
        return failure.report();
    }
    if let Err(failure) = memory::configure(cli.max_memory.as_deref()) {
        return failure.report();
    }
    let memory =
        |bytes_per_pixel| memory::budget_bytes().map(|budget| jnd_image::MemoryLimit { budget, bytes_per_pixel });
    let limits = jnd_image::ReadLimits { max_pixels: cli.max_pixels, memory: memory(IMAGE_BYTES_PER_PIXEL) };
    let metric_limits = jnd_image::ReadLimits { memory: memory(jnd_hvs::VDP_BYTES_PER_PIXEL), ..limits };
    let scenes =
        jnd_scene::LoadOptions { allow_external_paths: cli.allow_external_paths, max_texture_pixels: cli.max_pixels };
    let done = |r: Result<(), Failure>| r.map(|()| ExitCode::SUCCESS);
    let outcome: Result<ExitCode, Failure> = match cli.command {
        Command::Info(args) => done(cmd::info::run(&args, &limits, &scenes)),
        Command::Tonemap(args) => done(cmd::tonemap::run(&args, &limits)),
        Command::Vdp(args) => cmd::vdp::run(&args, &metric_limits),
        Command::Aqm(args) => cmd::aqm::run(&args, &metric_limits),
        Command::Walkthrough(args) => done(cmd::walkthrough::run(&args, &scenes)),
        Command::Render(args) => done(cmd::render::run(&args, &scenes)),
        Command::Lux(args) => done(cmd::lux::run(&args, &scenes)),
        Command::Merge(args) => done(cmd::merge::run(&args, &scenes)),
        Command::Completions(args) => done(cmd::shell::completions(&args, Cli::command())),
        Command::Man(args) => done(cmd::shell::man(&args, Cli::command())),
    };
    match outcome {
        Ok(_) if failure::interrupted() => {
            Failure::interrupted("the outputs hold what was computed before the signal").report()
        }
        Ok(code) => code,
        Err(failure) => failure.report(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `jnd` command lines of the README's shell blocks, as words (comments, redirections
    /// and pipes left out).
    fn readme_commands() -> Vec<Vec<String>> {
        let readme = include_str!("../../../README.md");
        let mut in_shell = false;
        let mut commands = Vec::new();
        for line in readme.lines() {
            if line.starts_with("```") {
                in_shell = line == "```sh";
                continue;
            }
            let line = line.split(" #").next().unwrap_or_default().trim();
            let line = line.split(['<', '|']).next().unwrap_or_default().trim();
            let command = line.strip_prefix("cargo run --release -p jnd-cli -- ").map(|rest| format!("jnd {rest}"));
            match command.as_deref().or(Some(line)).filter(|l| in_shell && l.starts_with("jnd ")) {
                Some(l) => commands.push(l.split_whitespace().map(str::to_string).collect()),
                None => continue,
            }
        }
        commands
    }

    #[test]
    fn every_command_in_the_readme_parses_and_its_bundled_files_exist() {
        let commands = readme_commands();
        assert!(commands.len() >= 25, "{} commands found", commands.len());
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        for words in commands {
            if let Err(e) = Cli::try_parse_from(&words) {
                panic!("README: `{}` does not parse: {e}", words.join(" "));
            }
            for w in words.iter().filter(|w| w.starts_with("scenes/")) {
                assert!(
                    root.join(w).exists(),
                    "README: `{}` names {w}, which is not in the repository",
                    words.join(" ")
                );
            }
        }
    }
}
