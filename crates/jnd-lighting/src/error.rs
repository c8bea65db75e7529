//! What can go wrong in lighting simulation.

/// Errors of the lighting crate.
#[derive(Debug, thiserror::Error)]
pub enum LightingError {
    /// Nothing in the scene emits light.
    #[error("the scene has no light sources (no light with positive intensity and no emissive surface)")]
    NoLights,
    /// A schedule in which two methods write the same component.
    #[error("invalid method schedule: {0}")]
    Schedule(String),
}
