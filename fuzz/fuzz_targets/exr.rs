//! OpenEXR files, by layer as `jnd info` and `jnd vdp` read them.
#![no_main]

#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = common::as_file("image.exr", data);
    let limits = jnd_image::ReadLimits { max_pixels: common::MAX_PIXELS };
    let _ = jnd_image::read_exr_layers(&path, &limits);
    let _ = jnd_image::list_exr_layers(&path);
});
