#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

mod atomic;
mod display;
mod error;
mod exr_io;
mod falsecolour;
mod heatmap;
mod image;
mod read;
mod tonemap;

pub use crate::atomic::{output_directory, remove_pending_outputs, write_atomically, write_bytes_atomically};
pub use crate::display::{DisplayModel, Transfer, srgb_decode, srgb_encode};
pub use crate::error::{ImageError, Result};
pub use crate::exr_io::{
    Layer, LayerInfo, LayerPixels, MISS_DEPTH, list_exr_layers, read_exr_layer, read_exr_layers, write_exr,
    write_exr_with_provenance,
};
pub use crate::falsecolour::{
    FALSE_COLOUR_LEGEND_HEIGHT, FalseColourScale, ISOLINE, NO_VALUE, Quantity, false_colour, palette,
};
pub use crate::heatmap::{LEGEND_HEIGHT, THRESHOLD_1JND, THRESHOLD_2JND, heat_map, probability_colour};
pub use crate::image::{
    DisplayImage, FloatPixel, GrayImage, Image, LOG_MEAN_DELTA, LuminanceStats, NonFinite, Rgb, Rgb8, RgbImage,
    ShapeError, luminance,
};
pub use crate::read::{
    DecodedImage, Format, MemoryLimit, PixelEncoding, RADIANCE_EFFICACY, ReadLimits, encode_png, human_bytes,
    read_image, read_image_layer, read_luminance, srgb_decode_table, write_png,
};
pub use crate::tonemap::{
    Exposure, ToneMap, TumblinRushmeier, Ward, displayed_luminance, stevens_brightness,
    tumblin_rushmeier_display_luminance,
};
