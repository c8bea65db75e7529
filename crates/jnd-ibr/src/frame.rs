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
    /// Distance along the pixel-centre ray to the point it shows (m), +∞ where it leaves
    /// the scene: the first hit, or on a planar mirror the distance unfolded through it to
    /// the surface it shows (see [`PixelTracer`]).
    pub depth: GrayImage,
    /// The item buffer: the id of the object seen (0 for none), on a planar mirror the
    /// object the mirror shows.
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
    /// Distance to the point the pixel shows (m), +∞ for none, as [`Frame::depth`].
    pub depth: f32,
    /// Item id, 0 for none, as [`Frame::item`].
    pub item: f32,
}

/// The ray tracer image-based rendering falls back on. A pixel traced alone must have the
/// same value as in a whole frame, so that a frame patched from traced pixels is the frame
/// tracing would have made there.
///
/// Where a pixel centre sees a planar mirror (or a chain of them), the tracer should give
/// the distance along the ray unfolded through the mirrors to the first surface that is not
/// one, and that surface's item. The mirror then shows a virtual scene, the scene reflected
/// in its plane, whose points are fixed in space like any others: warping carries the
/// reflection exactly as it carries what is seen directly (the mirror's reflectance does
/// not change with the view). Where a tracer cannot (a curved mirror, glass), it gives the
/// first hit and an item whose [`ViewDependence`] is `Specular`.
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
    /// A mirror or glass whose view the tracer does not give as a virtual scene: it shows
    /// other objects, which a warp would paint onto it; always traced.
    Specular,
}
