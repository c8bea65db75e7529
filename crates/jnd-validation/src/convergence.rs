//! The convergence study: how soon each lighting method's image stops differing visibly from
//! the converged one (Myszkowski 2002, §1.4.1, Figs. 1.5 and 1.7).
//!
//! For a scene, a long `ddl+idept` run gives the converged image (the view rendered from the
//! mesh, as the intermediate images are). Each method then runs for a fixed time; at
//! `0.25 s · 2^k` the view is rendered from its mesh and the VDP, as displayed through the
//! Tumblin–Rushmeier operator, gives the share of pixels that differ visibly from the
//! converged image. The curves are the paper's plots; the times at which each falls below
//! 5 % and 1 % are its figures of merit.

use std::ops::ControlFlow;
use std::time::Duration;

use jnd_hvs::{Vdp, VdpConfig};
use jnd_image::{GrayImage, TumblinRushmeier, displayed_luminance};
use jnd_lighting::{LightingMesh, Method, Solver, SolverConfig, TimeLimit, render_preview};

use crate::cases::{Effort, load};
use crate::error::ValidationError;

/// Side of the square images compared (pixels).
pub const IMAGE_SIZE: usize = 256;

/// One point of a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Solver time (s).
    pub seconds: f64,
    /// Photons traced by then.
    pub photons: u64,
    /// Percent of pixels above one JND against the converged image.
    pub percent_above_threshold: f64,
}

/// One method's curve on one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// The scene's file name.
    pub scene: String,
    /// The method.
    pub method: Method,
    /// The points, in time order.
    pub points: Vec<Point>,
}

impl Curve {
    /// The first time the curve is at or below `percent` and stays there.
    pub fn time_to(&self, percent: f64) -> Option<f64> {
        let last_above = self.points.iter().rposition(|p| p.percent_above_threshold > percent);
        match last_above {
            None => self.points.first().map(|p| p.seconds),
            Some(i) => self.points.get(i + 1).map(|p| p.seconds),
        }
    }
}

/// Runs the study on `scene` for `methods`, each for `seconds`, against a `ddl+idept` run of
/// `reference_seconds`.
pub fn study(
    effort: &Effort,
    scene: &str,
    methods: &[Method],
    seconds: f64,
    reference_seconds: f64,
) -> Result<Vec<Curve>, ValidationError> {
    let loaded = load(effort, scene)?;
    let camera = loaded.camera(None).expect("a scene always has a camera");
    let view = |mesh: &LightingMesh| render_preview(&loaded, mesh, &camera, IMAGE_SIZE, IMAGE_SIZE).beauty.luminance();
    let run = |method: Method, seconds: f64, observe: &mut dyn FnMut(&Solver<'_>, f64, u64)| {
        let mesh = LightingMesh::build(&loaded, LightingMesh::default_element_size(&loaded));
        let config = SolverConfig::for_mesh(method, &mesh, effort.seed);
        let mut solver = Solver::new(&loaded, mesh, config)?;
        let mut stop = TimeLimit(Duration::from_secs_f64(seconds));
        let Ok(_) = solver.run::<std::convert::Infallible>(&mut stop, |s, p| {
            observe(s, p.elapsed.as_secs_f64(), p.photons);
            ControlFlow::Continue(())
        });
        Ok::<_, ValidationError>(solver.into_mesh())
    };
    let converged = view(&run(Method::DdlIdept, reference_seconds, &mut |_, _, _| {})?);
    let vdp = Vdp::new(VdpConfig::default());
    let operator = TumblinRushmeier::default();
    let judge = |image: &GrayImage| -> Result<f64, ValidationError> {
        let (reference, test) = displayed_luminance(&operator, &converged, image);
        Ok(vdp.compare(&reference, &test)?.summary.percent_above_threshold)
    };
    let mut curves = Vec::new();
    for &method in methods {
        let mut images: Vec<(f64, u64, GrayImage)> = Vec::new();
        let mut next = 0.25;
        run(method, seconds, &mut |s, t, photons| {
            if t >= next {
                images.push((t, photons, view(s.mesh())));
                next = 2.0 * t;
            }
        })?;
        let points = images
            .iter()
            .map(|(t, photons, image)| {
                Ok(Point { seconds: *t, photons: *photons, percent_above_threshold: judge(image)? })
            })
            .collect::<Result<Vec<_>, ValidationError>>()?;
        curves.push(Curve { scene: scene.to_owned(), method, points });
    }
    Ok(curves)
}

/// The curves as CSV: `scene,method,seconds,photons,percent_above_threshold`.
pub fn csv(curves: &[Curve]) -> String {
    let mut out = String::from("scene,method,seconds,photons,percent_above_threshold\n");
    for c in curves {
        for p in &c.points {
            out.push_str(&format!(
                "{},{},{:.3},{},{:.3}\n",
                c.scene,
                c.method.name(),
                p.seconds,
                p.photons,
                p.percent_above_threshold
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(points: &[(f64, f64)]) -> Curve {
        Curve {
            scene: "s".into(),
            method: Method::Dept,
            points: points.iter().map(|&(t, p)| Point { seconds: t, photons: 0, percent_above_threshold: p }).collect(),
        }
    }

    #[test]
    fn the_time_to_a_level_is_when_the_curve_stays_below_it() {
        let c = curve(&[(1.0, 40.0), (2.0, 4.0), (4.0, 6.0), (8.0, 0.5), (16.0, 0.2)]);
        assert_eq!(c.time_to(5.0), Some(8.0));
        assert_eq!(c.time_to(1.0), Some(8.0));
        assert_eq!(c.time_to(50.0), Some(1.0));
        assert_eq!(c.time_to(0.1), None);
    }
}
