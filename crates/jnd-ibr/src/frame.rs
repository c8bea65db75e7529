//! A frame as image-based rendering needs it: colour, depth and the item buffer, seen by a
//! camera; and the ray tracer that makes frames and single pixels.

use jnd_image::{GrayImage, Rgb, RgbImage};
use jnd_scene::Camera;

/// A frame: what `camera` sees, per pixel centre.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The camera.
    pub camera: Camera,
    /// Luminance (cd/m², RGB).
    pub colour: RgbImage,
    /// Distance along the pixel-centre ray to the first hit (m), +∞ where it leaves the scene.
    pub depth: GrayImage,
    /// The item buffer: the id of the object seen (0 for none).
    pub item: GrayImage,
}

impl Frame {
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.colour.width()
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.colour.height()
    }
}

/// One ray-traced pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TracedPixel {
    /// Luminance (cd/m², RGB).
    pub colour: Rgb,
    /// Distance to the first hit (m), +∞ for none.
    pub depth: f32,
    /// Item id, 0 for none.
    pub item: f32,
}

/// The ray tracer image-based rendering falls back on. A pixel traced alone must have the
/// same value as in a whole frame, so that a frame patched from traced pixels is the frame
/// tracing would have made there.
pub trait PixelTracer: Sync {
    /// Frame width and height in pixels.
    fn size(&self) -> (usize, usize);

    /// The whole frame seen by `camera`.
    fn trace_frame(&self, camera: &Camera) -> Frame;

    /// The pixels `indices` (`y · width + x`) of the frame seen by `camera`, in that order.
    fn trace_pixels(&self, camera: &Camera, indices: &[usize]) -> Vec<TracedPixel>;

    /// How the look of item `item` changes with the view.
    fn view_dependence(&self, item: u32) -> ViewDependence;
}

/// How an object's look changes with the view, which decides whether warping may carry it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewDependence {
    /// Diffuse: the same from every direction; warped.
    Diffuse,
    /// Glossy: highlights move with the view; traced where the AQM sees the warps differ.
    Glossy,
    /// A mirror or glass: it shows other objects, which a warp would paint onto it; always
    /// traced.
    Specular,
}
