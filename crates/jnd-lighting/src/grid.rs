//! Calculation grids on a work plane and the statistics a lighting study hands over.
//!
//! EN 12464-1 ("Light and lighting — Lighting of work places — Part 1: Indoor work places",
//! 2021, §5.4, after CIE x005) measures a task area or a room on a grid of points at the
//! centres of equal cells, whose largest size is `p = 0.2 · 5^log10(d)` m, `d` the longer side
//! of the area (m): 0.2 m for a 1 m area, 1 m for 10 m, 5 m for 100 m. A grid is reported
//! as its maintained mean `Em`, its minimum and maximum, the uniformity `U0 = Emin / Em` and
//! the diversity `Ud = Emin / Emax`.
//!
//! A grid here is a horizontal plane at a height above the scene's floor of coordinates: the
//! plane `z = h` of a lighting plan (Blender's z up) is glTF's `y = h`, since glTF's up axis
//! is +Y. Its rectangle is the scene's extent in plan less a margin (a wall zone, 0.5 m by
//! default as in room calculations), and every point reads the illuminance on the plane's
//! upper side. A point inside an object (a cabinet taller than the plane) is no point of the
//! work plane and is left out: the first surface straight above it faces away from it.

use glam::Vec3;
use jnd_scene::{Bounds, Ray, Scene};

use crate::sensors::{Sensor, SensorEstimate};

/// Why a grid cannot be laid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// The specification is not `plane:z=H`.
    #[error("grid `{0}`: write a work plane as `plane:z=HEIGHT` (metres above the scene's origin, along its up axis)")]
    Spec(String),
    /// The margin leaves no area.
    #[error("grid `{spec}`: the margin of {margin} m leaves nothing of the scene's {width} × {depth} m plan")]
    NoArea {
        /// The specification.
        spec: String,
        /// The margin (m).
        margin: f32,
        /// The plan's width (m).
        width: f32,
        /// The plan's depth (m).
        depth: f32,
    },
    /// The spacing is not a positive length or gives too many points.
    #[error("grid spacing {0} m: it must be positive and give at most 10⁶ points")]
    Spacing(f32),
}

/// The largest grid cell EN 12464-1 allows on an area whose longer side is `d` m:
/// `0.2 · 5^log10(d)` m.
pub fn en12464_spacing(d: f32) -> f32 {
    0.2 * 5f32.powf(d.max(1e-3).log10())
}

/// A horizontal work plane at `height` m.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkPlane {
    /// The specification as written (`plane:z=0.8`).
    pub spec: String,
    /// Height along the scene's up axis (glTF's +Y), m.
    pub height: f32,
}

impl std::str::FromStr for WorkPlane {
    type Err = GridError;

    fn from_str(spec: &str) -> Result<Self, GridError> {
        let height = spec
            .strip_prefix("plane:z=")
            .and_then(|h| h.parse::<f32>().ok())
            .filter(|h| h.is_finite())
            .ok_or_else(|| GridError::Spec(spec.to_owned()))?;
        Ok(Self { spec: spec.to_owned(), height })
    }
}

/// The points of a grid, row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The plane.
    pub plane: WorkPlane,
    /// Points along glTF's x and z.
    pub columns: usize,
    /// See `columns`.
    pub rows: usize,
    /// The cells' size along x and z (m).
    pub spacing: (f32, f32),
    /// The sensors, facing up, at the centres of the cells, row after row, without those
    /// inside objects.
    pub sensors: Vec<Sensor>,
    /// Each sensor's cell: (row, column).
    pub cells: Vec<(usize, usize)>,
}

impl Grid {
    /// Lays `plane` over `bounds`' plan less `margin` on every side, with cells no larger
    /// than `spacing` (EN 12464-1's when `None`).
    pub fn lay(plane: WorkPlane, bounds: &Bounds, margin: f32, spacing: Option<f32>) -> Result<Self, GridError> {
        let (width, depth) = (bounds.max.x - bounds.min.x, bounds.max.z - bounds.min.z);
        let (w, d) = (width - 2.0 * margin, depth - 2.0 * margin);
        if !(w > 0.0 && d > 0.0 && margin >= 0.0) {
            return Err(GridError::NoArea { spec: plane.spec, margin, width, depth });
        }
        let p = spacing.unwrap_or_else(|| en12464_spacing(w.max(d)));
        let count = |side: f32| (side / p).ceil().max(1.0);
        if !(p > 0.0 && p.is_finite()) || count(w) * count(d) > 1e6 {
            return Err(GridError::Spacing(p));
        }
        let (columns, rows) = (count(w) as usize, count(d) as usize);
        let spacing = (w / columns as f32, d / rows as f32);
        let origin = (bounds.min.x + margin, bounds.min.z + margin);
        let cells: Vec<(usize, usize)> = (0..rows).flat_map(|r| (0..columns).map(move |c| (r, c))).collect();
        let sensors = cells
            .iter()
            .map(|&(r, c)| Sensor {
                position: Vec3::new(
                    origin.0 + (c as f32 + 0.5) * spacing.0,
                    plane.height,
                    origin.1 + (r as f32 + 0.5) * spacing.1,
                ),
                normal: Vec3::Y,
            })
            .collect();
        Ok(Self { plane, columns, rows, spacing, sensors, cells })
    }

    /// The grid over `scene`'s plan less `margin`, without the points inside its objects.
    pub fn over(scene: &Scene, plane: WorkPlane, margin: f32, spacing: Option<f32>) -> Result<Self, GridError> {
        let mut grid = Self::lay(plane, &scene.bounds(), margin, spacing)?;
        let inside = |s: &Sensor| {
            scene
                .bvh()
                .closest_hit(&Ray::new(s.position, s.normal))
                .is_some_and(|hit| scene.triangles()[hit.triangle as usize].geometric_normal().dot(s.normal) > 0.0)
        };
        let keep: Vec<bool> = grid.sensors.iter().map(|s| !inside(s)).collect();
        let mut k = keep.iter();
        grid.sensors.retain(|_| *k.next().expect("one flag per sensor"));
        let mut k = keep.iter();
        grid.cells.retain(|_| *k.next().expect("one flag per cell"));
        Ok(grid)
    }
}

/// A grid's figures (lux), each with its 95 % error where the readings have one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSummary {
    /// The mean.
    pub mean: f64,
    /// The smallest reading.
    pub min: f64,
    /// The largest reading.
    pub max: f64,
    /// `Emin / Em`.
    pub uniformity: f64,
    /// `Emin / Emax`.
    pub diversity: f64,
    /// 95 % errors of the mean, min, max (lux) and of U0, Ud: each reading's own error; the
    /// mean's the mean of the points' errors (neighbouring points share photons, so their
    /// errors are taken as fully correlated, the bound that holds either way); the ratios'
    /// by adding relative errors in quadrature.
    pub errors: GridErrors,
}

/// See [`GridSummary::errors`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridErrors {
    /// Of the mean (lux).
    pub mean: f64,
    /// Of the minimum (lux).
    pub min: f64,
    /// Of the maximum (lux).
    pub max: f64,
    /// Of `U0`.
    pub uniformity: f64,
    /// Of `Ud`.
    pub diversity: f64,
}

impl GridSummary {
    /// The figures of `estimates` (one per point); `None` for no points.
    pub fn of(estimates: &[SensorEstimate]) -> Option<Self> {
        let lux = |e: &SensorEstimate| f64::from(e.reading.lux());
        let error = |e: &SensorEstimate| f64::from(e.lux_error);
        let n = estimates.len() as f64;
        let lowest = estimates.iter().min_by(|a, b| lux(a).total_cmp(&lux(b)))?;
        let highest = estimates.iter().max_by(|a, b| lux(a).total_cmp(&lux(b)))?;
        let mean = estimates.iter().map(lux).sum::<f64>() / n;
        let mean_error = estimates.iter().map(error).sum::<f64>() / n;
        let (min, max) = (lux(lowest), lux(highest));
        let ratio = |a: f64, ea: f64, b: f64, eb: f64| {
            let r = if b > 0.0 { a / b } else { 0.0 };
            let relative = |x: f64, e: f64| if x > 0.0 { e / x } else { 0.0 };
            (r, r * relative(a, ea).hypot(relative(b, eb)))
        };
        let (uniformity, u_error) = ratio(min, error(lowest), mean, mean_error);
        let (diversity, d_error) = ratio(min, error(lowest), max, error(highest));
        Some(Self {
            mean,
            min,
            max,
            uniformity,
            diversity,
            errors: GridErrors {
                mean: mean_error,
                min: error(lowest),
                max: error(highest),
                uniformity: u_error,
                diversity: d_error,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spacing_follows_en_12464() {
        for (d, p) in [(1.0, 0.2), (10.0, 1.0), (100.0, 5.0), (5.0, 0.2 * 5f32.powf(5f32.log10()))] {
            assert!((en12464_spacing(d) - p).abs() < 1e-5, "{d} m: {}", en12464_spacing(d));
        }
    }

    #[test]
    fn a_grid_lies_at_cell_centres_inside_its_margin() {
        let bounds = Bounds { min: Vec3::new(0.0, 0.0, 0.0), max: Vec3::new(6.0, 3.0, 4.0) };
        let grid = Grid::lay("plane:z=0.8".parse().unwrap(), &bounds, 0.5, None).unwrap();
        // 5 × 3 m: p = 0.2 · 5^log10(5) = 0.61 m, so 9 × 5 cells of 0.556 × 0.6 m.
        assert_eq!((grid.columns, grid.rows), (9, 5));
        assert_eq!(grid.sensors.len(), 45);
        let first = grid.sensors[0].position;
        assert!((first - Vec3::new(0.5 + 5.0 / 18.0, 0.8, 0.5 + 0.3)).length() < 1e-5, "{first}");
        assert!(grid.sensors.iter().all(|s| s.normal == Vec3::Y && (s.position.y - 0.8).abs() < 1e-6));
        assert!(matches!("plane:y=0.8".parse::<WorkPlane>(), Err(GridError::Spec(_))));
        let narrow = Grid::lay("plane:z=1".parse().unwrap(), &bounds, 2.5, None);
        assert!(matches!(narrow, Err(GridError::NoArea { .. })), "{narrow:?}");
    }
}
