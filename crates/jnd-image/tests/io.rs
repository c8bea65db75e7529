//! File-level behaviour of jnd-image: EXR layers, PNG decoding, and bad input.

use std::path::{Path, PathBuf};

use jnd_image::*;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Deterministic values covering tiny, huge, negative and non-round floats.
fn awkward(i: usize) -> f32 {
    let h = (i as u32).wrapping_mul(2_654_435_761);
    f32::from_bits(0x3000_0000 + (h >> 4)) * if i.is_multiple_of(7) { -1.0 } else { 1.0 }
}

fn layers() -> Vec<Layer> {
    let (w, h) = (37, 23);
    let rgb =
        |seed: usize| RgbImage::from_fn(w, h, |x, y| std::array::from_fn(|c| awkward(seed + 3 * (y * w + x) + c)));
    vec![
        Layer::rgb("beauty", rgb(0)),
        Layer::rgb("direct", rgb(10_000)),
        Layer::rgb("indirect", rgb(20_000)),
        Layer::gray("probability", GrayImage::from_fn(w, h, |x, y| ((x * y) % 17) as f32 / 16.0)),
        Layer::gray("depth", GrayImage::from_fn(w, h, |x, y| awkward(40_000 + y * w + x).abs())),
    ]
}

#[test]
fn multi_layer_exr_round_trips_bit_exact() {
    let dir = tmp();
    let path = dir.path().join("layers.exr");
    let written = layers();
    write_exr(&path, &written).unwrap();
    let read = read_exr_layers(&path, &ReadLimits::default()).unwrap();
    assert_eq!(read.len(), written.len());
    for (a, b) in written.iter().zip(&read) {
        assert_eq!(a.name, b.name);
        let bits = |l: &Layer| match &l.pixels {
            LayerPixels::Rgb(i) => i.pixels().iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>(),
            LayerPixels::Gray(i) => i.pixels().iter().map(|v| v.to_bits()).collect(),
        };
        assert_eq!(bits(a), bits(b), "layer {}", a.name);
    }
}

#[test]
fn layers_are_listed_and_found_by_name() {
    let dir = tmp();
    let path = dir.path().join("layers.exr");
    write_exr(&path, &layers()).unwrap();
    let info = list_exr_layers(&path).unwrap();
    let names: Vec<_> = info.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["beauty", "direct", "indirect", "probability", "depth"]);
    assert_eq!((info[0].width, info[0].height), (37, 23));
    assert_eq!(info[0].channels, ["B", "G", "R"]);
    assert_eq!(info[3].channels, ["Y"]);
    assert_eq!(info[4].channels, ["Z"], "depth is Z, as compositing tools read it");

    let depth = read_exr_layer(&path, Some("depth"), &ReadLimits::default()).unwrap();
    assert_eq!(depth.pixels, layers()[4].pixels);
    let first = read_image(&path, &ReadLimits::default()).unwrap();
    assert_eq!(first.encoding, PixelEncoding::SceneLinear);
    let err = read_exr_layer(&path, Some("albedo"), &ReadLimits::default()).unwrap_err();
    assert!(matches!(err, ImageError::NoSuchLayer { .. }));
    assert!(err.to_string().contains("beauty, direct"), "{err}");
}

/// Mitsuba, pbrt-v4, Blender and Nuke write one part whose channels are dotted groups.
#[test]
fn dotted_channel_groups_in_one_part_are_read_as_layers() {
    use exr::prelude::*;
    let dir = tmp();
    let path = dir.path().join("mitsuba.exr");
    let (w, h) = (5, 3);
    let plane = |v: f32| FlatSamples::F32((0..w * h).map(|i| v + i as f32).collect());
    let names = ["R", "G", "B", "A", "albedo.R", "albedo.G", "albedo.B", "depth.Z", "normal.X", "normal.Y", "normal.Z"];
    let channels: Vec<AnyChannel<FlatSamples>> =
        names.iter().enumerate().map(|(k, n)| AnyChannel::new(*n, plane(100.0 * k as f32))).collect();
    let layer = exr::image::Layer::new(
        (w, h),
        LayerAttributes::default(),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    Image::from_layer(layer).write().to_file(&path).unwrap();
    let read = read_exr_layers(&path, &ReadLimits::default()).unwrap();
    let found: Vec<(&str, bool)> =
        read.iter().map(|l| (l.name.as_str(), matches!(l.pixels, LayerPixels::Rgb(_)))).collect();
    assert_eq!(
        found,
        [
            ("", true),
            ("A", false),
            ("albedo", true),
            ("depth", false),
            ("normal.X", false),
            ("normal.Y", false),
            ("normal.Z", false)
        ]
    );
    let LayerPixels::Rgb(albedo) = &read[2].pixels else { unreachable!() };
    assert_eq!(albedo[(1, 0)], [401.0, 501.0, 601.0]);
    let depth = read_exr_layer(&path, Some("depth"), &ReadLimits::default()).unwrap();
    assert_eq!(depth.pixels.to_gray()[(0, 1)], 705.0);
    let listed: Vec<String> = list_exr_layers(&path).unwrap().into_iter().map(|l| l.name).collect();
    assert_eq!(listed, read.iter().map(|l| l.name.clone()).collect::<Vec<_>>());
}

/// Depth misses are finite (tools cannot show +∞), and the header says what the values
/// mean and where they came from.
#[test]
fn headers_state_white_luminance_and_provenance_and_misses_are_finite() {
    use exr::prelude::Text;
    let dir = tmp();
    let path = dir.path().join("render.exr");
    let depth = GrayImage::from_fn(2, 1, |x, _| if x == 0 { 2.5 } else { f32::INFINITY });
    let provenance = [("seed", "7".to_string()), ("method", "ddl+shr → hybrid".to_string())];
    let layers = [Layer::rgb("beauty", RgbImage::new(2, 1, [1.0; 3])), Layer::gray("depth", depth)];
    write_exr_with_provenance(&path, &layers, "jnd 0.1.0", &provenance).unwrap();
    let read = read_exr_layer(&path, Some("depth"), &ReadLimits::default()).unwrap();
    assert_eq!(read.pixels.to_gray().pixels(), [2.5, MISS_DEPTH]);
    let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
    for header in &meta.headers {
        assert_eq!(header.own_attributes.white_luminance, Some(1.0));
        assert_eq!(header.own_attributes.software_name, Some(Text::from("jnd 0.1.0")));
        assert_eq!(header.own_attributes.comments, Some(Text::from("seed=7; method=ddl+shr ? hybrid")));
    }
}

#[test]
fn layers_of_different_sizes_are_refused() {
    let dir = tmp();
    let path = dir.path().join("bad.exr");
    let err =
        write_exr(&path, &[Layer::gray("a", GrayImage::new(4, 4, 0.0)), Layer::gray("b", GrayImage::new(4, 5, 0.0))])
            .unwrap_err();
    assert!(matches!(err, ImageError::BadLayers { .. }), "{err}");
    assert!(!path.exists());
}

fn write_test_png(path: &Path, w: usize, h: usize, code: u8) {
    write_png(path, &DisplayImage::new(w, h, [code; 3])).unwrap();
}

#[test]
fn png_code_values_decode_through_srgb_and_the_display_model() {
    let dir = tmp();
    let path = dir.path().join("grey.png");
    write_test_png(&path, 3, 2, 128);
    let img = read_image(&path, &ReadLimits::default()).unwrap();
    assert_eq!(img.encoding, PixelEncoding::DisplayLinear);
    assert!((img.rgb[(1, 1)][0] - 0.215_861).abs() < 1e-5);
    let d = DisplayModel::default();
    let l = img.luminance(&d)[(0, 0)];
    assert!((l - (0.5 + 99.5 * 0.215_861)).abs() < 1e-3, "{l}");
}

#[test]
fn display_images_read_as_luminance_agree_with_their_colour_reading_for_every_bit_depth() {
    let dir = tmp();
    let (w, h) = (7u32, 5u32);
    let code = |i: u32, scale: u32| (i.wrapping_mul(2_654_435_761) % scale) as u16;
    let files = [
        ("rgb8.png", image::ExtendedColorType::Rgb8),
        ("grey8.png", image::ExtendedColorType::L8),
        ("rgba8.png", image::ExtendedColorType::Rgba8),
        ("rgb16.png", image::ExtendedColorType::Rgb16),
        ("grey16.png", image::ExtendedColorType::L16),
    ];
    let d = DisplayModel::default();
    for (name, color) in files {
        let samples = (w * h) as usize * usize::from(color.channel_count());
        let bytes: Vec<u8> = if color.bits_per_pixel() / u16::from(color.channel_count()) == 16 {
            (0..samples as u32).flat_map(|i| code(i, 65536).to_ne_bytes()).collect()
        } else {
            (0..samples as u32).map(|i| code(i, 256) as u8).collect()
        };
        let path = dir.path().join(name);
        image::save_buffer(&path, &bytes, w, h, color).unwrap();
        let direct = read_luminance(&path, &ReadLimits::default(), &d).unwrap();
        let via_colour = read_image(&path, &ReadLimits::default()).unwrap().luminance(&d);
        assert_eq!(direct, via_colour, "{name}");
        // A grey pixel shows its code value through sRGB and the display, at full depth
        // (16-bit codes read as 8-bit would be off by up to 0.4 %).
        if name.starts_with("grey") {
            let max = if name == "grey16.png" { 65535.0 } else { 255.0 };
            let expected = d.luminance_of_linear(srgb_decode(f32::from(code(1, max as u32 + 1)) / max));
            assert!((direct[(1, 0)] / expected - 1.0).abs() < 1e-5, "{name}: {} vs {expected}", direct[(1, 0)]);
        }
    }
}

#[test]
fn radiance_hdr_is_read_in_candela_per_square_metre() {
    let dir = tmp();
    let path = dir.path().join("flat.hdr");
    // RGBE (128, 128, 128, 129) = 0.5 · 2^(129−128) = 1.0 W/sr/m², EXPOSURE=2 halves it.
    let mut bytes = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\nEXPOSURE=2\n\n-Y 1 +X 2\n".to_vec();
    bytes.extend_from_slice(&[128, 128, 128, 129, 128, 128, 128, 129]);
    std::fs::write(&path, bytes).unwrap();
    let img = read_image(&path, &ReadLimits::default()).unwrap();
    assert_eq!((img.rgb.width(), img.rgb.height()), (2, 1));
    assert!((img.rgb[(1, 0)][1] - RADIANCE_EFFICACY / 2.0).abs() < 1e-3, "{:?}", img.rgb[(1, 0)]);
}

fn expect_err(path: &Path) -> ImageError {
    let err = read_image(path, &ReadLimits::default()).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains(&path.display().to_string()), "message does not name the file: {msg}");
    err
}

#[test]
fn missing_and_empty_files() {
    let dir = tmp();
    assert!(matches!(expect_err(&dir.path().join("nope.exr")), ImageError::Read { .. }));
    let empty = dir.path().join("empty.exr");
    std::fs::write(&empty, b"").unwrap();
    assert!(matches!(expect_err(&empty), ImageError::Empty { .. }));
    let empty_png = dir.path().join("empty.png");
    std::fs::write(&empty_png, b"").unwrap();
    assert!(matches!(expect_err(&empty_png), ImageError::Empty { .. }));
}

#[test]
fn truncated_exr_is_corrupt() {
    let dir = tmp();
    let path = dir.path().join("full.exr");
    write_exr(&path, &layers()[..1]).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.exr");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert!(matches!(expect_err(&cut), ImageError::Corrupt { .. }));
}

#[test]
fn png_renamed_exr_is_recognised() {
    let dir = tmp();
    let path = dir.path().join("photo.exr");
    write_test_png(&path, 4, 4, 10);
    let err = expect_err(&path);
    assert!(matches!(err, ImageError::WrongFormat { found: Some("a PNG"), .. }), "{err}");
    assert!(err.to_string().contains("looks like a PNG"));
}

/// Overwrites the four little-endian i32 of the box2i attribute `name`.
fn patch_box(bytes: &mut [u8], name: &str, values: [i32; 4]) {
    let key = format!("{name}\0box2i\0");
    let at = bytes.windows(key.len()).position(|w| w == key.as_bytes()).unwrap() + key.len() + 4;
    for (i, v) in values.iter().enumerate() {
        bytes[at + 4 * i..at + 4 * i + 4].copy_from_slice(&v.to_le_bytes());
    }
}

/// A 100 000 × 100 000 image as an EXR header.
fn huge_exr(path: &PathBuf) {
    write_exr(path, &[Layer::gray("big", GrayImage::new(2, 2, 1.0))]).unwrap();
    let mut bytes = std::fs::read(path).unwrap();
    patch_box(&mut bytes, "dataWindow", [0, 0, 99_999, 99_999]);
    patch_box(&mut bytes, "displayWindow", [0, 0, 99_999, 99_999]);
    std::fs::write(path, bytes).unwrap();
}

fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

/// A 100 000 × 100 000 image as a PNG header (IHDR patched, CRC recomputed).
fn huge_png(path: &PathBuf) {
    write_test_png(path, 2, 2, 0);
    let mut bytes = std::fs::read(path).unwrap();
    bytes[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    bytes[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    let crc = crc32(&bytes[12..29]);
    bytes[29..33].copy_from_slice(&crc.to_be_bytes());
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn headers_claiming_ten_gigapixels_are_refused_before_allocation() {
    let dir = tmp();
    let exr = dir.path().join("huge.exr");
    huge_exr(&exr);
    assert!(matches!(expect_err(&exr), ImageError::TooLarge { width: 100_000, height: 100_000, .. }));
    let png = dir.path().join("huge.png");
    huge_png(&png);
    assert!(matches!(expect_err(&png), ImageError::TooLarge { width: 100_000, height: 100_000, .. }));
}

#[test]
fn the_pixel_limit_is_configurable() {
    let dir = tmp();
    let path = dir.path().join("small.exr");
    write_exr(&path, &[Layer::gray("y", GrayImage::new(10, 10, 1.0))]).unwrap();
    let err = read_image(&path, &ReadLimits { max_pixels: 99, memory: None }).unwrap_err();
    assert!(matches!(err, ImageError::TooLarge { limit: 99, .. }));
    assert!(read_image(&path, &ReadLimits { max_pixels: 100, memory: None }).is_ok());
}

#[test]
fn nan_pixels_are_read_and_reported() {
    let dir = tmp();
    let path = dir.path().join("nan.exr");
    let mut img = RgbImage::new(5, 4, [1.0; 3]);
    img[(3, 1)] = [f32::NAN, 0.0, 0.0];
    img[(0, 2)] = [0.0, f32::INFINITY, 0.0];
    write_exr(&path, &[Layer::rgb("beauty", img)]).unwrap();
    let back = read_image(&path, &ReadLimits::default()).unwrap();
    let nf = back.rgb.non_finite().unwrap();
    assert_eq!((nf.nan_pixels, nf.infinite_pixels, nf.first), (1, 1, (3, 1)));
}

/// A process killed outright leaves its temporary file behind; the next write into the same
/// folder, of any target, removes it when its process no longer runs, and leaves a running
/// process's alone.
#[test]
fn the_next_write_removes_temporary_files_of_processes_that_are_gone() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("out.exr");
    // Linux process ids stay below 2²² (pid_max): 999999999 never runs.
    let stale = dir.path().join(".out.exr.999999999.a1B2c3.tmp");
    let own = dir.path().join(format!(".out.exr.{}.zzzzzz.tmp", std::process::id()));
    let other = dir.path().join(".other.exr.999999999.a1B2c3.tmp");
    for f in [&stale, &own, &other] {
        std::fs::write(f, b"partial").unwrap();
    }
    write_atomically(&target, |w| {
        std::io::Write::write_all(w, b"new").map_err(|e| ImageError::Write { path: target.clone(), source: e })
    })
    .unwrap();
    assert_eq!(std::fs::read(&target).unwrap(), b"new");
    assert_eq!(!stale.exists(), cfg!(target_os = "linux"), "the killed process's file");
    assert_eq!(!other.exists(), cfg!(target_os = "linux"), "the killed process's file of another target");
    assert!(own.exists(), "a running process's file");
}

/// A file of alpha and depth alone (another program's mask) holds no image: read as one, it
/// is refused with its layers named, not tone-mapped as if its alpha were luminance.
#[test]
fn an_exr_of_alpha_and_depth_alone_is_not_read_as_luminance() {
    use exr::prelude as x;
    use exr::prelude::WritableImage;
    let dir = tmp();
    let path = dir.path().join("mask.exr");
    let plane = |v: f32| x::FlatSamples::F32(vec![v; 16]);
    let channels = x::AnyChannels::sort(x::SmallVec::from_vec(vec![
        x::AnyChannel::new("A", plane(1.0)),
        x::AnyChannel::new("Z", plane(3.0)),
    ]));
    let layer = x::Layer::new((4, 4), x::LayerAttributes::default(), x::Encoding::UNCOMPRESSED, channels);
    x::Image::from_layer(layer).write().to_file(&path).unwrap();
    let message = read_image(&path, &ReadLimits::default()).unwrap_err().to_string();
    assert!(message.contains("no layer holds an image") && message.contains("A, Z"), "{message}");
    // Asked for by name, such a layer is still read.
    assert!(read_exr_layer(&path, Some("Z"), &ReadLimits::default()).is_ok());
}
