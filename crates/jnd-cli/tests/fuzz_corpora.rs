//! The fuzzers' corpora (`fuzz/corpus/TARGET`, the inputs libFuzzer kept for new coverage,
//! crashes fixed among them) replayed through the same readers as the fuzz targets, in
//! every test run: what once panicked, hung or blew up memory must now end in a value or an
//! error. The long coverage-guided runs are `cargo fuzz run -s none TARGET` (`fuzz/README.md`).
#![cfg(jnd_workspace)]

use std::path::{Path, PathBuf};

#[allow(dead_code)]
#[path = "../src/sensor_table.rs"]
mod sensor_table;

fn corpus(target: &str) -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{}: an empty corpus", dir.display());
    files
}

/// Copies `input` into `dir` as `name` (the readers check extensions), beside the buffer
/// file the fuzz targets provide.
fn staged(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn every_corpus_input_ends_in_a_value_or_an_error() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.bin"), [0u8; 1024]).unwrap();
    let scenes = jnd_scene::LoadOptions { allow_external_paths: false, max_texture_pixels: 1 << 20 };
    let limits = jnd_image::ReadLimits { max_pixels: 1 << 20 };
    let mut replayed = 0;
    for (target, name) in [("gltf", "scene.gltf"), ("glb", "scene.glb")] {
        for file in corpus(target) {
            let path = staged(dir.path(), name, &std::fs::read(&file).unwrap());
            let _ = jnd_scene::Scene::load_with(&path, &scenes);
            replayed += 1;
        }
    }
    for file in corpus("exr") {
        let path = staged(dir.path(), "image.exr", &std::fs::read(&file).unwrap());
        let _ = jnd_image::read_exr_layers(&path, &limits);
        let _ = jnd_image::list_exr_layers(&path);
        replayed += 1;
    }
    for file in corpus("image") {
        let bytes = std::fs::read(&file).unwrap();
        let Some((&kind, rest)) = bytes.split_first() else { continue };
        let path = staged(dir.path(), ["image.png", "image.hdr", "image.jpg"][usize::from(kind % 3)], rest);
        let _ = jnd_image::read_image(&path, &limits);
        replayed += 1;
    }
    for file in corpus("ies") {
        let _ = jnd_scene::IesProfile::parse(&String::from_utf8_lossy(&std::fs::read(&file).unwrap()));
        replayed += 1;
    }
    for file in corpus("merl") {
        let _ = jnd_scene::MerlBrdf::from_bytes(&std::fs::read(&file).unwrap());
        replayed += 1;
    }
    for file in corpus("sensors") {
        if let Ok(table) = sensor_table::SensorTable::read(std::fs::read(&file).unwrap().as_slice()) {
            let written = table.write_readings(&vec![jnd_lighting::Reading::default(); table.sensors.len()]);
            let again = sensor_table::SensorTable::read(written.as_slice()).expect("jnd reads its own output");
            assert_eq!(again.sensors.len(), table.sensors.len(), "{}", file.display());
        }
        replayed += 1;
    }
    assert!(replayed > 20, "{replayed} inputs");
}
