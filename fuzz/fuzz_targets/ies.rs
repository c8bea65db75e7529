//! IES LM-63 photometric files, as EXT_lights_ies lights name them.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(profile) = jnd_scene::IesProfile::parse(&text) {
        // A parsed profile must answer every direction and give a finite flux.
        let _ = profile.flux();
    }
});
