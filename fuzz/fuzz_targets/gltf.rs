//! A scene read as `jnd render` reads it: any bytes must give a scene or an error.
#![no_main]

#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = common::as_file("scene.gltf", data);
    let options = jnd_scene::LoadOptions { allow_external_paths: false, max_texture_pixels: common::MAX_PIXELS };
    let _ = jnd_scene::Scene::load_with(&path, &options);
});
