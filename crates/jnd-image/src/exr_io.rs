//! OpenEXR with named layers, f32 samples, lossless ZIP compression.
//!
//! A layer is either RGB (channels `R`, `G`, `B`) or a single channel. jnd writes one part
//! per layer (`beauty`, `direct`, `indirect`, `depth`, `object_id`…; the VDP's
//! `probability` beside the two inputs); a single channel is `Y`, except depth, which is `Z`
//! as compositing tools expect it, with rays that hit nothing at [`MISS_DEPTH`] rather than
//! +∞ (which no tool can display). Every part states `whiteLuminance` = 1: the values are
//! cd/m². Samples are written as f32, so a round trip is bit-exact.
//!
//! Files other tools write are read by layer too: Mitsuba, pbrt-v4, Blender and Nuke put
//! several layers in one part as dotted channel groups (`albedo.R`, `depth.Z`,
//! `ViewLayer.Combined.R`). A layer is a part's name joined with a channel's prefix before
//! its last dot; within it `R`, `G`, `B` make the colour and every other channel is a
//! single-channel layer of its own (`depth.Z` alone is `depth`; `A` beside `R,G,B` in an
//! unnamed part is `A`).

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

/// The depth written for a ray that hit nothing (m), as Blender writes its background.
pub const MISS_DEPTH: f32 = 1e10;

/// Writes `layers` into one EXR file at `path`, atomically.
///
/// All layers must have the same size and distinct, non-empty names.
pub fn write_exr(path: &Path, layers: &[Layer]) -> Result<()> {
    write(path, layers, None)
}

/// [`write_exr`] with the render's provenance in the header: `software` (the program and
/// its version) and `comments`, the `key=value` pairs in the order given, joined by `; `
/// (one standard attribute, shown by `exrheader` and tev, and the same bytes every run).
/// Characters outside Latin-1, which EXR text cannot hold, become `?`.
pub fn write_exr_with_provenance(
    path: &Path,
    layers: &[Layer],
    software: &str,
    provenance: &[(&str, String)],
) -> Result<()> {
    let comments = provenance.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join("; ");
    write(path, layers, Some((software, comments)))
}

fn write(path: &Path, layers: &[Layer], provenance: Option<(&str, String)>) -> Result<()> {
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
    let text = |value: &str| {
        let latin1: String = value.chars().map(|c| if u32::from(c) < 256 { c } else { '?' }).collect();
        x::Text::new_or_none(latin1).expect("Latin-1 text is EXR text")
    };
    let (software, comments) = provenance.map(|(s, c)| (text(s), text(&c))).unzip();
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
                LayerPixels::Gray(img) if l.name == "depth" => {
                    let depth = img.pixels().iter().map(|&d| if d.is_finite() { d } else { MISS_DEPTH }).collect();
                    x::SmallVec::from_vec(vec![x::AnyChannel::new("Z", x::FlatSamples::F32(depth))])
                }
                LayerPixels::Gray(img) => {
                    x::SmallVec::from_vec(vec![x::AnyChannel::new("Y", x::FlatSamples::F32(img.pixels().to_vec()))])
                }
            };
            let mut header = x::LayerAttributes::named(l.name.as_str());
            header.white_luminance = Some(1.0);
            header.software_name.clone_from(&software);
            header.comments.clone_from(&comments);
            x::Layer::new((w, h), header, x::Encoding::SMALL_LOSSLESS, x::AnyChannels::sort(channels))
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
        limits.check(path, w, hgt, h.channels.list.len() as u64)?;
    }
    Ok((bytes, meta))
}

/// The layers in a part: its channels grouped by the prefix before their last dot.
/// Each entry is a layer name and the indices of its channels (in the part's order): three
/// for R, G, B, one for a single channel.
fn layers_of_part(part: &str, channels: &[String]) -> Vec<(String, Vec<usize>)> {
    let join = |a: &str, b: &str| match (a.is_empty(), b.is_empty()) {
        (true, _) => b.to_string(),
        (_, true) => a.to_string(),
        _ => format!("{a}.{b}"),
    };
    let split = |c: &str| match c.rsplit_once('.') {
        Some((prefix, short)) if !short.is_empty() => (prefix.to_string(), short.to_string()),
        _ => (String::new(), c.to_string()),
    };
    let mut groups: Vec<(String, Vec<(usize, String)>)> = Vec::new();
    for (i, c) in channels.iter().enumerate() {
        let (prefix, short) = split(c);
        match groups.iter_mut().find(|(p, _)| *p == prefix) {
            Some((_, members)) => members.push((i, short)),
            None => groups.push((prefix, vec![(i, short)])),
        }
    }
    let mut layers = Vec::new();
    for (prefix, members) in groups {
        let group = join(part, &prefix);
        let find = |n: &str| members.iter().find(|(_, s)| s == n).map(|(i, _)| *i);
        let colour = match (find("R"), find("G"), find("B")) {
            (Some(r), Some(g), Some(b)) => Some([r, g, b]),
            _ => None,
        };
        if let Some(rgb) = colour {
            layers.push((group.clone(), rgb.to_vec()));
        }
        let rest: Vec<&(usize, String)> =
            members.iter().filter(|(i, _)| !colour.is_some_and(|rgb| rgb.contains(i))).collect();
        match rest.as_slice() {
            [(i, _)] if colour.is_none() => layers.push((group, vec![*i])),
            _ => layers.extend(rest.iter().map(|(i, short)| (join(&group, short), vec![*i]))),
        }
    }
    layers
}

fn part_name(attributes: &x::LayerAttributes) -> String {
    attributes.layer_name.as_ref().map(ToString::to_string).unwrap_or_default()
}

/// The layers of an EXR file, from its header only.
pub fn list_exr_layers(path: &Path) -> Result<Vec<LayerInfo>> {
    let (_, meta) = open_exr(path, &ReadLimits::unlimited())?;
    let mut out = Vec::new();
    for h in &meta.headers {
        let names: Vec<String> = h.channels.list.iter().map(|c| c.name.to_string()).collect();
        for (name, members) in layers_of_part(&part_name(&h.own_attributes), &names) {
            let mut channels: Vec<String> = members.iter().map(|&i| names[i].clone()).collect();
            channels.sort();
            out.push(LayerInfo { name, width: h.layer_size.width(), height: h.layer_size.height(), channels });
        }
    }
    Ok(out)
}

/// Reads every layer of an EXR file.
pub fn read_exr_layers(path: &Path, limits: &ReadLimits) -> Result<Vec<Layer>> {
    Ok(read_layers_and_channels(path, limits)?.into_iter().map(|(layer, _)| layer).collect())
}

/// Every layer of an EXR file with the names of its channels.
fn read_layers_and_channels(path: &Path, limits: &ReadLimits) -> Result<Vec<(Layer, Vec<String>)>> {
    let (bytes, _) = open_exr(path, limits)?;
    let image = x::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| corrupt(path, e))?;
    let mut out = Vec::new();
    for part in &image.layer_data {
        let (w, h) = (part.size.width(), part.size.height());
        let list = &part.channel_data.list;
        let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
        let plane = |i: usize| list[i].sample_data.values_as_f32().collect::<Vec<f32>>();
        for (name, members) in layers_of_part(&part_name(&part.attributes), &names) {
            let pixels = match members[..] {
                [r, g, b] => {
                    let (r, g, b) = (plane(r), plane(g), plane(b));
                    let px = r.iter().zip(&g).zip(&b).map(|((&r, &g), &b)| [r, g, b]).collect();
                    LayerPixels::Rgb(Image::from_pixels(w, h, px).map_err(|e| corrupt(path, e))?)
                }
                _ => LayerPixels::Gray(Image::from_pixels(w, h, plane(members[0])).map_err(|e| corrupt(path, e))?),
            };
            out.push((Layer { name, pixels }, members.iter().map(|&i| names[i].clone()).collect()));
        }
    }
    Ok(out)
}

/// Reads one layer: the one named `name`, or, when `name` is `None`, the first that holds
/// an image (channels R, G, B, or one channel Y): a file of alpha and depth alone is not
/// read as luminance.
pub fn read_exr_layer(path: &Path, name: Option<&str>, limits: &ReadLimits) -> Result<Layer> {
    let mut layers = read_layers_and_channels(path, limits)?;
    let names = || layers.iter().map(|(l, _)| l.name.clone()).collect::<Vec<_>>();
    let short = |c: &String| c.rsplit_once('.').map_or(c.clone(), |(_, s)| s.to_string());
    let index = match name {
        None => layers
            .iter()
            .position(|(l, channels)| {
                matches!(l.pixels, LayerPixels::Rgb(_)) || channels.iter().map(short).eq(["Y".to_string()])
            })
            .ok_or_else(|| ImageError::NoImageLayer { path: path.to_path_buf(), available: names() })?,
        Some(n) => layers.iter().position(|(l, _)| l.name == n).ok_or_else(|| ImageError::NoSuchLayer {
            path: path.to_path_buf(),
            name: n.to_string(),
            available: names(),
        })?,
    };
    Ok(layers.swap_remove(index).0)
}
