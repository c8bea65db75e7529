//! The meshing study: how many elements each subdivision criterion needs for the same image
//! (Myszkowski 2002, §1.2: Myszkowski, Khodulev and Kopylov's brightness criterion, and the
//! improvement the indirect estimate brings, Volevich et al. 2000).
//!
//! One converged DEPT solution on the uniform mesh provides the indirect light, the same for
//! every variant (splits keep the interpolated field). Each variant then computes the direct
//! light with DDL under one criterion, refining as that criterion says:
//!
//! - **uniform**: every element split `k` times, no adaptive refinement;
//! - **radiometric**: the exact direct illuminance at an edge's midpoint differs from its
//!   interpolation by more than a fraction of it;
//! - **brightness, direct only**: by more than a number of brightness JNDs, judged on the
//!   direct light alone (Myszkowski, Khodulev and Kopylov);
//! - **brightness with an ambient term**: the same, with a uniform estimate of the indirect
//!   light added (Gibson and Hubbold 1997);
//! - **brightness with the indirect estimate**: the same, with the indirect light on the mesh
//!   added, which washes out discontinuities no one would see (Volevich et al. 2000).
//!
//! The view is rendered from each mesh and compared by the VDP, as displayed, with a
//! reference meshed far finer (brightness with the indirect estimate at a quarter JND, two
//! more levels), or, where that mesh would cost hours, with the view whose direct light is
//! computed exactly at every pixel ([`Reference`]). For each criterion the study sweeps its
//! parameter from coarse to fine ([`Sweep`]) and reports the elements of the first setting
//! whose image differs visibly in fewer than 1 % of the pixels.

use std::ops::ControlFlow;

use jnd_hvs::{Vdp, VdpConfig};
use jnd_image::{GrayImage, TumblinRushmeier};
use jnd_lighting::{
    Criterion, Ddl, DdlConfig, IndirectEstimate, LightingMesh, Solver, TimeLimit, element_levels, render_exact_direct,
    render_preview,
};

use crate::cases::{Effort, load, solve};
use crate::error::ValidationError;

/// Side of the square images compared (pixels).
pub const IMAGE_SIZE: usize = 256;

/// The share of pixels visibly different from the reference a mesh may leave (%).
pub const TARGET_PERCENT: f64 = 1.0;

/// A picture of a variant's mesh: the view, and the level of the element each pixel sees.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshPicture {
    /// The view as rendered from the mesh (cd/m²).
    pub view: GrayImage,
    /// The element levels ([`jnd_lighting::element_levels`]).
    pub levels: GrayImage,
}

/// One variant of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The criterion's name.
    pub criterion: &'static str,
    /// Its parameter, as written in the report.
    pub parameter: String,
    /// Leaf elements of the final mesh.
    pub elements: usize,
    /// Percent of pixels above one JND against the reference.
    pub percent_above_threshold: f64,
    /// The mesh, seen from the camera.
    pub picture: MeshPicture,
}

/// The study on one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The scene's file name.
    pub scene: String,
    /// Elements of the uniform mesh the variants start from.
    pub base_elements: usize,
    /// Elements of the reference mesh ([`Reference::FinerMesh`]); `None` for the exact direct
    /// light.
    pub reference_elements: Option<usize>,
    /// Every variant, each criterion's coarse to fine.
    pub rows: Vec<Row>,
}

impl Study {
    /// The first row of `criterion` within [`TARGET_PERCENT`], if any.
    pub fn needed(&self, criterion: &str) -> Option<&Row> {
        self.rows.iter().find(|r| r.criterion == criterion && r.percent_above_threshold < TARGET_PERCENT)
    }
}

/// The criteria's names in report order.
pub const CRITERIA: [&str; 5] = [
    "uniform",
    "radiometric",
    "brightness (direct only)",
    "brightness with an ambient term",
    "brightness with the indirect estimate",
];

/// What the variants' views are compared with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reference {
    /// The view from a mesh refined far finer: brightness with the indirect estimate at a
    /// quarter JND, two more levels.
    FinerMesh,
    /// The view with the exact direct light at every pixel ([`render_exact_direct`]), what
    /// refinement tends to; for scenes whose finer mesh would cost hours (the theatre's, at a
    /// quarter JND two levels down, passed 2.5 GB and twenty minutes unfinished).
    ExactDirect,
}

/// The settings each adaptive criterion is tried at, coarse to fine (the uniform mesh is
/// always split 0, 1 and 2 times).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sweep {
    /// Radiometric 100 % to 2 % in six steps, brightness 32 to ½ JND in halvings.
    Full,
    /// Every other setting of each parameter (radiometric 50, 10 and 2 %; brightness 16, 4
    /// and 1 JND), for scenes whose DDL runs are long: the theatre's 581 lights cost 581
    /// shadow rays per vertex and per trial midpoint.
    Sparse,
}

impl Sweep {
    fn radiometric(self) -> &'static [f64] {
        match self {
            Sweep::Full => &[1.0, 0.5, 0.2, 0.1, 0.05, 0.02],
            Sweep::Sparse => &[0.5, 0.1, 0.02],
        }
    }

    fn jnd(self) -> &'static [f64] {
        match self {
            Sweep::Full => &[32.0, 16.0, 8.0, 4.0, 2.0, 1.0, 0.5],
            Sweep::Sparse => &[16.0, 4.0, 1.0],
        }
    }
}

/// Runs the study on `scene` with `photons` for the shared indirect solution, handing each
/// row to `progress` as it is made.
pub fn study(
    effort: &Effort,
    scene: &str,
    photons: u64,
    (sweep, reference): (Sweep, Reference),
    progress: &mut dyn FnMut(&Row),
) -> Result<Study, ValidationError> {
    let loaded = load(effort, scene)?;
    let h = LightingMesh::default_element_size(&loaded);
    let base = solve(&loaded, h, photons, effort.seed, None)?;
    let camera = loaded.camera(None).expect("a scene always has a camera");
    let base_config = DdlConfig::for_element_size(h);
    // DDL to completion on a copy of the base mesh split `uniform` times.
    let mesh_with = |criterion: Criterion, uniform: u8, max_level: u8| -> Result<LightingMesh, ValidationError> {
        let mut mesh = base.clone();
        for _ in 0..uniform {
            let leaves: Vec<jnd_lighting::ElementId> = mesh.leaves().map(|(id, _)| id).collect();
            mesh.split_many(&leaves);
        }
        let config = DdlConfig { criterion, max_level, ..base_config };
        let ddl = Ddl::new(&loaded, &mesh, config);
        let mut solver = Solver::with_methods(&loaded, mesh, vec![Box::new(ddl)])?;
        let mut unlimited = TimeLimit(std::time::Duration::MAX);
        let Ok(_) = solver.run::<std::convert::Infallible>(&mut unlimited, |_, _| ControlFlow::Continue(()));
        Ok(solver.into_mesh())
    };
    let view = |mesh: &LightingMesh| render_preview(&loaded, mesh, &camera, IMAGE_SIZE, IMAGE_SIZE).beauty.luminance();
    let max = base_config.max_level;
    let (reference, reference_elements) = match reference {
        Reference::FinerMesh => {
            let finer = mesh_with(Criterion::Brightness { jnd: 0.25, indirect: IndirectEstimate::Mesh }, 0, max + 2)?;
            (view(&finer), Some(finer.leaves().count()))
        }
        Reference::ExactDirect => {
            (render_exact_direct(&loaded, &base, &camera, IMAGE_SIZE, IMAGE_SIZE).beauty.luminance(), None)
        }
    };
    let vdp = Vdp::new(VdpConfig::default());
    let judge = |image: &GrayImage| -> Result<f64, ValidationError> {
        Ok(vdp.compare_displayed(&TumblinRushmeier::default(), &reference, image)?.summary.percent_above_threshold)
    };
    let never = Criterion::Radiometric { relative: f64::INFINITY };
    let mut variants: Vec<(&'static str, String, Criterion, u8, u8)> = Vec::new();
    for k in 0..=2u8 {
        variants.push((CRITERIA[0], format!("{} splits (h/{})", k, 1u32 << k), never, k, k));
    }
    for &relative in sweep.radiometric() {
        variants.push((CRITERIA[1], format!("{:.0} %", 100.0 * relative), Criterion::Radiometric { relative }, 0, max));
    }
    let estimates = [
        (CRITERIA[2], IndirectEstimate::None),
        (CRITERIA[3], IndirectEstimate::Ambient),
        (CRITERIA[4], IndirectEstimate::Mesh),
    ];
    for (name, indirect) in estimates {
        for &jnd in sweep.jnd() {
            variants.push((name, format!("{jnd} JND"), Criterion::Brightness { jnd, indirect }, 0, max));
        }
    }
    let mut rows = Vec::new();
    for (criterion, parameter, rule, uniform, max_level) in variants {
        let mesh = mesh_with(rule, uniform, max_level)?;
        let image = view(&mesh);
        let percent_above_threshold = judge(&image)?;
        let levels = element_levels(&loaded, &mesh, &camera, IMAGE_SIZE, IMAGE_SIZE);
        let picture = MeshPicture { view: image, levels };
        let row = Row { criterion, parameter, elements: mesh.leaves().count(), percent_above_threshold, picture };
        progress(&row);
        rows.push(row);
    }
    Ok(Study { scene: scene.to_owned(), base_elements: base.leaves().count(), reference_elements, rows })
}
