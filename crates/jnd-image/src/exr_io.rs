//! OpenEXR with named layers (multi-part files), f32 samples, lossless ZIP compression.
//!
//! A layer is either RGB (channels `R`, `G`, `B`) or a single channel (written as `Y`,
//! read whatever its name). jnd's renderers write `beauty`, `direct`, `indirect`, `depth`
//! and `object_id` side by side; the VDP writes `probability` beside the two inputs.
//! Samples are written as f32, so a round trip is bit-exact.

use std::io::Cursor;
use std::path::Path;

use exr::prelude as x;
use exr::prelude::{ReadChannels, ReadLayers, WritableImage};

use crate::read::{Format, read_file_bytes, sniff};
use crate::{GrayImage, Image, ImageError, ReadLimits, Result, RgbImage};

/// The pixels of one EXR layer.
#[derive(Debug, Clone, PartialEq)]
pub enum LayerPixels {
    /// Three channels R, G, B.
    Rgb(RgbImage),
    /// One channel.
    Gray(GrayImage),
}

impl LayerPixels {
    /// Width in pixels.
    pub fn width(&self) -> usize {
        match self {
            Self::Rgb(i) => i.width(),
            Self::Gray(i) => i.width(),
        }
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        match self {
            Self::Rgb(i) => i.height(),
            Self::Gray(i) => i.height(),
        }
    }

    /// The layer as RGB (a single channel is replicated).
    pub fn to_rgb(&self) -> RgbImage {
        match self {
            Self::Rgb(i) => i.clone(),
            Self::Gray(i) => i.map(|v| [v, v, v]),
        }
    }

    /// The layer as one channel: luminance of RGB, or the channel itself.
    pub fn to_gray(&self) -> GrayImage {
        match self {
            Self::Rgb(i) => i.luminance(),
            Self::Gray(i) => i.clone(),
        }
    }
}

/// A named layer of an EXR file.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// The layer name (`beauty`, `probability`, ...).
    pub name: String,
    /// Its pixels.
    pub pixels: LayerPixels,
}

impl Layer {
    /// An RGB layer.
    pub fn rgb(name: impl Into<String>, image: RgbImage) -> Self {
        Self { name: name.into(), pixels: LayerPixels::Rgb(image) }
    }

    /// A single-channel layer.
    pub fn gray(name: impl Into<String>, image: GrayImage) -> Self {
        Self { name: name.into(), pixels: LayerPixels::Gray(image) }
    }
}

/// What the header says about a layer, without reading its pixels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LayerInfo {
    /// Layer name; an unnamed single-part file's layer is reported as `""`.
    pub name: String,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Channel names as stored (sorted, as EXR stores them).
    pub channels: Vec<String>,
}

/// Writes `layers` into one EXR file at `path`, atomically.
///
/// All layers must have the same size and distinct, non-empty names.
pub fn write_exr(path: &Path, layers: &[Layer]) -> Result<()> {
    let bad = |reason: String| ImageError::BadLayers { path: path.to_path_buf(), reason };
    let Some(first) = layers.first() else { return Err(bad("no layers to write".into())) };
    let (w, h) = (first.pixels.width(), first.pixels.height());
    if w == 0 || h == 0 {
        return Err(bad(format!("layer {:?} is empty ({w}×{h})", first.name)));
    }
    for (i, l) in layers.iter().enumerate() {
        if l.name.is_empty() {
            return Err(bad(format!("layer {i} has no name")));
        }
        if layers[..i].iter().any(|o| o.name == l.name) {
            return Err(bad(format!("two layers are named {:?}", l.name)));
        }
        if (l.pixels.width(), l.pixels.height()) != (w, h) {
            return Err(bad(format!(
                "layer {:?} is {}×{}, the first layer {w}×{h}",
                l.name,
                l.pixels.width(),
                l.pixels.height()
            )));
        }
    }
    let exr_layers: Vec<x::Layer<x::AnyChannels<x::FlatSamples>>> = layers
        .iter()
        .map(|l| {
            let channels = match &l.pixels {
                LayerPixels::Rgb(img) => {
                    let plane = |c: usize| x::FlatSamples::F32(img.pixels().iter().map(|p| p[c]).collect());
                    x::SmallVec::from_vec(vec![
                        x::AnyChannel::new("R", plane(0)),
                        x::AnyChannel::new("G", plane(1)),
                        x::AnyChannel::new("B", plane(2)),
                    ])
                }
                LayerPixels::Gray(img) => {
                    x::SmallVec::from_vec(vec![x::AnyChannel::new("Y", x::FlatSamples::F32(img.pixels().to_vec()))])
                }
            };
            x::Layer::new(
                (w, h),
                x::LayerAttributes::named(l.name.as_str()),
                x::Encoding::SMALL_LOSSLESS,
                x::AnyChannels::sort(channels),
            )
        })
        .collect();
    let image = x::Image::from_layers(x::ImageAttributes::new(x::IntegerBounds::from_dimensions((w, h))), exr_layers);
    crate::write_atomically(path, |file| {
        image.write().to_buffered(file).map_err(|e| match e {
            x::Error::Io(source) => ImageError::Write { path: path.to_path_buf(), source },
            other => ImageError::Corrupt { path: path.to_path_buf(), format: "OpenEXR", source: Box::new(other) },
        })
    })
}

fn corrupt(path: &Path, e: impl std::error::Error + Send + Sync + 'static) -> ImageError {
    ImageError::Corrupt { path: path.to_path_buf(), format: "OpenEXR", source: Box::new(e) }
}

/// Reads the file's bytes, checks the magic number and the declared sizes against `limits`.
fn open_exr(path: &Path, limits: &ReadLimits) -> Result<(Vec<u8>, x::MetaData)> {
    let bytes = read_file_bytes(path)?;
    if sniff(&bytes) != Some(Format::Exr) {
        return Err(ImageError::WrongFormat {
            path: path.to_path_buf(),
            expected: "an OpenEXR",
            found: sniff(&bytes).map(Format::name),
        });
    }
    let meta = x::MetaData::read_from_buffered(Cursor::new(&bytes), false).map_err(|e| corrupt(path, e))?;
    let mut total: u64 = 0;
    for h in &meta.headers {
        let (w, hgt) = (h.layer_size.width() as u64, h.layer_size.height() as u64);
        total = total.saturating_add(w.saturating_mul(hgt));
        if total > limits.max_pixels {
            return Err(ImageError::TooLarge {
                path: path.to_path_buf(),
                width: w,
                height: hgt,
                limit: limits.max_pixels,
            });
        }
    }
    Ok((bytes, meta))
}

fn layer_name(h: &exr::meta::header::Header) -> String {
    h.own_attributes.layer_name.as_ref().map(ToString::to_string).unwrap_or_default()
}

/// The layers of an EXR file, from its header only.
pub fn list_exr_layers(path: &Path) -> Result<Vec<LayerInfo>> {
    let (_, meta) = open_exr(path, &ReadLimits::unlimited())?;
    Ok(meta
        .headers
        .iter()
        .map(|h| LayerInfo {
            name: layer_name(h),
            width: h.layer_size.width(),
            height: h.layer_size.height(),
            channels: h.channels.list.iter().map(|c| c.name.to_string()).collect(),
        })
        .collect())
}

/// Reads every layer of an EXR file.
pub fn read_exr_layers(path: &Path, limits: &ReadLimits) -> Result<Vec<Layer>> {
    let (bytes, _) = open_exr(path, limits)?;
    let image = x::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| corrupt(path, e))?;
    image
        .layer_data
        .iter()
        .map(|layer| {
            let name = layer.attributes.layer_name.as_ref().map(ToString::to_string).unwrap_or_default();
            let (w, h) = (layer.size.width(), layer.size.height());
            let list = &layer.channel_data.list;
            let plane = |n: &str| {
                list.iter()
                    .find(|c| c.name.to_string() == n)
                    .map(|c| c.sample_data.values_as_f32().collect::<Vec<f32>>())
            };
            let pixels = match (plane("R"), plane("G"), plane("B")) {
                (Some(r), Some(g), Some(b)) => {
                    let px = r.iter().zip(&g).zip(&b).map(|((&r, &g), &b)| [r, g, b]).collect();
                    LayerPixels::Rgb(Image::from_pixels(w, h, px).map_err(|e| corrupt(path, e))?)
                }
                _ if list.len() == 1 => {
                    let px = list[0].sample_data.values_as_f32().collect();
                    LayerPixels::Gray(Image::from_pixels(w, h, px).map_err(|e| corrupt(path, e))?)
                }
                _ => {
                    return Err(ImageError::UnsupportedChannels {
                        path: path.to_path_buf(),
                        layer: name,
                        channels: list.iter().map(|c| c.name.to_string()).collect(),
                    });
                }
            };
            Ok(Layer { name, pixels })
        })
        .collect()
}

/// Reads one layer: the one named `name`, or the first when `name` is `None`.
pub fn read_exr_layer(path: &Path, name: Option<&str>, limits: &ReadLimits) -> Result<Layer> {
    let mut layers = read_exr_layers(path, limits)?;
    let index = match name {
        None => 0,
        Some(n) => layers.iter().position(|l| l.name == n).ok_or_else(|| ImageError::NoSuchLayer {
            path: path.to_path_buf(),
            name: n.to_string(),
            available: layers.iter().map(|l| l.name.clone()).collect(),
        })?,
    };
    Ok(layers.swap_remove(index))
}
