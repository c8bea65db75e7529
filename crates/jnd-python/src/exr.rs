//! `jnd.read_exr` and `jnd.write_exr`: EXR files as dicts of named layers, read and written
//! by the same code as the `jnd` command (single- and multi-part files, dotted channel
//! groups such as Blender's or Mitsuba's `albedo.R`; writes are atomic).

use std::path::PathBuf;

use jnd_image::{Layer, LayerPixels, ReadLimits};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyMapping};

use crate::arrays::{self, Samples};
use crate::error;

/// Reads every layer of an EXR file.
///
/// Returns a dict from layer name to a float32 array: (H, W, 3) for a layer of R, G and B,
/// (H, W) for a single channel (a `depth` layer's Z, a `probability` map). jnd's renders
/// hold "beauty", "direct" and "indirect" (cd/m²), "depth" (m), "illuminance" (lx) and
/// more; an unnamed single-part file's colour layer is named "". Files declaring more than
/// 2²⁸ pixels are refused.
#[pyfunction]
pub fn read_exr<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let layers = py.detach(|| jnd_image::read_exr_layers(&path, &ReadLimits::default())).map_err(error::image)?;
    let d = PyDict::new(py);
    for layer in layers {
        match layer.pixels {
            LayerPixels::Rgb(image) => d.set_item(layer.name, arrays::rgb(py, image))?,
            LayerPixels::Gray(image) => d.set_item(layer.name, arrays::gray(py, image))?,
        }
    }
    Ok(d)
}

/// Writes layers into one EXR file, atomically (a failed write leaves what was there).
///
/// layers: a mapping from layer name to an array, (H, W) for one channel or (H, W, 3) for
/// R, G and B, every layer of the same size; stored as 32-bit float.
#[pyfunction]
pub fn write_exr(py: Python<'_>, path: PathBuf, layers: &Bound<'_, PyMapping>) -> PyResult<()> {
    let mut named = Vec::new();
    for item in layers.items()?.iter() {
        let (name, array): (String, Bound<'_, PyAny>) = item.extract()?;
        let samples = Samples::of(&array, format!("layer {name:?}"))?;
        named.push((name, samples));
    }
    py.detach(|| {
        let layers = named
            .iter()
            .map(|(name, samples)| {
                let pixels = samples.layer_pixels().map_err(error::value)?;
                Ok(Layer { name: name.clone(), pixels })
            })
            .collect::<PyResult<Vec<_>>>()?;
        jnd_image::write_exr(&path, &layers).map_err(error::image)
    })
}
