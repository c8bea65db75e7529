//! `cargo xtask validate [--quick] [--merl FILE]`: every validation case, one line each,
//! the report in `target/validation/`, and (full runs) `docs/validation.md`. Exits non-zero
//! when a case is out of tolerance.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use jnd_lighting::Method;
use jnd_validation::noise::{self, NoiseStudy};
use jnd_validation::report::{
    Report, converged_section, convergence_section, meshing_section, modelfest_table, noise_section, results_table,
    stopping_section, study_table, write_report,
};
use jnd_validation::{Effort, Outcome, all_cases, discretisation_study};
use jnd_validation::{converged, convergence, meshing, modelfest};

pub fn run(root: &Path, args: &[String]) -> Result<()> {
    let mut quick = false;
    let mut merl = std::env::var_os("JND_MERL").map(PathBuf::from);
    let mut rest = args.iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--quick" => quick = true,
            "--merl" => merl = Some(rest.next().context("--merl needs a file")?.into()),
            other => bail!("unknown argument `{other}`; usage: cargo xtask validate [--quick] [--merl FILE.binary]"),
        }
    }
    let effort = Effort { quick, scenes: root.join("scenes"), seed: 1, merl };
    let started = Instant::now();
    let mut outcomes = Vec::new();
    for case in all_cases() {
        let outcome = case.run(&effort).with_context(|| format!("case {}", case.name))?;
        match &outcome {
            Outcome::Ran(r) => println!(
                "{:<22} {:>4}  {:>2} points  mean {:6.2} %  max {:6.2} %  ({:.1} s)",
                r.name,
                if r.summary.passed { "pass" } else { "FAIL" },
                r.summary.points,
                100.0 * r.summary.mean_relative_error,
                100.0 * r.summary.max_relative_error,
                r.seconds
            ),
            Outcome::Skipped { name, reason } => println!("{name:<22} skip  {reason}"),
        }
        outcomes.push(outcome);
    }
    let study = discretisation_study(&effort)?;
    for r in &study {
        println!(
            "{:<22} h = {:<6} {:>6} elements  mean {:6.2} %  max {:6.2} %",
            "discretisation",
            r.element_size,
            r.elements,
            100.0 * r.mean_relative_error,
            100.0 * r.max_relative_error
        );
    }
    let stimuli = if quick { modelfest::quick_stimuli()? } else { modelfest::stimuli()? };
    let fit_started = Instant::now();
    let fit = modelfest::fit(jnd_hvs::VdpConfig::default(), &stimuli)?;
    println!(
        "{:<22} {:>4}  {:>2} stimuli  RMSE {:5.2} dB after an offset of {:+.2} dB  ({:.1} s)",
        "modelfest",
        if modelfest::passes(&fit, quick) { "pass" } else { "FAIL" },
        fit.rows.len(),
        fit.rmse_db,
        fit.offset_db,
        fit_started.elapsed().as_secs_f64()
    );
    let aqm_started = Instant::now();
    let aqm_fit = modelfest::fit_aqm(jnd_hvs::AqmConfig::default(), &modelfest::gabor_stimuli(quick)?)?;
    let aqm_passes = aqm_fit.rmse_db <= modelfest::TARGET_RMSE_DB;
    println!(
        "{:<22} {:>4}  {:>2} stimuli  RMSE {:5.2} dB after an offset of {:+.2} dB  ({:.1} s)",
        "aqm-modelfest",
        if aqm_passes { "pass" } else { "FAIL" },
        aqm_fit.rows.len(),
        aqm_fit.rmse_db,
        aqm_fit.offset_db,
        aqm_started.elapsed().as_secs_f64()
    );
    // The noise study renders 4096 spp and runs both peers: full runs only (a small series is
    // a unit test of jnd-validation).
    let noise = if quick { None } else { Some(noise_study(&effort)?) };
    let convergence = if quick { Vec::new() } else { convergence_study(&effort)? };
    let meshing = if quick { Vec::new() } else { meshing_study(&effort)? };
    let converged = if quick { None } else { Some(converged_study(&effort)?) };
    let mode = if quick { "quick" } else { "full" };
    let dir = root.join("target/validation");
    let title = format!("jnd validation report ({mode} run)");
    let report_data = Report {
        title: &title,
        outcomes: &outcomes,
        discretisation: &study,
        modelfest: Some(&fit),
        aqm_modelfest: Some(&aqm_fit),
        noise: noise.as_ref(),
        convergence: &convergence,
        meshing: &meshing,
        converged: converged.as_ref(),
    };
    let report = write_report(&dir, &report_data)?;
    println!("wrote {} in {:.0} s", report.display(), started.elapsed().as_secs_f64());
    if !quick {
        let docs = root.join("docs/validation.md");
        jnd_image::write_bytes_atomically(&docs, validation_doc(&report_data, &fit, &aqm_fit).as_bytes())
            .with_context(|| format!("writing {}", docs.display()))?;
        println!("wrote {}", docs.display());
    }
    let mut failed: Vec<&str> = outcomes
        .iter()
        .filter_map(|o| match o {
            Outcome::Ran(r) if !r.summary.passed => Some(r.name.as_str()),
            _ => None,
        })
        .collect();
    if !modelfest::passes(&fit, quick) {
        failed.push("modelfest");
    }
    if !aqm_passes {
        failed.push("aqm-modelfest");
    }
    if noise.as_ref().is_some_and(|n| !n.passes()) {
        failed.push("noise");
    }
    if converged.as_ref().is_some_and(|c| !c.passes()) {
        failed.push("converged");
    }
    if !failed.is_empty() {
        bail!("out of tolerance: {}", failed.join(", "));
    }
    Ok(())
}

/// Budget doublings of jnd's converged-image curve.
const CONVERGED_STEPS: u32 = 8;

/// jnd's Cornell box against Mitsuba 3's, time to quality for both.
fn converged_study(effort: &Effort) -> Result<converged::Study> {
    let started = Instant::now();
    let judge = converged::Judge::new(converged::reference()?, &crate::peers::Flip, &crate::peers::ColorVideoVdp);
    let study = converged::study(effort, &judge, CONVERGED_STEPS)?;
    for p in study.jnd.iter().chain(&study.gathered) {
        println!(
            "{:<22} {:>8.2} s  FLIP {:.4}  JOD {:.3}  VDP {:5.2} %  ({})",
            "converged", p.seconds, p.flip, p.jod, p.vdp_percent, p.label
        );
    }
    println!(
        "{:<22} {:>4}  speed-up to JOD {} over Mitsuba 3: {}  ({:.1} s)",
        "converged",
        if study.passes() { "pass" } else { "FAIL" },
        converged::QUALITY_JOD,
        study.speedup().map_or("–".to_owned(), |s| s.to_string()),
        started.elapsed().as_secs_f64()
    );
    Ok(study)
}

/// Judges Mitsuba 3's renders at 1 … 2048 spp (`mitsuba-spp-N.exr` and `mitsuba-times.csv`,
/// `spp,seconds`, in `dir`) against the reference once, into `data/mitsuba-cornell.csv`.
pub fn mitsuba_scores(root: &Path, dir: &Path) -> Result<()> {
    let judge = converged::Judge::new(converged::reference()?, &crate::peers::Flip, &crate::peers::ColorVideoVdp);
    let times = std::fs::read_to_string(dir.join("mitsuba-times.csv"))
        .with_context(|| format!("reading {}", dir.join("mitsuba-times.csv").display()))?;
    let mut out = String::from(
        "# Mitsuba 3 (scalar_rgb, path, multijitter, box filter) on the bundled Cornell box, 256 x 256, at 1 ... 2048 spp:\n\
         # its render time on the jnd development machine (2 cores) and its images judged against the 4096-spp\n\
         # reference as jnd's validation judges its own (Tumblin-Rushmeier with the reference's adaptation, FLIP mean,\n\
         # ColorVideoVDP JOD, jnd's VDP percent of pixels above 1 JND). Written by `cargo xtask mitsuba-scores`.\n\
         spp,seconds,flip,jod,vdp_percent\n",
    );
    for line in times.lines().skip(1).filter(|l| !l.trim().is_empty() && !l.starts_with('#')) {
        let (spp, seconds) = line.split_once(',').context("mitsuba-times.csv: expected `spp,seconds`")?;
        let seconds: f64 = seconds.trim().parse().context("mitsuba-times.csv: seconds")?;
        let exr = dir.join(format!("mitsuba-spp-{}.exr", spp.trim()));
        let image = jnd_image::read_exr_layer(&exr, None, &jnd_image::ReadLimits::default())?.pixels.to_gray();
        let p = judge.point(format!("{spp} spp"), seconds, &image)?;
        println!("{spp:>5} spp  {seconds:8.2} s  FLIP {:.4}  JOD {:.3}  VDP {:.2} %", p.flip, p.jod, p.vdp_percent);
        writeln!(out, "{},{seconds},{:.6},{:.6},{:.4}", spp.trim(), p.flip, p.jod, p.vdp_percent)?;
    }
    let path = root.join("crates/jnd-validation/data/mitsuba-cornell.csv");
    jnd_image::write_bytes_atomically(&path, out.as_bytes())?;
    println!("wrote {}", path.display());
    Ok(())
}

/// Judges each render in `files` against the Cornell reference, and writes `FILE.diff.png`:
/// the displayed luminance's relative difference over 5 × 5 pixels (so that bias shows
/// through the noise), red where the render is brighter and blue where it is darker, full
/// colour at 5 %, and the picture twice the image's size.
pub fn judge_cornell(files: &[String]) -> Result<()> {
    let reference = converged::reference()?;
    let judge = converged::Judge::new(reference.clone(), &crate::peers::Flip, &crate::peers::ColorVideoVdp);
    for file in files {
        let path = Path::new(file);
        let image = jnd_image::read_exr_layer(path, None, &jnd_image::ReadLimits::default())
            .with_context(|| format!("reading {file}"))?
            .pixels
            .to_gray();
        if !image.same_size(&reference) {
            bail!(
                "{file}: {}×{} pixels, the reference has {}×{}",
                image.width(),
                image.height(),
                reference.width(),
                reference.height()
            );
        }
        let p = judge.point(file.clone(), 0.0, &image)?;
        println!("{file}  FLIP {:.4}  JOD {:.3}  VDP {:.2} %", p.flip, p.jod, p.vdp_percent);
        let (r, t) = jnd_image::displayed_luminance(&jnd_image::TumblinRushmeier::default(), &reference, &image);
        let (w, h) = (r.width(), r.height());
        let box_mean = |image: &jnd_image::GrayImage| {
            jnd_image::GrayImage::from_fn(w, h, |x, y| {
                let (xs, ys) = (x.saturating_sub(2)..(x + 3).min(w), y.saturating_sub(2)..(y + 3).min(h));
                let n = (xs.len() * ys.len()) as f32;
                ys.flat_map(|y| xs.clone().map(move |x| (x, y))).map(|p| image[p]).sum::<f32>() / n
            })
        };
        let (r, t) = (box_mean(&r), box_mean(&t));
        let diff = jnd_image::DisplayImage::from_fn(2 * w, 2 * h, |x, y| {
            let (rm, tm) = (r[(x / 2, y / 2)], t[(x / 2, y / 2)]);
            let d = ((tm - rm) / rm.max(1e-3) / 0.05).clamp(-1.0, 1.0);
            let fade = |v: f32| (255.0 * (1.0 - v)) as u8;
            if d >= 0.0 { [255, fade(d), fade(d)] } else { [fade(-d), fade(-d), 255] }
        });
        let out = path.with_extension("diff.png");
        jnd_image::write_png(&out, &diff)?;
        println!("  wrote {}", out.display());
    }
    Ok(())
}

/// The VDP, FLIP and ColorVideoVDP on the Cornell box's final pass at 1 … 256 spp, under
/// the image's default viewing and at twice and four times its pixels per degree.
fn noise_study(effort: &Effort) -> Result<NoiseStudy> {
    let started = Instant::now();
    let series = noise::render_series(effort, noise::IMAGE_SIZE, &noise::SERIES_SPP, noise::REFERENCE_SPP)?;
    let n = noise::IMAGE_SIZE;
    let ppd = jnd_hvs::ViewingConditions::default().pixels_per_degree(n, n);
    let study =
        noise::study(&series, &[&crate::peers::Flip, &crate::peers::ColorVideoVdp], &[ppd, 2.0 * ppd, 4.0 * ppd])?;
    for v in &study.viewings {
        let spearman: Vec<String> = v.spearman.iter().map(|r| format!("{r:+.3}")).collect();
        println!(
            "{:<22} {:>4}  {:5.1} ppd  % > 1 JND from {:.1} to {:.1}  Spearman {}  clearly visible ≥ {}  invisible ≤ {}",
            "noise",
            if v.passes() { "pass" } else { "FAIL" },
            v.pixels_per_degree,
            v.rows.first().map_or(0.0, |r| r.percent_above_threshold),
            v.rows.last().map_or(0.0, |r| r.percent_above_threshold),
            spearman.join(" "),
            v.clearly_visible.as_ref().map_or("n/a".to_owned(), |c| format!("{:.1} %", c.1)),
            v.invisible.as_ref().map_or("n/a".to_owned(), |c| format!("{:.1} %", c.1))
        );
    }
    println!("{:<22} ({:.1} s)", "noise", started.elapsed().as_secs_f64());
    Ok(study)
}

/// Each lighting method's view against the converged one over time, on the Cornell box and
/// the point room: 32 s per method, the converged image from 96 s of `ddl+idept`.
fn convergence_study(effort: &Effort) -> Result<Vec<convergence::Curve>> {
    let methods = [Method::Dept, Method::DdlIdept, Method::DdlShr, Method::Hybrid];
    let mut curves = Vec::new();
    for scene in ["cornell-box.gltf", "point-room.gltf"] {
        let started = Instant::now();
        let found = convergence::study(effort, scene, &methods, 32.0, 96.0)?;
        for c in &found {
            let time = |t: Option<f64>| t.map_or("never".to_owned(), |t| format!("{t:.1} s"));
            println!(
                "{:<22}       {:<18} {:<10} 5 % at {:>8}, 1 % at {:>8}",
                "convergence",
                scene,
                c.method.name(),
                time(c.time_to(5.0)),
                time(c.time_to(1.0))
            );
        }
        println!("{:<22}       {scene} ({:.0} s)", "convergence", started.elapsed().as_secs_f64());
        curves.extend(found);
    }
    Ok(curves)
}

/// The elements each subdivision criterion needs on the Cornell box and the furnished room.
/// The theatre has its own task, `cargo xtask meshing-theater`: its 581 lights cost 581
/// shadow rays per vertex and per trial midpoint, and its study would add a quarter of an hour.
fn meshing_study(effort: &Effort) -> Result<Vec<meshing::Study>> {
    let mut studies = Vec::new();
    for scene in ["cornell-box.gltf", "point-room.gltf"] {
        studies.push(meshing_of(effort, scene, (meshing::Sweep::Full, meshing::Reference::FinerMesh))?);
    }
    Ok(studies)
}

/// The meshing study on one scene, its results printed as they come.
fn meshing_of(effort: &Effort, scene: &str, plan: (meshing::Sweep, meshing::Reference)) -> Result<meshing::Study> {
    let started = Instant::now();
    let study = meshing::study(effort, scene, 8_000_000, plan, &mut |r| {
        println!(
            "{:<22}       {scene:<18} {:<40} {:<10} {:>9} elements {:>6.2} %",
            "meshing", r.criterion, r.parameter, r.elements, r.percent_above_threshold
        );
    })?;
    for c in meshing::CRITERIA {
        let needed = study.needed(c).map_or("not within the sweep".to_owned(), |r| format!("{} elements", r.elements));
        println!("{:<22}       {scene:<18} {c:<40} {needed}", "meshing");
    }
    println!("{:<22}       {scene} ({:.0} s)", "meshing", started.elapsed().as_secs_f64());
    Ok(study)
}

/// `cargo xtask meshing-theater`: the meshing study on the theatre with every other setting
/// and the exact direct light as its reference; its report, with the meshes' pictures, in
/// `target/meshing-theater/`, and its tables in `docs/meshing-theater.md`.
pub fn meshing_theater(root: &Path) -> Result<()> {
    let effort = Effort { quick: false, scenes: root.join("scenes"), seed: 1, merl: None };
    let started = Instant::now();
    let study = meshing_of(&effort, "theater.gltf", (meshing::Sweep::Sparse, meshing::Reference::ExactDirect))?;
    let report = Report::meshing("jnd meshing study: the theatre", std::slice::from_ref(&study));
    let written = write_report(&root.join("target/meshing-theater"), &report)?;
    println!("wrote {}", written.display());
    let docs = root.join("docs/meshing-theater.md");
    let md = format!(
        "# Meshing study: the theatre\n\n<!-- Written by `cargo xtask meshing-theater`; do not edit by hand. -->\n\n\
         The full validation's meshing study (`docs/validation.md`) on the bundled theatre, 576 point lights and 5 \
         spots, with every other setting of each criterion, and against the view with the exact direct light at \
         every pixel: the finer reference mesh of the other scenes would take hours here. It took {:.0} s; \
         `docs/algorithms/ddl.md` says what it shows.\n\n{}",
        started.elapsed().as_secs_f64(),
        meshing_section(std::slice::from_ref(&study))
    );
    jnd_image::write_bytes_atomically(&docs, md.as_bytes()).with_context(|| format!("writing {}", docs.display()))?;
    println!("wrote {}", docs.display());
    Ok(())
}

/// `docs/validation.md`: what each case checks and the latest full results.
fn validation_doc(report: &Report<'_>, fit: &modelfest::Fit, aqm_fit: &modelfest::Fit) -> String {
    let Report { outcomes, discretisation: study, noise, convergence, meshing, converged, .. } = *report;
    let mut md = String::from(
        "# Validation\n\n<!-- Written by `cargo xtask validate`; do not edit by hand. -->\n\n\
         Every case runs the lighting simulation as a user would (DEPT on the lighting mesh, then the sensor \
         readings of `jnd lux` or the mesh's own values) and compares lux with a reference. `cargo xtask validate` \
         runs them all and writes `target/validation/report.md` with the per-point tables and plots; \
         `--quick` is the reduced set CI runs.\n\n## Cases\n\n| case | what it checks | reference |\n|---|---|---|\n",
    );
    for case in all_cases() {
        let _ = writeln!(md, "| {} | {} | {} |", case.name, case.checks, case.reference);
    }
    let _ = write!(md, "\n## Latest results (full run)\n\n{}\n", results_table(outcomes));
    let _ = write!(md, "## Discretisation study\n\n{}", study_table(study));
    let _ = write!(
        md,
        "\n## The VDP against ModelFest\n\nPredicted detection thresholds of the ModelFest calibration subset \
         (Watson and Ahumada 2005) against the mean of 16 observers, after one common offset of {:+.2} dB: \
         RMS error **{:.2} dB** (target ≤ {} dB). See `docs/algorithms/vdp.md` for the model.\n\n{}",
        fit.offset_db,
        fit.rmse_db,
        modelfest::TARGET_RMSE_DB,
        modelfest_table(fit)
    );
    let _ = write!(
        md,
        "\n## The animation quality metric at rest\n\nThe AQM with every pattern still, on the ModelFest Gabor \
         patches: RMS error **{:.2} dB** after an offset of {:+.2} dB (target ≤ {} dB). See `docs/algorithms/aqm.md`.\n\n{}",
        aqm_fit.rmse_db,
        aqm_fit.offset_db,
        modelfest::TARGET_RMSE_DB,
        modelfest_table(aqm_fit)
    );
    if let Some(noise) = noise {
        let _ = write!(md, "\n## The VDP on rendering noise\n\n{}", noise_section(noise));
    }
    if !convergence.is_empty() {
        let _ = write!(
            md,
            "\n## Convergence of the lighting methods\n\n{}{}",
            convergence_section(convergence),
            stopping_section(convergence)
        );
    }
    if !meshing.is_empty() {
        let _ = write!(md, "\n## Meshing: elements each criterion needs\n\n{}", meshing_section(meshing));
    }
    if let Some(c) = converged {
        let _ = write!(md, "\n## A converged image without the mesh's bias\n\n{}", converged_section(c));
    }
    md
}
