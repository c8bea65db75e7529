//! Image-based rendering for walkthroughs: 3D warping of ray-traced keyframes by depth, pixel flow in degrees per second, depth-tested compositing, and keyframe refinement guided by the animation quality metric.
//!
//! It asks for ray-traced pixels through a small trait the lighting crate implements; until its issue lands it holds only this documentation.
#![deny(missing_docs)]
