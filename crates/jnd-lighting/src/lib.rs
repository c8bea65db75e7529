//! Global illumination stored on a view-independent lighting mesh, direct and indirect apart: density-estimation photon tracing, deterministic direct lighting with perceptually adaptive subdivision, shooting hierarchical radiosity, the hybrid schedule, energy and perceptual stopping, and the ray-traced final pass.
//!
//! This crate holds only its documentation until its issue lands.
#![deny(missing_docs)]
