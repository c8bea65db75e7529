//! The convergence study: how soon each lighting method's image stops differing visibly from
//! the converged one (Myszkowski 2002, §1.4.1, Figs. 1.5 and 1.7).
//!
//! For a scene, a long `ddl+idept` run gives the converged image (the view rendered from the
//! mesh, as the intermediate images are); `ddl+shr`, deterministic, is judged against its
//! own final image when it completes within the run, as in the paper. Each method runs for a
//! fixed time; at
//! `0.25 s · 2^k` the view is rendered from its mesh and the VDP, as displayed through the
//! Tumblin–Rushmeier operator, gives the share of pixels that differ visibly from the
//! converged image. The curves are the paper's plots; the times at which each falls below
//! 5 % and 1 % are its figures of merit.
//!
//! The same runs compare the stopping rules (§1.4.3). The perceptual rule stops at the first
//! image that differs visibly in fewer than 1 % of pixels from the converged image it
//! extrapolates from that image and the one of half its time ([`Curve::perceptual_stop`],
//! [`jnd_lighting::Extrapolation`]). An energy rule stops when the indirect solution's relative
//! RMS error reaches a threshold; to promise a visible quality (fewer than 1 % of pixels
//! visibly different from the converged image) on every scene it must use the smallest of
//! the errors at which each scene first reaches that quality ([`energy_comparison`]).

use std::ops::ControlFlow;
use std::time::Duration;

use jnd_hvs::{Vdp, VdpConfig};
use jnd_image::{GrayImage, TumblinRushmeier};
use jnd_lighting::{Extrapolation, LightingMesh, Method, Solver, SolverConfig, TimeLimit, render_preview};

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
    /// Percent of pixels above one JND against the converged image the perceptual rule
    /// extrapolates from this image and the previous one (none for the first).
    pub percent_against_previous: Option<f64>,
    /// Relative RMS error of the indirect solution then.
    pub indirect_relative_error: f32,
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
    /// Solver time (s) and the indirect solution's relative RMS error after every step.
    pub errors: Vec<(f64, f32)>,
}

impl Curve {
    /// Where the perceptual rule with `threshold_percent` stops.
    pub fn perceptual_stop(&self, threshold_percent: f64) -> Option<&Point> {
        self.points.iter().find(|p| p.percent_against_previous.is_some_and(|v| v < threshold_percent))
    }

    /// The first time the indirect error is at or below `error`.
    pub fn time_to_error(&self, error: f32) -> Option<f64> {
        self.errors.iter().find(|e| e.1 <= error).map(|e| e.0)
    }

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
/// `reference_seconds` (`ddl+shr` against its own final image if it completes).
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
    let run = |method: Method, seconds: f64, observe: &mut dyn FnMut(&Solver<'_>, &jnd_lighting::Progress)| {
        let mesh = LightingMesh::build(&loaded, LightingMesh::default_element_size(&loaded));
        let config = SolverConfig::for_mesh(&mesh, effort.seed);
        let mut solver = method.solver(&loaded, mesh, config)?;
        let mut stop = TimeLimit(Duration::from_secs_f64(seconds));
        let Ok(_) = solver.run::<std::convert::Infallible>(&mut stop, |s, p| {
            observe(s, p);
            ControlFlow::Continue(())
        });
        Ok::<_, ValidationError>(solver.into_mesh())
    };
    let converged = view(&run(Method::DdlIdept, reference_seconds, &mut |_, _| {})?);
    let vdp = Vdp::new(VdpConfig::default());
    let operator = TumblinRushmeier::default();
    let judge = |reference: &GrayImage, image: &GrayImage| -> Result<f64, ValidationError> {
        Ok(vdp.compare_displayed(&operator, reference, image)?.summary.percent_above_threshold)
    };
    let mut curves = Vec::new();
    for &method in methods {
        let mut images: Vec<(f64, u64, f32, GrayImage)> = Vec::new();
        let mut errors = Vec::new();
        let mut next = 0.25;
        let mut complete = false;
        let last = run(method, seconds, &mut |s, p| {
            complete = p.complete;
            let t = p.elapsed.as_secs_f64();
            errors.push((t, p.indirect_relative_error));
            if t >= next {
                images.push((t, p.photons, p.indirect_relative_error, view(s.mesh())));
                next = 2.0 * t;
            }
        })?;
        // As the paper does, SHR is judged against its own final image when it completes
        // within the run: its discretisation of the light differs slightly from the photon
        // tracer's, and the study asks how fast each method converges, not to what.
        let own = (method == Method::DdlShr && complete).then(|| view(&last));
        let reference = own.as_ref().unwrap_or(&converged);
        let mut points = Vec::new();
        let mut extrapolation = Extrapolation::default();
        for (k, (t, photons, error, image)) in images.iter().enumerate() {
            let percent_against_previous = match k {
                0 => None,
                _ => Some(judge(image, &extrapolation.converged(image, &images[k - 1].3).0)?),
            };
            points.push(Point {
                seconds: *t,
                photons: *photons,
                percent_above_threshold: judge(reference, image)?,
                percent_against_previous,
                indirect_relative_error: *error,
            });
        }
        curves.push(Curve { scene: scene.to_owned(), method, points, errors });
    }
    Ok(curves)
}

/// The stopping rules compared on one scene, for one method.
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyRow {
    /// The scene's file name.
    pub scene: String,
    /// When the perceptual rule (1 %) stops, and how far from the converged image it is then.
    pub perceptual: Option<(f64, f64)>,
    /// When the view first stays within 1 % of the converged image, and the indirect error then.
    pub quality: Option<(f64, f32)>,
    /// The energy threshold that promises that quality on every scene of the comparison.
    pub safe_error: f32,
    /// When an energy rule with `safe_error` stops on this scene.
    pub energy: Option<f64>,
    /// How long the run lasted (s): a rule that did not stop takes longer.
    pub run_seconds: f64,
}

impl EnergyRow {
    /// The energy rule's time over the perceptual rule's, or a lower bound for it (`true`)
    /// when the energy rule had not stopped by the end of the run.
    pub fn ratio(&self) -> Option<(f64, bool)> {
        let (perceptual, _) = self.perceptual?;
        Some(match self.energy {
            Some(e) => (e / perceptual, false),
            None => (self.run_seconds / perceptual, true),
        })
    }
}

/// The perceptual rule against an energy rule that promises the same visible quality on all
/// the scenes, for `method`'s curves.
pub fn energy_comparison(curves: &[Curve], method: Method) -> Vec<EnergyRow> {
    let chosen: Vec<&Curve> = curves.iter().filter(|c| c.method == method).collect();
    let quality = |c: &Curve| {
        let t = c.time_to(1.0)?;
        let p = c.points.iter().find(|p| p.seconds == t)?;
        Some((t, p.indirect_relative_error))
    };
    let safe_error = chosen.iter().filter_map(|c| quality(c)).map(|q| q.1).fold(f32::INFINITY, f32::min);
    chosen
        .iter()
        .map(|c| EnergyRow {
            scene: c.scene.clone(),
            perceptual: c.perceptual_stop(1.0).map(|p| (p.seconds, p.percent_above_threshold)),
            quality: quality(c),
            safe_error,
            energy: c.time_to_error(safe_error),
            run_seconds: c.errors.last().map_or(0.0, |e| e.0),
        })
        .collect()
}

/// The curves as CSV: `scene,method,seconds,photons,percent_above_threshold,
/// percent_against_previous,indirect_relative_error` (the second percentage empty for the
/// first image).
pub fn csv(curves: &[Curve]) -> String {
    let mut out = String::from(
        "scene,method,seconds,photons,percent_above_threshold,percent_against_previous,indirect_relative_error\n",
    );
    for c in curves {
        for p in &c.points {
            out.push_str(&format!(
                "{},{},{:.3},{},{:.3},{},{:.5}\n",
                c.scene,
                c.method.name(),
                p.seconds,
                p.photons,
                p.percent_above_threshold,
                p.percent_against_previous.map_or(String::new(), |v| format!("{v:.3}")),
                p.indirect_relative_error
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
            points: points
                .iter()
                .map(|&(t, p)| Point {
                    seconds: t,
                    photons: 0,
                    percent_above_threshold: p,
                    percent_against_previous: None,
                    indirect_relative_error: 0.0,
                })
                .collect(),
            errors: Vec::new(),
        }
    }

    /// Two scenes reach the visible quality at indirect errors of 2 % and 1 %: only 1 %
    /// promises it on both, and on the first scene the energy rule then runs on past it.
    #[test]
    fn the_energy_threshold_that_promises_the_quality_everywhere_is_the_smallest() {
        let scene = |name: &str, quality_at: f64, error_at_quality: f32| {
            let mut c = curve(&[(1.0, 30.0), (quality_at, 0.5), (2.0 * quality_at, 0.1)]);
            c.scene = name.into();
            c.points[1].indirect_relative_error = error_at_quality;
            c.points[2].percent_against_previous = Some(0.4);
            // The error falls as 1/√t from 4 % at 1 s.
            c.errors = (1..=64).map(|t| (f64::from(t), 0.04 / (t as f32).sqrt())).collect();
            c
        };
        let curves = [scene("a", 4.0, 0.02), scene("b", 16.0, 0.01)];
        let rows = energy_comparison(&curves, Method::Dept);
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].safe_error, 0.01);
        assert_eq!(rows[0].quality, Some((4.0, 0.02)));
        assert_eq!(rows[0].perceptual, Some((8.0, 0.1)));
        // 0.04 / √t ≤ 0.01 from t = 16 s.
        assert_eq!(rows[0].energy, Some(16.0));
        assert_eq!(rows[0].ratio(), Some((2.0, false)));
        assert_eq!(rows[1].energy, Some(16.0));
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
