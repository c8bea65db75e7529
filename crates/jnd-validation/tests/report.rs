//! The report written into a temporary directory and read back, and the cases that need no
//! photon tracing run end to end.

use std::path::{Path, PathBuf};

use jnd_validation::report::{Report, parse_results_table, write_report};
use jnd_validation::{CaseResult, Effort, Outcome, PointResult, StudyRow, Summary, Tolerance, all_cases};

/// A scene bundled with the workspace, or `None` (and a note) when this crate is built from
/// its package alone, which does not carry the workspace's scenes: the test is then skipped.
fn workspace_scene(name: &str) -> Option<PathBuf> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(name);
    let found = path.exists();
    if !found {
        eprintln!("skipped: {} is not here (the crate is built outside its workspace)", path.display());
    }
    found.then_some(path)
}

fn synthetic(name: &str, pairs: &[(f64, f64)], tolerance: Tolerance) -> Outcome {
    let points: Vec<PointResult> = pairs
        .iter()
        .enumerate()
        .map(|(i, &(computed, reference))| PointResult {
            label: format!("p{i}"),
            x: i as f64,
            computed,
            reference,
            stated_error: None,
            reference_error: 0.0,
        })
        .collect();
    let (c, r): (Vec<f64>, Vec<f64>) = pairs.iter().copied().unzip();
    Outcome::Ran(CaseResult {
        name: name.into(),
        checks: "synthetic".into(),
        reference: "made up".into(),
        tolerance,
        line: Some("x".into()),
        summary: Summary::of(&c, &r, tolerance),
        points,
        seconds: 0.25,
    })
}

/// The texts of an SVG's `<text>` elements.
fn labels(svg: &str) -> Vec<String> {
    svg.split("</text>").filter_map(|t| t.rsplit_once('>')).map(|(_, l)| l.trim().to_owned()).collect()
}

#[test]
fn the_report_tables_read_back_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let outcomes = vec![
        synthetic("close", &[(101.0, 100.0), (49.0, 50.0)], Tolerance { mean: 0.05, max: 0.05 }),
        synthetic("far", &[(130.0, 100.0), (100.0, 100.0)], Tolerance { mean: 0.05, max: 0.1 }),
        Outcome::Skipped { name: "absent".into(), reason: "no data".into() },
    ];
    let study = [
        StudyRow { element_size: 0.5, elements: 100, photons: 1000, mean_relative_error: 0.2, max_relative_error: 0.3 },
        StudyRow {
            element_size: 0.25,
            elements: 400,
            photons: 1000,
            mean_relative_error: 0.05,
            max_relative_error: 0.1,
        },
    ];
    let path = write_report(
        dir.path(),
        &Report {
            title: "test report",
            outcomes: &outcomes,
            discretisation: &study,
            modelfest: None,
            aqm_modelfest: None,
            noise: None,
            convergence: &[],
            meshing: &[],
            converged: None,
        },
    )
    .unwrap();
    let md = std::fs::read_to_string(&path).unwrap();
    let rows = parse_results_table(&md);
    assert_eq!(rows.len(), 3);
    assert_eq!((rows[0].case.as_str(), rows[0].points, rows[0].status.as_str()), ("close", 2, "pass"));
    assert!((rows[0].mean_error_percent - 1.5).abs() < 1e-9 && (rows[0].max_error_percent - 2.0).abs() < 1e-9);
    assert_eq!((rows[1].status.as_str(), rows[1].max_error_percent), ("FAIL", 30.0));
    assert!((rows[1].mean_error_percent - 15.0).abs() < 1e-9);
    assert_eq!((rows[2].case.as_str(), rows[2].status.as_str()), ("absent", "skipped"));
    for svg in ["errors.svg", "close.svg", "far.svg", "discretisation.svg"] {
        let text = std::fs::read_to_string(dir.path().join(svg)).unwrap();
        assert!(text.contains("<svg") && text.trim_end().ends_with("</svg>"), "{svg}");
        assert!(md.contains(svg), "the report links {svg}");
        // Axis labels as a person writes numbers: no `1000.0`.
        assert!(labels(&text).iter().all(|l| !l.ends_with(".0")), "{svg}: {:?}", labels(&text));
    }
    // The log axis of element counts (70 … 560) is labelled at 1, 2 and 5 times a power of
    // ten only: plotters' other key points (300, 400) would crowd the labels together.
    let elements = labels(&std::fs::read_to_string(dir.path().join("discretisation.svg")).unwrap());
    assert!(["100", "200", "500"].iter().all(|l| elements.contains(&l.to_string())), "{elements:?}");
    assert!(!elements.contains(&"300".to_string()) && !elements.contains(&"400".to_string()), "{elements:?}");
    assert!(md.contains("| 0.25 | 400 | 1000 | 5.00 % | 10.00 % |"));
}

#[test]
fn the_exact_direct_cases_pass() {
    let Some(scenes) = workspace_scene("") else { return };
    let effort = Effort { quick: true, scenes, seed: 1, merl: None };
    for case in all_cases().into_iter().filter(|c| ["cube-direct", "rectangle-source", "kdks"].contains(&c.name)) {
        match case.run(&effort).unwrap() {
            Outcome::Ran(r) => {
                assert!(r.summary.passed, "{}: {:?}", r.name, r.summary);
                assert!(r.summary.points >= 13);
            }
            Outcome::Skipped { name, reason } => {
                assert_eq!(name, "kdks");
                assert!(reason.contains("MERL"));
            }
        }
    }
}

/// A MERL file of a constant BRDF ρ/π (the format's channel scales undone).
fn constant_merl(rho: f64) -> Vec<u8> {
    let mut bytes: Vec<u8> = [90i32, 90, 180].iter().flat_map(|d| d.to_le_bytes()).collect();
    for scale in [1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0] {
        let raw = (rho / std::f64::consts::PI / scale).to_le_bytes();
        for _ in 0..90 * 90 * 180 {
            bytes.extend_from_slice(&raw);
        }
    }
    bytes
}

#[test]
fn kdks_of_a_lambertian_measurement_agrees_with_the_measurement() {
    // A measured BRDF that is exactly Lambertian (ρ = 2/3, the CUBE test's walls) averages to
    // k_d = 2/3, k_s ≈ 0: the approximation must reproduce the measured floor within noise.
    let dir = tempfile::tempdir().unwrap();
    let merl = dir.path().join("white.binary");
    std::fs::write(&merl, constant_merl(2.0 / 3.0)).unwrap();
    let effort = Effort { quick: true, scenes: PathBuf::from("unused"), seed: 3, merl: Some(merl) };
    let case = all_cases().into_iter().find(|c| c.name == "kdks").unwrap();
    let Outcome::Ran(r) = case.run(&effort).unwrap() else { panic!("kdks did not run") };
    assert_eq!(r.summary.points, 8);
    assert!(r.summary.passed && r.summary.mean_relative_error < 0.02, "{:?}", r.summary);
    // Both are the CUBE test's floor: a few thousand lux.
    assert!(r.points.iter().all(|p| p.reference > 2000.0 && p.reference < 5000.0));
}

#[test]
fn the_vdp_predicts_the_quick_modelfest_subset_within_1_db_of_its_calibration() {
    use jnd_validation::modelfest;
    let stimuli = modelfest::quick_stimuli().unwrap();
    assert_eq!(stimuli.len(), modelfest::QUICK_SUBSET.len());
    let fit = modelfest::fit(jnd_hvs::VdpConfig::default(), &stimuli).unwrap();
    assert!(
        modelfest::passes(&fit, true),
        "RMSE {:.2} dB, offset {:+.2} dB: {:#?}",
        fit.rmse_db,
        fit.offset_db,
        fit.rows
    );
    // The absolute level too: the calibration gain was set on the full set's mean.
    assert!(fit.offset_db.abs() < 2.0, "offset {:+.2} dB", fit.offset_db);
}
