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
    /// A run would need more memory than its budget allows.
    #[error(
        "{quantity} would need about {} of memory, more than the budget of {}",
        jnd_image::human_bytes(*estimate),
        jnd_image::human_bytes(*budget)
    )]
    OverBudget {
        /// What would be allocated, counted (`the lighting mesh of 3.2e7 elements`).
        quantity: String,
        /// The estimate (bytes), with what the run holds already.
        estimate: u64,
        /// The budget (bytes).
        budget: u64,
    },
}
