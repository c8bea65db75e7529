//! The fuzzers' corpora (`fuzz/corpus/TARGET`, the inputs libFuzzer kept for new coverage,
//! crashes fixed among them) replayed through the same readers as the fuzz targets, in
//! every test run: what once panicked, hung or blew up memory must now end in a value or an
//! error; and mutations of them, as a smoke run. The long coverage-guided runs are
//! `cargo fuzz run -s none TARGET` (`fuzz/README.md`).
#![cfg(jnd_workspace)]

use std::path::{Path, PathBuf};

use rand::RngExt;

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

/// The targets and the file name each reader is given.
const TARGETS: [&str; 7] = ["gltf", "glb", "exr", "image", "ies", "merl", "sensors"];

/// One input through `target`'s readers, as its fuzz target does; `dir` holds the
/// `scene.bin` a scene may name.
fn read_as(target: &str, bytes: &[u8], dir: &Path) {
    let scenes = jnd_scene::LoadOptions { allow_external_paths: false, max_texture_pixels: 1 << 20 };
    let limits = jnd_image::ReadLimits { max_pixels: 1 << 20, memory: None };
    match target {
        "gltf" | "glb" => {
            let path = staged(dir, if target == "gltf" { "scene.gltf" } else { "scene.glb" }, bytes);
            let _ = jnd_scene::Scene::load_with(&path, &scenes);
        }
        "exr" => {
            let path = staged(dir, "image.exr", bytes);
            let _ = jnd_image::read_exr_layers(&path, &limits);
            let _ = jnd_image::list_exr_layers(&path);
        }
        "image" => {
            let Some((&kind, rest)) = bytes.split_first() else { return };
            let path = staged(dir, ["image.png", "image.hdr", "image.jpg"][usize::from(kind % 3)], rest);
            let _ = jnd_image::read_image(&path, &limits);
        }
        "ies" => {
            let _ = jnd_scene::IesProfile::parse(&String::from_utf8_lossy(bytes));
        }
        "merl" => {
            let _ = jnd_scene::MerlBrdf::from_bytes(bytes);
        }
        "sensors" => {
            if let Ok(table) = sensor_table::SensorTable::read(bytes) {
                let blank = jnd_lighting::SensorEstimate { reading: jnd_lighting::Reading::default(), lux_error: 0.0 };
                let written = table.write_estimates(&vec![blank; table.sensors.len()]);
                let again = sensor_table::SensorTable::read(written.as_slice()).expect("jnd reads its own output");
                assert_eq!(again.sensors.len(), table.sensors.len());
            }
        }
        _ => unreachable!("no target {target}"),
    }
}

fn stage_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.bin"), [0u8; 1024]).unwrap();
    dir
}

#[test]
fn every_corpus_input_ends_in_a_value_or_an_error() {
    let dir = stage_dir();
    let mut replayed = 0;
    for target in TARGETS {
        for file in corpus(target) {
            read_as(target, &std::fs::read(&file).unwrap(), dir.path());
            replayed += 1;
        }
    }
    assert!(replayed > 20, "{replayed} inputs");
}

/// Values that break length and count arithmetic.
const EDGES: [u32; 8] = [0, 1, 11, 0x7f, 0xff, 0x7fff_ffff, 0x8000_0000, u32::MAX];

/// One random change of the kinds libFuzzer makes: a bit flipped, a byte or a
/// little-endian word set to an edge value, a digit run made huge, a cut, or a slice copied
/// elsewhere.
fn mutate(bytes: &mut Vec<u8>, rng: &mut rand_pcg::Pcg64Mcg) {
    if bytes.is_empty() {
        bytes.push(rng.random());
        return;
    }
    // Headers, where lengths and counts live, are at the start: one change in four lands
    // in the first 32 bytes.
    let reach = if rng.random_range(0..4) == 0 { bytes.len().min(32) } else { bytes.len() };
    let at = rng.random_range(0..reach);
    match rng.random_range(0..6) {
        0 => bytes[at] ^= 1 << rng.random_range(0..8),
        1 => bytes[at] = EDGES[rng.random_range(0..EDGES.len())] as u8,
        2 => {
            let word = EDGES[rng.random_range(0..EDGES.len())].to_le_bytes();
            for (k, b) in word.iter().enumerate() {
                if let Some(slot) = bytes.get_mut(at + k) {
                    *slot = *b;
                }
            }
        }
        3 => {
            if let Some(start) = bytes[at..].iter().position(u8::is_ascii_digit).map(|p| at + p) {
                let end = bytes[start..].iter().position(|b| !b.is_ascii_digit()).map_or(bytes.len(), |p| start + p);
                bytes.splice(start..end, *b"99999999999");
            }
        }
        4 => bytes.truncate(at),
        _ => {
            let len = rng.random_range(1..=64.min(bytes.len() - at));
            let slice = bytes[at..at + len].to_vec();
            let to = rng.random_range(0..=bytes.len());
            bytes.splice(to..to, slice);
        }
    }
}

/// A smoke run of every target in every test run, standing in for the fuzzers themselves,
/// which CI has no time to build: corpus inputs changed one to three times each, by a
/// seeded stream per target (a failure reproduces), must end in a value or an error.
#[test]
fn mutated_corpus_inputs_end_in_a_value_or_an_error() {
    use rand::SeedableRng;
    let dir = stage_dir();
    for (stream, target) in TARGETS.iter().enumerate() {
        let files = corpus(target);
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0x6a6e_6400 + stream as u64);
        for _ in 0..1000 {
            let mut bytes = std::fs::read(&files[rng.random_range(0..files.len())]).unwrap();
            for _ in 0..rng.random_range(1..=3) {
                mutate(&mut bytes, &mut rng);
            }
            read_as(target, &bytes, dir.path());
        }
    }
}
