#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

pub mod composite;
pub mod flow;
mod frame;
pub mod temporal;
pub mod walkthrough;
pub mod warp;

pub use crate::composite::composite;
pub use crate::flow::{PixelFlow, image_velocity, pixel_flow};
pub use crate::frame::{Frame, PixelTracer, TracedPixel, ViewDependence};
pub use crate::temporal::{TemporalWindow, antialias};
pub use crate::walkthrough::{
    CheckedFrame, OutputFrame, Report, SegmentDecision, Statistics, Timing, Walkthrough, WalkthroughConfig,
};
pub use crate::warp::{Warped, warp};
