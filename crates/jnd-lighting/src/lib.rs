#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
// Colour channels are combined from several arrays at once; `for k in 0..3` says so best.
#![allow(clippy::needless_range_loop)]

pub mod accuracy;
pub mod ddl;
pub mod density;
pub mod dept;
pub mod direct;
mod error;
mod exposure;
pub mod final_pass;
pub mod grid;
pub mod hybrid;
pub mod ids;
mod lightcuts;
pub mod lighting_file;
pub mod memory;
pub mod mesh;
pub mod method;
pub mod schedule;
pub mod sensors;
mod shading;
pub mod shard;
pub mod shr;
pub mod solver;
pub mod stop;
mod streams;

pub use crate::accuracy::{Accuracy, REPLICATES, Replicates};
pub use crate::ddl::{Criterion, Ddl, DdlConfig, IndirectEstimate};
pub use crate::dept::{Dept, DeptConfig};
pub use crate::error::LightingError;
pub use crate::final_pass::{
    Pixel, RenderSettings, Rendering, element_levels, render, render_exact_direct, render_pixels, render_preview,
    render_with_progress,
};
pub use crate::grid::{Grid, GridError, GridErrors, GridSummary, WorkPlane, en12464_spacing};
pub use crate::hybrid::{Hybrid, HybridConfig};
pub use crate::ids::{ElementId, SurfaceId, VertexId};
pub use crate::lighting_file::{LightingFileError, Provenance};
pub use crate::mesh::{Element, Estimate, Illuminance, LightingMesh, MeshVertex, Split, VertexIlluminance};
pub use crate::method::{Components, LightingMethod, MethodMesh, PhotonTracing, Progress, StepReport, VertexDirect};
pub use crate::schedule::{Method, SolverConfig, UnknownMethod};
pub use crate::sensors::{
    Reading, Sensor, SensorEstimate, SensorSettings, largest_relative_error, read_sensors, read_sensors_with_errors,
};
pub use crate::shr::{Shr, ShrConfig};
pub use crate::solver::{Halt, Observation, Solver};
pub use crate::stop::{
    AnyOf, EnergyTarget, Extrapolation, Perceptual, PerceptualCheck, PhotonBudget, StopReason, StopRule, TimeLimit,
};
