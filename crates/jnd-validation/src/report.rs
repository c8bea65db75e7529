//! The report a person reads: `report.md` with the summary table, each case's points, the
//! discretisation study, and SVG plots (computed vs reference along lines of points as in
//! Fig. 3.2 of Myszkowski (2002), the histogram of errors, error vs mesh size).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::ValidationError;
use crate::cases::{CaseResult, Outcome, StudyRow};
use crate::noise::{self, NoiseStudy};

/// One row of the summary table, as written and as parsed back.
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    /// Case name.
    pub case: String,
    /// Points compared.
    pub points: usize,
    /// Mean relative error (%).
    pub mean_error_percent: f64,
    /// Largest relative error (%).
    pub max_error_percent: f64,
    /// `pass`, `FAIL` or `skipped`.
    pub status: String,
}

const TABLE_HEADER: &str =
    "| case | points | mean error | max error | ≤ 5 % | ≤ 10 % | ≤ 20 % | tolerance (mean / max) | result | seconds |";

/// The summary table in Markdown.
pub fn results_table(outcomes: &[Outcome]) -> String {
    let mut out = format!("{TABLE_HEADER}\n|---|---:|---:|---:|---:|---:|---:|---|---|---:|\n");
    for o in outcomes {
        match o {
            Outcome::Ran(r) => {
                let s = &r.summary;
                let _ = writeln!(
                    out,
                    "| {} | {} | {:.2} % | {:.2} % | {:.0} % | {:.0} % | {:.0} % | {:.1} % / {:.1} % | {} | {:.1} |",
                    r.name,
                    s.points,
                    100.0 * s.mean_relative_error,
                    100.0 * s.max_relative_error,
                    100.0 * s.within_5,
                    100.0 * s.within_10,
                    100.0 * s.within_20,
                    100.0 * r.tolerance.mean,
                    100.0 * r.tolerance.max,
                    if s.passed { "pass" } else { "FAIL" },
                    r.seconds
                );
            }
            Outcome::Skipped { name, reason } => {
                let _ = writeln!(out, "| {name} | 0 | – | – | – | – | – | – | skipped: {reason} | – |");
            }
        }
    }
    out
}

/// The share of points whose difference from the reference lies within the stated errors,
/// among those that state one.
pub fn coverage(points: &[crate::cases::PointResult]) -> Option<f64> {
    let judged: Vec<bool> = points.iter().filter_map(|p| p.covered()).collect();
    (!judged.is_empty()).then(|| judged.iter().filter(|&&c| c).count() as f64 / judged.len() as f64)
}

/// Reads the summary table back from a report.
pub fn parse_results_table(markdown: &str) -> Vec<TableRow> {
    let percent = |s: &str| s.trim().trim_end_matches('%').trim().parse::<f64>().unwrap_or(f64::NAN);
    markdown
        .lines()
        .skip_while(|l| *l != TABLE_HEADER)
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .filter_map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            (cells.len() == 10).then(|| TableRow {
                case: cells[0].to_string(),
                points: cells[1].parse().unwrap_or(0),
                mean_error_percent: percent(cells[2]),
                max_error_percent: percent(cells[3]),
                status: cells[8].split(':').next().unwrap_or_default().to_string(),
            })
        })
        .collect()
}

/// The discretisation study in Markdown.
pub fn study_table(rows: &[StudyRow]) -> String {
    let mut out =
        "| element size (m) | elements | photons | mean error | max error |\n|---:|---:|---:|---:|---:|\n".to_string();
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.2} % | {:.2} % |",
            r.element_size,
            r.elements,
            r.photons,
            100.0 * r.mean_relative_error,
            100.0 * r.max_relative_error
        );
    }
    out
}

/// What a report holds: the cases and whichever studies were run.
#[derive(Debug, Clone, Copy)]
pub struct Report<'a> {
    /// The report's heading.
    pub title: &'a str,
    /// The validation cases.
    pub outcomes: &'a [Outcome],
    /// The discretisation study (empty when not run).
    pub discretisation: &'a [StudyRow],
    /// The ModelFest fit.
    pub modelfest: Option<&'a crate::modelfest::Fit>,
    /// The animation quality metric's ModelFest fit at zero image velocity.
    pub aqm_modelfest: Option<&'a crate::modelfest::Fit>,
    /// The rendering-noise study.
    pub noise: Option<&'a NoiseStudy>,
    /// The convergence study's curves.
    pub convergence: &'a [crate::convergence::Curve],
    /// The meshing study, per scene.
    pub meshing: &'a [crate::meshing::Study],
    /// The converged image against Mitsuba 3's.
    pub converged: Option<&'a crate::converged::Study>,
}

impl<'a> Report<'a> {
    /// A report of the meshing study alone.
    pub fn meshing(title: &'a str, studies: &'a [crate::meshing::Study]) -> Self {
        Self {
            title,
            outcomes: &[],
            discretisation: &[],
            modelfest: None,
            aqm_modelfest: None,
            noise: None,
            convergence: &[],
            meshing: studies,
            converged: None,
        }
    }
}

/// Writes `report.md` and its plots into `dir` (created if missing); returns the report's path.
///
/// # Errors
/// When a file cannot be written or a plot drawn.
pub fn write_report(dir: &Path, report: &Report<'_>) -> Result<PathBuf, ValidationError> {
    let Report {
        title,
        outcomes,
        discretisation: study,
        modelfest,
        aqm_modelfest,
        noise,
        convergence,
        meshing,
        converged,
    } = *report;
    std::fs::create_dir_all(dir).map_err(|source| ValidationError::Write { path: dir.into(), source })?;
    let mut md = format!("# {title}\n\n## Summary\n\n{}\n", results_table(outcomes));
    let all_errors: Vec<f64> = outcomes
        .iter()
        .filter_map(|o| if let Outcome::Ran(r) = o { Some(r) } else { None })
        .flat_map(|r| r.points.iter().map(|p| 100.0 * crate::summary::relative_error(p.computed, p.reference)))
        .collect();
    plot(&dir.join("errors.svg"), |p| histogram(p, &all_errors))?;
    md.push_str("![Relative errors of all points](errors.svg)\n\n## Cases\n\n");
    for o in outcomes {
        match o {
            Outcome::Ran(r) => {
                let _ = write!(md, "### {}\n\n{}\n\nReference: {}\n\n", r.name, r.checks, r.reference);
                if r.line.is_some() {
                    let file = format!("{}.svg", r.name);
                    plot(&dir.join(&file), |p| line_plot(p, r))?;
                    let _ = write!(md, "![{} computed vs reference]({file})\n\n", r.name);
                }
                let stated = r.points.iter().any(|p| p.stated_error.is_some());
                md.push_str(if stated {
                    "| point | computed (lx) | stated error (95 %) | reference (lx) | its error (95 %) | error | covered |\n\
                     |---|---:|---:|---:|---:|---:|---|\n"
                } else {
                    "| point | computed (lx) | reference (lx) | error |\n|---|---:|---:|---:|\n"
                });
                for p in &r.points {
                    let error = 100.0 * (p.computed - p.reference) / p.reference;
                    let _ = match (p.stated_error, p.covered()) {
                        (Some(e), Some(c)) => writeln!(
                            md,
                            "| {} | {:.3} | ±{:.3} | {:.3} | ±{:.3} | {error:+.2} % | {} |",
                            p.label,
                            p.computed,
                            e,
                            p.reference,
                            p.reference_error,
                            if c { "yes" } else { "no" }
                        ),
                        _ => writeln!(md, "| {} | {:.3} | {:.3} | {error:+.2} % |", p.label, p.computed, p.reference),
                    };
                }
                md.push('\n');
                if let Some(share) = coverage(&r.points) {
                    let _ = write!(
                        md,
                        "The error the computation states for itself (95 %, `jnd lux --target-error`), with the \
                         reference's own, covers the true difference at {:.0} % of the points.\n\n",
                        100.0 * share
                    );
                }
            }
            Outcome::Skipped { name, reason } => {
                let _ = write!(md, "### {name}\n\nSkipped: {reason}.\n\n");
            }
        }
    }
    if !study.is_empty() {
        plot(&dir.join("discretisation.svg"), |p| study_plot(p, study))?;
        let _ = write!(
            md,
            "## Discretisation study\n\nDirect illuminance interpolated from a non-adaptive mesh (DDEPT buckets, a filter one \
             element ring wide) at the 20 wall points of the analytic cube, against I cos θ / d², with the same photon count \
             at every size: coarse meshes are biased, fine ones noisy.\n\n{}\n![Error vs element count](discretisation.svg)\n",
            study_table(study)
        );
    }
    if let Some(fit) = modelfest {
        plot(&dir.join("modelfest.svg"), |p| modelfest_plot(p, fit))?;
        let _ = write!(
            md,
            "## The VDP against psychophysics: ModelFest\n\nPredicted detection thresholds (P = 0.75 of the largest \
             pooled probability, 120 pixels/degree, 30 cd/m²) against the mean thresholds of 16 observers (Watson and \
             Ahumada 2005), after one common offset of {:+.2} dB. RMS error {:.2} dB (target ≤ {} dB).\n\n{}\n\
             ![Predicted vs measured ModelFest thresholds](modelfest.svg)\n",
            fit.offset_db,
            fit.rmse_db,
            crate::modelfest::TARGET_RMSE_DB,
            modelfest_table(fit)
        );
    }
    if let Some(fit) = aqm_modelfest {
        let _ = write!(
            md,
            "## The animation quality metric at rest: ModelFest

The AQM with every pattern still (the eye's \
             drift, 0.15 °/s), on the ModelFest Gabor patches, as above: RMS error {:.2} dB after an offset of {:+.2} dB \
             (target ≤ {} dB). Its spectrum takes the VDP's static CSF and motion scales each channel by Kelly and \
             Daly's spatiovelocity ratio, so at rest it must judge as the VDP does.\n\n{}\n",
            fit.rmse_db,
            fit.offset_db,
            crate::modelfest::TARGET_RMSE_DB,
            modelfest_table(fit)
        );
    }
    if let Some(noise) = noise {
        plot(&dir.join("noise.svg"), |p| noise_plot(p, noise))?;
        let _ = write!(
            md,
            "## The VDP on rendering noise\n\n{}\n![The VDP against samples per pixel](noise.svg)\n",
            noise_section(noise)
        );
    }
    if !convergence.is_empty() {
        let mut scenes: Vec<&str> = convergence.iter().map(|c| c.scene.as_str()).collect();
        scenes.dedup();
        md.push_str("## Convergence of the lighting methods\n\n");
        md.push_str(&convergence_section(convergence));
        for (i, scene) in scenes.iter().enumerate() {
            let file = format!("convergence-{i}.svg");
            let curves: Vec<&crate::convergence::Curve> = convergence.iter().filter(|c| c.scene == *scene).collect();
            plot(&dir.join(&file), |p| convergence_plot(p, scene, &curves))?;
            let _ = write!(md, "![Convergence on {scene}]({file})\n\n");
        }
        md.push_str(&stopping_section(convergence));
        let csv = dir.join("convergence.csv");
        jnd_image::write_bytes_atomically(&csv, crate::convergence::csv(convergence).as_bytes())?;
        md.push_str("The curves' data: `convergence.csv`.\n\n");
    }
    if !meshing.is_empty() {
        md.push_str("## Meshing: elements each criterion needs\n\n");
        md.push_str(&meshing_section(meshing));
        for (i, s) in meshing.iter().enumerate() {
            for (k, c) in crate::meshing::CRITERIA.iter().enumerate() {
                let Some(row) = s.needed(c).or_else(|| s.rows.iter().rfind(|r| r.criterion == *c)) else { continue };
                let file = format!("mesh-{i}-{k}.png");
                jnd_image::write_png(&dir.join(&file), &mesh_picture(&row.picture))?;
                let _ = write!(md, "![{c}, {}: {} elements]({file}) ", row.parameter, row.elements);
            }
            md.push_str(
                "\n\nThe meshes each criterion needs (or its finest setting), seen from the camera: the view in grey, \
                 tinted by the level of the element each pixel sees, from blue (the uniform mesh) to red (six splits).\n\n",
            );
        }
    }
    if let Some(c) = converged {
        plot(&dir.join("converged.svg"), |p| converged_plot(p, c))?;
        md.push_str("## A converged image without the mesh's bias\n\n");
        md.push_str(&converged_section(c));
        md.push_str("![JOD against time, jnd and Mitsuba 3](converged.svg)\n\n");
    }
    let path = dir.join("report.md");
    jnd_image::write_bytes_atomically(&path, md.as_bytes())?;
    Ok(path)
}

/// The converged-image study in Markdown: both curves, the targets and the verdict.
pub fn converged_section(c: &crate::converged::Study) -> String {
    use crate::converged::{MIN_SPEEDUP, QUALITY_JOD, Study, TARGET_FLIP, TARGET_JOD};
    let mut md = format!(
        "The Cornell box, {0}² pixels, against Mitsuba 3's path-traced 4096 spp (scalar_rgb, multijitter, the glTF's \
         camera pixel for pixel), every image as displayed (Tumblin–Rushmeier, the reference's adaptation) at the \
         image's default viewing. jnd: DEPT, photons and samples doubling, the indirect light read from its mesh \
         (boundary-corrected at edges and contacts), and with a final gather of {1} rays per sample stratified over \
         the pixel (direct light at the gather's hits by shadow rays; hits within three element sizes gathering once \
         more), its converged image; its time is lighting plus final pass. Mitsuba: its render time at each spp on \
         the same machine.\n\n\
         | renderer | budget | seconds | FLIP (mean) | JOD | VDP % > 1 JND |\n|---|---|---:|---:|---:|---:|\n",
        crate::converged::IMAGE_SIZE,
        crate::converged::GATHER_RAYS
    );
    let mut row = |who: &str, p: &crate::converged::Point| {
        let _ = writeln!(
            md,
            "| {who} | {} | {:.2} | {:.4} | {:.3} | {:.2} |",
            p.label, p.seconds, p.flip, p.jod, p.vdp_percent
        );
    };
    for p in &c.jnd {
        row("jnd", p);
    }
    for p in &c.gathered {
        row("jnd, final gather", p);
    }
    for p in &c.mitsuba {
        row("Mitsuba 3", p);
    }
    let time = |t: Option<f64>| t.map_or("never".to_owned(), |t| format!("{t:.2} s"));
    let converged = c.converged();
    let _ = write!(
        md,
        "\nAt its longest budget, with the final gather, jnd has FLIP {} (target at convergence ≤ {TARGET_FLIP}) and JOD {} \
         (target ≥ {TARGET_JOD}); from the mesh alone, FLIP {} and JOD {}. Time to JOD ≥ {QUALITY_JOD}: jnd {}, Mitsuba {}; \
         ratio {} (target ≥ {MIN_SPEEDUP}). **{}**\n\n",
        converged.map_or("–".to_owned(), |p| format!("{:.4}", p.flip)),
        converged.map_or("–".to_owned(), |p| format!("{:.3}", p.jod)),
        c.jnd.last().map_or("–".to_owned(), |p| format!("{:.4}", p.flip)),
        c.jnd.last().map_or("–".to_owned(), |p| format!("{:.3}", p.jod)),
        time(c.jnd_time_to(QUALITY_JOD)),
        time(Study::time_to(&c.mitsuba, QUALITY_JOD)),
        c.speedup().map_or("–".to_owned(), |s| s.to_string()),
        if c.passes() { "pass" } else { "FAIL" }
    );
    md
}

fn converged_plot(path: &Path, c: &crate::converged::Study) -> PlotResult {
    let root = SVGBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let all = c.jnd.iter().chain(&c.gathered).chain(&c.mitsuba);
    let (t0, t1) = all.clone().fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.seconds), b.max(p.seconds)));
    let j0 = all.fold(10.0f64, |m, p| m.min(p.jod)).min(9.5);
    let mut chart = ChartBuilder::on(&root)
        .caption("Cornell box: quality against time", ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d((0.7 * t0.max(1e-3)..1.3 * t1.max(1e-3)).log_scale(), j0..10.0)?;
    chart
        .configure_mesh()
        .x_label_formatter(&log_label)
        .y_label_formatter(&number_label)
        .x_desc("time (s)")
        .y_desc("ColorVideoVDP quality (JOD; 10: no visible difference)")
        .draw()?;
    let curves =
        [("jnd, mesh", &c.jnd, BLUE), ("jnd, final gather", &c.gathered, GREEN), ("Mitsuba 3", &c.mitsuba, RED)];
    for (name, points, colour) in curves {
        let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.seconds, p.jod)).collect();
        chart
            .draw_series(LineSeries::new(xy.clone(), colour.stroke_width(2)))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        chart.draw_series(xy.into_iter().map(|p| Circle::new(p, 3, colour.filled())))?;
    }
    chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
    Ok(root.present()?)
}

/// The convergence study in Markdown: what it measures and each method's times to 5 % and
/// 1 % of pixels visibly different from the converged image.
pub fn convergence_section(curves: &[crate::convergence::Curve]) -> String {
    let mut md = format!(
        "The view rendered from each method's mesh at 0.25 s · 2^k of solver time, against the converged image (a \
         long `ddl+idept` run), {0}² pixels, by the VDP as displayed (Myszkowski 2002, Figs. 1.5 and 1.7).\n\n\
         | scene | method | time to 5 % | time to 1 % | at the end |\n|---|---|---:|---:|---:|\n",
        crate::convergence::IMAGE_SIZE
    );
    let time = |t: Option<f64>| t.map_or("not reached".to_owned(), |t| format!("{t:.1} s"));
    for c in curves {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.2} % |",
            c.scene,
            c.method.name(),
            time(c.time_to(5.0)),
            time(c.time_to(1.0)),
            c.points.last().map_or(f64::NAN, |p| p.percent_above_threshold)
        );
    }
    md.push('\n');
    md
}

/// The perceptual stopping rule against an energy rule that promises the same visible
/// quality on every scene of the study, for the hybrid.
pub fn stopping_section(curves: &[crate::convergence::Curve]) -> String {
    let rows = crate::convergence::energy_comparison(curves, jnd_lighting::Method::Hybrid);
    let Some(first) = rows.first() else { return String::new() };
    let mut md = format!(
        "### Perceptual against energy stopping (hybrid)\n\nThe perceptual rule stops at the first image within 1 % of \
         the one of half its time. An energy rule must promise a view within 1 % of the converged one on every scene, so \
         it needs the smallest indirect error at which any scene first reaches that: here {:.2} %.\n\n\
         | scene | perceptual stop (% from converged) | view within 1 % at (indirect error) | energy stop at {:.2} % | energy / perceptual |\n\
         |---|---:|---:|---:|---:|\n",
        100.0 * first.safe_error,
        100.0 * first.safe_error
    );
    let time = |t: Option<f64>, run: f64| t.map_or(format!("not within the {run:.0} s run"), |t| format!("{t:.1} s"));
    for r in &rows {
        let ratio = match r.ratio() {
            Some((x, false)) => format!("{x:.2}"),
            Some((x, true)) => format!("more than {x:.1}"),
            None => "–".to_owned(),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {ratio} |",
            r.scene,
            r.perceptual.map_or("not within the run".to_owned(), |(t, q)| format!("{t:.1} s ({q:.2} %)")),
            r.quality.map_or("not within the run".to_owned(), |(t, e)| format!("{t:.1} s ({:.2} %)", 100.0 * e)),
            time(r.energy, r.run_seconds)
        );
    }
    md.push('\n');
    md
}

fn convergence_plot(path: &Path, scene: &str, curves: &[&crate::convergence::Curve]) -> PlotResult {
    let root = SVGBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let t1 = curves.iter().flat_map(|c| c.points.iter().map(|p| p.seconds)).fold(1.0f64, f64::max) * 1.3;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{scene}: pixels visibly different from the converged image"), ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d((0.2f64..t1).log_scale(), 0.0..100.0)?;
    chart
        .configure_mesh()
        .x_label_formatter(&log_label)
        .y_label_formatter(&number_label)
        .x_desc("solver time (s)")
        .y_desc("pixels with P > 0.75 (%)")
        .draw()?;
    for (c, colour) in curves.iter().zip([BLUE, RED, GREEN, MAGENTA].iter().cycle()) {
        let points: Vec<(f64, f64)> = c.points.iter().map(|p| (p.seconds, p.percent_above_threshold)).collect();
        chart
            .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))?
            .label(c.method.name())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], *colour));
        chart.draw_series(points.into_iter().map(|p| Circle::new(p, 3, colour.filled())))?;
    }
    chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
    Ok(root.present()?)
}

/// A mesh's picture: the displayed view in grey, tinted by element level (blue: uniform, red:
/// six splits).
fn mesh_picture(picture: &crate::meshing::MeshPicture) -> jnd_image::DisplayImage {
    let display = jnd_image::DisplayModel::default();
    let (view, levels) = (&picture.view, &picture.levels);
    let (shown, _) = jnd_image::displayed_luminance(&jnd_image::TumblinRushmeier::default(), view, view);
    jnd_image::Image::from_fn(view.width(), view.height(), |x, y| {
        let i = y * view.width() + x;
        let grey = 255.0 * display.code_value(shown.pixels()[i]);
        let level = levels.pixels()[i];
        if level < 0.0 {
            return [grey as u8; 3];
        }
        let tint = jnd_image::probability_colour((level / 6.0).min(1.0));
        std::array::from_fn(|k| (0.5 * grey + 0.5 * f32::from(tint[k])) as u8)
    })
}

/// The meshing study in Markdown: every variant, then the elements each criterion needs.
pub fn meshing_section(studies: &[crate::meshing::Study]) -> String {
    let mut md = format!(
        "DDL's direct light on meshes refined by each criterion, over one converged indirect solution, the view \
         ({0}² pixels) against a reference, by the VDP as displayed. A criterion *needs* the elements of its \
         coarsest setting below {1} % of pixels visibly different.\n\n",
        crate::meshing::IMAGE_SIZE,
        crate::meshing::TARGET_PERCENT
    );
    for s in studies {
        let _ = write!(
            md,
            "### {}\n\nUniform mesh {} elements; the reference: {}.\n\n| criterion | setting | elements | % pixels > 1 JND |\n\
             |---|---|---:|---:|\n",
            s.scene,
            s.base_elements,
            s.reference_elements.map_or("the exact direct light at every pixel".to_owned(), |n| format!(
                "meshed at a quarter JND with the indirect estimate, two levels deeper ({n} elements)"
            ))
        );
        for r in &s.rows {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.2} |",
                r.criterion, r.parameter, r.elements, r.percent_above_threshold
            );
        }
        md.push_str("\n| criterion | elements needed |\n|---|---:|\n");
        for c in crate::meshing::CRITERIA {
            let needed =
                s.needed(c).map_or("not within the sweep".to_owned(), |r| format!("{} ({})", r.elements, r.parameter));
            let _ = writeln!(md, "| {c} | {needed} |");
        }
        md.push('\n');
    }
    md
}

/// The ModelFest table: measured and predicted thresholds in dB.
pub fn modelfest_table(fit: &crate::modelfest::Fit) -> String {
    let mut md = String::from(
        "| # | stimulus | measured (dB) | observers' SD (dB) | predicted (dB) | error after offset (dB) |\n\
         |---:|---|---:|---:|---:|---:|\n",
    );
    for r in &fit.rows {
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.1} | {:.2} | {:+.2} |",
            r.stimulus.number,
            r.stimulus.name,
            r.stimulus.measured_db,
            r.stimulus.observer_sd_db,
            r.predicted_db,
            r.error_db
        );
    }
    md
}

/// The noise study in Markdown: what it is, then one table per viewing condition with its
/// verdict.
pub fn noise_section(study: &NoiseStudy) -> String {
    let mut md = format!(
        "The Cornell box's final pass at 1 … 2048 samples per pixel over one lighting mesh, against {} spp, \
         {}² pixels, judged as displayed (Tumblin–Rushmeier, 100 cd/m² display) under three viewing conditions. \
         Peers: {}, oriented so that larger is more visible; each peer's verdicts are anchored on its own scores for \
         the ModelFest Gabors 1–10 at their measured thresholds (invisible below the median) and at four times them \
         (clearly visible above the median). Passing needs the pooled JND to fall strictly, a \
         Spearman correlation of at least {} in magnitude with every peer, at least {} % of pixels above one JND in \
         the local map wherever every peer calls the noise clearly visible, and at most {} % wherever every peer \
         calls it invisible.\n\n",
        noise::REFERENCE_SPP,
        noise::IMAGE_SIZE,
        study
            .peers
            .iter()
            .zip(&study.anchors)
            .map(|(p, a)| format!(
                "{p} (invisible below {:.4}, clearly visible above {:.4})",
                a.invisible_below, a.clearly_visible_above
            ))
            .collect::<Vec<_>>()
            .join(", "),
        noise::MIN_SPEARMAN,
        noise::MIN_PERCENT_CLEARLY_VISIBLE,
        noise::MAX_PERCENT_INVISIBLE
    );
    for v in &study.viewings {
        let _ = write!(
            md,
            "### {:.1} pixels per degree\n\n| spp | % pixels > 1 JND | pooled JND | P (whole image) |",
            v.pixels_per_degree
        );
        for p in &study.peers {
            let _ = write!(md, " {p} |");
        }
        md.push_str("\n|---:|---:|---:|---:|");
        md.push_str(&"---:|".repeat(study.peers.len()));
        md.push('\n');
        for r in &v.rows {
            let _ = write!(
                md,
                "| {} | {:.2} | {:.3} | {:.3} |",
                r.spp, r.percent_above_threshold, r.pooled_jnd, r.detection_probability
            );
            for s in &r.peers {
                let _ = write!(md, " {s:.4} |");
            }
            md.push('\n');
        }
        let spearman: Vec<String> = study.peers.iter().zip(&v.spearman).map(|(p, r)| format!("{p} {r:+.3}")).collect();
        let verdict = |v: &Option<(Vec<u32>, f64)>, worst: &str| match v {
            None => "none in the series".to_owned(),
            Some((spp, p)) => format!(
                "{} spp ({worst} {p:.2} % above one JND)",
                spp.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
            ),
        };
        let _ = write!(
            md,
            "\nPooled JND strictly falling: {}. Spearman: {}. Clearly visible to every peer: {}; invisible to every \
             peer: {}. **{}**\n\n",
            if v.strictly_falling { "yes" } else { "no" },
            if spearman.is_empty() { "no peers".to_owned() } else { spearman.join(", ") },
            verdict(&v.clearly_visible, "least"),
            verdict(&v.invisible, "most"),
            if v.passes() { "pass" } else { "FAIL" }
        );
    }
    md
}

fn noise_plot(path: &Path, study: &NoiseStudy) -> PlotResult {
    let root = SVGBackend::new(path, (960, 400)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(480);
    let spp_range = (0.7f64..3000.0).log_scale();
    let colours = [BLUE, RED, GREEN, MAGENTA];
    let mut share = ChartBuilder::on(&left)
        .caption("Pixels visibly different from the reference", ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d(spp_range.clone(), 0.0..100.0)?;
    share
        .configure_mesh()
        .x_label_formatter(&log_label)
        .y_label_formatter(&number_label)
        .x_desc("samples per pixel")
        .y_desc("pixels with P > 0.75 (%)")
        .draw()?;
    let jnds = study.viewings.iter().flat_map(|v| v.rows.iter().map(|r| r.pooled_jnd)).filter(|j| *j > 0.0);
    let (lo, hi) = jnds.fold((f64::INFINITY, 0.0f64), |(a, b), j| (a.min(j), b.max(j)));
    let mut pooled = ChartBuilder::on(&right)
        .caption("The image's pooled difference", ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(spp_range, ((0.5 * lo).min(0.5)..(2.0 * hi).max(2.0)).log_scale())?;
    pooled
        .configure_mesh()
        .x_label_formatter(&log_label)
        .y_label_formatter(&log_label)
        .x_desc("samples per pixel")
        .y_desc("pooled difference (JND)")
        .draw()?;
    for (v, colour) in study.viewings.iter().zip(colours.iter().cycle()) {
        let label = format!("{:.1} ppd", v.pixels_per_degree);
        let points: Vec<(f64, f64)> = v.rows.iter().map(|r| (f64::from(r.spp), r.percent_above_threshold)).collect();
        share
            .draw_series(LineSeries::new(points, colour.stroke_width(2)))?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], *colour));
        let points: Vec<(f64, f64)> =
            v.rows.iter().filter(|r| r.pooled_jnd > 0.0).map(|r| (f64::from(r.spp), r.pooled_jnd)).collect();
        pooled
            .draw_series(LineSeries::new(points, colour.stroke_width(2)))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], *colour));
    }
    pooled.draw_series(LineSeries::new([(0.7, 1.0), (400.0, 1.0)], BLACK.mix(0.4)))?;
    share.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
    pooled.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}

type PlotResult = Result<(), Box<dyn std::error::Error>>;

/// An axis value as a person writes it: integers without a decimal point (`1000`, not
/// `1000.0`), other values with the digits they need (`0.25`, `9.6`).
fn number_label(v: &f64) -> String {
    if (v - v.round()).abs() <= 1e-9 * v.abs().max(1.0) {
        format!("{:.0}", v.round())
    } else {
        let text = format!("{v:.3}");
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

/// A logarithmic axis's label: at 1, 2 and 5 times a power of ten, and nothing at the other
/// key points, which plotters places at every multiple and whose labels would overlap.
fn log_label(v: &f64) -> String {
    if *v <= 0.0 {
        return String::new();
    }
    let mantissa = v / 10f64.powf(v.log10().floor());
    let nice = [1.0, 2.0, 5.0, 10.0].iter().any(|m| (mantissa - m).abs() < 1e-6 * m);
    if nice { number_label(v) } else { String::new() }
}

fn modelfest_plot(path: &Path, fit: &crate::modelfest::Fit) -> PlotResult {
    let root = SVGBackend::new(path, (520, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let (lo, hi) = (-45.0, -5.0);
    let mut chart = ChartBuilder::on(&root)
        .caption("ModelFest thresholds: predicted (after the offset) vs measured", ("sans-serif", 15))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(lo..hi, lo..hi)?;
    chart
        .configure_mesh()
        .x_label_formatter(&number_label)
        .y_label_formatter(&number_label)
        .x_desc("measured threshold (dB of contrast)")
        .y_desc("predicted threshold (dB of contrast)")
        .draw()?;
    chart.draw_series(LineSeries::new([(lo, lo), (hi, hi)], BLACK.mix(0.4)))?;
    for r in &fit.rows {
        let (x, y) = (r.stimulus.measured_db, r.predicted_db - fit.offset_db);
        chart.draw_series(LineSeries::new([(x - 0.6, y), (x + 0.6, y)], BLUE.stroke_width(2)))?;
        chart.draw_series(LineSeries::new([(x, y - 0.6), (x, y + 0.6)], BLUE.stroke_width(2)))?;
    }
    root.present()?;
    Ok(())
}

/// Draws one plot, reporting a failure with the file's name.
fn plot(path: &Path, draw: impl FnOnce(&Path) -> PlotResult) -> Result<(), ValidationError> {
    draw(path).map_err(|e| ValidationError::Plot { path: path.into(), reason: e.to_string() })
}

fn line_plot(path: &Path, r: &CaseResult) -> PlotResult {
    let xs = r.points.iter().map(|p| p.x);
    let (x0, x1) = xs.clone().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let y1 = r.points.iter().map(|p| p.computed.max(p.reference)).fold(0.0f64, f64::max) * 1.1;
    let pad = 0.05 * (x1 - x0).max(1e-9);
    let root = SVGBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{}: computed vs reference", r.name), ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), 0.0..y1.max(1e-9))?;
    chart
        .configure_mesh()
        .x_label_formatter(&number_label)
        .y_label_formatter(&number_label)
        .x_desc(r.line.clone().unwrap_or_default())
        .y_desc("illuminance (lx)")
        .draw()?;
    chart
        .draw_series(LineSeries::new(r.points.iter().map(|p| (p.x, p.reference)), BLACK.stroke_width(2)))?
        .label("reference")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    chart
        .draw_series(r.points.iter().map(|p| Circle::new((p.x, p.computed), 4, RED.filled())))?
        .label("jnd (DEPT)")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, RED.filled()));
    chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
    Ok(root.present()?)
}

fn histogram(path: &Path, errors_percent: &[f64]) -> PlotResult {
    // 0.5 % bins up to 10 %, the last bin holding everything beyond.
    let bins = 21usize;
    let mut counts = vec![0u32; bins];
    for &e in errors_percent {
        counts[((e / 0.5) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(0).max(1);
    let root = SVGBackend::new(path, (720, 360)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Relative error of every validation point", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..(bins as f64 * 0.5), 0u32..(top + 1))?;
    chart
        .configure_mesh()
        .x_label_formatter(&number_label)
        .x_desc("relative error (%), last bin ≥ 10 %")
        .y_desc("points")
        .draw()?;
    chart.draw_series(counts.iter().enumerate().map(|(i, &c)| {
        let x = i as f64 * 0.5;
        Rectangle::new([(x + 0.03, 0), (x + 0.47, c)], BLUE.mix(0.6).filled())
    }))?;
    Ok(root.present()?)
}

fn study_plot(path: &Path, rows: &[StudyRow]) -> PlotResult {
    let (n0, n1) =
        rows.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(r.elements as f64), b.max(r.elements as f64)));
    let top = rows.iter().map(|r| 100.0 * r.max_relative_error).fold(0.0f64, f64::max) * 1.15;
    let root = SVGBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Discretisation error of a non-adaptive mesh (analytic cube, direct)", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((n0 * 0.7..n1 * 1.4).log_scale(), 0.0..top.max(1e-6))?;
    chart
        .configure_mesh()
        .x_label_formatter(&log_label)
        .y_label_formatter(&number_label)
        .x_desc("mesh elements")
        .y_desc("relative error (%)")
        .draw()?;
    for (name, colour, pick) in [
        ("mean", BLUE, (|r: &StudyRow| r.mean_relative_error) as fn(&StudyRow) -> f64),
        ("max", RED, |r| r.max_relative_error),
    ] {
        let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.elements as f64, 100.0 * pick(r))).collect();
        chart
            .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        chart.draw_series(points.into_iter().map(|p| Circle::new(p, 4, colour.filled())))?;
    }
    chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
    Ok(root.present()?)
}
