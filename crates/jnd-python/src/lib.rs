//! Python bindings of jnd: `import jnd`.
//!
//! A rendering researcher calls FLIP and ColorVideoVDP from Python on numpy arrays; this
//! crate puts jnd's metrics and image tools there too, computed by the same Rust code as the
//! `jnd` command, bit for bit:
//!
//! - `jnd.vdp(reference, test, ppd=…, …)`: Daly's Visible Differences Predictor (Daly, "The
//!   visible differences predictor: an algorithm for the assessment of image fidelity",
//!   1993) — the local probability map (where a difference would be seen), the pooled
//!   answers (would anyone see it: `detection_probability`, `pooled_jnd`) and the summary.
//! - `jnd.aqm(reference, test, velocity, …)`: the animation quality metric (Myszkowski,
//!   "Perception-based global illumination, rendering, and animation techniques", 2002):
//!   the VDP with the Kelly–Daly spatiovelocity CSF for patterns moving at the image
//!   velocity.
//! - `jnd.read_exr(path)` / `jnd.write_exr(path, layers)`: EXR files as dicts of named
//!   layers.
//! - `jnd.lux(scene, points)`: what lux meters at sensor points read in a glTF scene, to a
//!   stated accuracy (with `details=True`, the direct and indirect parts and each
//!   reading's 95 % error too).
//!
//! Inputs are luminance in cd/m² (2-D arrays, or linear RGB `(H, W, 3)` reduced to
//! luminance by Rec. 709), or, with `encoding="srgb"`, display images (8- or 16-bit codes,
//! or floats in 0…1) shown on the display model that `peak_luminance` and `black_level`
//! describe. Every computation releases the GIL; every failure is a Python exception
//! (`ValueError` for bad data, `OSError` for files), never a panic across the boundary.
//!
//! The wheel is built with maturin: `pip install ./crates/jnd-python`.

#![deny(missing_docs)]

mod arrays;
mod error;
mod exr;
mod lux;
mod metrics;

use pyo3::prelude::*;

/// The extension module `jnd._jnd`, re-exported by the package `jnd`.
#[pymodule]
fn _jnd(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("THRESHOLD_1JND", jnd_image::THRESHOLD_1JND)?;
    m.add_function(wrap_pyfunction!(metrics::vdp, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::aqm, m)?)?;
    m.add_function(wrap_pyfunction!(exr::read_exr, m)?)?;
    m.add_function(wrap_pyfunction!(exr::write_exr, m)?)?;
    m.add_function(wrap_pyfunction!(lux::lux, m)?)?;
    Ok(())
}
