//! A scene: triangles, their materials and emission, lights, cameras, and the BVH.

use std::sync::Arc;

use glam::Vec2;
use jnd_image::{Rgb, luminance};

use crate::{Bounds, Bvh, Camera, CameraPath, Light, LightTree, Material, PlanarMirrors, Texture, Triangle};

/// A material as the scene uses it: its name, how it scatters, and what it emits.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMaterial {
    /// Name in the file (or its index).
    pub name: String,
    /// Scattering.
    pub material: Material,
    /// Emitted luminance (cd/m²) per channel; zero for non-emitters.
    pub emission: Rgb,
    /// Base-colour texture multiplying the material's reflectance, where the file has one.
    pub base_colour_texture: Option<Arc<Texture>>,
    /// Emissive texture multiplying `emission`, where the file has one.
    pub emissive_texture: Option<Arc<Texture>>,
}

impl SurfaceMaterial {
    /// An untextured Lambertian surface of `reflectance`, emitting `emission` (cd/m²; zero
    /// for a surface that only reflects).
    pub fn lambertian(name: impl Into<String>, reflectance: Rgb, emission: Rgb) -> Self {
        Self {
            name: name.into(),
            material: Material::Lambertian { reflectance },
            emission,
            base_colour_texture: None,
            emissive_texture: None,
        }
    }

    /// Emitted luminance (cd/m²) at texture coordinates `uv`: `emission` times the
    /// emissive texture there (`emission` without a texture or coordinates).
    pub fn emission_at(&self, uv: Option<Vec2>) -> Rgb {
        let (Some(tex), Some(uv)) = (&self.emissive_texture, uv) else { return self.emission };
        let t = tex.sample(uv);
        std::array::from_fn(|k| self.emission[k] * t[k])
    }

    /// The mean emitted luminance over `triangle` (cd/m²): what the lighting simulation
    /// emits from it. With an emissive texture, the mean of 64 stratified samples over the
    /// triangle's texture coordinates, so its flux is right while the pattern within the
    /// triangle is seen only where a ray meets it.
    pub fn mean_emission(&self, triangle: &Triangle) -> Rgb {
        const N: usize = 8;
        if self.emissive_texture.is_none() || triangle.uvs.is_none() {
            return self.emission;
        }
        // The centroids of the N² equal sub-triangles, in barycentric coordinates × N.
        let centroids = (0..N).flat_map(|i| {
            (0..N - i).flat_map(move |j| {
                let (i, j) = (i as f32, j as f32);
                let down = (i + j + 1.0 < N as f32).then_some((i + 2.0 / 3.0, j + 2.0 / 3.0));
                std::iter::once((i + 1.0 / 3.0, j + 1.0 / 3.0)).chain(down)
            })
        });
        let mut sum = [0.0f64; 3];
        for (u, v) in centroids {
            let e = self.emission_at(triangle.uv(u / N as f32, v / N as f32));
            for k in 0..3 {
                sum[k] += f64::from(e[k]);
            }
        }
        sum.map(|s| (s / (N * N) as f64) as f32)
    }

    /// The material at texture coordinates `uv`: its reflectances multiplied by the
    /// base-colour texture there (unchanged without a texture or coordinates).
    pub fn at(&self, uv: Option<Vec2>) -> Material {
        let (Some(tex), Some(uv)) = (&self.base_colour_texture, uv) else { return self.material.clone() };
        let t = tex.sample(uv);
        let mul = |c: Rgb| -> Rgb { std::array::from_fn(|k| c[k] * t[k]) };
        match &self.material {
            Material::Lambertian { reflectance } => Material::Lambertian { reflectance: mul(*reflectance) },
            Material::Mirror { reflectance } => Material::Mirror { reflectance: mul(*reflectance) },
            Material::Glossy { diffuse, specular, exponent } => {
                Material::Glossy { diffuse: mul(*diffuse), specular: *specular, exponent: *exponent }
            }
            other => other.clone(),
        }
    }
}

/// Everything a lighting simulation needs, flattened to world space.
#[derive(Debug)]
pub struct Scene {
    triangles: Vec<Triangle>,
    materials: Vec<SurfaceMaterial>,
    lights: Vec<Light>,
    light_tree: LightTree,
    cameras: Vec<Camera>,
    camera_paths: Vec<CameraPath>,
    warnings: Vec<String>,
    light_names: Vec<String>,
    bvh: Bvh,
    bounds: Bounds,
    mirrors: PlanarMirrors,
}

impl Scene {
    /// A scene from its parts. Every triangle whose material emits becomes an area light
    /// (appended to `lights`); the BVH is built here, once.
    ///
    /// # Panics
    /// When a triangle names a material index that `materials` does not have.
    pub fn new(
        triangles: Vec<Triangle>,
        materials: Vec<SurfaceMaterial>,
        mut lights: Vec<Light>,
        cameras: Vec<Camera>,
    ) -> Self {
        for (i, t) in triangles.iter().enumerate() {
            let emission = materials[t.material as usize].mean_emission(t);
            if luminance(emission) > 0.0 {
                lights.push(Light::Area { triangle: i as u32, vertices: t.vertices, luminance: emission });
            }
        }
        let bvh = Bvh::build(&triangles);
        let bounds = Bounds::around(triangles.iter().flat_map(|t| t.vertices))
            .unwrap_or(Bounds { min: glam::Vec3::ZERO, max: glam::Vec3::ZERO });
        let mirrors = PlanarMirrors::new(&triangles, &materials);
        let light_tree = LightTree::build(&lights);
        Self {
            triangles,
            materials,
            lights,
            light_tree,
            cameras,
            camera_paths: Vec::new(),
            warnings: Vec::new(),
            light_names: Vec::new(),
            bvh,
            bounds,
            mirrors,
        }
    }

    /// The sphere the scene fits in (at least 1 mm across).
    pub fn extent(&self) -> crate::Extent {
        crate::Extent { centre: self.bounds.centre(), radius: (0.5 * self.bounds.size().length()).max(1e-3) }
    }

    /// Whether the light sample `s` reaches `p` (unit normal `n`) unblocked: a shadow ray to
    /// the sample's point, or, for a light at infinity, to beyond the scene.
    pub fn reaches(&self, p: glam::Vec3, n: glam::Vec3, s: &crate::LightSample) -> bool {
        if s.distance.is_finite() {
            !self.bvh().occluded(p, n, s.point)
        } else {
            !self.bvh().occluded_towards(p, n, s.direction, self.distance_beyond(p))
        }
    }

    /// A distance from `p` beyond everything in the scene (m): how far a shadow ray towards a
    /// light at infinity must go.
    pub fn distance_beyond(&self, p: glam::Vec3) -> f32 {
        2.0 * self.bounds.size().length() + p.distance(self.bounds.centre()) + 1.0
    }

    /// The planar mirrors, in which lights have images.
    pub fn planar_mirrors(&self) -> &PlanarMirrors {
        &self.mirrors
    }

    /// The triangles.
    pub fn triangles(&self) -> &[Triangle] {
        &self.triangles
    }

    /// The materials, indexed by `Triangle::material`.
    pub fn materials(&self) -> &[SurfaceMaterial] {
        &self.materials
    }

    /// The material of triangle `t`.
    pub fn material_of(&self, t: u32) -> &SurfaceMaterial {
        &self.materials[self.triangles[t as usize].material as usize]
    }

    /// The lights, area lights last.
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    /// The tree over the lights that have a position, for choosing among many.
    pub fn light_tree(&self) -> &LightTree {
        &self.light_tree
    }

    /// The scene with `paths` as its animated cameras.
    pub fn with_camera_paths(mut self, paths: Vec<CameraPath>) -> Self {
        self.camera_paths = paths;
        self
    }

    /// The scene with what its importer skipped, said for the user.
    pub fn with_warnings(mut self, warnings: Vec<String>) -> Self {
        self.warnings = warnings;
        self
    }

    /// The scene with `names` for its first lights (the file's, in their order).
    pub fn with_light_names(mut self, names: Vec<String>) -> Self {
        self.light_names = names;
        self
    }

    /// The name of light `index` in the file (its node's or the light's own), if it has one.
    pub fn light_name(&self, index: usize) -> Option<&str> {
        self.light_names.get(index).map(String::as_str)
    }

    /// What the importer skipped and why (a camera jnd cannot use), one sentence each.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The animated cameras of the file.
    pub fn camera_paths(&self) -> &[CameraPath] {
        &self.camera_paths
    }

    /// The animated camera named `name`, or the first one.
    pub fn camera_path(&self, name: Option<&str>) -> Option<&CameraPath> {
        match name {
            Some(n) => self.camera_paths.iter().find(|p| p.camera.name == n),
            None => self.camera_paths.first(),
        }
    }

    /// The cameras of the file.
    pub fn cameras(&self) -> &[Camera] {
        &self.cameras
    }

    /// The camera named `name`, or the first one, or one framing the scene.
    pub fn camera(&self, name: Option<&str>) -> Option<Camera> {
        match name {
            Some(n) => self.cameras.iter().find(|c| c.name == n).cloned(),
            None => Some(self.cameras.first().cloned().unwrap_or_else(|| Camera::framing(&self.bounds()))),
        }
    }

    /// The ray queries.
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The bounding box of all triangles.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// Total flux of the lights that have one (lm).
    pub fn total_flux(&self) -> f64 {
        self.lights.iter().filter_map(Light::flux).sum()
    }
}
