//! MERL measured BRDF files (`.binary`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = jnd_scene::MerlBrdf::from_bytes(data);
});
