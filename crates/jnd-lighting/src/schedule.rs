//! The schedules a user chooses: which methods write the lighting mesh, with which
//! parameters. This is the one module that knows every concrete method; the solver runs
//! whatever it is given.
//!
//! | [`Method`] | direct component | indirect component |
//! |---|---|---|
//! | `dept` | photon tracing (DEPT) | photon tracing |
//! | `ddl+idept` | deterministic direct lighting (DDL) | photon tracing (IDEPT) |
//! | `hybrid` | DEPT, then DDL taking over (Myszkowski 2002, §1.4.2) | IDEPT |
//! | `ddl+shr` | DDL | shooting hierarchical radiosity (SHR) |
//!
//! Adding a method is one file implementing [`crate::LightingMethod`], one [`Method`] arm
//! (its name in [`Method::ALL`] and its construction in [`Method::solver`]) and one field of
//! [`SolverConfig`] for its parameters.

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use jnd_scene::Scene;

use crate::LightingError;
use crate::ddl::{Ddl, DdlConfig};
use crate::density::Neighbourhoods;
use crate::dept::{Dept, DeptConfig};
use crate::hybrid::{Hybrid, HybridConfig};
use crate::mesh::LightingMesh;
use crate::method::{Components, LightingMethod};
use crate::shr::{Shr, ShrConfig};
use crate::solver::Solver;

/// The global illumination methods, as a user chooses them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// DEPT first; DDL gradually replacing its direct component from the switch-over the
    /// heuristic sets; IDEPT to the end.
    Hybrid,
    /// Density-estimation photon tracing for direct and indirect light.
    Dept,
    /// Deterministic direct lighting with perceptual adaptive meshing; photon tracing for
    /// the indirect light, the two taking turns.
    DdlIdept,
    /// Deterministic direct lighting with perceptual adaptive meshing; shooting hierarchical
    /// radiosity for the indirect light (diffuse scenes with few polygons).
    DdlShr,
}

impl Method {
    /// Every method, the default (the hybrid) first.
    pub const ALL: [Method; 4] = [Method::Hybrid, Method::Dept, Method::DdlIdept, Method::DdlShr];

    /// Its name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dept => "dept",
            Self::DdlIdept => "ddl+idept",
            Self::Hybrid => "hybrid",
            Self::DdlShr => "ddl+shr",
        }
    }

    /// One line on what it computes, for help texts.
    pub fn summary(self) -> &'static str {
        match self {
            Self::Hybrid => "DEPT for direct, DDL then IDEPT, switched by the hybrid schedule",
            Self::Dept => "density-estimation photon tracing, direct and indirect",
            Self::DdlIdept => "deterministic direct lighting with adaptive meshing, photon-traced indirect",
            Self::DdlShr => "deterministic direct lighting with adaptive meshing, hierarchical radiosity",
        }
    }

    /// Whether it traces photons (and so needs the density filter's neighbourhoods).
    pub fn traces_photons(self) -> bool {
        self != Self::DdlShr
    }

    /// What this method leaves out of `scene`'s light, if anything: SHR transfers light
    /// between diffuse surfaces only, so with `ddl+shr` mirrors and glass absorb what
    /// reaches them (the direct light seen in planar mirrors is still DDL's).
    pub fn limitation(self, scene: &Scene) -> Option<&'static str> {
        let specular = scene.materials().iter().any(|m| m.material.kind() == jnd_scene::Kind::Specular);
        (self == Self::DdlShr && specular).then_some(
            "ddl+shr transfers light between diffuse surfaces only: its mirrors and glass absorb the indirect light \
             (use hybrid or ddl+idept)",
        )
    }

    /// A solver for `scene` on `mesh` running this schedule with `config`'s parameters.
    ///
    /// # Errors
    /// [`LightingError::NoLights`] when no light in the scene emits;
    /// [`LightingError::OverBudget`] when the photon tracer's neighbourhoods would not fit
    /// in `config.memory_budget` beside the mesh.
    pub fn solver<'s>(
        self,
        scene: &'s Scene,
        mesh: LightingMesh,
        config: SolverConfig,
    ) -> Result<Solver<'s>, LightingError> {
        let held = crate::memory::scene_bytes(scene) + crate::memory::mesh_bytes(&mesh);
        let neighbourhoods = self
            .traces_photons()
            .then(|| Neighbourhoods::within(&mesh, config.dept.filter.max_radius, config.memory_budget, held))
            .transpose()?
            .map(Arc::new);
        let mut solver = self.solver_sharing(scene, mesh, config, neighbourhoods.as_ref())?;
        if let Some(budget) = config.memory_budget {
            let held = held + neighbourhoods.as_ref().map_or(0, |n| n.heap_bytes() as u64);
            solver.limit_elements(elements_within(budget, held, neighbourhoods.as_deref(), solver.mesh()));
        }
        Ok(solver)
    }

    /// [`Method::solver`] with the photon tracer's neighbourhoods already found for `mesh`
    /// within `config.dept.filter.max_radius`: replicate solutions of one mesh share them.
    pub(crate) fn solver_sharing<'s>(
        self,
        scene: &'s Scene,
        mesh: LightingMesh,
        config: SolverConfig,
        neighbourhoods: Option<&Arc<Neighbourhoods>>,
    ) -> Result<Solver<'s>, LightingError> {
        let dept = || match neighbourhoods {
            Some(n) => Dept::sharing(scene, &mesh, config.dept, Arc::clone(n)),
            None => Dept::new(scene, &mesh, config.dept),
        };
        let methods: Vec<Box<dyn LightingMethod + 's>> = match self {
            Self::Dept => vec![Box::new(dept()?)],
            Self::DdlIdept => {
                vec![Box::new(Ddl::new(scene, &mesh, config.ddl)), Box::new(dept()?.writing(Components::INDIRECT))]
            }
            Self::Hybrid => {
                let ddl = Ddl::new(scene, &mesh, config.ddl);
                vec![Box::new(Hybrid::new(Box::new(dept()?), Box::new(ddl), config.hybrid))]
            }
            Self::DdlShr => {
                if !crate::dept::emits(scene) {
                    return Err(LightingError::NoLights);
                }
                vec![Box::new(Ddl::new(scene, &mesh, config.ddl)), Box::new(Shr::new(scene, &mesh, config.shr))]
            }
        };
        Solver::with_methods(scene, mesh, methods)
    }
}

/// The most elements `mesh` may grow to by refinement when the run holds `held` bytes of a
/// `budget`: each added element costs [`crate::memory::added_element_bytes`].
pub(crate) fn elements_within(
    budget: u64,
    held: u64,
    neighbourhoods: Option<&Neighbourhoods>,
    mesh: &LightingMesh,
) -> usize {
    let room = budget.saturating_sub(held) / crate::memory::added_element_bytes(neighbourhoods);
    mesh.elements().len().saturating_add(usize::try_from(room).unwrap_or(usize::MAX))
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A method name that is none of [`Method::ALL`]'s.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownMethod(pub String);

impl fmt::Display for UnknownMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
        write!(f, "unknown method `{}` (expected one of: {})", self.0, names.join(", "))
    }
}

impl std::error::Error for UnknownMethod {}

impl FromStr for Method {
    type Err = UnknownMethod;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| UnknownMethod(s.to_owned()))
    }
}

/// The parameters of every method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverConfig {
    /// The photon tracer's parameters.
    pub dept: DeptConfig,
    /// Deterministic direct lighting's parameters.
    pub ddl: DdlConfig,
    /// The hybrid schedule's parameters.
    pub hybrid: HybridConfig,
    /// Hierarchical radiosity's parameters.
    pub shr: ShrConfig,
    /// The most memory (bytes) the run may hold: a photon tracer's neighbourhoods that would
    /// not fit are refused ([`LightingError::OverBudget`]) and refinement stops where the
    /// budget is spent ([`crate::memory`]); `None` for no limit.
    pub memory_budget: Option<u64>,
}

impl SolverConfig {
    /// The defaults of every method for `mesh`, with `seed` for the random streams.
    pub fn for_mesh(mesh: &LightingMesh, seed: u64) -> Self {
        Self {
            dept: DeptConfig::for_mesh(mesh, seed),
            ddl: DdlConfig::for_element_size(mesh.element_size()),
            hybrid: HybridConfig::default(),
            shr: ShrConfig::for_element_size(mesh.element_size()),
            memory_budget: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_method_parses_from_its_name() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>(), Ok(m));
            assert_eq!(m.to_string(), m.name());
        }
        assert_eq!("ddl-idept".parse::<Method>(), Err(UnknownMethod("ddl-idept".into())));
    }
}
