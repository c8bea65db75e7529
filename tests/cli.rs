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
    for sub in ["info", "tonemap", "vdp"] {
        let out = jnd(&[sub, "--help"]);
        assert!(out.status.success());
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"));
    }
}

/// A 128×128 pair in cd/m²: a uniform 40 cd/m² field, and the same with a bright blob.
fn vdp_pair(dir: &Path) -> (PathBuf, PathBuf) {
    let reference = GrayImage::new(128, 128, 40.0);
    let test = GrayImage::from_fn(128, 128, |x, y| {
        let r2 = (x as f32 - 80.0).powi(2) + (y as f32 - 50.0).powi(2);
        40.0 * (1.0 + 0.3 * (-r2 / 60.0).exp())
    });
    let (a, b) = (dir.join("reference.exr"), dir.join("test.exr"));
    write_exr(&a, &[Layer::gray("luminance", reference)]).unwrap();
    write_exr(&b, &[Layer::gray("luminance", test)]).unwrap();
    (a, b)
}

#[test]
fn vdp_json_agrees_with_its_maps() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = vdp_pair(dir.path());
    let (png, exr) = (dir.path().join("map.png"), dir.path().join("map.exr"));
    let out = jnd(&["vdp", arg(&a), arg(&b), "--json", "--map", arg(&png), "--map-exr", arg(&exr)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "width",
        "height",
        "pixels_per_degree",
        "threshold",
        "percent_above_threshold",
        "percent_above_2jnd",
        "max_probability",
        "seconds",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert_eq!(v["threshold"], 0.75);
    let ppd = v["pixels_per_degree"].as_f64().unwrap();
    // 128 px on 0.2/√2 m at 0.5 m.
    assert!((ppd - 7.90).abs() < 0.01, "{ppd}");

    let layers = jnd_image::read_exr_layers(&exr, &Default::default()).unwrap();
    let names: Vec<_> = layers.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["probability", "reference", "test"]);
    let p = layers[0].pixels.to_gray();
    let above = 100.0 * p.pixels().iter().filter(|&&x| x > 0.75).count() as f64 / p.pixels().len() as f64;
    assert!((above - v["percent_above_threshold"].as_f64().unwrap()).abs() < 1e-9);
    let max = p.pixels().iter().copied().fold(0.0f32, f32::max);
    assert!((f64::from(max) - v["max_probability"].as_f64().unwrap()).abs() < 1e-6);
    assert!(above > 0.5 && above < 50.0, "the blob is visible and local: {above} %");

    let heat = jnd_image::read_image(&png, &Default::default()).unwrap().rgb;
    assert_eq!((heat.width(), heat.height()), (128, 128 + jnd_image::LEGEND_HEIGHT));

    let text = jnd(&["vdp", arg(&a), arg(&b)]);
    assert!(text.status.success());
    assert!(String::from_utf8_lossy(&text.stdout).contains("1 JND"));
}

#[test]
fn vdp_refuses_mismatched_and_non_finite_images() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (a, _) = vdp_pair(d);
    let small = d.join("small.exr");
    write_exr(&small, &[Layer::gray("y", GrayImage::new(64, 128, 40.0))]).unwrap();
    let map = d.join("map.png");
    assert_refused(&["vdp", arg(&a), arg(&small), "--map", arg(&map)], "small.exr is 64×128", &map);
    assert!(stderr(&jnd(&["vdp", arg(&a), arg(&small)])).contains("reference.exr is 128×128"));

    let nan = d.join("nan.exr");
    let mut img = GrayImage::new(128, 128, 40.0);
    img[(17, 9)] = f32::NAN;
    write_exr(&nan, &[Layer::gray("y", img)]).unwrap();
    assert_refused(&["vdp", arg(&a), arg(&nan), "--map", arg(&map)], "nan.exr", &map);
    assert!(stderr(&jnd(&["vdp", arg(&nan), arg(&a)])).contains("x=17, y=9"));

    let inf = d.join("inf.exr");
    let mut img = GrayImage::new(128, 128, 40.0);
    img[(3, 100)] = f32::INFINITY;
    write_exr(&inf, &[Layer::gray("y", img)]).unwrap();
    assert!(stderr(&jnd(&["vdp", arg(&a), arg(&inf)])).contains("x=3, y=100"));

    // A header whose data window is empty.
    let empty = d.join("zero.exr");
    std::fs::copy(&a, &empty).unwrap();
    let mut bytes = std::fs::read(&empty).unwrap();
    let key = b"dataWindow\0box2i\0";
    let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
    bytes[at + 8..at + 16].copy_from_slice(&[0xff; 8]);
    std::fs::write(&empty, bytes).unwrap();
    assert_refused(&["vdp", arg(&empty), arg(&a), "--map", arg(&map)], "zero.exr", &map);

    assert_eq!(jnd(&["vdp", arg(&a), arg(&a), "--ppd", "0"]).status.code(), Some(2));
    assert_eq!(jnd(&["vdp", arg(&a), arg(&a), "--ppd", "30", "--display-diagonal", "0.3"]).status.code(), Some(2));
}

fn bundled(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(name)
}

#[test]
fn info_summarises_a_scene() {
    let out = jnd(&["info", bundled("analytic-cube.gltf").to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["triangles"], 768);
    assert_eq!(v["materials"]["diffuse"], 1);
    let lumens = v["total_lumens"].as_f64().unwrap();
    assert!((lumens - 400.0 * std::f64::consts::PI).abs() < 1e-3, "{lumens}");
    assert_eq!(v["bounds"]["max"], serde_json::json!([1.0, 1.0, 1.0]));
}

#[test]
fn info_refuses_broken_scenes_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(bundled("analytic-cube.gltf")).unwrap();
    let cases = [
        ("nobin.gltf", text.clone(), "buffer"),
        ("draco.gltf", text.replacen("\"asset\"", "\"extensionsRequired\": [\"KHR_draco_mesh_compression\"], \"extensionsUsed\": [\"KHR_draco_mesh_compression\"], \"asset\"", 1), "KHR_draco_mesh_compression"),
        ("broken.gltf", "{ \"asset\": ".to_string(), "not a valid glTF"),
    ];
    for (name, body, why) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, body).unwrap();
        let out = jnd(&["info", arg(&path)]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(name) && err.contains(why), "{name}: {err}");
    }
}
