//! PNG, Radiance HDR and JPEG files; the first byte chooses the extension the file is named
//! with (the reader checks the content against it).
#![no_main]

#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&kind, bytes)) = data.split_first() else { return };
    let name = ["image.png", "image.hdr", "image.jpg"][usize::from(kind % 3)];
    let path = common::as_file(name, bytes);
    let limits = jnd_image::ReadLimits { max_pixels: common::MAX_PIXELS };
    let _ = jnd_image::read_image(&path, &limits);
});
