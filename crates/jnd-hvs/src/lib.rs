//! Models of the human visual system as image metrics: the amplitude nonlinearity, contrast sensitivity functions, the cortex transform, threshold-elevation masking and Daly's Visible Differences Predictor, later the spatiovelocity CSF and the animation quality metric.
//!
//! It works on images alone and never depends on the scene or lighting crates, so the metric can be taken by itself; until its issue lands it holds only this documentation.
#![deny(missing_docs)]
