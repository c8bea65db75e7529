//! `jnd.lux`: what lux meters at sensor points read in a glTF scene, to a stated accuracy.
//!
//! The run is `jnd lux`'s default: independent replicate solutions of the lighting
//! (`jnd_lighting::Replicates`) traced until every sensor's reading is within
//! `target_error` (relative, 95 % confidence) by the replicates' spread, or the time or
//! photon budget ends; the direct light is exact per sensor, the indirect gathered from the
//! replicates' meshes.

use std::ffi::CString;
use std::path::PathBuf;
use std::time::Duration;

use glam::Vec3;
use jnd_lighting::{LightingError, LightingMesh, Method, Replicates, Sensor, SensorSettings, SolverConfig};
use jnd_scene::{LoadOptions, Scene};
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyUserWarning;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::Samples;
use crate::error;

/// The longest run `time_limit` may ask for: a year, as the `jnd` command allows.
const MOST_SECONDS: f64 = 3.2e7;

/// Emits a Python `UserWarning`.
fn warn(py: Python<'_>, message: String) -> PyResult<()> {
    let message = CString::new(message.replace('\0', " ")).expect("NUL bytes were replaced");
    PyErr::warn(py, &py.get_type::<PyUserWarning>(), &message, 1)
}

/// The sensors: positions (N, 3) with normals (N, 3) or one normal (3,), or (N, 6) rows of
/// position and normal; without normals, horizontal sensors facing up (+Y, glTF's up).
fn sensors(points: &Samples, normals: Option<&Samples>) -> Result<Vec<Sensor>, String> {
    let p = points.floats();
    let (count, columns) = match points.shape[..] {
        [n, c @ (3 | 6)] => (n, c),
        [3] => (1, 3),
        _ => return Err(format!("points: expected shape (N, 3) or (N, 6), got {:?}", points.shape)),
    };
    let normal_of: Box<dyn Fn(usize) -> Vec3> = match (columns, normals) {
        (6, Some(_)) => return Err("points of shape (N, 6) carry their normals: leave out normals".into()),
        (6, None) => Box::new(|k| Vec3::from_slice(&p[6 * k + 3..6 * k + 6])),
        (_, None) => Box::new(|_| Vec3::Y),
        (_, Some(n)) => {
            let v = n.floats();
            match n.shape[..] {
                [3] => Box::new(move |_| Vec3::from_slice(&v)),
                [m, 3] if m == count => Box::new(move |k| Vec3::from_slice(&v[3 * k..3 * k + 3])),
                _ => return Err(format!("normals: expected shape (3,) or ({count}, 3), got {:?}", n.shape)),
            }
        }
    };
    (0..count)
        .map(|k| {
            let position = Vec3::from_slice(&p[columns * k..columns * k + 3]);
            if !position.is_finite() {
                return Err(format!("sensor {k}: the position {position} is not finite"));
            }
            let normal = normal_of(k)
                .try_normalize()
                .ok_or_else(|| format!("sensor {k}: the normal has zero length (or is not finite)"))?;
            Ok(Sensor { position, normal })
        })
        .collect()
}

/// Illuminance (lx) at sensor points of a glTF scene, every reading within target_error
/// (relative, 95 % confidence) unless the budget ends first (a UserWarning says so).
///
/// scene: a .gltf or .glb file (metres, glTF's +Y up). points: sensor positions (N, 3) in
/// metres, with normals (N, 3) or one normal (3,) for all (the sensing surface's normal;
/// +Y, a horizontal sensor facing up, when None), or rows (N, 6) of x, y, z, nx, ny, nz as
/// `jnd lux --points` reads them.
///
/// The run: method ("hybrid", "dept", "ddl+idept", "ddl+shr"), seed, time_limit (s) and
/// photons bound it; element_size (m) sets the lighting mesh (1/50 of the scene's diagonal
/// by default); gather_rays per sensor and area_light_rays per area-light triangle;
/// max_memory (bytes) refuses a mesh or neighbourhoods that would not fit (ValueError) and
/// stops refinement where it is spent.
///
/// Returns the readings (lx) as a float64 array (N,); with details=True a dict of arrays
/// "lux", "direct_lux", "indirect_lux" and "lux_error" (each reading's 95 % error, lx) and
/// "target_reached", "largest_relative_error", "photons" and "seconds".
#[pyfunction]
#[pyo3(signature = (
    scene, points, normals=None, *, target_error=0.01, time_limit=600.0, photons=None, method="hybrid",
    seed=1, element_size=None, gather_rays=1024, area_light_rays=64, max_memory=None, details=false
))]
#[expect(clippy::too_many_arguments, reason = "a Python function's keyword arguments, each with its default")]
pub fn lux<'py>(
    py: Python<'py>,
    scene: PathBuf,
    points: &Bound<'py, PyAny>,
    normals: Option<&Bound<'py, PyAny>>,
    target_error: f32,
    time_limit: f64,
    photons: Option<u64>,
    method: &str,
    seed: u64,
    element_size: Option<f32>,
    gather_rays: u32,
    area_light_rays: u32,
    max_memory: Option<u64>,
    details: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if !(target_error > 0.0 && target_error < 1.0) {
        return Err(error::value(format!("target_error must be a fraction within 0…1 (got {target_error})")));
    }
    if !(time_limit > 0.0 && time_limit <= MOST_SECONDS) {
        return Err(error::value(format!(
            "time_limit must be positive seconds up to {MOST_SECONDS:e} (got {time_limit})"
        )));
    }
    if let Some(h) = element_size
        && !(h.is_finite() && h > 0.0)
    {
        return Err(error::value(format!("element_size must be positive metres (got {h})")));
    }
    if gather_rays == 0 || area_light_rays == 0 || photons == Some(0) {
        return Err(error::value("gather_rays, area_light_rays and photons must be at least 1"));
    }
    let method: Method = method.parse().map_err(|e: jnd_lighting::UnknownMethod| error::other(&e))?;
    let points = Samples::of(points, "points")?;
    let normals = normals.map(|n| Samples::of(n, "normals")).transpose()?;
    let sensors = sensors(&points, normals.as_ref()).map_err(error::value)?;
    let loaded = py.detach(|| Scene::load_with(&scene, &LoadOptions::default())).map_err(error::scene)?;
    for warning in loaded.warnings() {
        warn(py, format!("{}: {warning}", scene.display()))?;
    }
    if let Some(limitation) = method.limitation(&loaded) {
        warn(py, format!("{}: {limitation}", scene.display()))?;
    }
    let settings = SensorSettings { area_light_rays, gather_rays, seed };
    let run = py.detach(|| {
        let h = element_size.unwrap_or_else(|| LightingMesh::default_element_size(&loaded));
        let mesh = jnd_lighting::memory::build_within(&loaded, h, max_memory)?;
        let mut config = SolverConfig::for_mesh(&mesh, seed);
        config.memory_budget = max_memory;
        if let Some(n) = photons {
            config.dept.photons_per_batch = config.dept.photons_per_batch.min(n.min(u64::from(u32::MAX)) as u32);
        }
        let mut replicates = Replicates::new(&loaded, &mesh, method, config)?;
        let limit = Duration::from_secs_f64(time_limit);
        let most_photons = photons.unwrap_or(u64::MAX);
        Ok(replicates.run_to_accuracy(&sensors, &settings, target_error, |n, t| n < most_photons && t < limit))
    });
    let run = run.map_err(|e: LightingError| error::value(format!("{}: {e}", scene.display())))?;
    let largest = jnd_lighting::largest_relative_error(&run.estimates);
    if !run.reached {
        warn(
            py,
            format!(
                "{}: the budget ended before every sensor was within {:.2} %: the largest error is {:.2} % (95 %)",
                scene.display(),
                100.0 * target_error,
                100.0 * largest
            ),
        )?;
    }
    let column = |f: &dyn Fn(&jnd_lighting::SensorEstimate) -> f32| -> Bound<'py, PyArray1<f64>> {
        run.estimates.iter().map(|e| f64::from(f(e))).collect::<Vec<f64>>().into_pyarray(py)
    };
    if !details {
        return Ok(column(&|e| e.reading.lux()).into_any());
    }
    let d = PyDict::new(py);
    d.set_item("lux", column(&|e| e.reading.lux()))?;
    d.set_item("direct_lux", column(&|e| jnd_image::luminance(e.reading.direct)))?;
    d.set_item("indirect_lux", column(&|e| jnd_image::luminance(e.reading.indirect)))?;
    d.set_item("lux_error", column(&|e| e.lux_error))?;
    d.set_item("target_reached", run.reached)?;
    d.set_item("largest_relative_error", largest)?;
    d.set_item("photons", run.photons)?;
    d.set_item("seconds", run.elapsed.as_secs_f64())?;
    Ok(d.into_any())
}
