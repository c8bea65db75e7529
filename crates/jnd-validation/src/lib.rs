//! Validation of the lighting simulation: analytic cases (the point source in a cube, the furnace, spheres closed by mirrors), reference sensor data with CIE-style error summaries, discretisation studies and the reports of `cargo xtask validate`.
//!
//! This crate holds only its documentation until its issue lands.
#![deny(missing_docs)]
