//! Reading images: the format is named by the extension and confirmed by the content.
//!
//! - `.exr`: absolute luminance (cd/m²) in linear RGB, the first layer or a named one.
//! - `.hdr` (Radiance RGBE): the file stores radiance in W·sr⁻¹·m⁻² divided by its
//!   `EXPOSURE`; jnd converts to cd/m² with Radiance's luminous efficacy of 179 lm/W.
//! - `.png`, `.jpg`, `.jpeg`: 8- or 16-bit code values, sRGB-decoded to linear display
//!   values in [0, 1]. They become luminance only through a [`DisplayModel`].
//!
//! A file whose bytes are another format than its extension says is refused with both
//! names, so a PNG renamed `.exr` is reported as such. Sizes declared by a header are
//! checked against [`ReadLimits`] before any pixel buffer is allocated.

use std::io::Cursor;
use std::path::Path;

use image::ImageDecoder;

use crate::{DisplayModel, GrayImage, Image, ImageError, Result, RgbImage, srgb_decode};

/// Radiance's standard luminous efficacy for its RGB radiance (lm/W): `L = 179 · Y`.
pub const RADIANCE_EFFICACY: f32 = 179.0;

/// Limits a reader enforces before allocating.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// The largest number of pixels (summed over EXR parts) a file may declare.
    pub max_pixels: u64,
    /// The memory the image may take, decoded and then processed; `None` for no limit.
    pub memory: Option<MemoryLimit>,
}

/// A memory budget for reading an image and working on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryLimit {
    /// Bytes the reader and its caller may hold.
    pub budget: u64,
    /// Bytes the caller holds per pixel of the image once read (a metric's buffers), besides
    /// the decoder's.
    pub bytes_per_pixel: u64,
}

impl Default for ReadLimits {
    /// 2²⁸ pixels (a 16k × 16k image), no memory limit.
    fn default() -> Self {
        Self { max_pixels: 1 << 28, memory: None }
    }
}

/// Bytes a decoder holds per sample while it reads (the file's codes and their 32-bit
/// linear values), a little generously.
const DECODE_BYTES_PER_SAMPLE: u64 = 6;

impl ReadLimits {
    /// No limit (for header-only queries).
    pub fn unlimited() -> Self {
        Self { max_pixels: u64::MAX, memory: None }
    }

    /// Checks a declared size of `width` × `height` pixels of `samples` samples each.
    pub(crate) fn check(&self, path: &Path, width: u64, height: u64, samples: u64) -> Result<()> {
        let pixels = width.saturating_mul(height);
        if pixels > self.max_pixels {
            return Err(ImageError::TooLarge { path: path.to_path_buf(), width, height, limit: self.max_pixels });
        }
        if let Some(m) = self.memory {
            let estimate = pixels.saturating_mul(samples.saturating_mul(DECODE_BYTES_PER_SAMPLE) + m.bytes_per_pixel);
            if estimate > m.budget {
                return Err(ImageError::OverMemory {
                    path: path.to_path_buf(),
                    width,
                    height,
                    estimate,
                    budget: m.budget,
                });
            }
        }
        Ok(())
    }
}

/// `bytes` for a person: `512 B`, `3.4 MB`, `27.0 GB` (powers of 1000).
pub fn human_bytes(bytes: u64) -> String {
    let b = bytes as f64;
    match bytes {
        0..1_000 => format!("{bytes} B"),
        1_000..1_000_000 => format!("{:.1} kB", b / 1e3),
        1_000_000..1_000_000_000 => format!("{:.1} MB", b / 1e6),
        1_000_000_000..1_000_000_000_000 => format!("{:.1} GB", b / 1e9),
        _ => format!("{:.1} TB", b / 1e12),
    }
}

/// The image file formats jnd reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// OpenEXR.
    Exr,
    /// Radiance RGBE (`.hdr`).
    RadianceHdr,
    /// PNG.
    Png,
    /// JPEG.
    Jpeg,
}

impl Format {
    /// The format's name: `OpenEXR`, `Radiance HDR`, `PNG`, `JPEG`.
    pub fn label(self) -> &'static str {
        self.name().split_once(' ').map_or("", |(_, label)| label)
    }

    /// The format's name with its article, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Self::Exr => "an OpenEXR",
            Self::RadianceHdr => "a Radiance HDR",
            Self::Png => "a PNG",
            Self::Jpeg => "a JPEG",
        }
    }

    /// The format an extension names (case-insensitive).
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "exr" => Some(Self::Exr),
            "hdr" | "pic" => Some(Self::RadianceHdr),
            "png" => Some(Self::Png),
            "jpg" | "jpeg" => Some(Self::Jpeg),
            _ => None,
        }
    }
}

/// The format the first bytes belong to.
pub(crate) fn sniff(bytes: &[u8]) -> Option<Format> {
    if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        Some(Format::Exr)
    } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some(Format::Png)
    } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        Some(Format::Jpeg)
    } else if bytes.starts_with(b"#?") {
        Some(Format::RadianceHdr)
    } else {
        None
    }
}

pub(crate) fn read_file_bytes(path: &Path) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).map_err(|source| ImageError::Read { path: path.to_path_buf(), source })?;
    if bytes.is_empty() {
        return Err(ImageError::Empty { path: path.to_path_buf() });
    }
    Ok(bytes)
}

/// What the pixel values of a decoded image mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelEncoding {
    /// Absolute linear RGB in cd/m² (EXR, Radiance HDR).
    SceneLinear,
    /// Linear display values in [0, 1] after sRGB decoding (PNG, JPEG).
    DisplayLinear,
}

/// A decoded image and the meaning of its values.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedImage {
    /// Linear RGB.
    pub rgb: RgbImage,
    /// Units of `rgb`.
    pub encoding: PixelEncoding,
    /// The file's format.
    pub format: Format,
}

impl DecodedImage {
    /// Luminance in cd/m²: EXR/HDR values as they are, display-referred values through
    /// `display` (`L = L_black + (L_peak − L_black) · Y_linear`).
    pub fn luminance(&self, display: &DisplayModel) -> GrayImage {
        match self.encoding {
            PixelEncoding::SceneLinear => self.rgb.luminance(),
            PixelEncoding::DisplayLinear => self.rgb.map(|p| display.luminance_of_linear(crate::luminance(p))),
        }
    }
}

/// Reads an image (for EXR, its first layer).
pub fn read_image(path: &Path, limits: &ReadLimits) -> Result<DecodedImage> {
    read_image_layer(path, None, limits)
}

/// Reads an image as the luminance it stands for (cd/m²): PNG and JPEG through `display`,
/// decoded straight to luminance with no colour image in between (what a metric that needs
/// only luminance reads); EXR (its first layer) and Radiance HDR as stored.
pub fn read_luminance(path: &Path, limits: &ReadLimits, display: &DisplayModel) -> Result<GrayImage> {
    match Format::from_path(path) {
        Some(format @ (Format::Png | Format::Jpeg)) => {
            let bytes = read_file_of_format(path, format)?;
            let img = decode_display_codes(path, &bytes, format, limits)?;
            Ok(display_linear(img, |rgb| display.luminance_of_linear(crate::luminance(rgb))))
        }
        _ => Ok(read_image(path, limits)?.luminance(display)),
    }
}

/// Reads an image; for EXR the layer named `layer` (the first when `None`).
pub fn read_image_layer(path: &Path, layer: Option<&str>, limits: &ReadLimits) -> Result<DecodedImage> {
    let format = Format::from_path(path).ok_or_else(|| ImageError::UnknownExtension { path: path.to_path_buf() })?;
    if format == Format::Exr {
        let layer = crate::read_exr_layer(path, layer, limits)?;
        return Ok(DecodedImage { rgb: layer.pixels.to_rgb(), encoding: PixelEncoding::SceneLinear, format });
    }
    let bytes = read_file_of_format(path, format)?;
    match format {
        Format::Png | Format::Jpeg => {
            let img = decode_display_codes(path, &bytes, format, limits)?;
            Ok(DecodedImage { rgb: display_linear(img, |rgb| rgb), encoding: PixelEncoding::DisplayLinear, format })
        }
        Format::RadianceHdr => {
            let corrupt = |e: image::ImageError| ImageError::Corrupt {
                path: path.to_path_buf(),
                format: "Radiance HDR",
                source: Box::new(e),
            };
            let dec = image::codecs::hdr::HdrDecoder::new(Cursor::new(&bytes)).map_err(corrupt)?;
            let exposure = dec.metadata().exposure.filter(|e| e.is_finite() && *e > 0.0).unwrap_or(1.0);
            let scale = RADIANCE_EFFICACY / exposure;
            let raw = decode_raw(path, dec, limits, "Radiance HDR")?;
            Ok(DecodedImage { rgb: raw.map(|p| p.map(|c| c * scale)), encoding: PixelEncoding::SceneLinear, format })
        }
        Format::Exr => unreachable!("EXR is read above"),
    }
}

/// The bytes of `path`, refused when they are not of `format`.
fn read_file_of_format(path: &Path, format: Format) -> Result<Vec<u8>> {
    let bytes = read_file_bytes(path)?;
    let found = sniff(&bytes);
    if found != Some(format) {
        return Err(ImageError::WrongFormat {
            path: path.to_path_buf(),
            expected: format.name(),
            found: found.map(Format::name),
        });
    }
    Ok(bytes)
}

/// The code values of a PNG or JPEG, its size checked against `limits` first.
fn decode_display_codes(path: &Path, bytes: &[u8], format: Format, limits: &ReadLimits) -> Result<image::DynamicImage> {
    let corrupt = |e: image::ImageError| ImageError::Corrupt {
        path: path.to_path_buf(),
        format: format.label(),
        source: Box::new(e),
    };
    let checked = |dec: Box<dyn ImageDecoder + '_>| {
        let (w, h) = dec.dimensions();
        let samples = u64::from(dec.color_type().channel_count());
        limits.check(path, u64::from(w), u64::from(h), samples)?;
        image::DynamicImage::from_decoder(dec).map_err(corrupt)
    };
    match format {
        Format::Png => checked(Box::new(image::codecs::png::PngDecoder::new(Cursor::new(bytes)).map_err(corrupt)?)),
        _ => checked(Box::new(image::codecs::jpeg::JpegDecoder::new(Cursor::new(bytes)).map_err(corrupt)?)),
    }
}

/// Every pixel of a decoded PNG or JPEG as linear RGB, through `each`: 8- and 16-bit code
/// values are decoded by a table of the sRGB curve (no `powf` per sample).
fn display_linear<P: Copy>(img: image::DynamicImage, each: impl Fn([f32; 3]) -> P) -> Image<P> {
    fn through<T: Copy + Into<usize>, P>(samples: &[T], table: &[f32], each: impl Fn([f32; 3]) -> P) -> Vec<P> {
        samples.chunks_exact(3).map(|p| each([table[p[0].into()], table[p[1].into()], table[p[2].into()]])).collect()
    }
    let (w, h) = (img.width() as usize, img.height() as usize);
    let pixels = match code_bits(&img) {
        8 => through(img.into_rgb8().as_raw(), &srgb_decode_table(256), each),
        16 => through(img.into_rgb16().as_raw(), &srgb_decode_table(65536), each),
        _ => img.into_rgb32f().pixels().map(|p| each(p.0.map(srgb_decode))).collect(),
    };
    Image::from_pixels(w, h, pixels).expect("the decoder returns width × height pixels")
}

/// Bits per code value of a decoded display image: 8, 16, or 32 for float.
fn code_bits(img: &image::DynamicImage) -> u16 {
    8 * u16::from(img.color().bytes_per_pixel() / img.color().channel_count())
}

/// sRGB decoding of every code value of `levels` (256 or 65536), the transfer function
/// evaluated once per image instead of once per sample.
pub fn srgb_decode_table(levels: usize) -> Vec<f32> {
    (0..levels).map(|i| srgb_decode(i as f32 / (levels - 1) as f32)).collect()
}

/// Decodes to linear RGB f32 without any transfer function.
fn decode_raw(path: &Path, dec: impl ImageDecoder, limits: &ReadLimits, format: &'static str) -> Result<RgbImage> {
    let (w, h) = dec.dimensions();
    limits.check(path, u64::from(w), u64::from(h), 3)?;
    let img = image::DynamicImage::from_decoder(dec)
        .map_err(|e| ImageError::Corrupt { path: path.to_path_buf(), format, source: Box::new(e) })?
        .into_rgb32f();
    let px = img.pixels().map(|p| p.0).collect();
    Ok(Image::from_pixels(w as usize, h as usize, px).expect("the decoder returns width × height pixels"))
}

/// Writes an 8-bit sRGB PNG, atomically.
pub fn write_png(path: &Path, image: &crate::DisplayImage) -> Result<()> {
    crate::write_atomically(path, |w| encode_png(w, image, path))
}

/// Encodes an 8-bit sRGB PNG into `out` (standard output, a buffer); errors name `path`.
pub fn encode_png(out: &mut impl std::io::Write, image: &crate::DisplayImage, path: &Path) -> Result<()> {
    use image::ImageEncoder;
    let bytes: Vec<u8> = image.pixels().iter().flatten().copied().collect();
    image::codecs::png::PngEncoder::new(out)
        .write_image(&bytes, image.width() as u32, image.height() as u32, image::ExtendedColorType::Rgb8)
        .map_err(|e| match e {
            image::ImageError::IoError(source) => ImageError::Write { path: path.to_path_buf(), source },
            other => ImageError::Corrupt { path: path.to_path_buf(), format: "PNG", source: Box::new(other) },
        })
}
