//! End-to-end tests of the `jnd` command: the built binary run on files the tests write.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use jnd_image::{GrayImage, Layer, RgbImage, write_exr};

fn jnd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_jnd")).args(args).output().expect("the jnd binary runs")
}

fn arg(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A gradient from 0.1 to 1000 cd/m² left to right, with a depth layer.
fn gradient_exr(dir: &Path) -> PathBuf {
    let path = dir.join("gradient.exr");
    let beauty = RgbImage::from_fn(64, 16, |x, _| [0.1 * 10f32.powf(4.0 * x as f32 / 63.0); 3]);
    write_exr(&path, &[Layer::rgb("beauty", beauty), Layer::gray("depth", GrayImage::new(64, 16, 3.0))]).unwrap();
    path
}

#[test]
fn info_reports_layers_and_luminance() {
    let dir = tempfile::tempdir().unwrap();
    let exr = gradient_exr(dir.path());
    let out = jnd(&["info", arg(&exr)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("64 × 16") && text.contains("beauty") && text.contains("depth"), "{text}");

    let out = jnd(&["info", arg(&exr), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["width"], 64);
    assert_eq!(v["layers"][0]["name"], "beauty");
    let max = v["layers"][0]["max_luminance"].as_f64().unwrap();
    assert!((max - 1000.0).abs() < 1e-2, "{max}");
    assert_eq!(v["layers"][1]["nan_pixels"], 0);
}

#[test]
fn tonemap_writes_a_png_that_keeps_the_order_of_luminance() {
    let dir = tempfile::tempdir().unwrap();
    let exr = gradient_exr(dir.path());
    for op in ["tumblin-rushmeier", "ward", "exposure"] {
        let png = dir.path().join(format!("{op}.png"));
        let out = jnd(&["tonemap", arg(&exr), "-o", arg(&png), "--operator", op]);
        assert!(out.status.success(), "{op}: {}", stderr(&out));
        let shown = jnd_image::read_image(&png, &Default::default()).unwrap().rgb;
        assert_eq!((shown.width(), shown.height()), (64, 16));
        let row: Vec<f32> = (0..64).map(|x| shown[(x, 8)][1]).collect();
        assert!(row.windows(2).all(|w| w[0] <= w[1]) && row[0] < row[63], "{op}: {row:?}");
    }
}

/// Runs a failing command and checks exit code 2, a message naming `names`, and that
/// the output either does not appear or keeps its old content.
fn assert_refused(args: &[&str], names: &str, output: &Path) {
    let before = std::fs::read(output).ok();
    let out = jnd(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.starts_with("error: ") && err.contains(names), "{args:?}: {err}");
    assert!(!err.contains("panicked") && !err.contains("RUST_BACKTRACE"), "{err}");
    assert_eq!(std::fs::read(output).ok(), before, "{args:?} touched {}", output.display());
    let leftovers: Vec<_> = std::fs::read_dir(output.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn bad_inputs_exit_2_and_leave_outputs_alone() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = gradient_exr(d);
    let fresh = d.join("fresh.png");
    let kept = d.join("kept.png");
    std::fs::write(&kept, b"a good earlier result").unwrap();

    let missing = d.join("missing.exr");
    let empty = d.join("empty.exr");
    std::fs::write(&empty, b"").unwrap();
    let truncated = d.join("truncated.exr");
    let bytes = std::fs::read(&good).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let renamed = d.join("renamed.exr");
    jnd_image::write_png(&renamed, &jnd_image::DisplayImage::new(4, 4, [9; 3])).unwrap();

    for (input, why) in [
        (&missing, "cannot read"),
        (&empty, "empty"),
        (&truncated, "corrupt or truncated"),
        (&renamed, "looks like a PNG"),
    ] {
        for out in [&fresh, &kept] {
            assert_refused(&["tonemap", arg(input), "-o", arg(out)], arg(input), out);
            assert!(stderr(&jnd(&["tonemap", arg(input), "-o", arg(out)])).contains(why));
        }
        let info = jnd(&["info", arg(input)]);
        assert_eq!(info.status.code(), Some(2), "info {}: {}", input.display(), stderr(&info));
    }
    // The pixel limit is checked on the header; jnd-image's tests do it for 10¹⁰ pixels.
    assert_refused(&["--max-pixels", "1000", "tonemap", arg(&good), "-o", arg(&kept)], "more than the limit", &kept);
    // A missing output directory.
    let nowhere = d.join("no-such-dir").join("out.png");
    let out = jnd(&["tonemap", arg(&good), "-o", arg(&nowhere)]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("does not exist"));
    // Usage errors.
    assert_refused(
        &["tonemap", arg(&good), "-o", arg(&kept), "--operator", "ward", "--exposure", "1"],
        "--exposure",
        &kept,
    );
    assert_eq!(jnd(&["tonemap", arg(&good)]).status.code(), Some(2));
}

#[test]
fn nan_pixels_are_counted_by_info_and_refused_by_tonemap() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("nan.exr");
    let mut img = RgbImage::new(10, 10, [5.0; 3]);
    img[(7, 2)] = [f32::NAN; 3];
    img[(1, 4)] = [f32::NAN; 3];
    img[(2, 6)] = [f32::INFINITY; 3];
    write_exr(&exr, &[Layer::rgb("beauty", img)]).unwrap();

    let out = jnd(&["info", arg(&exr), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["layers"][0]["nan_pixels"], 2);
    assert_eq!(v["layers"][0]["infinite_pixels"], 1);
    assert_eq!(v["layers"][0]["first_non_finite"], serde_json::json!([7, 2]));

    let png = dir.path().join("nan.png");
    assert_refused(&["tonemap", arg(&exr), "-o", arg(&png)], "3 pixel(s) are not finite", &png);
    assert!(stderr(&jnd(&["tonemap", arg(&exr), "-o", arg(&png)])).contains("x=7, y=2"));
}

#[test]
fn every_subcommand_has_help() {
    for sub in ["info", "tonemap"] {
        let out = jnd(&[sub, "--help"]);
        assert!(out.status.success());
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"));
    }
}
