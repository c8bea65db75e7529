//! The hybrid schedule (Myszkowski 2002, §1.4.2): photon tracing first, deterministic direct
//! light taking over, photon tracing for the indirect light to the end.
//!
//! 1. DEPT computes direct and indirect light: within a second the mesh holds a complete,
//!    if blurred, solution.
//! 2. From `t1`, DDL computes the exact direct light at the vertices; each step overlays its
//!    values on DEPT's stochastic direct component, which they gradually replace. When every
//!    vertex has its exact value (`t2`), DDL owns the direct component and refines the mesh.
//! 3. IDEPT continues for the indirect light until the stopping rule ends the run.
//!
//! The switch-over `t1` follows the paper's heuristic. A pilot computes a few vertices with
//! DDL and estimates `t_d1`, the time of its first complete pass (every vertex, and a trial
//! per edge for the refinement). DEPT runs alone for `t0 = max(α · t_d1, t_min)`
//! ([`initial_photon_time`]), and its indirect solution's relative RMS error `ε0` then gives
//! the time it would need to reach `ε_th` at the stochastic rate (error ∝ 1/√t):
//! `t_th = t0 (ε0 / ε_th)²`, and `t1 = min(t_th, t_d1)` ([`switch_time`]): DDL starts once
//! photon tracing has made the indirect light good enough, or once waiting longer would cost
//! more than DDL's own pass.
//!
//! Time here is **work**, counted in rays (photon path segments and shadow rays) rather than
//! read off a clock: the schedule, and so the solution, is then the same at any thread
//! count and on any machine. The paper's floor of 0.5 s becomes the work of
//! [`HybridConfig::min_photon_batches`] photon batches (16 batches of 65 536 photons take
//! about half a second on two cores).

use crate::mesh::{LightingMesh, Split};
use crate::method::{Components, LightingMethod, MethodMesh, PhotonTracing, StepReport, VertexDirect};

/// The hybrid schedule's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridConfig {
    /// `α`: the share of DDL's estimated first pass that DEPT runs alone at least.
    pub alpha: f64,
    /// `ε_th`: the relative RMS error of the indirect solution that is good enough to start
    /// DDL.
    pub target_error: f64,
    /// Vertices the pilot computes to cost DDL's pass.
    pub pilot_vertices: usize,
    /// Photon batches DEPT traces alone at least (the paper's 0.5 s).
    pub min_photon_batches: u64,
}

impl Default for HybridConfig {
    /// α = 0.25, ε_th = 5 %, a pilot of 256 vertices, at least 16 photon batches.
    fn default() -> Self {
        Self { alpha: 0.25, target_error: 0.05, pilot_vertices: 256, min_photon_batches: 16 }
    }
}

/// `t0 = max(α · t_d1, t_min)`: how long DEPT runs alone before the switch is decided.
pub fn initial_photon_time(first_ddl_pass: f64, alpha: f64, floor: f64) -> f64 {
    (alpha * first_ddl_pass).max(floor)
}

/// `t1 = min(t0 (ε0 / ε_th)², t_d1)`: when DDL starts, from the error `ε0` DEPT's
/// indirect solution has at `t0`.
pub fn switch_time(t0: f64, error_at_t0: f64, target_error: f64, first_ddl_pass: f64) -> f64 {
    let t_th = if error_at_t0.is_finite() { t0 * (error_at_t0 / target_error).powi(2) } else { f64::INFINITY };
    t_th.min(first_ddl_pass)
}

/// Where the schedule is.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Before the pilot.
    Pilot,
    /// DEPT alone, for direct and indirect light, until `t0` and then `t1`.
    Photons,
    /// DDL's values overlaid on DEPT's direct component.
    Replacing,
    /// DDL owns the direct component and refines; IDEPT the indirect one.
    Refining,
}

/// DEPT, then DDL gradually replacing its direct component, then DDL and IDEPT.
pub struct Hybrid<'s> {
    dept: Box<dyn PhotonTracing + 's>,
    ddl: Box<dyn VertexDirect + 's>,
    config: HybridConfig,
    phase: Phase,
    /// `t_d1` (rays).
    first_ddl_pass: f64,
    /// `t1` (rays), once decided.
    switch_over: Option<f64>,
    /// Rays cast so far: the schedule's clock.
    work: u64,
}

impl std::fmt::Debug for Hybrid<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hybrid")
            .field("dept", &self.dept.name())
            .field("ddl", &self.ddl.name())
            .field("config", &self.config)
            .field("phase", &self.phase)
            .field("first_ddl_pass", &self.first_ddl_pass)
            .field("switch_over", &self.switch_over)
            .field("work", &self.work)
            .finish()
    }
}

impl<'s> Hybrid<'s> {
    /// The schedule of a photon tracer writing both components (DEPT) and a deterministic
    /// direct-light method (DDL) on one mesh.
    pub fn new(dept: Box<dyn PhotonTracing + 's>, ddl: Box<dyn VertexDirect + 's>, config: HybridConfig) -> Self {
        Self { dept, ddl, config, phase: Phase::Pilot, first_ddl_pass: f64::INFINITY, switch_over: None, work: 0 }
    }

    /// `t_d1`, DDL's estimated first pass (rays), once the pilot has run.
    pub fn estimated_first_ddl_pass(&self) -> f64 {
        self.first_ddl_pass
    }

    /// `t1` (rays of work), once decided.
    pub fn switch_over(&self) -> Option<f64> {
        self.switch_over
    }

    fn run(&mut self, mesh: &mut MethodMesh<'_>) -> StepReport {
        match self.phase {
            Phase::Pilot => {
                let shadow_rays = self.ddl.compute_pending(mesh, self.config.pilot_vertices);
                let per_vertex = shadow_rays as f64 / self.config.pilot_vertices.max(1) as f64;
                // The pass: every vertex, and a trial at the midpoint of every edge (about
                // 1.5 per element).
                let work = mesh.vertices().len() as f64 + 1.5 * mesh.leaves().count() as f64;
                self.first_ddl_pass = per_vertex * work;
                self.phase = Phase::Photons;
                StepReport { shadow_rays, ..StepReport::default() }
            }
            Phase::Photons => {
                let report = self.dept.step(&mut mesh.narrowed(self.dept.writes()));
                let now = self.work as f64;
                let batches = self.dept.batches();
                if self.switch_over.is_none() && batches >= self.config.min_photon_batches {
                    let floor = now * self.config.min_photon_batches as f64 / batches as f64;
                    let t0 = initial_photon_time(self.first_ddl_pass, self.config.alpha, floor);
                    if now >= t0 {
                        let (_, error) = self.dept.indirect_rms_error();
                        self.switch_over =
                            Some(switch_time(t0, f64::from(error), self.config.target_error, self.first_ddl_pass));
                    }
                }
                if self.switch_over.is_some_and(|t1| now >= t1) {
                    self.phase = Phase::Replacing;
                }
                report
            }
            Phase::Replacing => {
                let mut report = self.dept.step(&mut mesh.narrowed(self.dept.writes()));
                report.shadow_rays = self.ddl.step(&mut mesh.narrowed(self.ddl.writes())).shadow_rays;
                if self.ddl.vertices_done() {
                    self.dept.hand_over_direct();
                    self.phase = Phase::Refining;
                }
                report
            }
            Phase::Refining => {
                let mut report = self.ddl.step(&mut mesh.narrowed(self.ddl.writes()));
                report.photons = self.dept.step(&mut mesh.narrowed(self.dept.writes())).photons;
                report
            }
        }
    }
}

impl LightingMethod for Hybrid<'_> {
    fn name(&self) -> &'static str {
        "hybrid"
    }

    fn writes(&self) -> Components {
        Components::BOTH
    }

    fn step(&mut self, mesh: &mut MethodMesh<'_>) -> StepReport {
        let rays_before = self.dept.rays();
        let report = self.run(mesh);
        self.work += self.dept.rays() - rays_before + report.shadow_rays;
        report
    }

    fn follow_splits(&mut self, mesh: &LightingMesh, splits: &[Split]) {
        self.dept.follow_splits(mesh, splits);
        self.ddl.follow_splits(mesh, splits);
    }

    fn finish(&mut self, mesh: &mut MethodMesh<'_>) {
        self.dept.finish(&mut mesh.narrowed(self.dept.writes()));
        self.ddl.finish(&mut mesh.narrowed(self.ddl.writes()));
    }

    fn indirect_error(&self) -> Option<(f32, f32)> {
        Some(self.dept.indirect_rms_error())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The heuristic's arithmetic on mocked timings: a DDL pass estimated at 8 s.
    #[test]
    fn the_switch_over_follows_the_heuristic() {
        // t0 = max(α t_d1, 0.5 s).
        assert_eq!(initial_photon_time(8.0, 0.25, 0.5), 2.0);
        assert_eq!(initial_photon_time(1.0, 0.25, 0.5), 0.5);
        // DEPT at 4 % after 2 s reaches 2 % in 2 · (4/2)² = 8 s: t1 = min(8, t_d1).
        assert!((switch_time(2.0, 0.04, 0.02, 10.0) - 8.0).abs() < 1e-12);
        assert_eq!(switch_time(2.0, 0.04, 0.02, 5.0), 5.0);
        // Already below the target at t0: switch at once.
        assert!((switch_time(2.0, 0.01, 0.02, 10.0) - 0.5).abs() < 1e-12);
        // No error estimate yet (one batch): wait for DDL's pass time.
        assert_eq!(switch_time(2.0, f64::INFINITY, 0.02, 10.0), 10.0);
    }
}
