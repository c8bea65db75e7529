//! End-to-end tests of the `jnd` command: the built binary run on files the tests write.
#![cfg(jnd_workspace)]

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
    // `-o -` writes the same PNG to standard output, for a pipeline.
    let out = jnd(&["tonemap", arg(&exr), "-o", "-", "--operator", "exposure"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(out.stdout, std::fs::read(dir.path().join("exposure.png")).unwrap());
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
    for sub in SUBCOMMANDS {
        let out = jnd(&[sub, "--help"]);
        assert!(out.status.success());
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"));
    }
}

const SUBCOMMANDS: [&str; 10] =
    ["info", "tonemap", "vdp", "aqm", "render", "lux", "merge", "walkthrough", "completions", "man"];

/// Completions and manual pages come from the parser itself, so they name every flag.
#[test]
fn completions_and_manual_pages_cover_every_subcommand() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let o = jnd(&["completions", shell]);
        assert!(o.status.success(), "{shell}: {}", stderr(&o));
        let script = String::from_utf8(o.stdout).unwrap();
        assert!(SUBCOMMANDS.iter().all(|s| script.contains(s)) && script.contains("--target-error"), "{shell}");
    }
    let root = tempfile::tempdir().unwrap();
    // A folder that does not exist yet is made.
    let dir = root.path().join("man/man1");
    let o = jnd(&["man", "--out-dir", arg(&dir)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lux = std::fs::read_to_string(dir.join("jnd-lux.1")).unwrap();
    assert!(lux.starts_with(".ie") && lux.contains(".TH jnd-lux 1") && lux.contains("\\-\\-points"), "{lux}");
    for sub in SUBCOMMANDS {
        assert!(dir.join(format!("jnd-{sub}.1")).is_file(), "{sub}");
    }
    let top = jnd(&["man"]);
    assert_eq!(top.stdout, std::fs::read(dir.join("jnd.1")).unwrap());
    assert_eq!(jnd(&["man", "--out-dir", arg(&dir.join("jnd.1"))]).status.code(), Some(2));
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
        "fixation_probability",
        "detection_probability",
        "pooled_jnd",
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
    assert_eq!(names, ["probability", "fixation", "reference", "test"]);
    let p = layers[0].pixels.to_gray();
    let above = 100.0 * p.pixels().iter().filter(|&&x| x > 0.75).count() as f64 / p.pixels().len() as f64;
    assert!((above - v["percent_above_threshold"].as_f64().unwrap()).abs() < 1e-9);
    let max = p.pixels().iter().copied().fold(0.0f32, f32::max);
    assert!((f64::from(max) - v["max_probability"].as_f64().unwrap()).abs() < 1e-6);
    let fixation = layers[1].pixels.to_gray().pixels().iter().copied().fold(0.0f32, f32::max);
    assert!((f64::from(fixation) - v["fixation_probability"].as_f64().unwrap()).abs() < 1e-6);
    assert!(above > 0.5 && above < 50.0, "the blob is visible and local: {above} %");

    let heat = jnd_image::read_image(&png, &Default::default()).unwrap().rgb;
    assert_eq!((heat.width(), heat.height()), (128, 128 + jnd_image::LEGEND_HEIGHT));

    let text = jnd(&["vdp", arg(&a), arg(&b)]);
    assert!(text.status.success());
    assert!(String::from_utf8_lossy(&text.stdout).contains("1 JND"));
    // 7.9 pixels/degree cannot show the 4 cpd where the eye is most sensitive: a note says so.
    assert!(stderr(&text).contains("note: the image is seen at 7.9 pixels/degree"), "{}", stderr(&text));
    let at_40 = jnd(&["vdp", arg(&a), arg(&b), "--ppd", "40"]);
    assert!(at_40.status.success() && !stderr(&at_40).contains("note"), "{}", stderr(&at_40));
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
    // The help's range of Daly's learning slope is the one accepted.
    assert_refused(&["vdp", arg(&a), arg(&a), "--map", arg(&map), "--learning-slope", "2"], "0.65…1", &map);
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

/// The bundled analytic cube, its 100 cd light set to `intensity`, written into `dir` as
/// `name` beside a copy of its buffer.
fn cube_with_intensity(dir: &Path, name: &str, intensity: &str) -> PathBuf {
    let path = dir.join(name);
    let text = std::fs::read_to_string(bundled("analytic-cube.gltf")).unwrap();
    std::fs::write(&path, text.replace("\"intensity\": 100.0", &format!("\"intensity\": {intensity}"))).unwrap();
    std::fs::copy(bundled("analytic-cube.bin"), dir.join("analytic-cube.bin")).unwrap();
    path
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

/// `jnd render` on the Cornell box with a small budget, as a test can afford.
fn quick_render(out: &Path, extra: &[&str], threads: &str) -> Output {
    let scene = bundled("cornell-box.gltf");
    let mut args = vec!["render", arg(&scene), "-o", arg(out), "--photons", "70000", "--width", "48", "--height", "40"];
    args.extend_from_slice(&["--spp", "2", "--json"]);
    args.extend_from_slice(extra);
    Command::new(env!("CARGO_BIN_EXE_jnd"))
        .args(&args)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("the jnd binary runs")
}

#[test]
fn render_writes_the_layers_and_reports_its_summary() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("cornell.exr");
    let png = dir.path().join("cornell.png");
    let progress = dir.path().join("progress");
    let out = quick_render(&exr, &["--png", arg(&png), "--progress-dir", arg(&progress)], "2");
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["method", "seconds", "stop_reason", "photons", "mesh_vertices", "output"] {
        assert!(v.get(key).is_some(), "no `{key}` in {v}");
    }
    assert_eq!(v["method"], "hybrid", "the default method");
    assert_eq!(v["stop_reason"], "photons");
    // Two batches: 65 536 photons, then the rest rounded up to a second batch.
    assert!(v["photons"].as_u64().unwrap() >= 70_000);
    assert!(png.is_file());
    let layers = jnd_image::read_exr_layers(&exr, &jnd_image::ReadLimits::default()).unwrap();
    let names: Vec<&str> = layers.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "beauty",
            "direct",
            "indirect",
            "depth",
            "object_id",
            "triangle_id",
            "material_id",
            "illuminance",
            "direct_illuminance"
        ]
    );
    let [beauty, direct, indirect] = [0, 1, 2].map(|i| layers[i].pixels.to_rgb());
    // beauty = direct + indirect, and interreflection adds a visible share of the light.
    let sum = |img: &RgbImage| img.pixels().iter().map(|p| f64::from(jnd_image::luminance(*p))).sum::<f64>();
    assert!((sum(&beauty) - sum(&direct) - sum(&indirect)).abs() < 1e-3 * sum(&beauty));
    assert!(sum(&indirect) > 0.1 * sum(&beauty), "indirect {} of {}", sum(&indirect), sum(&beauty));
    // The camera sits 0.8 m in front of the open box (0.56 m deep): the back wall is about
    // 1.36 m away straight ahead (above the blocks), rays past the box's rim see nothing
    // (written as 10¹⁰ m, finite for other tools).
    let depth = layers[3].pixels.to_gray();
    let ids = layers[4].pixels.to_gray();
    let triangles = layers[5].pixels.to_gray();
    let back_wall = depth.pixels()[12 * 48 + 24];
    assert!((back_wall - 1.37).abs() < 0.05, "back wall at {back_wall} m");
    assert!(
        depth
            .pixels()
            .iter()
            .zip(ids.pixels())
            .all(|(&d, &id)| (d > 0.7 && d < 2.0 && id >= 1.0) || (d == jnd_image::MISS_DEPTH && id == 0.0))
    );
    // Object ids name the box's meshes, not its 32 triangles; each triangle lies in one object.
    let objects: std::collections::BTreeSet<u32> = ids.pixels().iter().map(|&i| i as u32).collect();
    let mut object_of = std::collections::HashMap::new();
    for (&t, &o) in triangles.pixels().iter().zip(ids.pixels()) {
        assert_eq!(*object_of.entry(t as u32).or_insert(o), o, "triangle {t} in two objects");
    }
    assert!(object_of.len() > objects.len() && objects.len() >= 4, "{objects:?} for {} triangles", object_of.len());
    // One preview per step of the solver (the hybrid's pilot, then two batches), named by
    // its time.
    let previews: Vec<String> =
        std::fs::read_dir(&progress).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(previews.len() as u64, v["steps"].as_u64().unwrap(), "{previews:?}");
    assert!(previews.len() >= 2, "{previews:?}");
    assert!(previews.iter().all(|n| n.starts_with("preview-") && n.ends_with("ms.exr")), "{previews:?}");
}

#[test]
fn a_black_render_warns_why_and_the_summary_says_what_stopped_it() {
    let dir = tempfile::tempdir().unwrap();
    // Blender's exporter by default writes no lamps and no camera: the default camera frames
    // the closed room from outside, where no light reaches.
    let room = Path::new(env!("CARGO_MANIFEST_DIR")).join("../jnd-scene/tests/data/blender/room-defaults.glb");
    let exr = dir.path().join("room.exr");
    let args = ["--photons", "20000", "--width", "24", "--height", "24", "--spp", "1"];
    let out = jnd(&[&["render", arg(&room), "-o", arg(&exr)], &args[..]].concat());
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("warning:") && err.contains("the image is black"), "{err}");
    assert!(err.contains("default camera") && err.contains("export_cameras"), "{err}");

    let png = dir.path().join("cornell.png");
    let out =
        jnd(&[&["render", arg(&bundled("cornell-box.gltf")), "-o", arg(&exr), "--png", arg(&png)], &args[..]].concat());
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("stopped when the photon budget was spent"), "{summary}");
    assert!(summary.contains(arg(&png)), "the summary names the PNG it wrote: {summary}");
}

#[test]
fn the_same_seed_gives_the_same_bytes_at_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (one, two) = (dir.path().join("one.exr"), dir.path().join("two.exr"));
    assert!(quick_render(&one, &["--seed", "5", "--threads", "1"], "2").status.success());
    assert!(quick_render(&two, &["--seed", "5"], "2").status.success());
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&two).unwrap());
}

#[test]
fn quiet_prints_nothing_but_writes_and_threads_must_be_positive() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("quiet.exr");
    let scene = bundled("cornell-box.gltf");
    let out = jnd(&["render", arg(&scene), "-o", arg(&exr), "--photons", "20000", "--width", "16", "--quiet"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(out.stdout.is_empty() && out.stderr.is_empty(), "{}{}", String::from_utf8_lossy(&out.stdout), stderr(&out));
    assert!(exr.is_file());
    // Without --quiet, one batch's summary says its indirect error is not known yet.
    let out = jnd(&["render", arg(&scene), "-o", arg(&exr), "--photons", "20000", "--width", "16"]);
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("not yet estimated") && !summary.contains("inf"), "{summary}");
    let out = jnd(&["render", arg(&scene), "-o", arg(&exr), "--threads", "0"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--threads"), "{}", stderr(&out));
}

#[test]
fn render_refuses_what_it_cannot_do() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.exr");
    std::fs::write(&out, b"keep me").unwrap();
    let scene = bundled("cornell-box.gltf");
    assert_refused(
        &["render", arg(&scene), "-o", arg(&out), "--stop", "perceptual", "--stop-threshold", "0"],
        "--stop-threshold",
        &out,
    );
    assert_refused(&["render", arg(&scene), "-o", arg(&out), "--camera", "nobody"], "nobody", &out);
    // Budgets and sizes that cannot be met are refused before any work.
    assert_refused(&["render", arg(&scene), "-o", arg(&out), "--time-limit", "1e300"], "--time-limit", &out);
    assert_refused(
        &["render", arg(&scene), "-o", arg(&out), "--width", "100000", "--height", "100000", "--photons", "1000"],
        "100000 × 100000",
        &out,
    );
    // A scene whose only light has zero intensity.
    let dark = cube_with_intensity(dir.path(), "dark.gltf", "0.0");
    assert_refused(&["render", arg(&dark), "-o", arg(&out), "--photons", "1000"], "no light sources", &out);
    // A missing output directory: refused before any work, nothing written.
    let missing = dir.path().join("no/such/dir/out.exr");
    let o = jnd(&["render", arg(&scene), "-o", arg(&missing), "--photons", "1000"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no/such/dir") && !dir.path().join("no").exists());
}

/// `--stop perceptual` ends when the view stops changing visibly, and records each
/// comparison; `jnd lux` has no view to judge and refuses it.
#[test]
fn render_stops_perceptually_and_records_the_curve() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c.exr");
    let scene = bundled("cornell-box.gltf");
    let o = jnd(&[
        "render",
        arg(&scene),
        "-o",
        arg(&out),
        "--method",
        "dept",
        "--stop",
        "perceptual",
        "--width",
        "48",
        "--spp",
        "1",
        "--element-size",
        "0.08",
        "--time-limit",
        "60",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["stop_reason"], "perceptual", "{v}");
    let checks = v["perceptual_checks"].as_array().unwrap();
    let last = checks.last().unwrap()["percent_above_threshold"].as_f64().unwrap();
    assert!(last < 1.0, "{v}");
    let t: Vec<f64> = checks.iter().map(|c| c["seconds"].as_f64().unwrap()).collect();
    assert!(t.windows(2).all(|w| w[1] >= 1.9 * w[0]), "images compared at t and t/2: {t:?}");
    let points = dir.path().join("p.csv");
    std::fs::write(&points, "x,y,z,nx,ny,nz\n0,0.1,0,0,1,0\n").unwrap();
    let csv = dir.path().join("lux.csv");
    assert_refused(
        &["lux", arg(&scene), "--points", arg(&points), "-o", arg(&csv), "--stop", "perceptual"],
        "judges an image",
        &csv,
    );
}

/// `--method ddl+idept` refines the mesh where the light changes, and its JSON says so.
#[test]
fn render_with_ddl_refines_the_mesh_and_shr_completes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c.exr");
    let scene = bundled("cornell-box.gltf");
    let run = |method: &str| {
        let o = jnd(&[
            "render",
            arg(&scene),
            "-o",
            arg(&out),
            "--method",
            method,
            "--photons",
            "200000",
            "--width",
            "32",
            "--spp",
            "1",
            "--element-size",
            "0.1",
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let (dept, ddl) = (run("dept"), run("ddl+idept"));
    assert_eq!(ddl["method"], "ddl+idept");
    assert!(ddl["mesh_elements"].as_u64() > dept["mesh_elements"].as_u64(), "{ddl} vs {dept}");
    assert!(ddl["shadow_rays"].as_u64().unwrap() > 0 && dept["shadow_rays"] == 0);
    // Hierarchical radiosity traces no photons and runs until its unshot power is 10⁻³ of
    // the first reflected; the error it states is what that power could still add.
    let shr = run("ddl+shr");
    assert_eq!(shr["method"], "ddl+shr");
    assert_eq!(shr["stop_reason"], "complete", "{shr}");
    assert_eq!(shr["photons"], 0);
    let error = shr["indirect_relative_error"].as_f64().unwrap();
    assert!(error > 0.0 && error < 0.01, "{shr}");
}

/// `ddl+shr` carries no light through mirrors: on a mirror scene it says so, and goes on.
#[test]
fn ddl_shr_warns_that_mirrors_absorb_and_hybrid_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let scene = bundled("mirror-hemisphere.gltf");
    let out = dir.path().join("m.exr");
    let run = |method: &str| {
        let args = ["render", arg(&scene), "-o", arg(&out), "--method", method, "--photons", "65536"];
        let o = jnd(&[&args[..], &["--width", "16", "--spp", "1", "--element-size", "0.5"]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    let warned = run("ddl+shr");
    assert!(
        warned.contains("warning:")
            && warned.contains("mirror-hemisphere.gltf")
            && warned.contains("diffuse surfaces only"),
        "{warned}"
    );
    assert!(!run("hybrid").contains("warning:"));
}

#[test]
fn lux_reads_inverse_square_direct_light_and_refuses_bad_points() {
    let dir = tempfile::tempdir().unwrap();
    let scene = bundled("analytic-cube.gltf");
    let points = dir.path().join("points.csv");
    let out = dir.path().join("lux.csv");
    // Floor centre, a floor point off-centre, a wall point.
    std::fs::write(&points, "x,y,z,nx,ny,nz\n0,-1,0,0,1,0\n0.5,-1,0.5,0,1,0\n1,0.3,-0.2,-1,0,0\n").unwrap();
    let o = jnd(&["lux", arg(&scene), "--points", arg(&points), "-o", arg(&out), "--photons", "100000"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,z,nx,ny,nz,lux,direct_lux,indirect_lux,lux_error"));
    let expected = [100.0, 100.0 * 1.0 / 1.5f32.powf(1.5), 100.0 / 1.13f32.powf(1.5)];
    for (line, e) in lines.zip(expected) {
        let v: Vec<f32> = line.split(',').map(|f| f.parse().unwrap()).collect();
        assert!((v[7] / e - 1.0).abs() < 0.01, "direct {} vs {e}", v[7]);
        assert!((v[6] - v[7] - v[8]).abs() < 1e-3 * v[6]);
        // Interreflection in a ρ = 0.5 cube is about as much again as the mean direct light.
        assert!(v[8] > 20.0 && v[8] < 80.0, "indirect {}", v[8]);
    }
    std::fs::write(&out, b"keep me").unwrap();
    let cases = [
        ("header.csv", "x,y,z\n0,0,0\n", "no `nx` column"),
        ("field.csv", "x,y,z,nx,ny,nz\n0,-1,0,0,1,0\n0,abc,0,0,1,0\n", "line 3"),
        ("normal.csv", "x,y,z,nx,ny,nz\n0,-1,0,0,0,0\n", "line 2"),
    ];
    for (name, body, line) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, body).unwrap();
        assert_refused(&["lux", arg(&scene), "--points", arg(&p), "-o", arg(&out)], line, &out);
        assert!(stderr(&jnd(&["lux", arg(&scene), "--points", arg(&p), "-o", arg(&out)])).contains(name));
    }
    let missing = dir.path().join("nowhere/lux.csv");
    let o = jnd(&["lux", arg(&scene), "--points", arg(&points), "-o", arg(&missing), "--photons", "1000"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!dir.path().join("nowhere").exists());
}

/// `jnd lux` in a pipeline, as `rtrace` is used: points from standard input, readings to
/// standard output, the file's own columns and comments kept; `--json` for scripts.
#[test]
fn lux_reads_and_writes_standard_streams_and_passes_columns_through() {
    use std::io::Write as _;
    let scene = bundled("analytic-cube.gltf");
    let mut child = Command::new(env!("CARGO_BIN_EXE_jnd"))
        .args(["lux", arg(&scene), "--points", "-", "-o", "-", "--photons", "100000", "--quiet"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(b"# floor centre\nname,nz,ny,nx,z,y,x\nmiddle,0,1,0,0,-1,0\n").unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("name,nz,ny,nx,z,y,x,lux,direct_lux,indirect_lux,lux_error"));
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&row[..7], ["middle", "0", "1", "0", "0", "-1", "0"]);
    let direct: f32 = row[8].parse().unwrap();
    assert!((direct / 100.0 - 1.0).abs() < 0.01, "direct {direct} lx under a 100 cd light 1 m above");
    assert_eq!(lines.next(), None);

    let dir = tempfile::tempdir().unwrap();
    let (points, out) = (dir.path().join("p.csv"), dir.path().join("o.csv"));
    std::fs::write(&points, "x,y,z,nx,ny,nz\n0,-1,0,0,1,0\n0.5,-1,0.5,0,1,0\n").unwrap();
    let o = jnd(&["lux", arg(&scene), "--points", arg(&points), "-o", arg(&out), "--photons", "100000", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["sensors"], 2);
    assert_eq!(v["stop_reason"], "photons");
    let (min, max) = (v["lux_min"].as_f64().unwrap(), v["lux_max"].as_f64().unwrap());
    assert!(min < max && max > 100.0, "{v}");
    let o = jnd(&["lux", arg(&scene), "--points", arg(&points), "-o", "-", "--json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("standard output"));
}

/// Photon tracing across machines: three shards of a DEPT run, traced apart and merged in
/// any order, give the bytes of the lighting solution one run saves; partials that are not
/// one run's every shard once are refused, naming the file.
#[test]
fn three_merged_shards_are_the_bytes_of_one_run() {
    let dir = tempfile::tempdir().unwrap();
    let scene = bundled("cornell-box.gltf");
    let at = |name: &str| dir.path().join(name);
    let run = ["--method", "dept", "--photons", "300000", "--seed", "5"];
    let (one_exr, one_lighting) = (at("one.exr"), at("one.lighting"));
    let mut one = vec!["render", arg(&scene), "-o", arg(&one_exr), "--width", "8", "--spp", "1"];
    one.extend(["--save-lighting", arg(&one_lighting)].iter().chain(&run));
    assert!(jnd(&one).status.success());
    for i in 0..3 {
        let (shard, part) = (format!("{i}/3"), at(&format!("part-{i}.lighting")));
        let mut args = vec!["render", arg(&scene), "--shard", &shard, "--save-partial", arg(&part)];
        args.extend(run);
        let o = jnd(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let parts = [at("part-2.lighting"), at("part-0.lighting"), at("part-1.lighting")];
    let merge = |parts: &[&Path], out: &Path| {
        let mut args = vec!["merge"];
        args.extend(parts.iter().map(|p| arg(p)));
        args.extend(["-o", arg(out)]);
        jnd(&args)
    };
    let o = merge(&[&parts[0], &parts[1], &parts[2]], &at("merged.lighting"));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(at("merged.lighting")).unwrap(), std::fs::read(at("one.lighting")).unwrap());

    std::fs::write(at("kept.lighting"), b"keep me").unwrap();
    assert_refused(
        &["merge", arg(&parts[0]), arg(&parts[1]), "-o", arg(&at("kept.lighting"))],
        "shard 1 of 3 is missing",
        &at("kept.lighting"),
    );
    assert_refused(
        &["merge", arg(&parts[0]), arg(&parts[0]), arg(&parts[1]), "-o", arg(&at("kept.lighting"))],
        "is also",
        &at("kept.lighting"),
    );
    assert_refused(
        &["merge", arg(&at("one.lighting")), "-o", arg(&at("kept.lighting"))],
        "one.lighting",
        &at("kept.lighting"),
    );
    let part = at("hybrid.lighting");
    assert_refused(
        &["render", arg(&scene), "--shard", "0/3", "--save-partial", arg(&part), "--photons", "1000"],
        "--method dept",
        &part,
    );
    assert_refused(&["render", arg(&scene), "--shard", "3/3", "--save-partial", arg(&part)], "0 to K", &part);
}

/// What a new user gets from `jnd lux` with no flag but the files: every sensor of the
/// bundled office within 1 % of Radiance's reading (rtrace -I, the reference's own spread
/// 0.1–0.3 %), and every row its stated error, within the 1 % the run aims at.
#[test]
fn lux_by_default_reaches_every_office_sensor_within_a_percent_of_radiance() {
    let reference = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../jnd-validation/data/radiance-office.csv"),
    )
    .unwrap();
    let radiance: Vec<f64> = reference
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').nth(6).unwrap().parse().unwrap())
        .collect();
    let (scene, points) = (bundled("office.gltf"), bundled("office-sensors.csv"));
    let o = jnd(&["lux", arg(&scene), "--points", arg(&points), "-o", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("every sensor within the target"), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,z,nx,ny,nz,lux,direct_lux,indirect_lux,lux_error"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|f| f.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), radiance.len());
    for (row, r) in rows.iter().zip(&radiance) {
        let (lux, error) = (row[6], row[9]);
        assert!(error > 0.0 && error <= 0.01 * lux, "{lux} ± {error}");
        assert!((lux / r - 1.0).abs() <= 0.01, "{lux} lx against Radiance's {r}");
    }
}

#[test]
fn lux_to_a_target_error_states_every_sensors_error_within_it() {
    let dir = tempfile::tempdir().unwrap();
    let scene = bundled("analytic-cube.gltf");
    let points = dir.path().join("points.csv");
    let out = dir.path().join("lux.csv");
    std::fs::write(&points, "x,y,z,nx,ny,nz\n0,-1,0,0,1,0\n0.5,-1,0.5,0,1,0\n1,0.3,-0.2,-1,0,0\n").unwrap();
    let run = |target: &str, extra: &[&str]| {
        let mut args = vec!["lux", arg(&scene), "--points", arg(&points), "-o", arg(&out), "--target-error", target];
        args.extend_from_slice(extra);
        jnd(&args)
    };
    let o = run("0.01", &["--method", "dept"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("(every sensor within the target)"), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,z,nx,ny,nz,lux,direct_lux,indirect_lux,lux_error"));
    for line in lines {
        let v: Vec<f32> = line.split(',').map(|f| f.parse().unwrap()).collect();
        // The indirect light is noisy, so the error is positive, and within 1 % of the reading.
        assert!(v[9] > 0.0 && v[9] <= 0.01 * v[6], "lux {} ± {}", v[6], v[9]);
    }
    std::fs::write(&out, b"keep me").unwrap();
    for (target, extra, says) in [
        ("0.01", &["--stop", "energy"][..], "leave out --stop"),
        ("0.01", &["--save-lighting", "x.lighting"][..], "replicate"),
        ("1.5", &[][..], "--target-error must lie in (0, 1)"),
    ] {
        let o = run(target, extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{extra:?}: {}", stderr(&o));
        assert_eq!(std::fs::read(&out).unwrap(), b"keep me");
    }
}

/// A short walkthrough of the bundled scene: 13 frames of 64 × 64 on a 10 cm display,
/// keyframes every 6.
fn quick_walkthrough(out: &Path, extra: &[&str]) -> Output {
    let scene = bundled("walkthrough.gltf");
    let mut args = vec![
        "walkthrough",
        arg(&scene),
        "-o",
        arg(out),
        "--width",
        "64",
        "--spp",
        "8",
        "--photons",
        "60000",
        "--keyframe-every",
        "6",
        "--display-diagonal",
        "0.1",
    ];
    args.extend_from_slice(extra);
    jnd(&args)
}

#[test]
fn walkthrough_writes_its_frames_and_the_table_of_traced_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let out = quick_walkthrough(dir.path(), &["--frames", "0..13", "--json", "--png", "--check-every", "4"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["frames_written"], 13);
    let keyframes: Vec<u64> = v["keyframes"].as_array().unwrap().iter().map(|k| k.as_u64().unwrap()).collect();
    assert!(keyframes.starts_with(&[0]) && keyframes.contains(&6) && keyframes.contains(&12), "{keyframes:?}");
    let t = &v["table"];
    let parts = ["slow_motion_percent", "specular_percent", "holes_percent", "keyframes_percent"];
    let sum: f64 = parts.iter().map(|k| t[k].as_f64().unwrap()).sum();
    assert!((sum - t["total_percent"].as_f64().unwrap()).abs() < 1e-6);
    // Keyframes are traced whole: their share of all pixels is their share of the frames.
    let share = 100.0 * keyframes.len() as f64 / 13.0;
    assert!((t["keyframes_percent"].as_f64().unwrap() - share).abs() < 1e-6);
    assert!(t["total_percent"].as_f64().unwrap() < 100.0);
    for f in 0..13 {
        assert!(
            dir.path().join(format!("frame-{f:04}.exr")).is_file()
                && dir.path().join(format!("frame-{f:04}.png")).is_file()
        );
    }
    assert!(dir.path().join("walkthrough.json").is_file() && dir.path().join("frames.csv").is_file());
    assert!(!v["checked"].as_array().unwrap().is_empty());
    // Every frame carries its image velocity, which `jnd aqm` reads.
    let (a, b) = (dir.path().join("frame-0003.exr"), dir.path().join("frame-0004.exr"));
    let out = jnd(&["aqm", arg(&a), arg(&b), "--json", "--layer", "beauty"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["mean_speed_deg_per_s"].as_f64().unwrap() > 0.1, "{v}");
    assert!(v["percent_above_threshold"].as_f64().unwrap() > 0.0);
}

#[test]
fn temporal_antialiasing_writes_every_frame_filtered_along_the_flow() {
    let (plain, filtered) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    assert!(quick_walkthrough(plain.path(), &["--frames", "0..7"]).status.success());
    let out = quick_walkthrough(filtered.path(), &["--frames", "0..7", "--temporal-aa", "1", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["temporal_aa"], 1);
    assert!(v["temporal_aa_seconds"].as_f64().unwrap() > 0.0);
    let limits = jnd_image::ReadLimits::default();
    let mut changed = 0;
    for f in 0..7 {
        let read =
            |dir: &Path| jnd_image::read_exr_layer(&dir.join(format!("frame-{f:04}.exr")), Some("beauty"), &limits);
        let (a, b) = (read(plain.path()).unwrap().pixels.to_rgb(), read(filtered.path()).unwrap().pixels.to_rgb());
        let mean = |img: &RgbImage| img.pixels().iter().map(|p| f64::from(jnd_image::luminance(*p))).sum::<f64>();
        // Averaging along the flow moves no light around.
        assert!((mean(&a) - mean(&b)).abs() < 0.01 * mean(&a), "frame {f}");
        changed += usize::from(a.pixels() != b.pixels());
    }
    assert_eq!(changed, 7, "every frame is filtered");
}

#[test]
fn three_shards_make_the_frames_of_one_run_bit_for_bit() {
    let whole = tempfile::tempdir().unwrap();
    let out = quick_walkthrough(whole.path(), &["--frames", "0..13"]);
    assert!(out.status.success(), "{}", stderr(&out));
    // The shards load the lighting a render saved, solved with the same seed and photons.
    let shards = tempfile::tempdir().unwrap();
    let lighting = shards.path().join("room.lighting");
    let scene = bundled("walkthrough.gltf");
    let still = shards.path().join("still.exr");
    let out = jnd(&[
        "render",
        arg(&scene),
        "-o",
        arg(&still),
        "--width",
        "8",
        "--photons",
        "60000",
        "--save-lighting",
        arg(&lighting),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    for i in 0..3 {
        let shard = format!("{i}/3");
        let mut args = vec!["walkthrough", arg(&scene), "-o", arg(shards.path()), "--width", "64", "--spp", "8"];
        args.extend(["--keyframe-every", "6", "--display-diagonal", "0.1", "--frames", "0..13"]);
        args.extend(["--lighting", arg(&lighting), "--shard", &shard]);
        let out = jnd(&args);
        assert!(out.status.success(), "{}", stderr(&out));
    }
    for f in 0..13 {
        let name = format!("frame-{f:04}.exr");
        let (a, b) =
            (std::fs::read(whole.path().join(&name)).unwrap(), std::fs::read(shards.path().join(&name)).unwrap());
        assert!(a == b, "{name} differs between the shards and the whole run");
    }
}

#[test]
fn walkthrough_and_aqm_refuse_what_they_cannot_do() {
    let dir = tempfile::tempdir().unwrap();
    let out = jnd(&["walkthrough", arg(&bundled("cornell-box.gltf")), "-o", arg(dir.path()), "--photons", "1000"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no animated camera"), "{}", stderr(&out));
    let out = quick_walkthrough(dir.path(), &["--frames", "5..500"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--frames"), "{}", stderr(&out));
    let scene = bundled("walkthrough.gltf");
    let out = jnd(&["walkthrough", arg(&scene), "-o", arg(dir.path()), "--shard", "1/3"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--photons"), "{}", stderr(&out));
    let out = jnd(&["walkthrough", arg(&scene), "-o", arg(dir.path()), "--shard", "3/3", "--photons", "100"]);
    assert_eq!(out.status.code(), Some(2));
    let out = jnd(&[
        "walkthrough",
        arg(&scene),
        "-o",
        arg(dir.path()),
        "--shard",
        "0/3",
        "--photons",
        "100",
        "--temporal-aa",
        "1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--temporal-aa"), "{}", stderr(&out));
    // A lighting file that is not one.
    let out = jnd(&["walkthrough", arg(&scene), "-o", arg(dir.path()), "--lighting", arg(&scene)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("JNDLIGHT"), "{}", stderr(&out));
    // Frames without a velocity layer.
    let exr = gradient_exr(dir.path());
    let out = jnd(&["aqm", arg(&exr), arg(&exr)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("velocity"), "{}", stderr(&out));
}

#[test]
fn a_closed_pipe_ends_the_command_quietly() {
    // The reader is gone before `jnd info` prints a line, as with `| head -1`.
    let mut child = Command::new(env!("CARGO_BIN_EXE_jnd"))
        .args(["info", arg(&bundled("theater.gltf"))])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
}

#[test]
fn outputs_are_checked_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let scene = bundled("cornell-box.gltf");
    let png = dir.path().join("x.png");
    std::fs::write(&png, b"keep me").unwrap();
    // An EXR under a .png name, and a PNG under an EXR name.
    assert_refused(&["render", arg(&scene), "-o", arg(&png), "--photons", "1000"], ".exr", &png);
    let exr = gradient_exr(dir.path());
    let before = std::fs::read(&exr).unwrap();
    let out =
        jnd(&["render", arg(&scene), "-o", arg(&dir.path().join("o.exr")), "--png", arg(&exr), "--photons", "1000"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read(&exr).unwrap(), before);
    assert!(!dir.path().join("o.exr").exists(), "nothing is written when an output is refused");
    // An output that is an input.
    let out = jnd(&["vdp", arg(&exr), arg(&exr), "--map-exr", arg(&exr)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("must not overwrite the input"), "{}", stderr(&out));
    assert_eq!(std::fs::read(&exr).unwrap(), before);
    let map = dir.path().join("d.jpg");
    let out = jnd(&["vdp", arg(&exr), arg(&exr), "--map", arg(&map)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains(".png") && !map.exists(), "{}", stderr(&out));
}

#[test]
fn negative_luminance_and_impossible_exposures_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("negative.exr");
    let mut img = RgbImage::new(16, 16, [5.0; 3]);
    img[(3, 9)] = [5.0, -0.1, 5.0];
    write_exr(&exr, &[Layer::rgb("beauty", img)]).unwrap();
    let png = dir.path().join("n.png");
    assert_refused(&["tonemap", arg(&exr), "-o", arg(&png)], "x = 3, y = 9", &png);
    let out = jnd(&["vdp", arg(&exr), arg(&exr), "--json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("negative"), "{}", stderr(&out));
    let fine = gradient_exr(dir.path());
    assert_refused(
        &["tonemap", arg(&fine), "-o", arg(&png), "--operator", "exposure", "--exposure", "NaN"],
        "--exposure",
        &png,
    );
    // A light far brighter than any real one.
    let scene = cube_with_intensity(dir.path(), "blinding.gltf", "1e38");
    let out = dir.path().join("o.exr");
    assert_refused(&["render", arg(&scene), "-o", arg(&out), "--photons", "1000"], "beyond any real source", &out);
}

#[test]
fn an_interrupted_render_writes_the_light_computed_so_far_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("cornell.exr");
    let scene = bundled("cornell-box.gltf");
    let started = std::time::Instant::now();
    let child = Command::new(env!("CARGO_BIN_EXE_jnd"))
        .args(["render", arg(&scene), "-o", arg(&exr), "--time-limit", "300", "--width", "32", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(3));
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    assert!(started.elapsed().as_secs() < 60, "the run stopped early");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["stop_reason"], "interrupted", "{v}");
    assert!(v["photons"].as_u64().unwrap() > 0);
    assert!(jnd_image::read_exr_layers(&exr, &jnd_image::ReadLimits::default()).is_ok());
    let names: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["cornell.exr"], "no temporary file is left");
}

/// A plan view is an orthographic camera: the file with one (and one camera jnd cannot use)
/// loads with a warning naming the skipped camera, `info` describes both kinds, and the plan
/// renders looking straight down from its znear plane, 0.1 m below the ceiling: every pixel
/// sees a surface at most 2.9 m below that plane (the floor where nothing stands on it) and
/// none sees the ceiling; all but a few pixels of it are lit after one second, and its
/// illuminance layers and false-colour PNG are written.
#[test]
fn an_orthographic_plan_view_renders_and_an_unusable_camera_is_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(bundled("point-room.gltf")).unwrap()).unwrap();
    let cameras = doc["cameras"].as_array_mut().unwrap();
    cameras.push(serde_json::json!({"type": "orthographic", "orthographic": {"xmag": 2.5, "ymag": 2.0, "znear": 7.1, "zfar": 20.0}}));
    cameras.push(serde_json::json!({"type": "perspective", "perspective": {"yfov": 0.0, "znear": 0.1}}));
    let nodes = doc["nodes"].as_array_mut().unwrap();
    let (plan, broken) = (nodes.len(), nodes.len() + 1);
    nodes.push(serde_json::json!({"name": "plan", "camera": 1, "translation": [2.5, 10.0, 2.0], "rotation": [-0.70710677, 0.0, 0.0, 0.70710677]}));
    nodes.push(serde_json::json!({"name": "broken", "camera": 2}));
    doc["scenes"][0]["nodes"].as_array_mut().unwrap().extend([serde_json::json!(plan), serde_json::json!(broken)]);
    std::fs::copy(bundled("point-room.bin"), dir.path().join("point-room.bin")).unwrap();
    let scene = dir.path().join("plan.gltf");
    std::fs::write(&scene, serde_json::to_string(&doc).unwrap()).unwrap();

    let info = jnd(&["info", arg(&scene), "--json"]);
    assert!(info.status.success(), "{}", stderr(&info));
    assert!(stderr(&info).contains("warning") && stderr(&info).contains("\"broken\" skipped"), "{}", stderr(&info));
    let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    let views = v["camera_views"].as_array().unwrap();
    assert_eq!(views.len(), 2, "{v}");
    let plan_view = views.iter().find(|c| c["name"] == "plan").unwrap();
    assert_eq!(plan_view["kind"], "orthographic");
    assert!((plan_view["height_m"].as_f64().unwrap() - 4.0).abs() < 1e-6, "{plan_view}");
    assert!((plan_view["aspect_ratio"].as_f64().unwrap() - 1.25).abs() < 1e-6, "{plan_view}");

    let out = dir.path().join("plan.exr");
    let o = jnd(&[
        "render",
        arg(&scene),
        "--camera",
        "plan",
        "--width",
        "50",
        "--spp",
        "1",
        "--time-limit",
        "1",
        "-o",
        arg(&out),
        "--png",
        arg(&dir.path().join("plan-lux.png")),
        "--falsecolor",
        "lux",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let layers = jnd_image::read_exr_layers(&out, &Default::default()).unwrap();
    let depth = layers.iter().find(|l| l.name == "depth").unwrap().pixels.to_gray();
    assert_eq!((depth.width(), depth.height()), (50, 40), "the plan's aspect gives the height");
    assert!(
        depth.pixels().iter().all(|&d| d.is_finite() && d > 0.5 && d < 2.9 + 1e-3),
        "nothing above the plane, nothing below the floor"
    );
    let floor = depth.pixels().iter().filter(|&&d| (d - 2.9).abs() < 1e-3).count();
    assert!(floor > depth.pixels().len() / 3, "the floor is most of the plan: {floor} pixels");
    let beauty = layers.iter().find(|l| l.name == "beauty").unwrap().pixels.to_gray();
    let dark = beauty.pixels().iter().filter(|&&l| l <= 0.0).count();
    assert!(dark * 100 < beauty.pixels().len(), "the plan is lit: {dark} dark pixels");
    // The illuminance layers: lux on the surfaces seen, the direct part no larger than the
    // whole; the false-colour PNG is the image with its legend below.
    let layer = |name: &str| layers.iter().find(|l| l.name == name).unwrap().pixels.to_gray();
    let (total, direct) = (layer("illuminance"), layer("direct_illuminance"));
    assert!(total.pixels().iter().zip(direct.pixels()).all(|(t, d)| *d >= 0.0 && d <= t), "direct ≤ total");
    let mean = total.pixels().iter().map(|&e| f64::from(e)).sum::<f64>() / total.pixels().len() as f64;
    assert!(mean > 10.0, "a lit room: {mean} lx on average");
    let png = jnd_image::read_image(&dir.path().join("plan-lux.png"), &Default::default()).unwrap().rgb;
    assert_eq!((png.width(), png.height()), (50, 40 + jnd_image::FALSE_COLOUR_LEGEND_HEIGHT));
}

/// `jnd lux --grid` on the bundled office: the work plane's Em, Emin, Emax and U0 with their
/// errors, and the grid's Em is the mean of the same points read through `--points`.
#[test]
fn a_work_plane_grid_reports_its_uniformity_and_agrees_with_its_points() {
    let dir = tempfile::tempdir().unwrap();
    let scene = bundled("office.gltf");
    let (grid_csv, points_csv) = (dir.path().join("grid.csv"), dir.path().join("points-out.csv"));
    let plan = dir.path().join("plan.png");
    let o = jnd(&[
        "lux",
        arg(&scene),
        "--grid",
        "plane:z=0.8",
        "--target-error",
        "0.02",
        "-o",
        arg(&grid_csv),
        "--json",
        "--plan",
        arg(&plan),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let g = &v["grid"];
    for key in ["em", "emin", "emax", "u0", "ud", "em_error", "emin_error", "u0_error"] {
        assert!(g[key].as_f64().is_some_and(f64::is_finite), "{key}: {g}");
    }
    let (em, emin, emax, u0) = (
        g["em"].as_f64().unwrap(),
        g["emin"].as_f64().unwrap(),
        g["emax"].as_f64().unwrap(),
        g["u0"].as_f64().unwrap(),
    );
    assert!(emin > 0.0 && emin <= em && em <= emax, "{g}");
    assert!((u0 - emin / em).abs() < 1e-9, "{g}");
    // The 6 × 5 m office less 0.5 m: EN 12464-1's cells of 0.2 · 5^log10(5) = 0.61 m.
    assert_eq!((g["columns"].as_u64(), g["rows"].as_u64()), (Some(9), Some(7)), "{g}");

    let text = std::fs::read_to_string(&grid_csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(&header[..8], ["grid_row", "grid_column", "x", "y", "z", "nx", "ny", "nz"]);
    let points: String =
        text.lines().map(|l| l.split(',').skip(2).take(6).collect::<Vec<_>>().join(",") + "\n").collect();
    let points_file = dir.path().join("points.csv");
    std::fs::write(&points_file, points).unwrap();
    let o = jnd(&["lux", arg(&scene), "--points", arg(&points_file), "--target-error", "0.02", "-o", arg(&points_csv)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = std::fs::read_to_string(&points_csv).unwrap();
    let lux: Vec<f64> = read.lines().skip(1).map(|l| l.split(',').nth(6).unwrap().parse().unwrap()).collect();
    assert_eq!(lux.len() as u64, g["points"].as_u64().unwrap());
    let mean = lux.iter().sum::<f64>() / lux.len() as f64;
    assert!((mean - em).abs() < 0.005 * em, "grid Em {em} against the points' mean {mean}");

    // The plan: its legend's bar shows the scale's colour at every tick, and at each grid
    // point off an isolux line the plan's colour is that of the point's reading.
    let picture = jnd_image::read_image(&plan, &Default::default()).unwrap().rgb;
    let code = |x: usize, y: usize| picture[(x, y)].map(|v| (jnd_image::srgb_encode(v) * 255.0).round() as i32);
    let (w, h) = (picture.width(), picture.height() - 2 * jnd_image::FALSE_COLOUR_LEGEND_HEIGHT);
    let scale = jnd_image::FalseColourScale::linear_to(emax as f32, jnd_image::Quantity::Illuminance);
    let near = |a: [i32; 3], b: [u8; 3]| a.iter().zip(b).all(|(&a, b)| (a - i32::from(b)).abs() <= 1);
    for tick in scale.ticks() {
        let x = (scale.position(tick) * (w - 1) as f32).round() as usize;
        assert!(near(code(x, h + 5), scale.colour(tick)), "legend at {tick} lx: {:?}", code(x, h + 5));
    }
    let (columns, rows) = (g["columns"].as_u64().unwrap() as usize, g["rows"].as_u64().unwrap() as usize);
    let (sx, sz) = (g["spacing_m"][0].as_f64().unwrap(), g["spacing_m"][1].as_f64().unwrap());
    let metres = sx / (w / columns) as f64;
    assert_eq!(h, (rows as f64 * sz / metres).round() as usize, "square pixels");
    let mut checked = 0;
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (r, c, reading): (usize, usize, f32) =
            (f[0].parse().unwrap(), f[1].parse().unwrap(), f[8].parse().unwrap());
        let (x, y) = (((c as f64 + 0.5) * sx / metres) as usize, ((r as f64 + 0.5) * sz / metres) as usize);
        if code(x, y) != [255, 255, 255] {
            assert!(near(code(x, y), scale.colour(reading)), "point {r},{c}: {reading} lx shown as {:?}", code(x, y));
            checked += 1;
        }
    }
    assert!(checked > 40, "{checked} points checked on the plan");
}

/// `jnd info` lists every light with its name, kind, place, aim and photometry, and an
/// emissive mesh as one emitter, in text and in `--json`.
#[test]
fn info_lists_every_light_by_name() {
    let o = jnd(&["info", arg(&bundled("office.gltf")), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let lights = v["lights"].as_array().unwrap();
    assert_eq!(lights.len(), 7, "four downlights, a desk lamp, a spot and the panel: {v}");
    let named = |n: &str| lights.iter().find(|l| l["name"] == n).unwrap_or_else(|| panic!("no {n}: {v}"));
    let lamp = named("desk lamp 80 cd");
    assert_eq!(lamp["kind"], "point");
    assert!((lamp["candela"].as_f64().unwrap() - 80.0).abs() < 1e-3, "{lamp}");
    // An isotropic 80 cd source gives 4π · 80 lm.
    assert!((lamp["lumens"].as_f64().unwrap() - 4.0 * std::f64::consts::PI * 80.0).abs() < 0.1, "{lamp}");
    for k in 0..4 {
        let d = named(&format!("downlight {k}"));
        assert_eq!(d["kind"], "goniometric");
        assert!((d["direction"][1].as_f64().unwrap() + 1.0).abs() < 1e-5, "a downlight aims down: {d}");
    }
    let panel = lights.iter().find(|l| l["kind"] == "emissive").unwrap();
    assert!(panel["name"].as_str().unwrap().starts_with("ceiling panel"), "{panel}");
    assert_eq!(panel["triangles"], 2);
    let text = jnd(&["info", arg(&bundled("office.gltf"))]);
    let out = String::from_utf8_lossy(&text.stdout);
    assert!(out.contains("light \"downlight 0\": IES profile") && out.contains("emissive \"ceiling panel"), "{out}");
}

#[test]
fn the_memory_budget_refuses_a_mesh_an_image_and_a_metric_before_allocating_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c.exr");
    std::fs::write(&out, b"earlier").unwrap();
    let scene = bundled("cornell-box.gltf");
    let refused = |args: &[&str], words: &[&str]| {
        let o = jnd(args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        for w in words {
            assert!(e.contains(w), "{args:?}: {w:?} not in {e}");
        }
        assert_eq!(std::fs::read(&out).unwrap(), b"earlier", "{args:?} left the earlier output alone");
    };
    // 32 triangles at 10⁻⁴ m: 1024² elements each, counted before any is made.
    refused(
        &[
            "render",
            arg(&scene),
            "-o",
            arg(&out),
            "--element-size",
            "0.0001",
            "--time-limit",
            "2",
            "--max-memory",
            "200M",
        ],
        &["lighting mesh", "33554432 elements", "--max-memory (now 200M)", "--element-size"],
    );
    refused(
        &["render", arg(&scene), "-o", arg(&out), "--width", "8192", "--height", "8192", "--max-memory", "1G"],
        &["8192 × 8192 pixels", "to render", "--max-memory (now 1G)"],
    );
    let (a, b) = vdp_pair(dir.path());
    let o = jnd(&["vdp", arg(&a), arg(&b), "--max-memory", "1M"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("128 × 128 pixels would need about") && stderr(&o).contains("now 1M"),
        "{}",
        stderr(&o)
    );
    assert!(jnd(&["vdp", arg(&a), arg(&b), "--max-memory", "64M", "--quiet"]).status.success());
    let o = jnd(&["info", arg(&a), "--max-memory", "lots"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--max-memory \"lots\" is not a size"), "{}", stderr(&o));
}

#[test]
fn refinement_that_reaches_the_memory_budget_ends_with_a_warning_and_a_valid_image() {
    let dir = tempfile::tempdir().unwrap();
    let scene = bundled("cornell-box.gltf");
    let run = |budget: &str| {
        let out = dir.path().join(format!("c-{budget}.exr"));
        let o = jnd(&[
            "render",
            arg(&scene),
            "-o",
            arg(&out),
            "--method",
            "ddl+idept",
            "--photons",
            "400000",
            "--width",
            "24",
            "--height",
            "24",
            "--spp",
            "1",
            "--max-memory",
            budget,
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let beauty = jnd_image::read_exr_layer(&out, Some("beauty"), &jnd_image::ReadLimits::default()).unwrap();
        let rgb = beauty.pixels.to_rgb();
        assert!(rgb.non_finite().is_none() && rgb.luminance().luminance_stats().unwrap().mean > 0.0);
        (summary, stderr(&o))
    };
    let (free, _) = run("20G");
    let (capped, warnings) = run("160M");
    assert_eq!(free["element_budget_reached"], false);
    assert_eq!(capped["element_budget_reached"], true);
    assert!(
        warnings.contains("refinement stopped at the memory budget") && warnings.contains("now 160M"),
        "{warnings}"
    );
    assert!(capped["mesh_elements"].as_u64() < free["mesh_elements"].as_u64(), "{capped} against {free}");
}

#[test]
fn time_limits_hold_for_every_method_and_stop_rule() {
    let dir = tempfile::tempdir().unwrap();
    let rules: [&[&str]; 6] = [
        &["--method", "hybrid"],
        &["--method", "dept"],
        &["--method", "ddl+idept"],
        &["--method", "ddl+shr"],
        &["--stop", "energy", "--target-error", "0.000001"],
        &["--stop", "perceptual", "--stop-threshold", "0.000001"],
    ];
    let mut runs: Vec<(&str, f64, &[&str])> = Vec::new();
    for limit in [2.0, 8.0] {
        runs.extend(rules.iter().map(|r| ("cornell-box.gltf", limit, *r)));
    }
    runs.extend(rules[..4].iter().map(|r| ("point-room.gltf", 2.0, *r)));
    // All at once: each run is judged against its own steps, however the machine is shared.
    std::thread::scope(|threads| {
        for (k, &(scene, limit, flags)) in runs.iter().enumerate() {
            let (scene, out) = (bundled(scene), dir.path().join(format!("t{k}.exr")));
            threads.spawn(move || {
                let seconds = limit.to_string();
                // 64 pixels across, so that the perceptual rule does not end a run before its limit.
                let mut args = vec!["render", arg(&scene), "-o", arg(&out), "--width", "64", "--spp", "1", "--json"];
                args.extend(["--time-limit", &seconds]);
                args.extend(flags);
                let o = jnd(&args);
                assert!(o.status.success(), "{flags:?}: {}", stderr(&o));
                let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
                let (spent, step) =
                    (j["photon_seconds"].as_f64().unwrap(), j["longest_step_seconds"].as_f64().unwrap());
                // The simulation's own time ends within 5 % and one step of the limit, either side.
                let what = format!("{} {flags:?} at {limit} s", scene.display());
                assert!((spent - limit).abs() <= 0.05 * limit + step, "{what}: {spent} s, longest step {step} s");
                assert_eq!(j["stop_reason"], "time", "{what}");
                // Far from converged is said.
                let far = j["indirect_relative_error"].as_f64().is_none_or(|e| e > 0.1);
                assert_eq!(stderr(&o).contains("far from converged"), far, "{what}: {}", stderr(&o));
            });
        }
    });
}

#[test]
fn a_sensor_outside_the_scene_is_warned_of() {
    let dir = tempfile::tempdir().unwrap();
    let points = dir.path().join("p.csv");
    std::fs::write(&points, "x,y,z,nx,ny,nz\n0.28,0.2,0.28,0,1,0\n50,50,50,0,1,0\n").unwrap();
    let out = dir.path().join("o.csv");
    let o = jnd(&[
        "lux",
        arg(&bundled("cornell-box.gltf")),
        "--points",
        arg(&points),
        "-o",
        arg(&out),
        "--photons",
        "65536",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("1 sensor(s) lie outside the scene (the first, number 2"), "{e}");
}

#[test]
fn the_crate_readme_names_every_subcommand() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let help = String::from_utf8(jnd(&["--help"]).stdout).unwrap();
    let commands: Vec<&str> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert_eq!(commands.len(), 10, "{help}");
    for c in commands {
        assert!(readme.contains(&format!("`jnd {c}`")), "crates/jnd-cli/README.md does not name `jnd {c}`");
    }
}
