//! numpy arrays in and out. An image is `(height, width)` or `(height, width, channels)`,
//! row-major as numpy shows it (any strides, any byte order: numpy converts).
//!
//! Arrays are copied out of Python while the GIL is held ([`Samples::of`]); turning them
//! into images ([`Samples::luminance`], [`Samples::displayed`]) is plain Rust that runs
//! after the GIL is released, and says what is wrong as a message naming the argument.

use jnd_image::{DisplayModel, GrayImage, Image, RgbImage};
use numpy::ndarray::{Array2, Array3};
use numpy::{
    IntoPyArray, PyArray2, PyArray3, PyArrayDescrMethods, PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

/// The samples of an array as they were stored: display code values keep their integer
/// type, so that 8- and 16-bit codes decode through their own sRGB table, as `jnd vdp`
/// decodes PNG files.
#[derive(Debug)]
pub enum Values {
    /// 8-bit codes (0…255).
    U8(Vec<u8>),
    /// 16-bit codes (0…65535).
    U16(Vec<u16>),
    /// Any other number, as 32-bit float.
    F32(Vec<f32>),
}

/// An array argument copied out of Python.
#[derive(Debug)]
pub struct Samples {
    /// The argument's name, for messages.
    pub name: String,
    /// numpy's shape.
    pub shape: Vec<usize>,
    /// The samples in row-major order.
    pub values: Values,
}

impl Samples {
    /// Copies `obj` (anything `numpy.asarray` takes) out of Python.
    pub fn of(obj: &Bound<'_, PyAny>, name: impl Into<String>) -> PyResult<Self> {
        let name = name.into();
        let array = obj.py().import("numpy")?.call_method1("asarray", (obj,))?;
        let untyped = array.cast::<PyUntypedArray>()?;
        let dtype = untyped.dtype();
        let shape = untyped.shape().to_vec();
        fn copy<T: numpy::Element + Copy>(array: &Bound<'_, PyAny>) -> PyResult<Vec<T>> {
            let a: PyReadonlyArrayDyn<'_, T> = array.extract()?;
            Ok(a.as_array().iter().copied().collect())
        }
        let values = match (dtype.kind(), dtype.itemsize()) {
            (b'u', 1) => Values::U8(copy(&array.call_method1("astype", ("uint8",))?)?),
            (b'u', 2) => Values::U16(copy(&array.call_method1("astype", ("uint16",))?)?),
            (b'f' | b'u' | b'i' | b'b', _) => Values::F32(copy(&array.call_method1("astype", ("float32",))?)?),
            _ => {
                return Err(PyTypeError::new_err(format!(
                    "{name}: expected an array of numbers, got dtype {}",
                    dtype.str()?
                )));
            }
        };
        Ok(Self { name, shape, values })
    }

    /// Height, width and channels of an image array with one of `channels` per pixel (a
    /// 2-D array has one).
    fn image_shape(&self, channels: &[usize]) -> Result<(usize, usize, usize), String> {
        match self.shape[..] {
            [h, w] if channels.contains(&1) => Ok((h, w, 1)),
            [h, w, c] if channels.contains(&c) => Ok((h, w, c)),
            _ => {
                let allowed: Vec<String> = channels
                    .iter()
                    .map(|&c| if c == 1 { "(height, width)".into() } else { format!("(height, width, {c})") })
                    .collect();
                Err(format!("{}: expected an array of shape {}, got {:?}", self.name, allowed.join(" or "), self.shape))
            }
        }
    }

    /// The samples as floats, whatever their stored type.
    pub fn floats(&self) -> Vec<f32> {
        match &self.values {
            Values::U8(v) => v.iter().map(|&c| f32::from(c)).collect(),
            Values::U16(v) => v.iter().map(|&c| f32::from(c)).collect(),
            Values::F32(v) => v.clone(),
        }
    }

    /// Luminance (cd/m²): a 2-D array as it is, linear RGB `(H, W, 3)` by Rec. 709. A single
    /// channel goes through the same weighting as R = G = B, exactly as `jnd vdp` reads a
    /// one-channel EXR layer, so both give the same bits.
    pub fn luminance(&self) -> Result<GrayImage, String> {
        let (h, w, c) = self.image_shape(&[1, 3])?;
        let v = self.floats();
        let rgb: RgbImage = Image::from_pixels(
            w,
            h,
            if c == 1 {
                v.iter().map(|&l| [l; 3]).collect()
            } else {
                v.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect()
            },
        )
        .map_err(|e| e.to_string())?;
        if let Some(report) = rgb.non_finite() {
            return Err(format!("{}: {report}", self.name));
        }
        if let Some((count, (x, y))) = rgb.negative() {
            return Err(format!(
                "{}: {count} pixel(s) are negative (the first at row {y}, column {x}): luminance cannot be negative",
                self.name
            ));
        }
        Ok(rgb.luminance())
    }

    /// The luminance (cd/m²) `display` shows for display code values: `uint8` and `uint16`
    /// arrays as 8- and 16-bit codes, floats as codes in 0…1; grey `(H, W)`, RGB or RGBA
    /// (alpha is ignored, as `jnd vdp` ignores a PNG's).
    pub fn displayed(&self, display: &DisplayModel) -> Result<GrayImage, String> {
        let (h, w, c) = self.image_shape(&[1, 3, 4])?;
        let linear: Vec<f32> = match &self.values {
            Values::U8(v) => through_table(v, &jnd_image::srgb_decode_table(256)),
            Values::U16(v) => through_table(v, &jnd_image::srgb_decode_table(65536)),
            Values::F32(v) => {
                if let Some(bad) = v.iter().position(|s| !(0.0..=1.0).contains(s)) {
                    return Err(format!(
                        "{}: display code values as floats must be within 0…1 (sample {bad} is {})",
                        self.name, v[bad]
                    ));
                }
                v.iter().map(|&s| jnd_image::srgb_decode(s)).collect()
            }
        };
        let pixels = linear
            .chunks_exact(c)
            .map(|p| {
                let rgb = if c == 1 { [p[0]; 3] } else { [p[0], p[1], p[2]] };
                display.luminance_of_linear(jnd_image::luminance(rgb))
            })
            .collect();
        Image::from_pixels(w, h, pixels).map_err(|e| e.to_string())
    }

    /// The image velocity `(H, W, 2)` (°/s): horizontal and vertical (down) components.
    pub fn velocity(&self) -> Result<jnd_hvs::ImageVelocity, String> {
        let (h, w, _) = self.image_shape(&[2])?;
        let v = self.floats();
        if let Some(bad) = v.iter().position(|s| !s.is_finite()) {
            return Err(format!("{}: sample {bad} is {}: the velocity must be finite", self.name, v[bad]));
        }
        let component = |k: usize| Image::from_pixels(w, h, v.iter().skip(k).step_by(2).copied().collect());
        Ok(jnd_hvs::ImageVelocity {
            x: component(0).map_err(|e| e.to_string())?,
            y: component(1).map_err(|e| e.to_string())?,
        })
    }

    /// A layer to write: `(H, W)` as one channel, `(H, W, 3)` as R, G, B.
    pub fn layer_pixels(&self) -> Result<jnd_image::LayerPixels, String> {
        let (h, w, c) = self.image_shape(&[1, 3])?;
        let v = self.floats();
        Ok(if c == 1 {
            jnd_image::LayerPixels::Gray(Image::from_pixels(w, h, v).map_err(|e| e.to_string())?)
        } else {
            let px = v.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
            jnd_image::LayerPixels::Rgb(Image::from_pixels(w, h, px).map_err(|e| e.to_string())?)
        })
    }
}

/// Code values decoded through `table`, the one `jnd` decodes PNG files with, so the same
/// codes give the same linear values.
fn through_table<T: Copy + Into<u32>>(codes: &[T], table: &[f32]) -> Vec<f32> {
    codes.iter().map(|&c| table[c.into() as usize]).collect()
}

/// A grey image as a `(height, width)` float32 array.
pub fn gray<'py>(py: Python<'py>, image: GrayImage) -> Bound<'py, PyArray2<f32>> {
    let (w, h) = (image.width(), image.height());
    Array2::from_shape_vec((h, w), image.into_pixels()).expect("an image holds width · height pixels").into_pyarray(py)
}

/// An RGB image as a `(height, width, 3)` float32 array.
pub fn rgb<'py>(py: Python<'py>, image: RgbImage) -> Bound<'py, PyArray3<f32>> {
    let (w, h) = (image.width(), image.height());
    let flat: Vec<f32> = image.into_pixels().into_iter().flatten().collect();
    Array3::from_shape_vec((h, w, 3), flat).expect("an image holds width · height pixels").into_pyarray(py)
}
